"""sarf-gym: the RRP SCARA arm of "Sequential Adaptive RBF-Fuzzy Variable Structure Control Applied to
Robotics Systems" as a Gymnasium benchmark for classical adaptive robust control and RL.

``import sarf_gym`` registers ``ScaraRRP-v0``::

    import gymnasium as gym
    import sarf_gym

    env = gym.make("ScaraRRP-v0", scenario="paper-disturbed")
    agent = sarf_gym.make_agent("rbf-fuzzy-vsc", env)

The names below are the public API; each subpackage's ``__all__`` is its own documented API, and names with
a leading underscore are internal. The package's folders are its layers, each importing only those below:
``physics`` < ``tasks`` < ``envs`` < ``agents`` < ``rl`` and ``evaluation`` < ``reporting``.
"""

import importlib

from gymnasium.envs.registration import register, registry

from sarf_gym._utils import deprecation as _deprecation
from sarf_gym.physics.plant import PAPER_PLANT, ScaraPlant
from sarf_gym.tasks.scenarios import SCENARIOS, ScaraRRPConfig, make_config, scenario_names

__version__ = "0.2.0"

#: Public names imported on first use (the env, agents and evaluation pull in numba kernels; SB3Agent pulls
#: in torch and SB3), so that ``import sarf_gym`` stays light.
_LAZY = {
    "ScaraRRPEnv": "sarf_gym.envs.scara_rrp",
    "ScaraRRPVectorEnv": "sarf_gym.envs.scara_rrp_vector",
    "Agent": "sarf_gym.agents.base",
    "make_agent": ("sarf_gym.agents", "make"),
    "agent_names": ("sarf_gym.agents", "names"),
    "register_agent": ("sarf_gym.agents", "register"),
    "make_eval_env": "sarf_gym.evaluation.rollout",
    "rollout": "sarf_gym.evaluation.rollout",
    "episode_metrics": "sarf_gym.evaluation.metrics",
    "SB3Agent": "sarf_gym.rl.sb3_agent",
}

__all__ = ["ScaraPlant", "PAPER_PLANT", "ScaraRRPConfig", "SCENARIOS", "make_config", "scenario_names", *_LAZY, "__version__"]

_OLD_TOP_LEVEL = {old.split(".")[1] for old in _deprecation.MOVED_MODULES if old.count(".") == 1}


def __getattr__(name: str):
    if name in _LAZY:
        module, attribute = _LAZY[name] if isinstance(_LAZY[name], tuple) else (_LAZY[name], name)
        value = getattr(importlib.import_module(module), attribute)
        globals()[name] = value
        return value
    if name in _OLD_TOP_LEVEL:  # sarf_gym.plant and the like, after a bare ``import sarf_gym``
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))


_deprecation.install()

if "ScaraRRP-v0" not in registry:
    register(
        id="ScaraRRP-v0",
        entry_point="sarf_gym.envs.scara_rrp:ScaraRRPEnv",
        vector_entry_point="sarf_gym.envs.scara_rrp_vector:ScaraRRPVectorEnv",
        # no max_episode_steps: the env truncates itself at its horizon (5 s, 5000 steps by default), the
        # one source of truth, so that horizon= lengthens or shortens the episode and the divergence
        # penalty counts the steps really left. A max_episode_steps given to gym.make adds Gymnasium's
        # TimeLimit on top (it can only cut the episode earlier; use horizon= instead).
        max_episode_steps=None,
    )
