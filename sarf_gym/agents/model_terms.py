"""A plant's dynamics terms in Python floats, for controllers that evaluate them every step.

``ScaraPlant``'s numpy methods cost a few microseconds each on 3-vectors; a 1 kHz controller that needs
them once or twice a step spends more time there than in its own law. :class:`ModelTerms` is the same
formulas (:mod:`sarf_gym.physics.plant`) on floats; ``tests/agents/test_agents.py`` holds both of its methods to the
plant's numpy methods to 1e-12.
"""

from __future__ import annotations

import math

__all__ = ["ModelTerms"]


class ModelTerms:
    """The terms of one :class:`~sarf_gym.physics.plant.ScaraPlant` (a controller's nominal model, or the true arm
    for a controller trained on privileged terms)."""

    def __init__(self, plant):
        self.a, self.b, self.c = float(plant.a), float(plant.b), float(plant.c)
        self.m3, self.g3 = float(plant.m3), -float(plant.m3) * float(plant.g)
        self.viscous, self.coulomb = float(plant.viscous), float(plant.coulomb)
        self.wobble = float(plant.friction_disturbance)
        self.wobble_frequency = float(plant.friction_disturbance_frequency)

    def torque(self, q, v, x, y) -> tuple[float, float, float]:
        """``M(q) x + C(q, v) y + G + F(v)`` for sequences of 3 floats, F without its time-dependent wobble
        (a controller's model has none: ``ScaraRRPConfig.nominal_plant``)."""
        b = self.b
        cos2, h = math.cos(q[1]), b * math.sin(q[1])
        m11, m12 = self.a + 2.0 * b * cos2, -(self.c + b * cos2)
        visc, coul = self.viscous, self.coulomb
        f = [visc * v[j] + coul * ((v[j] > 0.0) - (v[j] < 0.0)) for j in range(3)]
        return (
            m11 * x[0] + m12 * x[1] - h * v[1] * y[0] + h * (v[1] - v[0]) * y[1] + f[0],
            m12 * x[0] + self.c * x[1] + h * v[0] * y[0] + f[1],
            self.m3 * x[2] + self.g3 + f[2],
        )

    def entries(self, q, v, t: float) -> list[float]:
        """The entries that can be non-zero, at state (q, v) and time t: ``[M11, M12, M22, M33, C11, C12, C21,
        F1, F2, F3, G3]`` (F with its wobble ``friction_disturbance sin(w t)``)."""
        b = self.b
        cos2, h = math.cos(q[1]), b * math.sin(q[1])
        wobble = self.wobble * math.sin(self.wobble_frequency * t)
        visc, coul = self.viscous, self.coulomb
        return [
            self.a + 2.0 * b * cos2,
            -(self.c + b * cos2),
            self.c,
            self.m3,
            -h * v[1],
            h * (v[1] - v[0]),
            h * v[0],
            visc * v[0] + coul * ((v[0] > 0.0) - (v[0] < 0.0)) + wobble,
            visc * v[1] + coul * ((v[1] > 0.0) - (v[1] < 0.0)) + wobble,
            visc * v[2] + coul * ((v[2] > 0.0) - (v[2] < 0.0)) + wobble,
            self.g3,
        ]
