"""Classical controllers over N arms at once: ``act(obs)`` takes the batched env's ``(N, 15)`` observations.

    from sarf_gym.agents.batched import make_batched
    base = make_batched("smc-sat", vector_env)       # vector_env: a ScaraRRPVectorEnv
    actions = base.act(obs)                          # (N, 3) float32, row i = the single agent's on arm i
    base.reset(mask)                                 # the arms whose episode starts

Each batched controller is its single agent's law (:mod:`sarf_gym.agents.classical`,
:mod:`sarf_gym.agents.sliding`) written on arrays, with the single agent's parameters (it is built from
one, so defaults and checks are shared). ``tests/test_batched_agents.py`` holds row i of ``act`` to the
single agent on arm i within 1e-12 over whole episodes (numpy's 3x3 products may round differently from
the single agent's, so not bit for bit). The residual trainer (:class:`sarf_gym.wrappers.BatchedResidualAction`)
runs them at 1 kHz under the held residual.
"""

from __future__ import annotations

import numpy as np

from sarf_gym.agents.classical import NominalSMCAgent

__all__ = ["BatchedSlidingMode", "make_batched", "batched_names"]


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
        rows = slice(None) if mask is None else np.asarray(mask, dtype=bool)
        self._started[rows] = False
        self._s_prev[rows] = 0.0

    def act(self, obs) -> np.ndarray:
        o = np.asarray(obs, dtype=np.float32)
        if o.shape != (self.num_envs, 15):
            raise ValueError(f"observations must have shape ({self.num_envs}, 15), got {o.shape}")
        o = o.astype(np.float64)
        if not np.isfinite(o).all():
            i = int(np.flatnonzero(~np.isfinite(o).all(axis=1))[0])
            raise ValueError(f"observation of arm {i} is not finite: agents need finite observations")
        q, qd = o[:, 0:3], o[:, 3:6]
        e = q - o[:, 6:9]
        ed = qd - o[:, 9:12]
        s = ed + self.lam * e
        qd_r = o[:, 9:12] - self.lam * e
        qdd_r = o[:, 12:15] - self.lam * ed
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


_BATCHED = {"smc-sat": BatchedSlidingMode, "smc-sign": BatchedSlidingMode}


def batched_names() -> list[str]:
    """Classical agents with a batched ``act``."""
    return list(_BATCHED)


def make_batched(name: str, vector_env, **kwargs):
    """The batched form of the registered agent ``name`` for a :class:`ScaraRRPVectorEnv` (``kwargs`` as
    for :func:`sarf_gym.agents.make`)."""
    from sarf_gym import agents

    if name not in _BATCHED:
        raise ValueError(f"agent {name!r} has no batched act; batched agents: {batched_names()}")
    import dataclasses

    from sarf_gym.envs.scara_rrp import ScaraRRPEnv

    base = vector_env.unwrapped
    # the single agent reads the env's control period, limits and nominal model: one single env of the
    # batched env's options has them
    single = ScaraRRPEnv(**{f.name: getattr(base.config, f.name) for f in dataclasses.fields(base.config)})
    return _BATCHED[name](agents.make(name, single, **kwargs), base.num_envs)
