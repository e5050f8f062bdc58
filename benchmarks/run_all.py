"""Run every benchmark once and rewrite ``benchmarks/README.md`` with the figures, machine and command.

    python benchmarks/run_all.py            # full sizes, a few minutes
    python benchmarks/run_all.py --out -    # print the table instead of writing the README
"""

from __future__ import annotations

import argparse
import importlib.util
import io
import os
import sys
from contextlib import redirect_stdout
from pathlib import Path

from sarf_gym.provenance import git_commit, stamp

HERE = Path(__file__).resolve().parent


def load(name):
    spec = importlib.util.spec_from_file_location(name, HERE / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def main(argv=None) -> str:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(HERE / "README.md"), help="file to write, or - for stdout")
    parser.add_argument("--quick", action="store_true", help="tiny sizes (CI): checks that everything runs")
    args = parser.parse_args(argv)
    quick = args.quick

    commit, dirty = git_commit(HERE)  # before the runs: the code measured, not what HEAD is by their end
    logs = {}
    results = {}
    for name, bench_args in (
        ("bench_env_step", ["--steps", "300", "--repeats", "1"] if quick else []),
        ("bench_vector_env", ["--sizes", "1", "8", "--sync-max", "4", "--seconds", "0.05", "--ppo-envs", "2",
                              "--ppo-steps", "64"] if quick else []),
        ("bench_baseline", ["--repeats", "1", "--horizon", "0.2"] if quick else []),
        ("bench_sb3_fps", ["--steps", "200"] if quick else []),
        ("bench_evaluate", ["--args", "--agents", "pd", "--scenarios", "paper-nominal", "--starts", "reference",
                            "--no-figures"] if quick else []),
    ):
        buf = io.StringIO()
        with redirect_stdout(buf):
            results[name] = load(name).main(bench_args)
        logs[name] = buf.getvalue()
        print(logs[name], end="", file=sys.stderr)

    step, vec, base = results["bench_env_step"], results["bench_vector_env"], results["bench_baseline"]
    sb3 = results["bench_sb3_fps"]
    evaluate = results["bench_evaluate"]
    serial = evaluate["walls"][evaluate["reference"]]
    command = "python benchmarks/run_all.py" + (" --quick" if quick else "")
    lines = [
        "# Benchmarks", "",
        stamp("Regenerated", command, commit, dirty) + " Each figure is "
        "compared with a reference measured in the same run; absolute rates drift 1.5-2x between runs on a "
        "shared machine, ratios much less.", "",
        "| benchmark | figure | reference (same run) | ratio | aim |",
        "|---|---:|---:|---:|---|",
        f"| single env `env.unwrapped.step` | {step['scara']:,.0f} steps/s | Pendulum-v1 {step['pendulum']:,.0f} steps/s "
        f"| {step['ratio']:.2f} | >= 1 |",
    ]
    for backend, label in (("batched", "batched env"), ("numpy", "batched env, numpy backend (reference)")):
        for n, rate in vec[backend].items():
            m = min(n, max(vec["sync"]))
            sync = vec["sync"].get(n, vec["sync"][m])
            aim = "N = 4096: >= 100 and >= 1e6 env-steps/s" if backend == "batched" else ""
            lines.append(f"| {label}, N = {n} | {rate:,.0f} env-steps/s | SyncVectorEnv (N = {m}) "
                         f"{sync:,.0f} env-steps/s | {rate / sync:.1f} | {aim} |")
    ppo = vec["ppo"]
    lines += [
        f"| SB3 PPO on the batched env | {ppo['batched']:,.0f} FPS | DummyVecEnv {ppo['dummy']:,.0f} FPS | "
        f"{ppo['batched'] / ppo['dummy']:.2f} | > 1 |",
        f"| {base['horizon']:g} s paper episode, env + rbf-fuzzy-vsc | {base['wall']:.3f} s wall | "
        f"{base['horizon']:g} s simulated | "
        f"{base['real_time_factor']:.1f}x real time | >= 15x (50x wished) |",
        f"| per step: env / agent.act / 4 network updates | {base['env_us']:.1f} / {base['act_us']:.1f} / "
        f"{base['networks_us']:.1f} us | | | |",
        *[f"| SB3 {algo.upper()} training (ActionRepeat 10) | {r['scara']:,.0f} FPS | Pendulum-v1 {r['pendulum']:,.0f} FPS "
          f"| {r['scara'] / r['pendulum']:.2f} | |" for algo, r in sb3.items()],
        *[f"| `{evaluate['command']}`, `--workers {w}` | {wall:.1f} s wall | `--workers {evaluate['reference']}` "
          f"{serial:.1f} s | {serial / wall:.2f} | <= 60 s (compass 30 s) |"
          for w, wall in evaluate["walls"].items() if w != evaluate["reference"]],
        "", "Raw output:", "", "```", *"".join(logs.values()).rstrip().splitlines(), "```", "",
    ]
    text = "\n".join(lines)
    if args.out == "-":
        print(text)
    else:
        out = Path(args.out)
        tmp = out.with_suffix(out.suffix + ".tmp")
        tmp.write_text(text)
        os.replace(tmp, out)
    return text


if __name__ == "__main__":
    main()
