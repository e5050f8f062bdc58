"""Classical controllers over N arms at once: ``act(obs)`` takes the batched env's ``(N, 15)`` observations.

    from sarf_gym.agents.batched import make_batched
    base = make_batched("smc-sat", vector_env)       # vector_env: a ScaraRRPVectorEnv
    actions = base.act(obs)                          # (N, 3) float32, row i = the single agent's on arm i
    base.reset(mask)                                 # the arms whose episode starts

``smc-sat``, ``smc-sign`` and ``smc-dob`` have a vectorised form: the single agent's law
(:mod:`sarf_gym.agents.classical`, :mod:`sarf_gym.agents.sliding`,
:mod:`sarf_gym.agents.disturbance_observer`) written on arrays, with the single agent's parameters (it
is built from one, so defaults and checks are shared). Every other agent that needs no ``info`` (those
that learn online, e.g. ``rbf-fuzzy-vsc-measured``) runs as N single agents called in turn
(:class:`BatchedSingleAgents`). ``tests/agents/test_batched_agents.py`` holds row i of ``act`` to the single agent
on arm i over whole episodes with resets: bit for bit for ``smc-dob`` and the looped agents, within 1e-12
in torque for ``smc-sat``/``smc-sign`` (their 3x3 products go through numpy's matmul, which may round
differently from the single agent's). The residual trainer (:class:`sarf_gym.rl.wrappers.BatchedResidualAction`)
runs them at 1 kHz under the held residual.
"""

from __future__ import annotations

import math

import numpy as np

from sarf_gym.agents.classical import NominalSMCAgent
from sarf_gym.agents.disturbance_observer import SmcDobAgent
from sarf_gym.agents.model_terms import ModelTerms

__all__ = ["BatchedSlidingMode", "BatchedSmcDob", "BatchedSingleAgents", "make_batched", "batched_names"]


def _checked_observations(obs, num_envs: int) -> np.ndarray:
    """The ``(N, 15)`` float32 observations, after checking shape and finiteness (naming the arm)."""
    o = np.asarray(obs, dtype=np.float32)
    if o.shape != (num_envs, 15):
        raise ValueError(f"observations must have shape ({num_envs}, 15), got {o.shape}")
    if not np.isfinite(o).all():
        i = int(np.flatnonzero(~np.isfinite(o).all(axis=1))[0])
        raise ValueError(f"observation of arm {i} is not finite: agents need finite observations")
    return o


def _rows(mask):
    return slice(None) if mask is None else np.asarray(mask, dtype=bool)


def _sliding_terms(obs: np.ndarray, lam):
    """``(q, q', s, q'_r, q''_r)`` of every arm from its observation: the sliding variable
    ``s = e' + lam e`` and the reference velocity and acceleration ``q_d' - lam e``, ``q_d'' - lam e'``."""
    o = obs.astype(np.float64)
    q, qd = o[:, 0:3], o[:, 3:6]
    e = q - o[:, 6:9]
    ed = qd - o[:, 9:12]
    return q, qd, ed + lam * e, o[:, 9:12] - lam * e, o[:, 12:15] - lam * ed


def _nominal_torque(plant, q, qd, qd_r, qdd_r) -> np.ndarray:
    """``M(q) q''_r + C(q, q') q'_r + G(q) + F(q')`` of a model plant for N arms, shape ``(N, 3)``."""
    mv = np.matmul(plant.mass_matrix(q), qdd_r[..., None])[..., 0]
    cv = np.matmul(plant.coriolis_matrix(q, qd), qd_r[..., None])[..., 0]
    return mv + cv + plant.gravity(q) + plant.friction(qd, 0.0)


class BatchedSlidingMode:
    """Sliding mode with the nominal model and a constant gain (``smc-sat``, ``smc-sign``) over N arms."""

    def __init__(self, single: NominalSMCAgent, num_envs: int):
        self.name = single.name
        self.num_envs = int(num_envs)
        self.plant = single.plant
        self.dt = single.dt
        self.lam = np.asarray(single.lam)
        self.k_max = np.asarray(single.k_max)
        self.k_d = np.asarray(single.k_d)
        self.switching = single.switching
        self.inv_boundary = np.asarray(single._inv_boundary)
        self.inv_limit = np.asarray(single._inv_limit)
        self._s_prev = np.zeros((self.num_envs, 3))
        self._started = np.zeros(self.num_envs, dtype=bool)

    def reset(self, mask=None) -> None:
        """Forget the previous sliding variable of the arms in ``mask`` (all by default)."""
        rows = _rows(mask)
        self._started[rows] = False
        self._s_prev[rows] = 0.0

    def act(self, obs) -> np.ndarray:
        q, qd, s, qd_r, qdd_r = _sliding_terms(_checked_observations(obs, self.num_envs), self.lam)
        # s' is not used by a constant gain; kept so that the state matches the single agent's
        self._s_prev = s
        self._started[:] = True
        eq = _nominal_torque(self.plant, q, qd, qd_r, qdd_r)
        if self.switching == "sign":
            switch = np.sign(s)
        else:
            switch = np.clip(s * self.inv_boundary, -1.0, 1.0)
        tau = eq - self.k_max * switch - self.k_d * s
        if not np.isfinite(tau).all():
            raise FloatingPointError(f"agent {self.name!r} computed a non-finite torque (its model diverged)")
        return (tau * self.inv_limit).astype(np.float32)


