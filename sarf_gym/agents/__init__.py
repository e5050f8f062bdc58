"""Agents that drive ScaraRRP-v0 through one interface (see :mod:`sarf_gym.agents.base`).

    from sarf_gym import agents
    agent = agents.make("rbf-fuzzy-vsc", env)
    agents.names()
"""

from __future__ import annotations

from sarf_gym.agents.base import Agent, split_observation
from sarf_gym.agents.classical import DEFAULT_S_SCALE, ComputedTorqueAgent, FuzzyVSCNominalAgent, NominalSMCAgent, PDAgent
from sarf_gym.agents.disturbance_observer import SmcDobAgent
from sarf_gym.agents.integral_smc import IntegralSmcAgent
from sarf_gym.agents.rbf_fuzzy_vsc import RbfFuzzyVscAgent

__all__ = ["Agent", "make", "names", "register", "split_observation"]


def _smc_sat(env, **kwargs):
    # boundary = s_scale: the same effective gain k_max / boundary near the surface as the fuzzy gain
    agent = NominalSMCAgent(env, **{"switching": "sat", "boundary": DEFAULT_S_SCALE, **kwargs})
    agent.name = "smc-sat"
    return agent


def _rbf_kd(env, **kwargs):
    # the paper's law plus Slotine & Li's linear term -k_d s: fast reaching from rest
    agent = RbfFuzzyVscAgent(env, **{"k_d": 10.0, **kwargs})
    agent.name = "rbf-fuzzy-vsc-kd"
    return agent


def _rbf_measured(env, **kwargs):
    # trained only on what a real robot measures: the torque residual (no privileged info)
    agent = RbfFuzzyVscAgent(env, **{"training": "measured", **kwargs})
    agent.name = "rbf-fuzzy-vsc-measured"
    return agent


def _rbf_ls(env, **kwargs):
    # the paper's law with the GAP-grown, jointly least-squares learner (learner="joint-ls")
    agent = RbfFuzzyVscAgent(env, **{"learner": "joint-ls", **kwargs})
    agent.name = "rbf-fuzzy-vsc-ls"
    return agent


def _rbf_ls_kd(env, **kwargs):
    agent = RbfFuzzyVscAgent(env, **{"learner": "joint-ls", "k_d": 10.0, **kwargs})
    agent.name = "rbf-fuzzy-vsc-ls-kd"
    return agent


def _fuzzy_nominal_kd(env, **kwargs):
    # the nominal-model counterpart of the -kd agents: the same law and k_d, no networks
    agent = FuzzyVSCNominalAgent(env, **{"k_d": 10.0, **kwargs})
    agent.name = "fuzzy-vsc-nominal-kd"
    return agent


_REGISTRY = {
    "rbf-fuzzy-vsc": RbfFuzzyVscAgent,
    "rbf-fuzzy-vsc-kd": _rbf_kd,
    "rbf-fuzzy-vsc-measured": _rbf_measured,
    "rbf-fuzzy-vsc-ls": _rbf_ls,
    "rbf-fuzzy-vsc-ls-kd": _rbf_ls_kd,
    "fuzzy-vsc-nominal": FuzzyVSCNominalAgent,
    "fuzzy-vsc-nominal-kd": _fuzzy_nominal_kd,
    "smc-dob": SmcDobAgent,
    "smc-integral": IntegralSmcAgent,
    "smc-sign": NominalSMCAgent,
    "smc-sat": _smc_sat,
    "computed-torque": ComputedTorqueAgent,
    "pd": PDAgent,
}


def names() -> list[str]:
    """Names :func:`make` knows."""
    return list(_REGISTRY)


def register(name: str, factory) -> None:
    """Add an agent factory ``factory(env, **kwargs) -> Agent`` under ``name``."""
    if name in _REGISTRY:
        raise ValueError(f"agent {name!r} is already registered")
    _REGISTRY[name] = factory


def make(name: str, env, **kwargs) -> Agent:
    """Build the agent ``name`` for ``env`` (a ScaraRRP-v0 env, wrapped or not)."""
    if name not in _REGISTRY:
        raise ValueError(f"unknown agent {name!r}; known agents: {names()}")
    return _REGISTRY[name](env, **kwargs)
