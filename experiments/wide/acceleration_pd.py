"""What an acceleration action can reach: a PD in acceleration units through three maps to torque, held 10 ms.

    python experiments/wide/acceleration_pd.py [--smoke]

The map ``action_map: inverse-dynamics`` (sarf_gym.rl.action_maps) is ``M̂(q) x + Ĉ(q, v) v + Ĝ + F̂(v)`` with
``v = q'`` (the measured velocity): the "measured" rows, the map's formula at other ``a_lim`` (without its
float32 cast of the command). The others: ``v = q_d'`` (the reference velocity) and ``v = 0``
(``M̂ x + Ĝ``: the inertia and gravity; the first PPO probes had the inertia alone, ``M̂ x``).
The command is ``x = clip(q_d'' - k_v e' - k_p e, -a_lim, a_lim)``, recomputed every 10 ms (10 control
periods) as a policy's would be. Cells: worst-joint RMS error after 1 s / torque reversals per second
(``docs/tried.md``, "An acceleration action"). ``--smoke`` runs the first row only.
"""

from __future__ import annotations

import argparse

import numpy as np

from sarf_gym.agents.base import Agent
from sarf_gym.agents.classical import NominalTorque
from sarf_gym.evaluation import episode_metrics, make_eval_env, rollout

CASES = (("paper-disturbed", "reference"), ("paper-disturbed", "rest"), ("multi-sine", "reference"))


class AccelerationPD(Agent):
    name = "acceleration-pd"

    def __init__(self, env, k_p, k_v, a_lim, velocity):
        super().__init__(env)
        self.k_p, self.k_v, self.a_lim, self.velocity = k_p, k_v, a_lim, velocity
        self.nominal = NominalTorque(env.unwrapped.nominal_plant)
        self.limit = np.asarray(env.unwrapped.config.torque_limit)
        self._k, self._held = 0, None

    def reset(self, seed=None) -> None:
        super().reset(seed)
        self._k = 0

    def act(self, obs, info) -> np.ndarray:
        if self._k % 10 == 0:
            o = obs.astype(float)
            x = np.clip(o[12:15] - self.k_v * (o[3:6] - o[9:12]) - self.k_p * (o[0:3] - o[6:9]), -self.a_lim, self.a_lim)
            v = {"reference": o[9:12], "measured": o[3:6], "none": np.zeros(3)}[self.velocity]
            self._held = np.clip(np.array(self.nominal(o[0:3], v, v, x)) / self.limit, -1, 1).astype(np.float32)
        self._k += 1
        return self._held


def cells(k_p, k_v, a_lim, velocity) -> list[str]:
    out = []
    for scenario, start in CASES:
        env = make_eval_env(scenario, 0, start)
        m = episode_metrics(rollout(env, AccelerationPD(env, k_p, k_v, a_lim, velocity), 0))
        out.append(f"{np.nanmax(m['rms_error_after_1s']):.2e} / {np.nanmax(m['torque_reversals_per_s']):.0f}")
    return out


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--smoke", action="store_true", help="the first row only")
    args = parser.parse_args(argv)
    print("| velocity in C, F | a_lim | k_p | k_v | " + " | ".join(f"{s} {t}" for s, t in CASES) + " |")
    print("|---|---:|---:|---:|---|---|---|")
    rows = [
        ("none", 25.1, 400, 40),
        ("measured", 25.1, 400, 40),
        ("measured", 25.1, 2500, 150),
        ("none", 400, 20000, 150),
        ("reference", 400, 20000, 150),
    ]
    rows += [("measured", 400, k_p, k_v) for k_p, k_v in ((2500, 100), (10000, 100), (20000, 150), (20000, 250))]
    for velocity, a_lim, k_p, k_v in rows[:1] if args.smoke else rows:
        print(f"| {velocity} | {a_lim} | {k_p} | {k_v} | " + " | ".join(cells(k_p, k_v, a_lim, velocity)) + " |")


if __name__ == "__main__":
    main()
