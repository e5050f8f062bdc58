"""``smc-integral``: sliding mode on an integral sliding surface, nominal model and the paper's fuzzy K.

With ``e = q - q_d`` and the integral ``z = sum_k e_k h`` (``z`` starts at 0)::

    s      = e' + 2 lam e + lam^2 z          (on s = 0: e'' + 2 lam e' + lam^2 e = 0, critically damped)
    q'_r   = q_d' - 2 lam e - lam^2 z        so that s = q' - q'_r
    q''_r  = q_d'' - 2 lam e' - lam^2 e
    Gamma  = M^ q''_r + C^ q'_r + G^ + F^ - K(s, s') sign(s) - k_d s

The integral removes the steady part of the error that a constant or slowly varying disturbance leaves
on the plain surface ``s = e' + lam e``. It is integrated conditionally: not while the joint's torque is
at its limit (from rest, without that, the integral winds up during the saturated reaching phase and
the arm never settles). The linear term ``k_d`` 30 reaches from rest (settling within 0.5 s on
paper-disturbed); ``lam`` 80 was chosen by measurement. No privileged information.
"""

from __future__ import annotations

import math

import numpy as np

from sarf_gym._utils.validation import three_non_negative, three_positive
from sarf_gym.agents.base import Agent, split_observation
from sarf_gym.agents.classical import DEFAULT_DS_SCALE, DEFAULT_K_MAX, DEFAULT_S_SCALE
from sarf_gym.agents.fuzzy import FuzzyGain
from sarf_gym.agents.model_terms import ModelTerms

__all__ = ["IntegralSmcAgent"]


class IntegralSmcAgent(Agent):
    """Integral sliding mode; ``lam`` (1/s, default 80), ``k_d`` (N m s/rad, default 30) per joint, the fuzzy
    K of the paper (``k_max``, ``s_scale``, ``ds_scale``)."""

    name = "smc-integral"

    def __init__(self, env, lam=80.0, k_max=DEFAULT_K_MAX, s_scale=DEFAULT_S_SCALE, ds_scale=DEFAULT_DS_SCALE, k_d=30.0):
        super().__init__(env)
        self.lam = three_positive("lam", lam)
        self.k_d = three_non_negative("k_d", k_d)
        self.fuzzy = FuzzyGain(k_max, s_scale, ds_scale)
        self.model = ModelTerms(env.unwrapped.nominal_plant)

    def reset(self, seed: int | None = None) -> None:
        super().reset(seed)
        self.integral = [0.0, 0.0, 0.0]
        self._s_prev = None
        self._saturated = (False, False, False)

    def act(self, obs, info) -> np.ndarray:
        o = split_observation(obs)
        lam, h, z = self.lam, self.dt, self.integral
        q, qd = o[0:3], o[3:6]
        e = [o[j] - o[6 + j] for j in range(3)]
        ed = [o[3 + j] - o[9 + j] for j in range(3)]
        for j in range(3):
            if not self._saturated[j]:  # conditional integration: no wind-up while the torque is at its limit
                z[j] += e[j] * h
        qd_r = [o[9 + j] - 2.0 * lam[j] * e[j] - lam[j] * lam[j] * z[j] for j in range(3)]
        qdd_r = [o[12 + j] - 2.0 * lam[j] * ed[j] - lam[j] * lam[j] * e[j] for j in range(3)]
        s = [qd[j] - qd_r[j] for j in range(3)]
        prev = self._s_prev
        ds = [0.0, 0.0, 0.0] if prev is None else [(s[j] - prev[j]) / h for j in range(3)]
        self._s_prev = s
        eq = self.model.torque(q, qd, qdd_r, qd_r)
        k = self.fuzzy.gains(s, ds)
        tau = [eq[j] - k[j] * ((s[j] > 0.0) - (s[j] < 0.0)) - self.k_d[j] * s[j] for j in range(3)]
        if not all(math.isfinite(v) for v in tau):
            raise FloatingPointError(f"agent {self.name!r} computed a non-finite torque {tau}")
        if self.records_telemetry:
            self.telemetry = {"s": s, "ds": ds, "K": k, "tau_eq": eq}
        lim = self.torque_limit
        self._saturated = tuple(abs(tau[j]) >= lim[j] for j in range(3))
        return self.torque_to_action(*tau)
