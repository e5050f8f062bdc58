"""An acceleration action for learning agents: the nominal model's inverse dynamics maps the policy's action
to torque.

With ``action_map: inverse-dynamics`` (a training YAML key, recorded in the agent's metadata) the policy's
action ``a`` in [-1, 1]^3 is a joint-acceleration command, and the arm gets the normalised torque

    u = clip((M̂(q) x + Ĉ(q, q') q' + Ĝ + F̂(q')) / tau_lim, -1, 1),   x = a_lim clip(a, -1, 1)

with the nominal model of every classical agent (``env.unwrapped.nominal_plant``), ``q`` and ``q'`` as
observed at the decision (float32, noise included), ``a_lim`` = 400 rad/s² (m/s² on joint 3), and the
torque held as any action is: the nominal inverse dynamics, so that the policy's command is the arm's
acceleration up to the model's error, the disturbances and the hold.

Why (``docs/tried.md#tried-wide``): a memoryless policy's stiffness ``M(q)^-1 dtau/dq``, measured, changes 2.1-2.8x
over the arm's configurations (its torque gain falls only 1.4-1.9x where the arm is light), where
``M(q)^-1``, and with it the sampled loop's margin, changes 3.9x; the policies
chatter where the arm is light. In acceleration units a uniform gain is a stiffness that follows ``M(q)``,
as a model-based law's ``M(q) K`` does. Measured choices:

- The inertia alone (``M̂ x``, four PPO probes: two acceleration ranges, two seeds each) learned nothing;
  an acceleration PD through ``M̂ x + Ĝ`` leaves joint 2 behind on paper-disturbed (0.75 rad at
  k_p = 2e4 /s²): its viscous friction (12 N m s/rad, about 38 N m at the paper's reference) is left to the
  command, which reaches joint 2 through its small inertia.
- ``a_lim``: an acceleration PD through this map at k_p = 2e4 /s², k_v = 150 /s reaches 1.1e-3 on
  paper-disturbed with 1 torque reversal a second (1.8e-3 and 3 on multi-sine); with ``a_lim`` = 25
  rad/s² (the torque limit over the heaviest mode's inertia) it did not track. These are
  ``python experiments/wide/acceleration_pd.py``.

It uses the nominal model: an agent trained with it is not model-free, and the fairness
table says so. One method, :meth:`InverseDynamicsMap.torque`, serves the training env
(:class:`sarf_gym.rl.vec_env.InverseDynamicsActions`) and the trained agent
(:class:`sarf_gym.rl.sb3_agent.SB3Agent`), row by row: the same bits on each.
"""

from __future__ import annotations

import numpy as np

from sarf_gym.agents.classical import NominalTorque

__all__ = ["ACTION_MAPS", "ACCELERATION_LIMIT", "InverseDynamicsMap", "check_action_map"]

#: The action maps a trained agent may have (None: the action is the normalised torque).
ACTION_MAPS = ("inverse-dynamics",)


def check_action_map(value, where: str = "action_map") -> str | None:
    """``value`` if it names an action map or is None, else a ValueError naming it and what is allowed."""
    if value is not None and value not in ACTION_MAPS:
        raise ValueError(f"{where} must be null or one of {list(ACTION_MAPS)}, got {value!r}")
    return value


#: The acceleration (rad/s², m/s² on joint 3) that an action of 1 commands.
ACCELERATION_LIMIT = 400.0


class InverseDynamicsMap:
    """The inverse-dynamics action map of one nominal plant and torque limit."""

    def __init__(self, plant, torque_limit):
        self.limit = np.asarray(torque_limit, dtype=np.float64).reshape(3)
        self.acceleration_limit = np.full(3, ACCELERATION_LIMIT)
        self._nominal = NominalTorque(plant)

    def torque(self, obs, action) -> np.ndarray:
        """The normalised torques (float32, shape ``(N, 3)``) for actions ``action`` (shape ``(N, 3)``) at the
        observations ``obs`` (shape ``(N, k)``, k >= 6: q and q' first, as the standard and featured observations
        have them), one row at a time."""
        obs = np.asarray(obs, dtype=np.float32)
        x = np.clip(np.asarray(action, dtype=np.float32), -1.0, 1.0).astype(np.float64) * self.acceleration_limit
        states = obs[:, 0:6].astype(np.float64).tolist()
        tau = [self._nominal(s[0:3], s[3:6], s[3:6], row) for s, row in zip(states, x.tolist())]
        return np.clip(np.array(tau).reshape(-1, 3) / self.limit, -1.0, 1.0).astype(np.float32)