def _model_torque(terms: ModelTerms, q, v, x, y) -> np.ndarray:
    """:meth:`ModelTerms.torque` for N arms (columns of ``(N, 3)`` arrays), shape ``(N, 3)``: the same
    operations in the same order, and cos/sin from :mod:`math` as the single agent's, so bit for bit."""
    b = terms.b
    cos2 = np.fromiter(map(math.cos, q[:, 1].tolist()), float, len(q))
    h = b * np.fromiter(map(math.sin, q[:, 1].tolist()), float, len(q))
    m11, m12 = terms.a + 2.0 * b * cos2, -(terms.c + b * cos2)
    f = terms.viscous * v + terms.coulomb * np.sign(v)
    out = np.empty_like(x)
    out[:, 0] = m11 * x[:, 0] + m12 * x[:, 1] - h * v[:, 1] * y[:, 0] + h * (v[:, 1] - v[:, 0]) * y[:, 1] + f[:, 0]
    out[:, 1] = m12 * x[:, 0] + terms.c * x[:, 1] + h * v[:, 0] * y[:, 0] + f[:, 1]
    out[:, 2] = terms.m3 * x[:, 2] + terms.g3 + f[:, 2]
    return out


def _fuzzy_gains(fuzzy, s, ds) -> np.ndarray:
    """:meth:`FuzzyGain.gains` for N arms, shape ``(N, 3)`` (the same piecewise-bilinear interpolation)."""
    values = np.asarray(fuzzy._values)  # rows ds (N, Z, P), columns s (NB..PB)
    x = np.clip(s * np.asarray(fuzzy._inv_s), -1.0, 1.0)
    y = np.clip(ds * np.asarray(fuzzy._inv_ds), -1.0, 1.0)
    u = (x + 1.0) * 2.0
    i = np.minimum(u.astype(np.int64), 3)
    fx = u - i
    v = y + 1.0
    j = np.minimum(v.astype(np.int64), 1)
    fy = v - j
    k = (1.0 - fy) * ((1.0 - fx) * values[j, i] + fx * values[j, i + 1]) + fy * (
        (1.0 - fx) * values[j + 1, i] + fx * values[j + 1, i + 1]
    )
    return np.asarray(fuzzy.k_max) * k


class BatchedSmcDob:
    """``smc-dob`` (:class:`SmcDobAgent`) over N arms: each arm keeps its own s, observer estimate and last
    (q, q', applied torque)."""

    def __init__(self, single: SmcDobAgent, num_envs: int):
        self.name = single.name
        self.num_envs = n = int(num_envs)
        self.dt = single.dt
        self.lam = np.asarray(single.lam)
        self.k_d = np.asarray(single.k_d)
        self.switching = single.switching
        self.inv_boundary = np.asarray(single._inv_boundary)
        self.torque_limit = np.asarray(single.torque_limit)
        self.inv_limit = np.asarray(single._inv_limit)
        self.fuzzy = single.fuzzy
        self.model = single.model
        self.alpha = single._alpha
        self._s_prev = np.zeros((n, 3))
        self._d_hat = np.zeros((n, 3))
        self._previous = np.zeros((3, n, 3))  # q, q', applied torque of each arm's last step
        self._started = np.zeros(n, dtype=bool)

    def reset(self, mask=None) -> None:
        """Forget s, the estimate and the last step of the arms in ``mask`` (all by default)."""
        rows = _rows(mask)
        self._started[rows] = False
        self._s_prev[rows] = 0.0
        self._d_hat[rows] = 0.0
        self._previous[:, rows] = 0.0

    def _observe(self, q, qd) -> np.ndarray:
        q_prev, qd_prev, tau_prev = self._previous
        qm, vm = 0.5 * (q + q_prev), 0.5 * (qd + qd_prev)
        acc = (qd - qd_prev) * (1.0 / self.dt)
        d = self._d_hat
        return d + self.alpha * (tau_prev - _model_torque(self.model, qm, vm, acc, vm) - d)

    def act(self, obs) -> np.ndarray:
        q, qd, s, qd_r, qdd_r = _sliding_terms(_checked_observations(obs, self.num_envs), self.lam)
        started = self._started[:, None]
        ds = np.where(started, (s - self._s_prev) / self.dt, 0.0)
        self._d_hat = np.where(started, self._observe(q, qd), self._d_hat)
        eq = _model_torque(self.model, q, qd, qdd_r, qd_r) + self._d_hat
        if self.switching == "sign":
            switch = np.sign(s)
        else:
            switch = np.clip(s * self.inv_boundary, -1.0, 1.0)
        tau = eq - _fuzzy_gains(self.fuzzy, s, ds) * switch - self.k_d * s
        if not np.isfinite(tau).all():
            raise FloatingPointError(f"agent {self.name!r} computed a non-finite torque (its model diverged)")
        action = (tau * self.inv_limit).astype(np.float32)
        self._s_prev = s
        self._started[:] = True
        self._previous = np.stack((q, qd, np.clip(action.astype(np.float64), -1.0, 1.0) * self.torque_limit))
        return action


