"""The batched env is the same physics as N single envs, with Gymnasium's vector conventions."""

import gymnasium as gym
import numpy as np
import pytest

import sarf_gym  # noqa: F401
from sarf_gym.envs.scara_rrp_vector import ScaraRRPVectorEnv


def batched(n, **kw):
    return gym.make_vec("ScaraRRP-v0", num_envs=n, vectorization_mode="vector_entry_point", **kw)


def singles(n, **kw):
    return gym.vector.SyncVectorEnv([lambda: gym.make("ScaraRRP-v0", **kw) for _ in range(n)])


@pytest.mark.parametrize("kw", [
    {"scenario": "paper-disturbed", "start": "reference"},
    {"scenario": "noisy", "start": "random", "start_noise": 0.05},
    {"scenario": "multi-sine", "start": "rest", "substeps": 2, "disturbance_sign": -1},
    {"scenario": "payload", "dt": 0.03, "start": "reference"},  # diverges: termination and autoreset
])
def test_batched_env_is_bit_equal_to_single_envs(kw):
    n = 6
    kw = {**kw, "horizon": kw.get("horizon", 0.25 if "dt" not in kw else 3.0)}
    venv, sync = batched(n, **kw), singles(n, **kw)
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


def test_spaces_and_info_masks():
    venv = batched(4)
    assert venv.single_observation_space == gym.make("ScaraRRP-v0").observation_space
    assert venv.action_space.shape == (4, 3) and venv.observation_space.dtype == np.float32
    _, info = venv.reset(seed=0)
    assert info["q"].shape == (4, 3) and info["_q"].all() and info["t"].shape == (4,)


def test_same_step_autoreset_reports_the_final_observation():
    venv = ScaraRRPVectorEnv(3, horizon=0.01, autoreset_mode="same_step", start="reference")
    venv.reset(seed=0)
    for k in range(10):
        obs, _, term, trunc, info = venv.step(np.zeros((3, 3), np.float32))
    assert trunc.all() and "final_obs" in info and info["_final_obs"].all()
    np.testing.assert_allclose(obs[:, 0], 1.0)  # already reset onto the reference at t = 0
    assert not np.allclose(info["final_obs"][:, 6], 1.0)


def test_bad_actions_name_the_env():
    venv = batched(5)
    venv.reset(seed=0)
    a = np.zeros((5, 3), np.float32)
    a[3, 1] = np.nan
    with pytest.raises(ValueError, match="action of env 3 must be finite"):
        venv.step(a)
    with pytest.raises(ValueError, match=r"actions must have shape \(5, 3\)"):
        venv.step(np.zeros((4, 3), np.float32))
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
