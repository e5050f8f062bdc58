"""The nominal model's torque ``M^(q) x + C^(q, v) y + G^ + F^(v)`` in Python floats (the hot path of the
classical references that evaluate it more than once a step; ``tests/test_agents.py`` holds it to
:func:`sarf_gym.agents.classical.nominal_torque`)."""

from __future__ import annotations

import math

__all__ = ["NominalModel"]


class NominalModel:
    """The terms of a :class:`~sarf_gym.plant.ScaraPlant` as used by a controller: no Gamma_d, no wobble."""

    def __init__(self, plant):
        self.a, self.b, self.c = float(plant.a), float(plant.b), float(plant.c)
        self.m3, self.g3 = float(plant.m3), -float(plant.m3) * float(plant.g)
        self.viscous, self.coulomb = float(plant.viscous), float(plant.coulomb)

    def torque(self, q, v, x, y) -> tuple[float, float, float]:
        """``M(q) x + C(q, v) y + G + F(v)`` for sequences of 3 floats."""
        b = self.b
        cos2, h = math.cos(q[1]), b * math.sin(q[1])
        m11, m12 = self.a + 2.0 * b * cos2, -(self.c + b * cos2)
        visc, coul = self.viscous, self.coulomb
        f = [visc * v[j] + coul * ((v[j] > 0.0) - (v[j] < 0.0)) for j in range(3)]
        return (m11 * x[0] + m12 * x[1] - h * v[1] * y[0] + h * (v[1] - v[0]) * y[1] + f[0],
                m12 * x[0] + self.c * x[1] + h * v[0] * y[0] + f[1],
                self.m3 * x[2] + self.g3 + f[2])
