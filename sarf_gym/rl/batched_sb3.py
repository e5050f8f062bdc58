"""Trained agents of one label over the rows of a batched env: row i acts as ``agents[i]`` (an
:class:`~sarf_gym.rl.sb3_agent.SB3Agent`) would alone on that arm, bit for bit.

    batched = BatchedSB3Agents(agents)          # one SB3Agent per row (each its trained seed), one label
    batched.reset(seeds)                        # the rows' episode seeds
    actions = batched.act(obs, active)          # obs: (B, 15) float32; active: the rows still running

Everything the single agent does, on arrays: the decisions every ``action_repeat`` periods and the hold, the
tracking features with the previous action, error integral and velocity change
(:func:`~sarf_gym.tasks.features.tracking_features` on (B, 15) rows gives each row's bits), each row's own
normaliser, the policies' forward in one stacked call (:class:`~sarf_gym.rl.stacked_policy.StackedPolicies`),
the inverse-dynamics action map, and a residual's ramp over a classical base. The base is vectorised where its
batched form has the single agent's bits (``smc-dob``: :mod:`sarf_gym.agents.batched`) and the batch is large
enough for it to pay; any other base runs as the rows' own single agents in turn (``smc-sat``'s batched form
is within 1e-12 only). A base that reads ``info``, and a recurrent policy, have no batched form. Rows that
ended (``active`` False) take the first active row's observation, so that their arrays stay finite, and their
results are not used; a looped base skips them. ``tests/evaluation/test_batched_rollout.py`` holds whole
rollouts to the single agents' for every array.
"""

from __future__ import annotations

import numpy as np

from sarf_gym.agents.batched import BatchedSmcDob
from sarf_gym.rl.stacked_policy import StackedPolicies
from sarf_gym.rl.wrappers import hold_residuals
from sarf_gym.tasks.features import disturbance_estimate, error_integral_step, tracking_features

__all__ = ["BatchedSB3Agents", "VECTORISED_BASES", "VECTORISED_FROM_ROWS"]

#: Residual bases with a vectorised form bit-equal to the single agent's (every other base is looped).
VECTORISED_BASES = {"smc-dob": BatchedSmcDob}
#: The rows from which the vectorised base is taken by default: ``smc-dob``'s took 317 us a step for 10 rows
#: against 270 us for 10 single agents in turn, 386 us against 777-847 us for 30 (2 cores at load 5).
VECTORISED_FROM_ROWS = 16


def _shared(agents, what: str, value) -> None:
    """A ValueError unless every agent has the same ``what`` (``value(agent)``)."""
    first = value(agents[0])
    for i, agent in enumerate(agents):
        if value(agent) != first:
            raise ValueError(f"agent {i} has another {what} ({value(agent)!r}) than agent 0 ({first!r}): batch one label")


def _sb3_policy(agent):
    """The SB3 policy :meth:`SB3Agent.reset` runs (None for a model without one: it has no stacked form)."""
    policy = getattr(agent.model, "policy", None)
    return policy if hasattr(policy, "_predict") else None


def _residual(agent):
    return None if agent.base is None else (agent.base.name, agent.scale, agent.ramp)


def _check_agents(agents) -> None:
    if not agents:
        raise ValueError("BatchedSB3Agents needs at least one agent")
    _shared(agents, "action_repeat", lambda a: a.action_repeat)
    _shared(agents, "observation", lambda a: a.observation)
    _shared(agents, "residual", _residual)
    _shared(agents, "action map", lambda a: a.action_map is not None)
    _shared(agents, "control period", lambda a: a.dt)
    _shared(agents, "trained torque limit", lambda a: tuple(a._trained_limit))
    _shared(agents, "nominal model", lambda a: a._nominal_plant)
    for i, agent in enumerate(agents):
        if agent.recurrent:
            raise ValueError(f"agent {i}'s policy is recurrent (its LSTM state is its own): it has no batched form")
        if agent.base is not None and agent.base.needs_info:
            raise ValueError(f"agent {i}'s base {agent.base.name!r} reads the env's info: it has no batched form")
        if agent._torque_gain is not None:
            raise ValueError(f"agent {i} drives a torque limit it was not trained with: it has no batched form")


