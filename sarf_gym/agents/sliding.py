"""Variable-structure (sliding-mode) control, the frame of the paper's controller (Section II-B).

With ``e = q - q_d`` (eq. 2) and ``lambda`` per joint::

    s      = e' + lambda e                    (3)
    q'_r   = q_d' - lambda e                  (8)   so that s = q' - q'_r
    q''_r  = q_d'' - lambda e'                (8)
    Gamma  = Gamma_eq - K(s, s') sw(s) - k_d s
    Gamma_eq = M^ q''_r + C^ q'_r + G^ + F^   (6)

``sw`` is ``sign`` (the paper's eq. 7; sign(0) = 0) or ``sat(s / boundary)`` (a boundary layer). The linear
term ``-k_d s`` (Slotine & Li) is not in the paper: it is 0 by default, an option for fast reaching.
Subclasses supply the model terms (:meth:`equivalent_torque`) and the gain (:meth:`switching_gains`).
s' is the backward difference of s over one control period (0 at the first step).
"""

from __future__ import annotations

import math

import numpy as np

from sarf_gym._utils.validation import three_non_negative, three_positive
from sarf_gym.agents.base import Agent, split_observation

__all__ = ["SlidingModeAgent"]


class SlidingModeAgent(Agent):
    """Common frame; ``lam`` (1/s), ``k_d`` (N m s/rad), ``boundary`` (rad/s) are per joint."""

    def __init__(self, env, lam=20.0, k_d=0.0, switching: str = "sign", boundary=0.05):
        super().__init__(env)
        self.lam = three_positive("lam", lam)
        self.k_d = three_non_negative("k_d", k_d)
        if switching not in ("sign", "sat"):
            raise ValueError(f"switching must be 'sign' or 'sat', got {switching!r}")
        self.switching = switching
        self.boundary = three_positive("boundary", boundary)
        self._inv_boundary = tuple(1.0 / b for b in self.boundary)
        self._s_prev = None

    def reset(self, seed: int | None = None) -> None:
        super().reset(seed)
        self._s_prev = None

    # --- to supply ---------------------------------------------------------------------------------
    def equivalent_torque(self, q, qd, qd_r, qdd_r, obs, info) -> tuple[float, float, float]:
        raise NotImplementedError

    def switching_gains(self, s, ds) -> tuple[float, float, float]:
        raise NotImplementedError

    # --- the law -----------------------------------------------------------------------------------
    def _switch(self, j: int, s: float) -> float:
        if self.switching == "sign":
            return (s > 0.0) - (s < 0.0)
        x = s * self._inv_boundary[j]
        return -1.0 if x < -1.0 else (1.0 if x > 1.0 else x)

    def act(self, obs, info) -> np.ndarray:
        # written out per joint: this runs at 1 kHz, and list comprehensions over range(3) cost more than the law
        o = split_observation(obs)
        l0, l1, l2 = self.lam
        e0, e1, e2 = o[0] - o[6], o[1] - o[7], o[2] - o[8]
        f0, f1, f2 = o[3] - o[9], o[4] - o[10], o[5] - o[11]
        s = [f0 + l0 * e0, f1 + l1 * e1, f2 + l2 * e2]
        qd_r = [o[9] - l0 * e0, o[10] - l1 * e1, o[11] - l2 * e2]
        qdd_r = [o[12] - l0 * f0, o[13] - l1 * f1, o[14] - l2 * f2]
        prev, dt = self._s_prev, self.dt
        ds = [0.0, 0.0, 0.0] if prev is None else [(s[0] - prev[0]) / dt, (s[1] - prev[1]) / dt, (s[2] - prev[2]) / dt]
        self._s_prev = s
        eq = self.equivalent_torque(o[0:3], o[3:6], qd_r, qdd_r, obs, info)
        k = self.switching_gains(s, ds)
        kd, sw = self.k_d, self._switch
        tau0 = eq[0] - k[0] * sw(0, s[0]) - kd[0] * s[0]
        tau1 = eq[1] - k[1] * sw(1, s[1]) - kd[1] * s[1]
        tau2 = eq[2] - k[2] * sw(2, s[2]) - kd[2] * s[2]
        if not (math.isfinite(tau0) and math.isfinite(tau1) and math.isfinite(tau2)):
            raise FloatingPointError(
                f"agent {self.name!r} computed a non-finite torque {[tau0, tau1, tau2]} (its model diverged)"
            )
        if self.records_telemetry:
            self.telemetry = {"s": s, "ds": ds, "K": k, "tau_eq": eq}
            self._extra_telemetry()
        return self.torque_to_action(tau0, tau1, tau2)

    def _extra_telemetry(self) -> None:
        """Hook: subclasses add to ``self.telemetry``."""
