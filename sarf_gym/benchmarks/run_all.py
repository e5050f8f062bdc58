"""Run every benchmark once and rewrite ``benchmarks/README.md`` with the figures, machine and command.

    sarf-bench                              # full sizes, a few minutes; writes ./benchmarks/README.md
    sarf-bench --out -                      # print the table instead of writing the README
    python benchmarks/run_all.py [--quick]  # in a checkout: the same, into the checkout's benchmarks/README.md

Paths are relative to ``root``: the current directory for ``sarf-bench``, the checkout for
``benchmarks/run_all.py``. Each benchmark is also a module of its own (``python -m
sarf_gym.benchmarks.env_step --help``, and so on).
"""

from __future__ import annotations

import argparse
import importlib
import io
import os
import sys
from contextlib import redirect_stdout
from pathlib import Path

from sarf_gym._utils.provenance import git_commit, stamp
from sarf_gym._utils.validation import description

__all__ = ["main", "run_benchmarks", "table", "BENCHMARKS"]

#: The benchmarks the table shows, in its order, with the arguments of ``--quick`` (tiny sizes: CI checks
#: that everything runs).
BENCHMARKS = (
    ("env_step", ["--steps", "300", "--repeats", "1"]),
    ("vector_env", ["--sizes", "1", "8", "--sync-max", "4", "--seconds", "0.05", "--ppo-envs", "2", "--ppo-steps", "64"]),
    ("baseline", ["--repeats", "1", "--horizon", "0.2"]),
    ("sb3_fps", ["--steps", "200"]),
    ("evaluate", ["--args", "--agents", "pd", "--scenarios", "paper-nominal", "--starts", "reference", "--no-figures"]),
    (
        "act_time",
        ["--agents", "pd", "--labels", "ppo-tracking-64envs", "--horizon", "0.05", "--repeats", "1"]
        + ["--batched-labels", "ppo-tracking-64envs", "--batched-scenarios", "paper-nominal"],
    ),
)
#: The benchmarks that run commands in ``root`` (the others need none).
ROOTED = ("evaluate", "act_time")


def run_benchmarks(quick: bool, root: Path) -> tuple[dict, dict]:
    """``(results, logs)`` by benchmark name: what each ``main`` returned and printed (also sent to stderr)."""
    results, logs = {}, {}
    for name, quick_args in BENCHMARKS:
        module = importlib.import_module(f"sarf_gym.benchmarks.{name}")  # here: sarf-bench --help imports no torch
        kwargs = {"root": root} if name in ROOTED else {}
        buf = io.StringIO()
        with redirect_stdout(buf):
            results[name] = module.main(quick_args if quick else [], **kwargs)
        logs[name] = buf.getvalue()
        print(logs[name], end="", file=sys.stderr)
    return results, logs


def _vector_rows(vec: dict) -> list[str]:
    rows = []
    for backend, label in (("batched", "batched env"), ("numpy", "batched env, numpy backend (reference)")):
        for n, rate in vec[backend].items():
            m = min(n, max(vec["sync"]))
            sync = vec["sync"].get(n, vec["sync"][m])
            aim = "N = 4096: >= 100 and >= 1e6 env-steps/s" if backend == "batched" else ""
            rows.append(
                f"| {label}, N = {n} | {rate:,.0f} env-steps/s | SyncVectorEnv (N = {m}) "
                f"{sync:,.0f} env-steps/s | {rate / sync:.1f} | {aim} |"
            )
    ppo = vec["ppo"]
    rows.append(
        f"| SB3 PPO on the batched env | {ppo['batched']:,.0f} FPS | DummyVecEnv {ppo['dummy']:,.0f} FPS | "
        f"{ppo['batched'] / ppo['dummy']:.2f} | > 1 |"
    )
    return rows


