"""An acceleration action for learning agents: the nominal inertia maps the policy's action to torque.

With ``action_map: inertia`` (a training YAML key, recorded in the agent's metadata) the policy's action
``a`` in [-1, 1]^3 is a joint-acceleration command, and the arm gets the normalised torque

    u = clip(M̂(q2) (a_lim * clip(a, -1, 1)) / tau_lim, -1, 1)

with ``M̂`` the nominal inertia (``env.unwrapped.nominal_plant``, the model every classical agent has),
``tau_lim`` the torque limit and ``a_lim`` the acceleration the torque limit gives the arm's heaviest mode:
``tau_lim / lambda_max`` for the coupled joints 1 and 2, with ``lambda_max`` the largest eigenvalue of M̂'s
upper 2x2 block over all q2 (at q2 = 0: about 4.0 kg m², so 25 rad/s², above the reference families'
accelerations), and ``tau_lim / m3`` for joint 3. A larger ``a_lim`` for joint 2 (its own inertia alone
allows 200 rad/s²) makes every unit of its command cost joint 1 about 250 N m at q2 = 0 through the
coupling: a first probe with it learned nothing (``notes/wide.md``). ``q2`` is the observed one (float32,
noise included) at the decision, and the torque is held as any action is.

Why: a memoryless policy's stiffness, measured (``notes/wide.md``), stays within 1.4-1.9x over the arm's
configurations, where the inertia, and with it the loop's margin, changes 3.9x; it chatters where the arm
is light. In acceleration units a uniform gain is a stiffness that follows ``M(q)``, as a model-based
law's ``M(q) K`` does. It uses the nominal model's inertia: an agent trained with it is not model-free, and
the fairness table says so.

One method, :meth:`InertiaMap.torque`, serves the training env (:class:`sarf_gym.envs.sb3.InertiaScaledActions`)
and the trained agent (:class:`sarf_gym.agents.rl.SB3Agent`): the same bits on each row.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["ACTION_MAPS", "InertiaMap", "check_action_map"]

#: The action maps a trained agent may have (None: the action is the normalised torque).
ACTION_MAPS = ("inertia",)


def check_action_map(value, where: str = "action_map") -> str | None:
    """``value`` if it names an action map or is None, else a ValueError naming it and what is allowed."""
    if value is not None and value not in ACTION_MAPS:
        raise ValueError(f"{where} must be null or one of {list(ACTION_MAPS)}, got {value!r}")
    return value


class InertiaMap:
    """The inertia map of one nominal plant and torque limit (their floats taken once)."""

    def __init__(self, plant, torque_limit):
        self.a, self.b, self.c, self.m3 = (float(plant.a), float(plant.b), float(plant.c), float(plant.m3))
        self.limit = np.asarray(torque_limit, dtype=np.float64).reshape(3)
        # M̂'s 2x2 block is heaviest at cos q2 = 1: M11 = a + 2b and |M12| = c + b are largest there
        heaviest = np.linalg.eigvalsh([[self.a + 2.0 * self.b, -(self.c + self.b)], [-(self.c + self.b), self.c]])[-1]
        self.acceleration_limit = self.limit / np.array([heaviest, heaviest, self.m3])

    def torque(self, q2, action) -> np.ndarray:
        """The normalised torque (float32, shape ``(..., 3)``) for actions ``action`` (shape ``(..., 3)``) at
        observed elbow angles ``q2`` (shape ``(...)``). Elementwise, with cos from :mod:`math` on each row:
        row i's bits do not depend on the other rows."""
        x = np.clip(np.asarray(action, dtype=np.float32), -1.0, 1.0).astype(np.float64) * self.acceleration_limit
        q2 = np.asarray(q2, dtype=np.float32).astype(np.float64)
        cos2 = np.fromiter(map(math.cos, q2.ravel().tolist()), float, q2.size).reshape(q2.shape)
        m11, m12 = self.a + 2.0 * self.b * cos2, -(self.c + self.b * cos2)
        tau = np.stack([m11 * x[..., 0] + m12 * x[..., 1], m12 * x[..., 0] + self.c * x[..., 1],
                        self.m3 * x[..., 2]], axis=-1)
        return np.clip(tau / self.limit, -1.0, 1.0).astype(np.float32)
