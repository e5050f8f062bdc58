"""The docstrings are valid reStructuredText (their tables, literals and lists), checked with docutils.

The docs build (``-W``) checks the documented API's docstrings as Sphinx renders them; this one test checks
every docstring of the package, documented or not."""

import importlib
import inspect
import io
import pkgutil

import docutils.core

import sarf_gym

# Sphinx's own roles and directives (:class:, .. seealso::) are not plain docutils: they are not errors here
SPHINX = ("Unknown interpreted text role", "No role entry", "Unknown directive type", "Trying")


def own_docstrings():
    for info in pkgutil.walk_packages(sarf_gym.__path__, "sarf_gym."):
        module = importlib.import_module(info.name)
        yield info.name, module.__doc__
        for name, obj in vars(module).items():
            if not (inspect.isclass(obj) or inspect.isfunction(obj)) or getattr(obj, "__module__", None) != info.name:
                continue
            yield f"{info.name}.{name}", obj.__doc__
            if inspect.isclass(obj):
                for member, value in vars(obj).items():
                    if inspect.isfunction(value):
                        yield f"{info.name}.{name}.{member}", value.__doc__


def rst_problems(doc: str) -> list[str]:
    stream = io.StringIO()
    docutils.core.publish_doctree(
        inspect.cleandoc(doc), settings_overrides={"warning_stream": stream, "report_level": 2, "halt_level": 5}
    )
    return [
        line
        for line in stream.getvalue().splitlines()
        if any(level in line for level in ("WARNING", "ERROR", "SEVERE")) and not any(s in line for s in SPHINX)
    ]


DOCSTRINGS = [(where, doc) for where, doc in own_docstrings() if doc]


def test_every_docstring_is_valid_restructuredtext():
    assert len(DOCSTRINGS) > 300
    problems = {where: found for where, doc in DOCSTRINGS if (found := rst_problems(doc))}
    assert problems == {}


def test_the_checker_finds_a_malformed_table():
    assert rst_problems("====  ====\na     b\n====  ====\nlonger than the column  x\n====  ====\n")


def test_no_command_describes_itself_with_its_docstrings_first_line_alone():
    """A docstring's first line stops mid-sentence in ``--help`` ("...against 5 s of"): every parser takes
    ``sarf_gym._utils.validation.description(__doc__)``, the whole first paragraph."""
    from pathlib import Path

    root = Path(sarf_gym.__file__).resolve().parents[1]
    sources = [
        *root.joinpath("sarf_gym").rglob("*.py"),
        *root.glob("baselines/*.py"),
        *root.glob("agents/*.py"),
        *root.glob("benchmarks/*.py"),
    ]
    assert len(sources) > 50
    cut = [str(p.relative_to(root)) for p in sources if "__doc__.splitlines()[0]" in p.read_text()]
    assert cut == []
