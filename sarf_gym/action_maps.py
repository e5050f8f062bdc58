"""An acceleration action for learning agents: the nominal model's inverse dynamics maps the policy's action
to torque.

With ``action_map: inverse-dynamics`` (a training YAML key, recorded in the agent's metadata) the policy's
action ``a`` in [-1, 1]^3 is a joint-acceleration command, and the arm gets the normalised torque

    u = clip((M̂(q) x + Ĉ(q, q') q' + Ĝ + F̂(q')) / tau_lim, -1, 1),   x = a_lim clip(a, -1, 1)

with the nominal model of every classical agent (``env.unwrapped.nominal_plant``; computed-torque's
feedforward with the policy's command for its acceleration), ``q, q'`` the observed ones (float32, noise
included) at the decision, and ``a_lim = tau_lim / lambda_max``, the acceleration the torque limit gives the
arm's heaviest mode (``lambda_max`` the largest eigenvalue of M̂ over all q2: about 4.0 kg m² at q2 = 0, so
25 rad/s², above the reference families' accelerations). The torque is held as any action is.

Why: a memoryless policy's stiffness, measured (``notes/wide.md``), stays within 1.4-1.9x over the arm's
configurations, where the inertia, and with it the loop's margin, changes 3.9x; it chatters where the arm
is light. In acceleration units a uniform gain is a stiffness that follows ``M(q)``, as a model-based
law's ``M(q) K`` does. The friction and gravity terms are there because the inertia alone was not enough
(``notes/wide.md``): joint 2's viscous friction (12 N m s/rad, about 38 N m at the paper's reference) is
more than its inertia times 25 rad/s² (12 N m), so through ``M̂ x`` alone joint 2 could not follow.
It uses the nominal model: an agent trained with it is not model-free, and the fairness table says so.

One method, :meth:`InverseDynamicsMap.torque`, serves the training env
(:class:`sarf_gym.envs.sb3.InverseDynamicsActions`) and the trained agent
(:class:`sarf_gym.agents.rl.SB3Agent`), row by row: the same bits on each.
"""

from __future__ import annotations

import numpy as np

from sarf_gym.agents.classical import NominalTorque

__all__ = ["ACTION_MAPS", "InverseDynamicsMap", "check_action_map"]

#: The action maps a trained agent may have (None: the action is the normalised torque).
ACTION_MAPS = ("inverse-dynamics",)


def check_action_map(value, where: str = "action_map") -> str | None:
    """``value`` if it names an action map or is None, else a ValueError naming it and what is allowed."""
    if value is not None and value not in ACTION_MAPS:
        raise ValueError(f"{where} must be null or one of {list(ACTION_MAPS)}, got {value!r}")
    return value


def heaviest_mode(plant) -> float:
    """The largest eigenvalue of the plant's M(q) over all q: at cos q2 = 1, where M11 = a + 2b and
    |M12| = c + b are largest (M33 = m3 is decoupled)."""
    a, b, c = float(plant.a), float(plant.b), float(plant.c)
    return max(float(np.linalg.eigvalsh([[a + 2.0 * b, -(c + b)], [-(c + b), c]])[-1]), float(plant.m3))


class InverseDynamicsMap:
    """The inverse-dynamics action map of one nominal plant and torque limit."""

    def __init__(self, plant, torque_limit):
        self.limit = np.asarray(torque_limit, dtype=np.float64).reshape(3)
        self.acceleration_limit = self.limit / heaviest_mode(plant)
        self._nominal = NominalTorque(plant)

    def torque(self, obs, action) -> np.ndarray:
        """The normalised torques (float32, shape ``(N, 3)``) for actions ``action`` (shape ``(N, 3)``) at the
        observations ``obs`` (shape ``(N, k)``, k >= 6: q and q' first, as the standard and featured
        observations have them), one row at a time."""
        obs = np.asarray(obs, dtype=np.float32)
        x = np.clip(np.asarray(action, dtype=np.float32), -1.0, 1.0).astype(np.float64) * self.acceleration_limit
        states = obs[:, 0:6].astype(np.float64).tolist()
        tau = [self._nominal(s[0:3], s[3:6], s[3:6], row) for s, row in zip(states, x.tolist())]
        return np.clip(np.array(tau).reshape(-1, 3) / self.limit, -1.0, 1.0).astype(np.float32)
