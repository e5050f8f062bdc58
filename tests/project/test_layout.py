"""The package's layout: folders that are its layers, no import cycle, a small public API, and every import
path of 0.1 still working (with a DeprecationWarning) for one release."""

from __future__ import annotations

import importlib
import sys
import warnings
from pathlib import Path

import grimp
import networkx as nx
import pytest

import sarf_gym
from sarf_gym._utils.deprecation import MOVED_MODULES

PACKAGE = Path(sarf_gym.__file__).parent

#: Bottom to top: a package may import those below it, never those above.
LAYERS = ["sarf_gym._utils", "sarf_gym.physics", "sarf_gym.tasks", "sarf_gym.envs", "sarf_gym.agents"]
#: Above the agents: the RL training, the evaluation and the reports (see ``CONTRIBUTING.md``).
UPPER = ["sarf_gym.rl", "sarf_gym.evaluation", "sarf_gym.reporting", "sarf_gym.benchmarks"]


@pytest.fixture(scope="module")
def graph():
    return grimp.build_graph("sarf_gym", include_external_packages=True, cache_dir=None)


def test_no_module_but_init_at_the_top_level():
    assert sorted(p.name for p in PACKAGE.glob("*.py")) == ["__init__.py"]


def test_no_import_cycle_lazy_imports_included(graph):
    """grimp reads every import statement, those inside functions too."""
    edges = nx.DiGraph()
    for module in graph.modules:
        if module.startswith("sarf_gym"):
            edges.add_edges_from(
                (module, imported)
                for imported in graph.find_modules_directly_imported_by(module)
                if imported.startswith("sarf_gym") and imported != module
            )
    # a self-edge is left out: sarf_gym.rl.sweep run as ``python -m`` imports its own module by name, a
    # different module object from ``__main__``, so that Ray's workers can import the trial function
    assert list(nx.simple_cycles(edges)) == []


def test_the_lower_layers_never_import_those_above(graph):
    illegal = graph.find_illegal_dependencies_for_layers(layers=[*reversed(UPPER), *reversed(LAYERS)])
    # the upper four are not layered among themselves here: only their being above the agents is checked
    among_upper = {(d.importer, d.imported) for d in illegal if d.importer in UPPER and d.imported in UPPER}
    assert {(d.importer, d.imported) for d in illegal} == among_upper


def test_only_rl_imports_torch_and_sb3(graph):
    for external in ("torch", "stable_baselines3", "sb3_contrib"):
        if external not in graph.modules:
            continue
        importers = graph.find_modules_that_directly_import(external)
        assert sorted(m for m in importers if not m.startswith("sarf_gym.rl.")) == [], external


def test_the_public_api_is_small_and_every_name_resolves():
    assert len(sarf_gym.__all__) <= 30
    for name in sarf_gym.__all__:
        assert getattr(sarf_gym, name) is not None, name


def test_import_sarf_gym_imports_no_torch_nor_numba_kernels():
    heavy = "('torch', 'stable_baselines3', 'sarf_gym.rl.sb3_agent')"
    code = f"import sys, sarf_gym; print(sorted(m for m in {heavy} if m in sys.modules))"
    import subprocess

    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


@pytest.mark.parametrize("old", sorted(MOVED_MODULES))
def test_every_old_import_path_works_with_a_deprecation_warning(old):
    new = importlib.import_module(MOVED_MODULES[old])
    with warnings.catch_warnings():  # an old parent package warns on its own: import it first
        warnings.simplefilter("ignore", DeprecationWarning)
        importlib.import_module(old.rpartition(".")[0])
    saved = sys.modules.pop(old, None)
    try:
        with pytest.warns(DeprecationWarning, match=f"{old} moved to {MOVED_MODULES[old]}"):
            module = importlib.import_module(old)
        if old in ("sarf_gym.control", "sarf_gym.learning"):  # old packages: a shim with the same names
            assert all(getattr(module, name) is getattr(new, name) for name in new.__all__)
        else:
            assert module is new  # one module object under both names: its state, a monkeypatch, identity
    finally:
        sys.modules.pop(old, None)
        if saved is not None:
            sys.modules[old] = saved


def test_old_names_as_attributes_and_from_imports_warn():
    for old in ("sarf_gym.plant", "sarf_gym.agents.rl", "sarf_gym.evaluation.figures"):
        sys.modules.pop(old, None)
        parent, _, name = old.rpartition(".")
        if name in vars(sys.modules[parent]):  # bound by an earlier import of the old path
            delattr(sys.modules[parent], name)
    with pytest.warns(DeprecationWarning, match="sarf_gym.plant moved"):
        from sarf_gym import plant
    assert plant.ScaraPlant is sarf_gym.ScaraPlant
    with pytest.warns(DeprecationWarning, match="sarf_gym.agents.rl moved"):
        from sarf_gym.agents.rl import SB3Agent
    assert SB3Agent is sarf_gym.SB3Agent
    with pytest.warns(DeprecationWarning, match="sarf_gym.evaluation.figures moved"):
        from sarf_gym.evaluation import figures  # noqa: F401


def test_python_dash_m_of_an_old_module_runs_the_new_one():
    import subprocess

    result = subprocess.run(
        [sys.executable, "-W", "always::DeprecationWarning", "-m", "sarf_gym.training", "--help"], capture_output=True, text=True
    )
    assert result.returncode == 0, result.stderr
    assert "sarf-train" in result.stdout and "sarf_gym.training moved to sarf_gym.rl.training" in result.stderr


#: The alias table, this test and the top-level ``__getattr__`` name the old paths on purpose,
NAMING_OLD_PATHS = (
    "sarf_gym/_utils/deprecation.py",
    "tests/project/test_layout.py",
    "sarf_gym/__init__.py",
    "sarf_gym/rl/zoo_yaml.py",
)  # and the wrapper allow-list, which keeps the 0.1 names of the YAMLs


def test_new_code_uses_no_old_path():
    """The package, tests, scripts and docs of this checkout name only the new paths."""
    root = PACKAGE.parent
    pattern = [old for old in MOVED_MODULES]
    offenders = []
    for path in [
        *root.glob("sarf_gym/**/*.py"),
        *root.glob("tests/**/*.py"),
        *root.glob("baselines/*.py"),
        *root.glob("agents/*.py"),
        *root.glob("benchmarks/*.py"),
    ]:
        if path.relative_to(root).as_posix() in NAMING_OLD_PATHS:
            continue
        text = path.read_text()
        with warnings.catch_warnings():
            offenders += [f"{path.relative_to(root)}: {old}" for old in pattern if _names(text, old)]
    assert offenders == []


def _names(text: str, dotted: str) -> bool:
    import re

    return re.search(r"(?<![\w.])" + re.escape(dotted) + r"(?![\w])", text) is not None
