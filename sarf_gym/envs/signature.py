"""The envs' explicit signatures, built from :class:`~sarf_gym.scenarios.ScaraRRPConfig` (the one list of
options), so that ``help()``, ``inspect.signature`` and IDEs that read it show every option with its default."""

from __future__ import annotations

import dataclasses
import inspect

from sarf_gym.scenarios import ScaraRRPConfig

__all__ = ["with_option_signature"]


def _option_parameters() -> list[inspect.Parameter]:
    defaults = ScaraRRPConfig()  # the defaults as the env sees them (checked and completed)
    return [inspect.Parameter(f.name, inspect.Parameter.KEYWORD_ONLY, default=getattr(defaults, f.name), annotation=f.type)
            for f in dataclasses.fields(ScaraRRPConfig)]


def with_option_signature(cls):
    """Class decorator: ``cls.__init__`` keeps its code (``**options`` checked by ``make_config``) and gets a
    signature that lists its own parameters, then every option as keyword-only."""
    own = [p for p in inspect.signature(cls.__init__).parameters.values() if p.kind is not inspect.Parameter.VAR_KEYWORD]
    cls.__init__.__signature__ = inspect.Signature(own + _option_parameters())
    return cls
