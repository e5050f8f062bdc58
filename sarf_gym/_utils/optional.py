"""Optional dependencies, imported where they are used and refused the Gymnasium way when missing."""

from __future__ import annotations

import importlib

from gymnasium.error import DependencyNotInstalled

__all__ = ["require"]


def require(module: str, extra: str, purpose: str):
    """``import module``, or a :class:`gymnasium.error.DependencyNotInstalled` naming the pip command."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise DependencyNotInstalled(
            f"{purpose} needs {module.split('.')[0]} ({exc}); install it with: pip install 'sarf-gym[{extra}]'"
        ) from exc
