"""``smc-integral``: sliding mode on an integral sliding surface, nominal model and the paper's fuzzy K.

With ``e = q - q_d`` and the integral ``z = sum_k e_k h`` (``z`` starts at 0)::

    s      = e' + 2 lam e + lam^2 z          (on s = 0: e'' + 2 lam e' + lam^2 e = 0, critically damped)
    q'_r   = q_d' - 2 lam e - lam^2 z        so that s = q' - q'_r
    q''_r  = q_d'' - 2 lam e' - lam^2 e
    Gamma  = M^ q''_r + C^ q'_r + G^ + F^ - K(s, s') sign(s) - k_d s

The integral removes the steady part of the error that a constant or slowly varying disturbance leaves
on the plain surface ``s = e' + lam e``. It is integrated conditionally: not while the joint's torque is
at its limit (from rest, without that, the integral winds up during the saturated reaching phase and
the arm never settles). The linear term ``k_d`` 30 reaches from rest; ``lam`` 80 was chosen by
measurement. No privileged information.

**The reaching transient** (``reach_time``, 0.8 s; 0 turns it off). The law tracks ``q_d + delta(t)``
instead of ``q_d``: ``delta`` starts at the arm's own offset (``q - q_d``, ``q' - q_d'`` at the first
step) and fades out by a quintic with zero velocity and acceleration at both ends, so that ``e``, ``e'``
and ``s`` start at 0 and there is no reaching phase. Without it, from rest, ``q''_r`` holds ``lam^2 e``
(6400 rad/s^2 per rad of error): the equivalent torque sits far beyond the torque limit while the arm
reaches and sweeps through the admissible range within a few milliseconds as the error closes, so the
applied torque stepped by 50-196 N m in one period (68 N m on paper-disturbed, 73-180 on held-out
references 0-5; the largest when a joint left saturation). The transient's peak acceleration is
``5.77 |q - q_d| / reach_time^2`` plus ``4 |q' - q_d'| / reach_time``: with 0.5 s steps of 60-187 N m
remained from rest on paper-disturbed and held-out references 3 and 5; with 0.8 s only reference 5
touches the limit (its own acceleration is 24 rad/s^2), and its largest step is 26 N m (the figures and
their command: ``docs/classical.md``, "The reaching transient"). From the reference start the offset is
zero and the law is unchanged.
"""

from __future__ import annotations

import math

import numpy as np

from sarf_gym._utils.validation import three_non_negative, three_positive
from sarf_gym.agents.base import Agent, split_observation
from sarf_gym.agents.classical import DEFAULT_DS_SCALE, DEFAULT_K_MAX, DEFAULT_S_SCALE
from sarf_gym.agents.fuzzy import FuzzyGain
from sarf_gym.agents.model_terms import ModelTerms

__all__ = ["IntegralSmcAgent", "REACH_TIME"]

#: default duration of the reaching transient, s
REACH_TIME = 0.8


class IntegralSmcAgent(Agent):
    """Integral sliding mode; ``lam`` (1/s, default 80), ``k_d`` (N m s/rad, default 30) per joint, the fuzzy
    K of the paper (``k_max``, ``s_scale``, ``ds_scale``) and the reaching transient's ``reach_time`` (s,
    default 0.8; 0: none)."""

    name = "smc-integral"

    def __init__(
        self,
        env,
        lam=80.0,
        k_max=DEFAULT_K_MAX,
        s_scale=DEFAULT_S_SCALE,
        ds_scale=DEFAULT_DS_SCALE,
        k_d=30.0,
        reach_time=REACH_TIME,
    ):
        super().__init__(env)
        if isinstance(reach_time, bool) or not (isinstance(reach_time, (int, float)) and 0 <= reach_time < math.inf):
            raise ValueError(f"reach_time must be a finite number >= 0 (0: no reaching transient), got {reach_time!r}")
        self.reach_time = float(reach_time)
        self.lam = three_positive("lam", lam)
        self.k_d = three_non_negative("k_d", k_d)
        self.fuzzy = FuzzyGain(k_max, s_scale, ds_scale)
        self.model = ModelTerms(env.unwrapped.nominal_plant)

    def reset(self, seed: int | None = None) -> None:
        super().reset(seed)
        self.integral = [0.0, 0.0, 0.0]
        self._s_prev = None
        self._saturated = (False, False, False)
        self._step = 0
        self._offset = None  # the reaching transient's start: (q - q_d, q' - q_d') at the first step

    def act(self, obs, info) -> np.ndarray:
        o = split_observation(obs)
        if self.reach_time > 0.0:
            self._shift_reference(o)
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
        self._step += 1
        self._saturated = tuple(abs(tau[j]) >= lim[j] for j in range(3))
        return self.torque_to_action(*tau)

    def _shift_reference(self, o: list[float]) -> None:
        """Replace the reference in ``o`` (in place) by the reaching transient: the reference plus an offset
        that starts at the arm's own state (``q - q_d``, ``q' - q_d'`` at the first step) and fades out by a
        quintic over ``reach_time`` with zero velocity and acceleration at both ends."""
        if self._offset is None:
            self._offset = [(o[j] - o[6 + j], o[3 + j] - o[9 + j]) for j in range(3)]
        t, duration = self._step * self.dt, self.reach_time
        if t >= duration:
            return
        x = t / duration
        x2, x3 = x * x, x * x * x
        # position basis 1 - 10x^3 + 15x^4 - 6x^5, velocity basis x - 6x^3 + 8x^4 - 3x^5, and their derivatives
        p, dp, ddp = 1.0 - x3 * (10.0 - 15.0 * x + 6.0 * x2), -30.0 * x2 * (1.0 - x) ** 2, -60.0 * x * (1.0 - x) * (1.0 - 2.0 * x)
        v = x - x3 * (6.0 - 8.0 * x + 3.0 * x2)
        dv = 1.0 - x2 * (18.0 - 32.0 * x + 15.0 * x2)
        ddv = -x * (36.0 - 96.0 * x + 60.0 * x2)
        for j, (e0, de0) in enumerate(self._offset):
            o[6 + j] += e0 * p + de0 * duration * v
            o[9 + j] += (e0 * dp + de0 * duration * dv) / duration
            o[12 + j] += (e0 * ddp + de0 * duration * ddv) / (duration * duration)