class BatchedSingleAgents:
    """Any agent that needs no ``info`` over N arms, as N independent single agents called in turn.

    Correct by construction (row i of ``act`` is agent i's ``act`` on arm i's observation, and ``reset``
    resets the masked arms' agents), and as slow as N single agents: the form for agents with no vectorised
    law, such as those that learn online (``rbf-fuzzy-vsc-measured``: each arm's networks learn from that
    arm alone). An agent whose ``act`` raises ``FloatingPointError`` (its model diverged) is reset and asked
    again, from the same observation (``restarts`` counts it; the residual trainer records the count): a
    residual's training then goes on where a single agent's episode would have stopped with the error.
    """

    def __init__(self, singles: list):
        self.agents = list(singles)
        for agent in self.agents:  # a batched agent has no telemetry: its arms need not record any
            agent.records_telemetry = False
        self.name = self.agents[0].name
        self.num_envs = len(self.agents)
        #: Agents restarted by :meth:`act` after their model diverged, since construction.
        self.restarts = 0
        self.reset()

    def reset(self, mask=None) -> None:
        """Reset the agents of the arms in ``mask`` (all by default)."""
        rows = range(self.num_envs) if mask is None else np.flatnonzero(np.asarray(mask, dtype=bool)).tolist()
        for i in rows:
            self.agents[i].reset()

    def act(self, obs) -> np.ndarray:
        o = _checked_observations(obs, self.num_envs)
        actions = np.empty((self.num_envs, 3), dtype=np.float32)
        for i, agent in enumerate(self.agents):
            try:
                actions[i] = agent.act(o[i], None)
            except FloatingPointError:
                # an online learner whose model went non-finite on this arm (rbf-fuzzy-vsc-measured does on
                # rare random references and starts): restart it with a fresh model from the arm's state, as
                # a watchdog would, and count it; a restarted agent that fails at once is an error
                agent.reset()
                self.restarts += 1
                actions[i] = agent.act(o[i], None)
        return actions


_BATCHED = {"smc-sat": BatchedSlidingMode, "smc-sign": BatchedSlidingMode, "smc-dob": BatchedSmcDob}


def batched_names() -> list[str]:
    """Classical agents with a vectorised batched ``act`` (every other agent that needs no ``info`` runs as
    :class:`BatchedSingleAgents`)."""
    return list(_BATCHED)


def make_batched(name: str, vector_env, loop: bool = False, **kwargs):
    """The batched form of the registered agent ``name`` for a :class:`ScaraRRPVectorEnv` (``kwargs`` as
    for :func:`sarf_gym.agents.make`): the vectorised one if it has one and ``loop`` is False, else N
    single agents (:class:`BatchedSingleAgents`). Agents that read ``info`` cannot be batched."""
    import dataclasses

    from sarf_gym import agents
    from sarf_gym.envs.scara_rrp import ScaraRRPEnv

    base = vector_env.unwrapped
    # the single agent reads the env's control period, limits and nominal model: one single env of the
    # batched env's options has them
    single_env = ScaraRRPEnv(**{f.name: getattr(base.config, f.name) for f in dataclasses.fields(base.config)})
    single = agents.make(name, single_env, **kwargs)
    if single.needs_info:
        raise ValueError(
            f"agent {name!r} has no batched act; batched agents: {batched_names()} (vectorised) and "
            f"every agent that needs no info ({name!r} reads the env's info, which the batched "
            f"env's arms do not pass to their base)"
        )
    if name in _BATCHED and not loop:
        return _BATCHED[name](single, base.num_envs)
    return BatchedSingleAgents([single] + [agents.make(name, single_env, **kwargs) for _ in range(base.num_envs - 1)])
