"""The import paths of sarf-gym 0.1, kept for one release: each imports its new home with a DeprecationWarning.

0.2.0 put the package's modules into folders that are its layers (physics, tasks, envs, agents, rl,
evaluation, reporting). ``import sarf_gym.plant`` (or ``from sarf_gym.plant import ScaraPlant``) still
works: :class:`MovedModuleFinder` finds the old name, warns, and binds it to the very module object of the
new path, so that the old and the new name share one module (its state, a test's monkeypatch, a
class's identity). ``python -m OLD_NAME`` runs the new module as ``__main__``.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys
import warnings

__all__ = ["MOVED_MODULES", "MovedModuleFinder", "install", "moved_module"]

#: Old dotted module path -> its new one (removed in 0.3.0).
MOVED_MODULES: dict[str, str] = {
    "sarf_gym.action_maps": "sarf_gym.rl.action_maps",
    "sarf_gym.agents.measured_signal": "sarf_gym.agents.rbf_fuzzy_vsc.measured_signal",
    "sarf_gym.agents.measured_step": "sarf_gym.agents.rbf_fuzzy_vsc.measured_step",
    "sarf_gym.agents.rl": "sarf_gym.rl.sb3_agent",
    "sarf_gym.backends": "sarf_gym.physics.backends",
    "sarf_gym.cluster": "sarf_gym.rl.cluster",
    "sarf_gym.control": "sarf_gym.agents.fuzzy",
    "sarf_gym.control.bumpless": "sarf_gym.agents.rbf_fuzzy_vsc.bumpless",
    "sarf_gym.control.fuzzy": "sarf_gym.agents.fuzzy",
    "sarf_gym.envs.sb3": "sarf_gym.rl.vec_env",
    "sarf_gym.evaluation.animation": "sarf_gym.reporting.animation",
    "sarf_gym.evaluation.figures": "sarf_gym.reporting.figures",
    "sarf_gym.evaluation.gains": "sarf_gym.reporting.gains",
    "sarf_gym.evaluation.learning_curves": "sarf_gym.reporting.learning_curves",
    "sarf_gym.evaluation.report": "sarf_gym.reporting.report",
    "sarf_gym.exploration": "sarf_gym.rl.exploration",
    "sarf_gym.features": "sarf_gym.tasks.features",
    "sarf_gym.integrator": "sarf_gym.physics.integrator",
    "sarf_gym.learning": "sarf_gym.agents.rbf_fuzzy_vsc",
    "sarf_gym.learning.gap_ekf": "sarf_gym.agents.rbf_fuzzy_vsc.gap_ekf",
    "sarf_gym.learning.gap_ekf_step": "sarf_gym.agents.rbf_fuzzy_vsc.gap_ekf_step",
    "sarf_gym.learning.gap_ls": "sarf_gym.agents.rbf_fuzzy_vsc.gap_ls",
    "sarf_gym.learning.gap_ls_step": "sarf_gym.agents.rbf_fuzzy_vsc.gap_ls_step",
    "sarf_gym.learning.window": "sarf_gym.agents.rbf_fuzzy_vsc.window",
    "sarf_gym.optional": "sarf_gym._utils.optional",
    "sarf_gym.plant": "sarf_gym.physics.plant",
    "sarf_gym.provenance": "sarf_gym._utils.provenance",
    "sarf_gym.rendering": "sarf_gym.envs.rendering",
    "sarf_gym.scenarios": "sarf_gym.tasks.scenarios",
    "sarf_gym.smoothness": "sarf_gym.rl.smoothness",
    "sarf_gym.sweep": "sarf_gym.rl.sweep",
    "sarf_gym.task": "sarf_gym.tasks.cost",
    "sarf_gym.training": "sarf_gym.rl.training",
    "sarf_gym.trajectories": "sarf_gym.tasks.references",
    "sarf_gym.validation": "sarf_gym._utils.validation",
    "sarf_gym.wrappers": "sarf_gym.rl.wrappers",
}

_REMOVED_IN = "0.3.0"
#: Old subpackages whose contents went to a module or to several places: a shim package stands for each
#: (its children are found through :data:`MOVED_MODULES`, its names in the module that holds them now).
_OLD_PACKAGES = ("sarf_gym.control", "sarf_gym.learning")


def moved_module(old: str):
    """Import ``old``'s new module with a :class:`DeprecationWarning` naming both paths."""
    new = MOVED_MODULES[old]
    warnings.warn(f"{old} moved to {new} in sarf-gym 0.2.0; the old path goes in {_REMOVED_IN}", DeprecationWarning, stacklevel=3)
    return importlib.import_module(new)


class _AliasLoader(importlib.abc.Loader):
    """Puts the new module in ``sys.modules`` under the old name (the import system returns what is there
    after ``exec_module``), leaving the new module's own ``__spec__`` untouched."""

    def create_module(self, spec):
        return None  # a placeholder module; exec_module replaces it

    def exec_module(self, module):
        target = moved_module(module.__name__)
        if module.__name__ in _OLD_PACKAGES:
            module.__path__ = []  # a package, so that its old submodules can be imported through it
            module.__all__ = list(getattr(target, "__all__", ()))
            module.__getattr__ = lambda name: getattr(target, name)
            return
        sys.modules[module.__name__] = target

    def get_code(self, fullname):
        # python -m OLD: run the new module as __main__ (runpy asks the loader for code)
        new = MOVED_MODULES[fullname]
        source = (
            f"import warnings\nwarnings.warn({fullname!r} ' moved to ' {new!r}, DeprecationWarning)\n"
            f"import runpy\nrunpy.run_module({new!r}, run_name='__main__', alter_sys=True)\n"
        )
        return compile(source, f"<moved module {fullname}>", "exec")

    def is_package(self, fullname):
        return fullname in _OLD_PACKAGES


class MovedModuleFinder(importlib.abc.MetaPathFinder):
    """A meta path finder for the names of :data:`MOVED_MODULES` only."""

    _loader = _AliasLoader()

    def find_spec(self, fullname, path=None, target=None):
        if fullname not in MOVED_MODULES:
            return None
        return importlib.machinery.ModuleSpec(fullname, self._loader)


def install() -> None:
    """Put the finder first on ``sys.meta_path`` (once)."""
    if not any(isinstance(finder, MovedModuleFinder) for finder in sys.meta_path):
        sys.meta_path.insert(0, MovedModuleFinder())
