"""Whether a classical agent holds on the held-out references and the smooth sines it can follow: per
reference and start, the worst joint's RMS error after 1 s, torque total variation per second, significant
reversals per second (``episode_metrics``) and the largest torque step of one control period.

    python experiments/classical/heldout_holds.py AGENT [--kwargs JSON] [--references R ...] [--starts S ...]

A reference is a scenario name (``paper-disturbed``, ``multi-sine``, ``payload``, ...: the scenario with its
own reference), ``two-sine`` (two sines per joint, ``SineReference((1, 1, 1), (((0.7, 1.1, 0.3), (0.2, 2.3,
1.0)),) * 3)``) or an index ``i`` of ``heldout_references(0)`` (both on paper-disturbed). ``--kwargs`` are
the agent's options, as JSON: for instance ``'{"reach_time": 0}'`` gives ``smc-integral`` without its
reaching transient (``docs/tried.md``, "The classical agents on held-out references").
"""

import argparse
import json

import numpy as np

from sarf_gym import agents
from sarf_gym.evaluation import episode_metrics, make_eval_env, rollout
from sarf_gym.tasks.heldout import HELDOUT_COUNT, heldout_references
from sarf_gym.tasks.references import SineReference
from sarf_gym.tasks.scenarios import SCENARIOS

TWO_SINE = SineReference((1.0, 1.0, 1.0), (((0.7, 1.1, 0.3), (0.2, 2.3, 1.0)),) * 3)
DEFAULT_REFERENCES = ["paper-disturbed", "multi-sine", "two-sine", *map(str, range(HELDOUT_COUNT))]


def evaluate(agent: str, kwargs: dict, reference: str, start: str) -> dict:
    """The figures of one episode (seed 0), or ``{"error": message}`` if the agent's torque went non-finite."""
    if reference in SCENARIOS:
        env = make_eval_env(reference, 0, start)
    else:
        ref = TWO_SINE if reference == "two-sine" else heldout_references(0)[int(reference)]
        env = make_eval_env("paper-disturbed", 0, start, reference=ref)
    try:
        traj = rollout(env, agents.make(agent, env, **kwargs), 0)
    except FloatingPointError as error:
        return {"error": str(error)}
    m = episode_metrics(traj)
    return {
        "rms_after_1s": float(m["rms_error_after_1s"].max()),
        "tv_per_s": float(m["torque_tv_per_s"].max()),
        "significant_reversals_per_s": float(m["torque_significant_reversals_per_s"].max()),
        "max_step": float(np.abs(np.diff(traj.torque, axis=0)).max()),
    }


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("agent")
    parser.add_argument("--kwargs", default="{}", help="the agent's options, as JSON")
    parser.add_argument("--references", nargs="+", default=DEFAULT_REFERENCES)
    parser.add_argument("--starts", nargs="+", default=["reference", "rest"], choices=["reference", "rest"])
    args = parser.parse_args(argv)
    kwargs = json.loads(args.kwargs)
    print(f"{args.agent} {kwargs}")
    print("| reference | start | RMS after 1 s | TV /s | sig. rev. /s | max step N m |")
    print("|---|---|---:|---:|---:|---:|")
    for reference in args.references:
        for start in args.starts:
            r = evaluate(args.agent, kwargs, reference, start)
            if "error" in r:
                print(f"| {reference} | {start} | diverged: {r['error']} | | | |", flush=True)
                continue
            print(
                f"| {reference} | {start} | {r['rms_after_1s']:.2e} | {r['tv_per_s']:.1f} "
                f"| {r['significant_reversals_per_s']:.1f} | {r['max_step']:.1f} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
