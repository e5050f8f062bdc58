"""The batched env is the same physics as N single envs, with Gymnasium's vector conventions."""

import hashlib
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

import sarf_gym  # noqa: F401
from sarf_gym.envs.scara_rrp_vector import ScaraRRPVectorEnv, observe, observe_compiled
from sarf_gym.integrator import advance_arms, advance_arms_compiled, plant_constants
from sarf_gym.scenarios import make_config

BACKENDS = ["numba", "numpy"]


def batched(n, **kw):
    return gym.make_vec("ScaraRRP-v0", num_envs=n, vectorization_mode="vector_entry_point", **kw)


def singles(n, **kw):
    return gym.vector.SyncVectorEnv([lambda: gym.make("ScaraRRP-v0", **kw) for _ in range(n)])


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("kw", [
    {"scenario": "paper-disturbed", "start": "reference"},
    {"scenario": "noisy", "start": "random", "start_noise": 0.05},
    {"scenario": "multi-sine", "start": "rest", "substeps": 2, "disturbance_sign": -1},
    {"scenario": "payload", "dt": 0.03, "start": "reference"},  # diverges: termination and autoreset
])
def test_batched_env_is_bit_equal_to_single_envs(kw, backend):
    n = 6
    kw = {**kw, "horizon": kw.get("horizon", 0.25 if "dt" not in kw else 3.0)}
    venv, sync = batched(n, backend=backend, **kw), singles(n, **kw)
    assert venv.unwrapped.backend == backend
    o1, _ = venv.reset(seed=21)
    o2, _ = sync.reset(seed=21)
    np.testing.assert_array_equal(o1, o2)
    rng = np.random.default_rng(0)
    ends = 0
    for _ in range(600):
        a = rng.uniform(-1.3, 1.3, (n, 3)).astype(np.float32)
        r1, r2 = venv.step(a), sync.step(a)
        for x, y in zip(r1[:4], r2[:4]):
            np.testing.assert_array_equal(x, y)  # bit-equal: the same transcription of the arithmetic
        for key in ("q", "qd", "torque", "tracking_error", "q_des"):
            np.testing.assert_array_equal(r1[4][key], r2[4][key])
        ends += int(np.sum(r1[2] | r1[3]))
    assert ends > 0  # autoreset exercised


@pytest.mark.parametrize("autoreset_mode", ["next_step", "same_step"])
def test_backends_are_bit_equal_with_envs_at_different_times(autoreset_mode):
    """Envs reset at different steps (each its own reference time) and diverging arms, in both backends."""
    n = 64
    kw = {"scenario": "payload", "start": "random", "horizon": 0.4, "velocity_limit": 6.0,
          "autoreset_mode": autoreset_mode}
    fast, ref = batched(n, backend="numba", **kw), batched(n, backend="numpy", **kw)
    for venv in (fast, ref):
        venv.reset(seed=3)
    rng = np.random.default_rng(5)
    push = rng.choice([-1.0, 1.0], (n, 3))  # held torques drive some arms out of the velocity box
    ends = 0
    for k in range(500):
        if k % 37 == 0:  # desynchronise the envs' clocks
            mask = rng.random(n) < 0.3
            for venv in (fast, ref):
                venv.reset(options={"reset_mask": mask})
        a = (push + rng.uniform(-0.5, 0.5, (n, 3))).astype(np.float32)
        r1, r2 = fast.step(a), ref.step(a)
        for x, y in zip(r1[:4], r2[:4]):
            np.testing.assert_array_equal(x, y)
        for key, value in r2[4].items():
            np.testing.assert_array_equal(r1[4][key], value, err_msg=key)
        ends += int(np.sum(r1[2]))
    assert ends > 0 and len(set(fast.unwrapped._k.tolist())) > 1  # divergence and distinct times exercised


def test_compiled_kernels_equal_their_numpy_references():
    cfg = make_config("paper-disturbed")
    p = plant_constants(cfg.true_plant())
    lim = np.asarray(cfg.torque_limit, dtype=float)
    rng = np.random.default_rng(1)
    n = 500
    q = rng.uniform(-3, 3, (n, 3))
    qd = rng.uniform(-4, 4, (n, 3))
    qd[::7, 1] = 0.0  # sign(0) = 0 in the Coulomb term
    qd[3] = 1e308  # overflows to inf: the previous state is kept
    a = rng.uniform(-1.5, 1.5, (n, 3))
    a[::5] *= 1000  # saturation
    k = rng.integers(0, 4, n)
    for substeps in (1, 3):
        outs = {}
        for name, advance in (("numpy", advance_arms), ("numba", advance_arms_compiled())):
            arrays = [q.copy(), qd.copy(), np.empty((n, 3)), np.empty((n, 3)), np.empty(n, bool), np.empty(n, bool)]
            assert advance(p, cfg.dt / substeps, substeps, cfg.dt, k, a, lim, 2.5, 3.0, *arrays) == -1
            outs[name] = arrays
        for x, y in zip(outs["numpy"], outs["numba"]):
            np.testing.assert_array_equal(x, y)
        inside = outs["numpy"][5]
        assert 0 < inside.sum() < n and not inside[3]
        np.testing.assert_array_equal(outs["numpy"][1][3], np.clip(qd[3], -3.0, 3.0))
    bad = a.copy()
    bad[42, 2] = np.inf
    for advance in (advance_arms, advance_arms_compiled()):
        q1 = q.copy()
        assert advance(p, cfg.dt, 1, cfg.dt, k, bad, lim, 2.5, 3.0, q1, qd.copy(), np.empty((n, 3)),
                       np.empty((n, 3)), np.empty(n, bool), np.empty(n, bool)) == 42
        np.testing.assert_array_equal(q1, q)  # nothing touched
    for ref in (rng.normal(size=(1, 9)), rng.normal(size=(n, 9))):
        inside = rng.random(n) < 0.8
        outs = {}
        for name, fill in (("numpy", observe), ("numba", observe_compiled())):
            arrays = [np.empty((n, 21)), np.empty((n, 15), np.float32), np.empty(n)]
            fill(q, np.clip(qd, -4, 4), ref, a, np.clip(a, -1, 1), inside, k, np.array([1.0, 0.01, 0.001]), 3, *arrays)
            outs[name] = arrays
        for x, y in zip(outs["numpy"], outs["numba"]):
            np.testing.assert_array_equal(x, y)


