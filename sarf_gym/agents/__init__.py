"""Agents that drive ScaraRRP-v0 through one interface (see :mod:`sarf_gym.agents.base`).

from sarf_gym import agents
agent = agents.make("rbf-fuzzy-vsc", env)
agents.names()
"""

from __future__ import annotations

import inspect

from sarf_gym.agents.base import Agent, check_env, split_observation
from sarf_gym.agents.classical import DEFAULT_S_SCALE, ComputedTorqueAgent, FuzzyVSCNominalAgent, NominalSMCAgent, PDAgent
from sarf_gym.agents.disturbance_observer import SmcDobAgent
from sarf_gym.agents.integral_smc import IntegralSmcAgent
from sarf_gym.agents.rbf_fuzzy_vsc import RbfFuzzyVscAgent

__all__ = ["Agent", "make", "names", "parameters", "register", "split_observation"]


def _preset(cls, name: str, **defaults):
    """A factory of ``cls`` with other defaults, registered under ``name``; ``make`` checks the keyword
    arguments against ``cls``'s own."""

    def factory(env, **kwargs):
        agent = cls(env, **{**defaults, **kwargs})
        agent.name = name
        return agent

    factory.agent_class = cls
    factory.__doc__ = f"{cls.__name__} with {defaults}"
    return factory


# boundary = s_scale: the same effective gain k_max / boundary near the surface as the fuzzy gain
_smc_sat = _preset(NominalSMCAgent, "smc-sat", switching="sat", boundary=DEFAULT_S_SCALE)
# the paper's law plus Slotine & Li's linear term -k_d s: fast reaching from rest
_rbf_kd = _preset(RbfFuzzyVscAgent, "rbf-fuzzy-vsc-kd", k_d=10.0)
# trained only on what a real robot measures: the torque residual (no privileged info)
_rbf_measured = _preset(RbfFuzzyVscAgent, "rbf-fuzzy-vsc-measured", training="measured")
# the paper's law with the GAP-grown, jointly least-squares learner (learner="joint-ls")
_rbf_ls = _preset(RbfFuzzyVscAgent, "rbf-fuzzy-vsc-ls", learner="joint-ls")
_rbf_ls_kd = _preset(RbfFuzzyVscAgent, "rbf-fuzzy-vsc-ls-kd", learner="joint-ls", k_d=10.0)
# the nominal-model counterpart of the -kd agents: the same law and k_d, no networks
_fuzzy_nominal_kd = _preset(FuzzyVSCNominalAgent, "fuzzy-vsc-nominal-kd", k_d=10.0)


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
    if not isinstance(name, str) or not name:
        raise ValueError(f"agent name must be a non-empty string, got {name!r}")
    if not callable(factory):
        raise ValueError(f"agent factory must be callable as factory(env, **kwargs), got {factory!r}")
    if name in _REGISTRY:
        raise ValueError(f"agent {name!r} is already registered")
    _REGISTRY[name] = factory


def parameters(name: str) -> list[str] | None:
    """The keyword arguments agent ``name`` accepts (None if its factory takes any)."""
    factory = _factory(name)
    target = getattr(factory, "agent_class", factory)
    try:
        signature = inspect.signature(target)
    except (TypeError, ValueError):  # a builtin or C callable: nothing to check against
        return None
    params = list(signature.parameters.values())
    if any(p.kind is p.VAR_KEYWORD for p in params):
        return None
    return [p.name for p in params[1:] if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)]


def _factory(name: str):
    if not isinstance(name, str) or name not in _REGISTRY:
        raise ValueError(f"unknown agent {name!r}; known agents: {names()}")
    return _REGISTRY[name]


def make(name: str, env, **kwargs) -> Agent:
    """Build the agent ``name`` for ``env`` (a ScaraRRP-v0 env, wrapped or not). The name, the env and the
    names of ``kwargs`` are checked before anything is built; each agent checks the values."""
    factory = _factory(name)
    check_env(env)
    allowed = parameters(name)
    unknown = sorted(set(kwargs) - set(allowed)) if allowed is not None else []
    if unknown:
        raise ValueError(f"agent {name!r} got unknown keyword argument(s) {unknown}; allowed: {allowed}")
    return factory(env, **kwargs)
