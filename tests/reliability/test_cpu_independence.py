"""Every agent's numbers are the same on every x86-64 CPU: numpy's AVX-512 dispatch on or off, and OpenBLAS's
Haswell or SkylakeX kernels, give the same trajectory arrays bit for bit (each setting in its own process,
since both are read when numpy loads). Where the CPU has no AVX-512, only what it can run is compared."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parents[2]
#: every agent that learns or observes, and the classical laws beside them (their nominal torque's products)
AGENTS = [
    "rbf-fuzzy-vsc",
    "rbf-fuzzy-vsc-kd",
    "rbf-fuzzy-vsc-measured",
    "rbf-fuzzy-vsc-ls",
    "rbf-fuzzy-vsc-ls-kd",
    "fuzzy-vsc-nominal-kd",
    "smc-dob",
    "smc-integral",
    "smc-sat",
    "computed-torque",
]
#: one trained seed of each algorithm and a residual
MODELS = ["ppo-tracking-64envs", "sac-tracking-estimate-5ms", "td3-tracking", "ppo-residual-smc-dob"]
EPISODES = [("paper-disturbed", "reference"), ("heavy-payload", "rest")]

RUN = r"""
import sys
from pathlib import Path
import numpy as np
from sarf_gym import agents
from sarf_gym.evaluation.benchmark import Episode, build_agent
from sarf_gym.evaluation.rollout import make_eval_env, rollout
from sarf_gym.rl.sb3_agent import find_saved_agents

out, names, models, episodes = Path(sys.argv[1]), sys.argv[2].split(","), sys.argv[3].split(","), sys.argv[4].split(",")
saved = find_saved_agents(Path(sys.argv[5]))
arrays = {}
for scenario, start in (e.split(":") for e in episodes):
    jobs = [Episode(n, None, scenario, start, 0) for n in names]
    jobs += [Episode(m, str(saved[m][0]), scenario, start, 0) for m in models]
    for job in jobs:
        env = make_eval_env(scenario, 0, start)
        agent, _ = build_agent(job, env)
        traj = rollout(env, agent, 0)
        for field in ("q", "qd", "torque", "action", "reward"):
            arrays[f"{job.agent}/{scenario}/{start}/{field}"] = getattr(traj, field)
np.savez(out, **arrays)
"""


def _cpu_has_avx512() -> bool:
    from numpy._core._multiarray_umath import __cpu_features__

    return bool(__cpu_features__.get("AVX512F")) and bool(__cpu_features__.get("AVX512_SKX", True))


def _run(tmp_path: Path, name: str, **env_changes) -> dict:
    env = {key: value for key, value in os.environ.items() if key not in env_changes}
    env.update({key: value for key, value in env_changes.items() if value is not None})
    out = tmp_path / f"{name}.npz"
    episodes = ",".join(f"{s}:{t}" for s, t in EPISODES)
    subprocess.run(
        [sys.executable, "-c", RUN, str(out), ",".join(AGENTS), ",".join(MODELS), episodes, str(ROOT / "agents" / "models")],
        env=env,
        check=True,
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    with np.load(out) as data:
        return {key: data[key] for key in data.files}


def _assert_same(reference: dict, other: dict, what: str):
    assert reference.keys() == other.keys()
    differ = sorted({key.split("/")[0] for key in reference if not np.array_equal(reference[key], other[key])})
    assert differ == [], f"{what}: these agents' trajectories differ: {differ}"


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """Every episode with numpy's dispatch as the CPU allows and OpenBLAS's Haswell kernels."""
    return _run(tmp_path_factory.mktemp("cpu"), "haswell", OPENBLAS_CORETYPE="Haswell")


def test_numpy_avx512_dispatch_changes_no_number(reference, tmp_path):
    if not _cpu_has_avx512():
        pytest.skip("this CPU has no AVX-512: numpy dispatches nothing to it")
    off = _run(tmp_path, "no-avx512", OPENBLAS_CORETYPE="Haswell", NPY_DISABLE_CPU_FEATURES="X86_V4 AVX512_ICL AVX512_SPR")
    _assert_same(reference, off, "NPY_DISABLE_CPU_FEATURES")


def test_openblas_kernels_change_no_number(reference, tmp_path):
    if not _cpu_has_avx512():
        pytest.skip("this CPU cannot run OpenBLAS's SkylakeX kernels")
    skylake = _run(tmp_path, "skylakex", OPENBLAS_CORETYPE="SkylakeX")
    _assert_same(reference, skylake, "OPENBLAS_CORETYPE")
