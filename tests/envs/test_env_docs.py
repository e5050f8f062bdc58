"""The envs' class docstrings are their spec, in the sections of Gymnasium's classic-control envs, with the
options table of ScaraRRPConfig (the source the signature is built from) in their Arguments section."""

import dataclasses
import inspect
import re

import pytest

from sarf_gym.envs.scara_rrp import ScaraRRPEnv
from sarf_gym.envs.scara_rrp_vector import ScaraRRPVectorEnv
from sarf_gym.envs.signature import OPTIONS_MARKER, with_option_signature
from sarf_gym.tasks.scenarios import ScaraRRPConfig

SECTIONS = [
    "Description",
    "Action Space",
    "Observation Space",
    "Rewards",
    "Starting State",
    "Episode End",
    "Info",
    "Arguments",
    "Version History",
]
ENVS = [ScaraRRPEnv, ScaraRRPVectorEnv]


def sections(cls) -> dict[str, str]:
    parts = re.split(r"^## (.+)$", inspect.cleandoc(cls.__doc__), flags=re.M)
    return dict(zip(parts[1::2], parts[2::2]))


def table_options(text: str) -> list[str]:
    """The first column of the rows of the simple tables whose header is ``option  default  meaning``."""
    names, inside = [], False
    lines = text.splitlines()
    for i, line in enumerate(lines):
        if line.startswith("option ") and "default" in line:
            inside = True
        elif inside and line.startswith("===") and i > 0 and not lines[i - 1].startswith("option "):
            inside = False
        elif inside and line and not line.startswith((" ", "===")):
            names.append(line.split()[0])
    return names


@pytest.mark.parametrize("cls", ENVS, ids=lambda c: c.__name__)
def test_the_class_docstring_has_gymnasiums_sections_in_order(cls):
    assert list(sections(cls)) == SECTIONS
    assert all(text.strip() for text in sections(cls).values())
    assert sections(cls)["Version History"].strip().startswith("* v0:")


@pytest.mark.parametrize("cls", ENVS, ids=lambda c: c.__name__)
def test_the_arguments_hold_the_options_table_of_the_config(cls):
    arguments = sections(cls)["Arguments"]
    assert inspect.cleandoc(ScaraRRPConfig.__doc__) in arguments
    assert OPTIONS_MARKER not in cls.__doc__


def test_the_options_table_lists_exactly_the_signatures_options():
    documented = table_options(inspect.cleandoc(ScaraRRPConfig.__doc__))
    fields = [f.name for f in dataclasses.fields(ScaraRRPConfig)]
    # reference and start are in both tables (the second adds the tracking formulation's values)
    assert sorted(set(documented)) == sorted(fields)
    assert [n for n in documented if documented.count(n) > 1] == ["reference", "start", "reference", "start"]
    signature = inspect.signature(ScaraRRPEnv)
    assert all(signature.parameters[name].kind is inspect.Parameter.KEYWORD_ONLY for name in fields)


def test_a_docstring_without_the_marker_is_refused():
    class Env:
        """No marker."""

        def __init__(self, **options):
            pass

    with pytest.raises(ValueError, match="OPTIONS_TABLE"):
        with_option_signature(Env)
