"""The envs' explicit signatures and options tables, built from :class:`~sarf_gym.tasks.scenarios.ScaraRRPConfig`
(the one list of options), so that ``help()``, ``inspect.signature`` and IDEs that read them show every
option with its default."""

from __future__ import annotations

import dataclasses
import inspect
import textwrap

from sarf_gym.tasks.scenarios import ScaraRRPConfig

__all__ = ["with_option_signature", "OPTIONS_MARKER"]

#: The line of an env's class docstring that :func:`with_option_signature` replaces with the options table.
OPTIONS_MARKER = "OPTIONS_TABLE"


def _option_parameters() -> list[inspect.Parameter]:
    defaults = ScaraRRPConfig()  # the defaults as the env sees them (checked and completed)
    return [
        inspect.Parameter(f.name, inspect.Parameter.KEYWORD_ONLY, default=getattr(defaults, f.name), annotation=f.type)
        for f in dataclasses.fields(ScaraRRPConfig)
    ]


def _with_options_table(doc: str, name: str) -> str:
    """``doc`` with its :data:`OPTIONS_MARKER` line replaced by ``ScaraRRPConfig``'s docstring (its tables)."""
    lines = doc.splitlines()
    at = [i for i, line in enumerate(lines) if line.strip() == OPTIONS_MARKER]
    if len(at) != 1:
        raise ValueError(f"{name}'s docstring must hold the line {OPTIONS_MARKER!r} once, where the options go")
    indent = lines[at[0]][: len(lines[at[0]]) - len(lines[at[0]].lstrip())]
    table = textwrap.indent(inspect.cleandoc(ScaraRRPConfig.__doc__), indent, lambda line: bool(line.strip()))
    return "\n".join(lines[: at[0]] + table.splitlines() + lines[at[0] + 1 :])


def with_option_signature(cls):
    """Class decorator: ``cls.__init__`` keeps its code (``**options`` checked by ``make_config``) and gets a
    signature that lists its own parameters, then every option as keyword-only; the options table of
    ``ScaraRRPConfig`` goes into the class docstring at its :data:`OPTIONS_MARKER` line."""
    own = [p for p in inspect.signature(cls.__init__).parameters.values() if p.kind is not inspect.Parameter.VAR_KEYWORD]
    cls.__init__.__signature__ = inspect.Signature(own + _option_parameters())
    cls.__doc__ = _with_options_table(cls.__doc__, cls.__name__)
    return cls