def test_backend_option():
    assert ScaraRRPVectorEnv(2).backend == "numba"  # "auto" picks the compiled path when numba is there
    with pytest.raises(ValueError, match=r"backend must be one of \['auto', 'numba', 'numpy'\], got 'cuda'"):
        batched(2, backend="cuda")


def batched_digest(seed: int, backend: str = "numba") -> str:
    venv = batched(8, backend=backend, scenario="noisy", start="random", start_noise=0.05)
    obs, _ = venv.reset(seed=seed)
    h = hashlib.sha256(obs.tobytes())
    for k in range(300):
        a = np.stack([np.sin(0.01 * k + np.arange(8)), np.cos(0.02 * k + np.arange(8)), np.full(8, 0.1)], 1)
        obs, reward, *_ = venv.step(a.astype(np.float32))
        h.update(obs.tobytes())
        h.update(reward.tobytes())
    return h.hexdigest()


def test_same_seed_same_batched_rollout_in_this_process_and_another():
    digest = batched_digest(11)
    assert digest == batched_digest(11) == batched_digest(11, backend="numpy")
    assert digest != batched_digest(12)
    code = ("import sys; sys.path.insert(0, 'tests'); from test_vector_env import batched_digest; "
            "print(batched_digest(11))")
    other = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert other.stdout.strip() == digest


def test_spaces_and_info_masks():
    venv = batched(4)
    assert venv.single_observation_space == gym.make("ScaraRRP-v0").observation_space
    assert venv.action_space.shape == (4, 3) and venv.observation_space.dtype == np.float32
    _, info = venv.reset(seed=0)
    assert info["q"].shape == (4, 3) and info["_q"].all() and info["t"].shape == (4,)


def test_same_step_autoreset_reports_the_final_observation():
    venv = ScaraRRPVectorEnv(3, horizon=0.01, autoreset_mode="same_step", start="reference")
    venv.reset(seed=0)
    for _ in range(10):
        obs, _, term, trunc, info = venv.step(np.zeros((3, 3), np.float32))
    assert trunc.all() and "final_obs" in info and info["_final_obs"].all()
    np.testing.assert_allclose(obs[:, 0], 1.0)  # already reset onto the reference at t = 0
    assert not np.allclose(info["final_obs"][:, 6], 1.0)


@pytest.mark.parametrize("backend", BACKENDS)
def test_bad_actions_name_the_env(backend):
    venv = batched(5, backend=backend)
    venv.reset(seed=0)
    a = np.zeros((5, 3), np.float32)
    a[3, 1] = np.nan
    with pytest.raises(ValueError, match="action of env 3 must be finite"):
        venv.step(a)
    with pytest.raises(ValueError, match=r"actions must have shape \(5, 3\)"):
        venv.step(np.zeros((4, 3), np.float32))
    with pytest.raises(ValueError, match="actions must be real numbers, got dtype complex128"):
        venv.step(np.zeros((5, 3), complex))
    with pytest.raises(ValueError, match="actions must be real numbers, got dtype object"):
        venv.step(np.full((5, 3), None))
    with pytest.raises(TypeError, match="unknown option"):
        batched(2, dtt=1)
    with pytest.raises(RuntimeError, match="reset"):
        ScaraRRPVectorEnv(2).step(np.zeros((2, 3), np.float32))


def test_sb3_trains_ppo_on_the_batched_env():
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_checker import check_env  # noqa: F401
    from stable_baselines3.common.vec_env import VecEnv

    from sarf_gym.envs.sb3 import make_sb3_vec_env

    torch.set_num_threads(1)
    venv = make_sb3_vec_env(4, start="random", horizon=0.05)
    assert isinstance(venv, VecEnv)
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(512)
    obs = venv.reset()
    actions, _ = model.predict(obs, deterministic=True)
    obs, rewards, dones, infos = venv.step(actions)
    assert obs.shape == (4, 15) and rewards.shape == (4,) and len(infos) == 4