def _normaliser_arrays(agents, size: int):
    """``(mean, std, bound)`` of each row's frozen normalisation (shapes (B, size), (B, size), (B, 1)), as
    :func:`~sarf_gym.rl.sb3_agent.frozen_normalization` computes them; a row without one gets 0, 1 and inf,
    which give its input back with the same bits. None if no row normalises."""
    stats = []
    for agent in agents:
        normalizer = agent.normalizer
        if normalizer is None or not normalizer.norm_obs:
            stats.append(None)
            continue
        mean = np.array(normalizer.obs_rms.mean)
        stats.append((mean, np.sqrt(normalizer.obs_rms.var + normalizer.epsilon), float(normalizer.clip_obs)))
    if all(s is None for s in stats):
        return None
    dtype = next(s[0].dtype for s in stats if s is not None)
    if any(s is not None and (s[0].dtype != dtype or s[1].dtype != dtype) for s in stats):
        raise ValueError("the rows' normalisers hold statistics of different dtypes: batch one label")
    plain = (np.zeros(size, dtype), np.ones(size, dtype), np.inf)
    stats = [plain if s is None else s for s in stats]
    return np.stack([s[0] for s in stats]), np.stack([s[1] for s in stats]), np.array([[s[2]] for s in stats])


class BatchedSB3Agents:
    """The SB3 agents of one label (one per row) acting on a batched env's rows together: see the module
    docstring. The agents are reset by :meth:`reset` and hold their policies and statistics; their own
    per-episode state is not used."""

    def __init__(self, agents, vectorised_base: bool | None = None):
        """``agents``: one :class:`SB3Agent` a row, of one label. ``vectorised_base``: whether a base in
        :data:`VECTORISED_BASES` runs vectorised (None: from :data:`VECTORISED_FROM_ROWS` rows); either way
        every row gets the single agent's bits."""
        agents = list(agents)
        _check_agents(agents)
        self.agents = agents
        self.num_rows = len(agents)
        first = agents[0]
        self.action_repeat = first.action_repeat
        self.observation = first.observation
        self.action_map = first.action_map
        self.ramp = first.ramp
        self.scale = getattr(first, "scale", None)
        self._decay = first._decay
        # the policies reset will use (SB3Agent.reset takes model.policy): refused here if they cannot stack
        self._stacked = StackedPolicies([_sb3_policy(agent) for agent in agents])
        self._base = None
        self._vectorised = len(agents) >= VECTORISED_FROM_ROWS if vectorised_base is None else bool(vectorised_base)

    def reset(self, seeds) -> None:
        """Start every row's episode; ``seeds`` the rows' episode seeds (what each single agent's reset gets)."""
        seeds = list(seeds)
        if len(seeds) != self.num_rows:
            raise ValueError(f"reset needs {self.num_rows} seeds (one per row), got {len(seeds)}")
        for agent, seed in zip(self.agents, seeds):
            agent.reset(seed)  # the policy in evaluation mode, the normaliser read again, the base reset
        n = self.num_rows
        self._held = None
        self._previous = np.zeros((n, 3), dtype=np.float32)
        self._integral = np.zeros((n, 3))
        self._observed_velocity = None
        self._ramp_from = np.zeros((n, 3), dtype=np.float32)
        self._residuals = None
        self._k = 0
        self._normaliser = None  # built at the first decision, from the input size
        self._base = None
        first = self.agents[0].base
        if first is not None and first.name in VECTORISED_BASES and self._vectorised:
            self._base = VECTORISED_BASES[first.name](first, n)
            self._base.reset()

    def policy_input(self, obs: np.ndarray) -> np.ndarray:
        """:meth:`SB3Agent.policy_input` of every row; advances the rows' error integrals and velocity memories."""
        spec = self.observation
        if not spec["tracking_features"]:
            return obs
        integral = None
        if spec["observe_error_integral"]:
            self._integral = integral = error_integral_step(self._integral, obs, self._decay, spec["feature_scales"][0])
        previous_velocity = None
        if spec["observe_velocity_change"]:
            velocity = np.array(obs[:, 3:6], dtype=np.float32)
            previous_velocity = velocity if self._observed_velocity is None else self._observed_velocity
            self._observed_velocity = velocity
        disturbance = None
        if spec["observe_disturbance_estimate"]:
            first = self.agents[0]
            disturbance = disturbance_estimate(
                first._nominal_plant, obs, previous_velocity, self._previous, first._trained_limit, self.action_repeat * first.dt
            )
        return tracking_features(
            obs,
            self._previous if spec["observe_previous_action"] else None,
            spec["feature_scales"],
            integral,
            spec["invariant_positions"],
            spec["scheduled_errors"],
            previous_velocity,
            disturbance,
        )

    def _normalize(self, x: np.ndarray) -> np.ndarray:
        if self._normaliser is None:
            self._normaliser = _normaliser_arrays(self.agents, x.shape[1]) or False
        if self._normaliser is False:
            return x
        mean, std, bound = self._normaliser
        return np.minimum(np.maximum((x - mean) / std, -bound), bound).astype(np.float32)

    def _decide(self, obs: np.ndarray) -> None:
        """A decision of every row: the held action (or torque), the previous action and the hold's residuals."""
        if self.ramp and self._held is not None:
            self._ramp_from = self.scale * self._held
        held = np.asarray(self._stacked(self._normalize(self.policy_input(obs))), dtype=np.float32)
        if self.action_map is not None:  # the torque the training env applied for each row's action
            held = self.action_map.torque(obs, held)
        self._held = held
        self._previous = np.minimum(np.maximum(held, -1.0), 1.0)
        if self.agents[0].base is not None:
            self._residuals = hold_residuals(self._ramp_from, self.scale * held, self.action_repeat, self.ramp)

    def act(self, obs, active=None) -> np.ndarray:
        """The rows' actions (B, 3) float32 for the batched observations ``obs`` (B, 15); ``active`` (bool (B,),
        all by default) the rows whose episode still runs (see the module docstring)."""
        obs = np.asarray(obs, dtype=np.float32)
        if obs.shape != (self.num_rows, 15):
            raise ValueError(f"observations must have shape ({self.num_rows}, 15), got {obs.shape}")
        if active is not None:
            active = np.asarray(active, dtype=bool)
            if not active.any():
                raise ValueError("act needs at least one active row")
            if not active.all():
                obs = np.where(active[:, None], obs, obs[np.flatnonzero(active)[0]])
        if not np.isfinite(obs).all():
            i = int(np.flatnonzero(~np.isfinite(obs).all(axis=1))[0])
            raise ValueError(f"observation of row {i} is not finite: agents need finite observations")
        k = self._k % self.action_repeat
        if k == 0:
            self._decide(obs)
        self._k += 1
        if self.agents[0].base is None:
            return self._held.copy()
        combined = self._base_act(obs, active) + self._residuals[k]
        return np.minimum(np.maximum(combined, -1.0), 1.0).astype(np.float32, copy=False)

    def _base_act(self, obs: np.ndarray, active: np.ndarray) -> np.ndarray:
        if self._base is not None:
            return self._base.act(obs)
        rows = range(self.num_rows) if active is None else np.flatnonzero(active)
        actions = [self.agents[i].base.act(obs[i], None) for i in rows]
        out = np.zeros((self.num_rows, 3), dtype=np.result_type(*actions))
        out[rows] = actions
        return out
