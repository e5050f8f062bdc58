"""``smc-dob``: nominal sliding mode with the paper's fuzzy gain plus a time-delay disturbance observer.

No learning and no privileged information: the nominal model (``env.unwrapped.nominal_plant``), the
observed q and q', and the torque the agent itself applied. The lumped disturbance ``d`` (model error,
Gamma_d, the friction wobble: everything that makes ``M q'' + C q' + G + F + d = Gamma`` hold with the
nominal terms) is estimated from the last control period and filtered::

    d_raw_k = Gamma_{k-1} - [M^(q_m) (q'_k - q'_{k-1}) / h + C^(q_m, q'_m) q'_m + G^ + F^(q'_m)]
    d^_k    = d^_{k-1} + h / (tau_f + h) (d_raw_k - d^_{k-1})
    Gamma_k = M^ q''_r + C^ q'_r + G^ + F^ + d^_k - K(s, s') sign(s) - k_d s

with ``q_m, q'_m`` the midpoints of steps k-1 and k (the acceleration over the period is best matched by
the state in its middle: it halves the residual against the end state) and ``Gamma_{k-1}`` the applied,
clipped torque. The estimate lags the disturbance by one period, so the residual is about ``d' h``
(19 N m/s times 1 ms on the paper's disturbances) divided by the loop gain. ``lam`` 150 and the linear
term ``k_d`` 30 (for reaching from rest: without it the fuzzy K alone reaches slowly) were chosen by
measurement on paper-disturbed (the README, "What the networks learn, and where the floor is").
"""

from __future__ import annotations

import math

import numpy as np

from sarf_gym.agents.classical import DEFAULT_DS_SCALE, DEFAULT_K_MAX, DEFAULT_S_SCALE
from sarf_gym.agents.fuzzy import FuzzyGain
from sarf_gym.agents.model_terms import ModelTerms
from sarf_gym.agents.sliding import SlidingModeAgent

__all__ = ["SmcDobAgent"]


class SmcDobAgent(SlidingModeAgent):
    """Sliding mode (nominal model, fuzzy K, linear term) with a time-delay disturbance observer.

    ===========  =======  ================================================================
    parameter    default  meaning
    ===========  =======  ================================================================
    lam          150      sliding-surface slope, 1/s
    k_max        20       fuzzy gain of KB, N m (N)
    s_scale      0.3      ``|s|`` at the edge of the fuzzy universe
    ds_scale     1000     ``|s'|`` at the edge of the fuzzy universe
    k_d          30       linear term -k_d s, N m s/rad
    filter_time  0.002    time constant of the observer's first-order filter, s (0: no filter)
    ===========  =======  ================================================================
    """

    name = "smc-dob"

    def __init__(
        self,
        env,
        lam=150.0,
        k_max=DEFAULT_K_MAX,
        s_scale=DEFAULT_S_SCALE,
        ds_scale=DEFAULT_DS_SCALE,
        k_d=30.0,
        switching="sign",
        boundary=0.05,
        filter_time: float = 0.002,
    ):
        super().__init__(env, lam=lam, k_d=k_d, switching=switching, boundary=boundary)
        if (
            isinstance(filter_time, bool)
            or not isinstance(filter_time, (int, float))
            or not (math.isfinite(filter_time) and filter_time >= 0)
        ):
            raise ValueError(f"filter_time must be a finite number >= 0, got {filter_time!r}")
        self.fuzzy = FuzzyGain(k_max, s_scale, ds_scale)
        self.model = ModelTerms(env.unwrapped.nominal_plant)
        self.filter_time = float(filter_time)
        self._alpha = self.dt / (self.filter_time + self.dt)

    def reset(self, seed: int | None = None) -> None:
        super().reset(seed)
        self.d_hat = (0.0, 0.0, 0.0)
        self._previous = None  # (q, q', applied torque) of the last step

    def equivalent_torque(self, q, qd, qd_r, qdd_r, obs, info):
        if self._previous is not None:
            self.d_hat = self._observe(q, qd, *self._previous)
        tau = self.model.torque(q, qd, qdd_r, qd_r)
        self._state = (q, qd)
        d = self.d_hat
        return tau[0] + d[0], tau[1] + d[1], tau[2] + d[2]

    def _observe(self, q, qd, q_prev, qd_prev, tau_prev):
        inv_h = 1.0 / self.dt
        qm = [0.5 * (q[j] + q_prev[j]) for j in range(3)]
        vm = [0.5 * (qd[j] + qd_prev[j]) for j in range(3)]
        acc = [(qd[j] - qd_prev[j]) * inv_h for j in range(3)]
        model = self.model.torque(qm, vm, acc, vm)
        alpha, d = self._alpha, self.d_hat
        return tuple(d[j] + alpha * (tau_prev[j] - model[j] - d[j]) for j in range(3))

    def switching_gains(self, s, ds):
        return self.fuzzy.gains(s, ds)

    def act(self, obs, info) -> np.ndarray:
        action = super().act(obs, info)
        lim = self.torque_limit
        applied = [min(max(float(a), -1.0), 1.0) * lim[j] for j, a in enumerate(action.tolist())]
        self._previous = (*self._state, applied)
        if self.records_telemetry:
            self.telemetry["d_hat"] = self.d_hat
        return action