def _episode_rows(base: dict, sb3: dict, evaluate: dict) -> list[str]:
    serial = evaluate["walls"][evaluate["reference"]]
    return [
        f"| {base['horizon']:g} s paper episode, env + rbf-fuzzy-vsc | {base['wall']:.3f} s wall | "
        f"{base['horizon']:g} s simulated | "
        f"{base['real_time_factor']:.1f}x real time | >= 15x (50x wished) |",
        f"| per step: env / agent.act / 4 network updates | {base['env_us']:.1f} / {base['act_us']:.1f} / "
        f"{base['networks_us']:.1f} us | | | |",
        *[
            f"| SB3 {algo.upper()} training (ActionRepeat 10) | {r['scara']:,.0f} FPS | Pendulum-v1 {r['pendulum']:,.0f} FPS "
            f"| {r['scara'] / r['pendulum']:.2f} | |"
            for algo, r in sb3.items()
        ],
        *[
            f"| `{evaluate['command']}`, `--workers {w}` | {wall:.1f} s wall | `--workers {evaluate['reference']}` "
            f"{serial:.1f} s | {serial / wall:.2f} | <= 60 s (compass 30 s) |"
            for w, wall in evaluate["walls"].items()
            if w != evaluate["reference"]
        ],
        *_floor_rows(evaluate),
    ]


def _floor_rows(evaluate: dict) -> list[str]:
    low = evaluate.get("floor")
    if low is None:
        return []
    wall = evaluate["walls"][low["workers"]]
    return [
        f"| its {low['episodes']} episodes of learning agents alone, `--workers {low['workers']}` | "
        f"{low['wall']:.1f} s wall | the whole run {wall:.1f} s | {low['wall'] / wall:.2f} | "
        f"a floor under the run's wall time |"
    ]


def _act_rows(result: dict) -> list[str]:
    rows = [
        f"| `act` per step on recorded observations, {name} | {1e6 * act:.1f} us | env step {1e6 * env:.1f} us "
        f"| {act / env:.2f} | |"
        for name, (act, env) in result["act"].items()
    ]
    rows += [
        f"| {label}: its {b['episodes']} episodes of the run batched | {b['batched']:.1f} s wall | one by one "
        f"{b['one_by_one']:.1f} s | {b['one_by_one'] / b['batched']:.1f} | rows equal: {b['rows_equal']} |"
        for label, b in result["batched"].items()
    ]
    return rows


def table(results: dict, logs: dict, command: str, commit: str, dirty: bool) -> str:
    """The text of ``benchmarks/README.md``: the figures against their references, then the raw output."""
    step = results["env_step"]
    lines = [
        "# Benchmarks",
        "",
        stamp("Regenerated", command, commit, dirty) + " Each figure is "
        "compared with a reference measured in the same run; absolute rates drift 1.5-2x between runs on a "
        "shared machine, ratios much less.",
        "",
        "| benchmark | figure | reference (same run) | ratio | aim |",
        "|---|---:|---:|---:|---|",
        f"| single env `env.unwrapped.step` | {step['scara']:,.0f} steps/s | Pendulum-v1 {step['pendulum']:,.0f} steps/s "
        f"| {step['ratio']:.2f} | >= 1 |",
        *_vector_rows(results["vector_env"]),
        *_episode_rows(results["baseline"], results["sb3_fps"], results["evaluate"]),
        *_act_rows(results["act_time"]),
        "",
        "Raw output:",
        "",
        "```",
        *"".join(logs.values()).rstrip().splitlines(),
        "```",
        "",
    ]
    return "\n".join(lines)


def write(text: str, out: str) -> None:
    """``text`` to stdout (``out`` is ``-``) or into the file ``out``, replaced as a whole."""
    if out == "-":
        print(text)
        return
    path = Path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def main(argv=None, *, root: Path | str | None = None, prog: str = "sarf-bench") -> int:
    """Run every benchmark and write the table; ``root`` is where ``benchmarks/README.md`` goes by default and
    the commit is read (the current directory unless given)."""
    root = Path.cwd() if root is None else Path(root)
    parser = argparse.ArgumentParser(prog=prog, description=description(__doc__))
    parser.add_argument(
        "--out",
        default=str(root / "benchmarks" / "README.md"),
        help="file to write, or - for stdout (default: benchmarks/README.md)",
    )
    parser.add_argument("--quick", action="store_true", help="tiny sizes (CI): checks that everything runs")
    args = parser.parse_args(argv)
    out = Path(args.out)
    if args.out != "-" and (out.is_dir() or next((p for p in out.parents if p.exists()), out).is_file()):
        # refused now, not after the minutes of the runs
        parser.error(
            f"--out {args.out!r}: a file to write (or - for stdout), not {'a directory' if out.is_dir() else 'below a file'}"
        )
    commit, dirty = git_commit(root)  # before the runs: the code measured, not what HEAD is by their end
    results, logs = run_benchmarks(args.quick, root)
    write(table(results, logs, prog + (" --quick" if args.quick else ""), commit, dirty), args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
