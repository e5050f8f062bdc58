"""Where a memoryless policy acting every 10 ms stops: a classical reference for the RL agents' aims.

A policy that sees one observation and holds its action 10 ms cannot know the disturbance
(``Gamma_d = 5 sin 2t`` plus the ``3 sin 3t`` friction wobble, about 8 N m at peak): it leaves an error of
about ``d / k_p`` for its stiffness ``k_p``, and the sampled loop bounds ``k_p``. :class:`HeldFeedback`
measures that ceiling with the best such law we know, the nominal model plus a stiff PD::

    Gamma = M^(q) q_d'' + C^(q, q') q_d' + G^ + F^(q') - k_p e - k_v e'      (held for ``hold`` periods)

and, as the bound memory could buy, the same law told the true disturbance (``known_disturbance``), or
given one frame of memory (``estimated_disturbance``): the disturbance read, as a disturbance observer
reads it, from the torque it held over the last decision and the velocity change over it,

    d^ = Gamma_prev - (M^(q) (q'_k - q'_k-1) / (hold dt) + C^(q, q') q' + G^ + F^(q'))

what a policy that observes its previous action and ``observe_velocity_change`` could compute.
``python -m sarf_gym.evaluation.ceiling [--scenario S] [--hold N]`` prints the worst-joint RMS error after 1 s
on paper-disturbed (or scenario S, e.g. the held-out chirp) for a range of stiffnesses, each with its best
velocity gain on a grid and that law's torque reversals per second, for a law that decides every ``N`` ms
(10 by default; the figures in docs/tried.md#tried-floor).
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from sarf_gym._utils.validation import description, int_argument
from sarf_gym.agents.base import Agent, split_observation
from sarf_gym.agents.classical import nominal_torque
from sarf_gym.evaluation.metrics import episode_metrics
from sarf_gym.evaluation.rollout import make_eval_env, rollout
from sarf_gym.tasks.scenarios import scenario_names

__all__ = ["HeldFeedback", "ceiling"]


class HeldFeedback(Agent):
    """Nominal model plus PD (``k_p`` N m/rad, ``k_v`` N m s/rad), recomputed every ``hold`` periods."""

    name = "held-feedback"

    def __init__(
        self,
        env,
        k_p: float,
        k_v: float = 10.0,
        hold: int = 10,
        known_disturbance: bool = False,
        estimated_disturbance: bool = False,
    ):
        super().__init__(env)
        if known_disturbance and estimated_disturbance:
            raise ValueError("known_disturbance and estimated_disturbance exclude each other: choose one")
        self.k_p, self.k_v, self.hold = float(k_p), float(k_v), int(hold)
        self.plant = env.unwrapped.nominal_plant
        self.true_plant = env.unwrapped.plant
        self.known_disturbance = known_disturbance
        self.estimated_disturbance = estimated_disturbance
        self._period = self.hold * env.unwrapped.dt
        self._limit = np.asarray(env.unwrapped.config.torque_limit, dtype=float)
        self._last_velocity = None
        self.uses_privileged_info = known_disturbance
        self.needs_info = known_disturbance
        self._held, self._k = None, 0

    def reset(self, seed=None) -> None:
        super().reset(seed)
        self._held, self._k = None, 0
        self._last_velocity = None

    def act(self, obs, info) -> np.ndarray:
        if self._k % self.hold == 0:
            o = split_observation(obs)
            tau = np.array(nominal_torque(self.plant, o[0:3], o[3:6], o[9:12], o[12:15]))
            tau -= self.k_p * (np.array(o[0:3]) - o[6:9]) + self.k_v * (np.array(o[3:6]) - o[9:12])
            if self.known_disturbance:  # what a memory of the disturbance could at best supply
                p, t = self.true_plant, info["t"]
                tau += p.disturbance(t) + p.friction_disturbance * math.sin(p.friction_disturbance_frequency * t)
            if self.estimated_disturbance:
                tau += self._estimate(o)
            self._held = self.torque_to_action(*tau)
        self._k += 1
        return self._held.copy()

    def _estimate(self, o) -> np.ndarray:
        """The disturbance over the last hold, from the torque held and the velocity change (0 at the first)."""
        velocity = np.array(o[3:6])
        last, self._last_velocity = self._last_velocity, velocity
        if last is None:
            return np.zeros(3)
        acceleration = (velocity - last) / self._period
        applied = np.clip(self._held, -1.0, 1.0) * self._limit
        return applied - np.array(nominal_torque(self.plant, o[0:3], velocity, velocity, acceleration))


#: The stiffnesses measured by default, and the velocity gains searched for each (a faster law's best k_v lies
#: at the grid's stiff end).
GAINS = (300.0, 1000.0, 2500.0, 3500.0, 4500.0, 6000.0)
DAMPING = (5.0, 8.0, 12.0, 16.0, 20.0, 25.0, 30.0, 40.0)


def ceiling(
    gains=GAINS,
    damping=DAMPING,
    scenario: str = "paper-disturbed",
    start: str = "reference",
    known_disturbance: bool = False,
    estimated_disturbance: bool = False,
    hold: int = 10,
    **env_options,
) -> dict[float, tuple[float, float, float]]:
    """For each stiffness ``k_p`` of ``gains``, ``(error, k_v, reversals)``: the smallest worst-joint RMS error
    after 1 s of :class:`HeldFeedback` over the velocity gains ``damping``, the ``k_v`` that gives it, and that
    law's worst-joint torque reversals per second (the smoothness the RL aims ask beside the precision)."""
    out = {}
    for k_p in gains:
        best = (math.inf, math.nan, math.nan)
        for k_v in damping:
            env = make_eval_env(scenario, 0, start, **env_options)
            agent = HeldFeedback(
                env, k_p, k_v, hold, known_disturbance=known_disturbance, estimated_disturbance=estimated_disturbance
            )
            metrics = episode_metrics(rollout(env, agent, 0))
            best = min(
                best,
                (
                    float(np.nanmax(metrics["rms_error_after_1s"])),
                    float(k_v),
                    float(np.nanmax(metrics["torque_reversals_per_s"])),
                ),
            )
        out[float(k_p)] = best
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=description(__doc__))
    parser.add_argument("--gains", nargs="+", type=float, default=list(GAINS))
    parser.add_argument("--scenario", default="paper-disturbed", choices=scenario_names())
    parser.add_argument(
        "--hold", type=int_argument(1), default=10, help="control periods (1 ms) the law holds its torque (default 10)"
    )
    parser.add_argument("--damping", nargs="+", type=float, default=list(DAMPING))
    args = parser.parse_args(argv)
    common = {"damping": args.damping, "scenario": args.scenario, "hold": args.hold}
    plain = ceiling(args.gains, **common)
    known = ceiling(args.gains, known_disturbance=True, **common)
    read = ceiling(args.gains, estimated_disturbance=True, **common)
    print(f"worst-joint RMS e after 1 s, {args.scenario}, reference start, torque held {args.hold} ms (best k_v of the grid)")
    print(
        "k_p [N m/rad]   memoryless (k_v, reversals/s)   told the true disturbance (k_v, reversals/s)   "
        "read from one frame (k_v, reversals/s)"
    )
    for k_p in args.gains:
        print(
            f"{k_p:12.0f}   {plain[k_p][0]:.3e} ({plain[k_p][1]:g}, {plain[k_p][2]:.3g})   "
            f"{known[k_p][0]:.3e} ({known[k_p][1]:g}, {known[k_p][2]:.3g})   "
            f"{read[k_p][0]:.3e} ({read[k_p][1]:g}, {read[k_p][2]:.3g})"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
