"""The batched env is the same physics as N single envs, with Gymnasium's vector conventions."""

import hashlib
import os
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

import sarf_gym  # noqa: F401
from sarf_gym.envs.scara_rrp_vector import ScaraRRPVectorEnv, observe, observe_compiled
from sarf_gym.physics.integrator import advance_arms, advance_arms_compiled, constants_rows
from sarf_gym.tasks.cost import inertia_constants
from sarf_gym.tasks.scenarios import make_config

BACKENDS = ["numba", "numpy"]


def batched(n, **kw):
    return gym.make_vec("ScaraRRP-v0", num_envs=n, vectorization_mode="vector_entry_point", **kw)


def singles(n, autoreset_mode="next_step", **kw):
    mode = gym.vector.AutoresetMode.SAME_STEP if autoreset_mode == "same_step" else gym.vector.AutoresetMode.NEXT_STEP
    return gym.vector.SyncVectorEnv([lambda: gym.make("ScaraRRP-v0", **kw) for _ in range(n)], autoreset_mode=mode)


#: The paper arm's nominal constants and torque limits, as the envs pass them to the reward's kernel.
INERTIA = inertia_constants(make_config().nominal_plant(), (100.0, 100.0, 100.0))
INFO_KEYS = ("t", "q", "qd", "q_des", "qd_des", "qdd_des", "tracking_error", "torque", "saturated", "diverged")
REWARD_TERMS = ("position", "velocity", "torque", "increment")
#: The learning formulation's options, all at once: random references, masses and mixed starts (the
#: "randomised" scenario), the log reward with an increment penalty, features with the previous action.
FORMULATION = {
    "scenario": "randomised",
    "reward": "log",
    "reward_sigma": 0.01,
    "reward_scale": 0.2,
    "reward_weights": {"increment": 0.3, "variation": 0.1, "acceleration_variation": 0.2, "velocity": 0.0},
    "tracking_features": True,
    "observe_previous_action": True,
}


def assert_info_equal(batched_info, sync_info, rows=None):
    """The batched env's info equals SyncVectorEnv's on every key and mask (on ``rows`` only, if given),
    the reward terms included."""
    sel = slice(None) if rows is None else rows
    np.testing.assert_array_equal(batched_info["_reward_terms"][sel], sync_info["_reward_terms"][sel])
    assert_info_keys_equal(batched_info["reward_terms"], sync_info["reward_terms"], REWARD_TERMS, sel, rows)
    assert_info_keys_equal(batched_info, sync_info, INFO_KEYS, sel, rows)


def assert_info_keys_equal(batched_info, sync_info, keys, sel, rows):
    for key in keys:
        np.testing.assert_array_equal(batched_info["_" + key][sel], sync_info["_" + key][sel], err_msg="_" + key)
        valid = np.flatnonzero(sync_info["_" + key])
        if rows is not None:
            valid = np.intersect1d(valid, rows)
        np.testing.assert_array_equal(
            np.asarray(batched_info[key])[valid],
            np.stack([np.asarray(v) for v in sync_info[key][valid]]) if sync_info[key].dtype == object else sync_info[key][valid],
            err_msg=key,
        )


def assert_steps_equal(r1, r2):
    for x, y in zip(r1[:4], r2[:4]):
        np.testing.assert_array_equal(x, y)  # bit-equal: the same transcription of the arithmetic
    assert_info_equal(r1[4], r2[4])
    if "final_obs" in r2[4]:  # same-step autoreset: the final observation and info of the envs that ended
        done = np.flatnonzero(r2[4]["_final_obs"])
        np.testing.assert_array_equal(r1[4]["_final_obs"], r2[4]["_final_obs"])
        np.testing.assert_array_equal(r1[4]["final_obs"][done], np.stack(r2[4]["final_obs"][done]))
        assert_info_equal(r1[4]["final_info"], r2[4]["final_info"], rows=done)
    else:
        assert "final_obs" not in r1[4]


def lockstep(venv, sync, actions, until=None, seed=0):
    """Reset both with ``seed``, step both with each action, require every step equal and its observation
    finite; stop once ``until(result)`` holds. Returns SyncVectorEnv's last step."""
    venv.reset(seed=seed)
    sync.reset(seed=seed)
    for a in actions:
        r1, r2 = venv.step(a), sync.step(a)
        assert_steps_equal(r1, r2)
        assert np.isfinite(r1[0]).all()
        if until is not None and until(r2):
            break
    return r2


def assert_same_dicts(a, b):
    assert set(a) == set(b)
    for key in a:
        if isinstance(a[key], dict):
            assert_same_dicts(a[key], b[key])
        else:
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)


# the unit tier runs every case on the default backend and autoreset mode; the full matrix is integration
@pytest.mark.parametrize("autoreset_mode", ["next_step", pytest.param("same_step", marks=pytest.mark.integration)])
@pytest.mark.parametrize("backend", ["numba", pytest.param("numpy", marks=pytest.mark.integration)])
@pytest.mark.parametrize(
    "kw",
    [
        {"scenario": "paper-disturbed", "start": "reference"},
        {"scenario": "noisy", "start": "random", "start_noise": 0.05},
        {"scenario": "multi-sine", "start": "rest", "substeps": 2, "disturbance_sign": -1},
        {"scenario": "payload", "dt": 0.03, "start": "reference"},  # diverges: termination and autoreset
        {
            "scenario": "payload",
            "dt": 0.03,
            "start": "reference",
            "reward": "log",
            "reward_scale": 0.3,
            "reward_weights": {"increment": 1.0},
        },  # the divergence penalty on scaled reward terms
        FORMULATION,
        {
            **FORMULATION,
            "scenario": "noisy",
            "start": "random",
            "mass_randomisation": (0.2, 0.3),
            "reward": "quadratic",
            "observe_previous_action": False,
            "feature_scales": (0.002, 0.05),
            "observe_error_integral": True,
            "reward_tolerance": 0.3,
        },
        {"scenario": "paper-disturbed", "start": "reference", "reward": "log", "reward_tolerance": 0.05},
        {"scenario": "chirp", "start": "mixed", "reference_start_share": 0.7, "dt": 0.01, "substeps": 10},
        {**FORMULATION, "dt": 0.01, "substeps": 10, "observe_error_integral": True, "error_integral_time": 0.03},
        {**FORMULATION, "scenario": "randomised", "start": "mixed", "invariant_positions": True},
        {**FORMULATION, "scenario": "randomised", "start": "mixed", "scheduled_errors": True, "invariant_positions": True},
        {
            **FORMULATION,
            "scenario": "noisy",
            "dt": 0.01,
            "substeps": 10,
            "observe_velocity_change": True,
            "observe_error_integral": True,
        },
        {
            **FORMULATION,
            "start": "mixed",
            "dt": 0.01,
            "substeps": 10,
            "observe_velocity_change": True,
            "observe_disturbance_estimate": True,
        },
    ],
)
def test_batched_env_is_bit_equal_to_single_envs(kw, backend, autoreset_mode):
    n = 6
    kw = {**kw, "horizon": kw.get("horizon", 0.25 if "dt" not in kw else 3.0)}
    venv = batched(n, backend=backend, autoreset_mode=autoreset_mode, **kw)
    sync = singles(n, autoreset_mode=autoreset_mode, **kw)
    assert venv.unwrapped.backend == backend
    o1, _ = venv.reset(seed=21)
    o2, _ = sync.reset(seed=21)
    np.testing.assert_array_equal(o1, o2)
    rng = np.random.default_rng(0)
    ends = 0
    for _ in range(600):
        a = rng.uniform(-1.3, 1.3, (n, 3)).astype(np.float32)
        assert_steps_equal(venv.step(a), sync.step(a))
        ends += int(np.sum(sync._terminations | sync._truncations))
    assert ends > 0  # autoreset exercised


@pytest.mark.parametrize(
    "formulation",
    [
        {},
        {
            **FORMULATION,
            "scenario": "noisy",
            "reference": "random-sines",
            "observe_error_integral": True,
            "observe_velocity_change": True,
        },
        # no noise: the velocity change alone is what the state does not give
        {**FORMULATION, "observe_velocity_change": True},
        {**FORMULATION, "observe_velocity_change": True, "observe_disturbance_estimate": True},
    ],
)
@pytest.mark.parametrize("backend", BACKENDS)
def test_reset_mask_resets_only_those_envs_as_sync_vector_env(backend, formulation):
    n = 5
    kw = {"scenario": "noisy", "start": "random", "start_noise": 0.05, "horizon": 0.2, **formulation}
    venv, sync = batched(n, backend=backend, **kw), singles(n, **kw)
    o1, i1 = venv.reset(seed=4)
    o2, i2 = sync.reset(seed=4)
    np.testing.assert_array_equal(o1, o2)
    assert_info_equal(i1, i2)
    rng = np.random.default_rng(1)
    for k in range(120):
        if k % 25 == 10:
            mask = rng.random(n) < 0.5
            mask[k % n] = True
            options = {"reset_mask": mask, "start_noise": 0.1}
            seed = None if k % 50 == 10 else k
            o1, i1 = venv.reset(seed=seed, options=dict(options))
            o2, i2 = sync.reset(seed=seed, options=dict(options))
            np.testing.assert_array_equal(o1, o2)  # the other envs keep their noisy observation
            assert_info_equal(i1, i2)
        a = rng.uniform(-1, 1, (n, 3)).astype(np.float32)
        assert_steps_equal(venv.step(a), sync.step(a))


@pytest.mark.parametrize("backend", BACKENDS)
def test_reset_mask_right_after_a_full_reset_keeps_the_noisy_observations(backend):
    n = 4
    kw = {"scenario": "noisy", "start": "random", "horizon": 0.2}
    venv, sync = batched(n, backend=backend, **kw), singles(n, **kw)
    mask = np.array([True, False, True, False])
    for steps in (0, 3):  # a partial reset straight after the first reset, and after a later full reset
        np.testing.assert_array_equal(venv.reset(seed=8)[0], sync.reset(seed=8)[0])
        for _ in range(steps):
            a = np.full((n, 3), 0.2, dtype=np.float32)
            assert_steps_equal(venv.step(a), sync.step(a))
        if steps:
            np.testing.assert_array_equal(venv.reset(seed=9)[0], sync.reset(seed=9)[0])
        o1, i1 = venv.reset(options={"reset_mask": mask})
        o2, i2 = sync.reset(options={"reset_mask": mask})
        np.testing.assert_array_equal(o1, o2)
        assert_info_equal(i1, i2)


@pytest.mark.parametrize("backend", BACKENDS)
def test_actions_of_envs_that_autoreset_are_ignored(backend):
    venv, sync = batched(2, backend=backend, horizon=0.002), singles(2, horizon=0.002)
    lockstep(venv, sync, [np.zeros((2, 3), np.float32)] * 2)
    assert sync._autoreset_envs.all()
    a = np.zeros((2, 3), np.float32)
    a[1] = np.nan  # env 1 only resets on this step: its action is ignored, as by SyncVectorEnv
    assert_steps_equal(venv.step(a), sync.step(a))


def test_max_episode_steps_truncates_as_time_limit_even_on_a_terminating_step():
    probe = gym.make("ScaraRRP-v0", start="rest").unwrapped
    probe.reset(seed=0)
    speeds = [np.abs(probe.step(np.ones(3, np.float32))[4]["qd"]).max() for _ in range(3)]
    kw = {"start": "rest", "velocity_limit": float(0.5 * (speeds[1] + speeds[2])), "max_episode_steps": 3}
    venv, sync = batched(2, **kw), singles(2, **kw)  # the arm leaves the box on the limit step
    r = lockstep(venv, sync, [np.ones((2, 3), np.float32)] * 3)
    assert r[2].all() and r[3].all()


def test_divergence_penalty_counts_the_envs_horizon_as_the_single_env():
    """Through gym.make/make_vec the horizon alone ends the episode (no registry TimeLimit); the penalty
    for diverging counts the steps left in it, in both."""
    kw = {"horizon": 10.0, "velocity_limit": 0.5, "start": "rest"}
    venv, sync = batched(2, **kw), singles(2, **kw)
    assert venv.unwrapped.max_episode_steps == 10000 and venv.unwrapped._penalty_steps == 10000
    r = lockstep(venv, sync, [np.ones((2, 3), np.float32)] * 100, until=lambda r: r[2].any())
    assert r[2].any() and r[1][0] < -1000


@pytest.mark.parametrize(
    "formulation", [{}, {**FORMULATION, "scenario": "payload", "reference": "random-sines", "mass_randomisation": (0.1, 0.1)}]
)
@pytest.mark.parametrize("autoreset_mode", ["next_step", "same_step"])
@pytest.mark.integration
def test_backends_are_bit_equal_with_envs_at_different_times(autoreset_mode, formulation):
    """Envs reset at different steps (each its own reference time) and diverging arms, in both backends."""
    n = 64
    kw = {
        "scenario": "payload",
        "start": "random",
        "horizon": 0.4,
        "velocity_limit": 6.0,
        "autoreset_mode": autoreset_mode,
        **formulation,
    }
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
        assert_same_dicts(r1[4], r2[4])
        ends += int(np.sum(r1[2]))
    assert ends > 0 and len(set(fast.unwrapped._k.tolist())) > 1  # divergence and distinct times exercised


def test_compiled_kernels_equal_their_numpy_references():
    cfg = make_config("paper-disturbed")
    lim = np.asarray(cfg.torque_limit, dtype=float)
    rng = np.random.default_rng(1)
    n = 500
    shared = constants_rows([cfg.true_plant()])
    per_arm = constants_rows([cfg.true_plant().replace(m2=m2, m3=m3) for m2, m3 in rng.uniform(0.3, 1.2, (n, 2))])
    q = rng.uniform(-3, 3, (n, 3))
    qd = rng.uniform(-4, 4, (n, 3))
    qd[::7, 1] = 0.0  # sign(0) = 0 in the Coulomb term
    qd[3] = 1e308  # overflows to inf: the previous state is kept
    a = rng.uniform(-1.5, 1.5, (n, 3))
    a[::5] *= 1000  # saturation
    k = rng.integers(0, 4, n)
    for substeps, p in ((1, shared), (3, shared), (2, per_arm)):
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
        assert (
            advance(
                shared,
                cfg.dt,
                1,
                cfg.dt,
                k,
                bad,
                lim,
                2.5,
                3.0,
                q1,
                qd.copy(),
                np.empty((n, 3)),
                np.empty((n, 3)),
                np.empty(n, bool),
                np.empty(n, bool),
            )
            == 42
        )
        np.testing.assert_array_equal(q1, q)  # nothing touched
    previous = rng.uniform(-1, 1, (n, 3))
    for ref, sigma, tolerance, scale in (
        (rng.normal(size=(1, 9)), 0.0, 0.0, 1.0),
        (rng.normal(size=(n, 9)), 0.0, 0.0, 0.3),
        (rng.normal(size=(n, 9)), 0.01, 0.0, 0.2),
        (rng.normal(size=(n, 9)), 0.01, 0.5, 0.2),
        (rng.normal(size=(n, 9)), 0.0, 0.7, 1.0),
    ):
        inside = rng.random(n) < 0.8
        outs = {}
        for name, fill in (("numpy", observe), ("numba", observe_compiled())):
            arrays = [np.empty((n, 21)), np.empty((n, 15), np.float32), np.empty(n), np.empty((n, 4))]
            fill(
                q,
                np.clip(qd, -4, 4),
                ref,
                a,
                np.clip(a, -1, 1),
                previous,
                inside,
                k,
                np.array([1.0, 0.01, 0.001, 0.5, 0.2, 0.3]),
                np.array(INERTIA),
                sigma,
                tolerance,
                scale,
                3,
                *arrays,
            )
            outs[name] = arrays
        for x, y in zip(outs["numpy"], outs["numba"]):
            np.testing.assert_array_equal(x, y)
        np.testing.assert_allclose(outs["numpy"][3].sum(axis=1), outs["numpy"][2], rtol=1e-12)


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


@pytest.mark.integration
def test_same_seed_same_batched_rollout_in_this_process_and_another():
    digest = batched_digest(11)
    assert digest == batched_digest(11) == batched_digest(11, backend="numpy")
    assert digest != batched_digest(12)
    here = os.path.dirname(os.path.abspath(__file__))  # this file's folder, wherever pytest runs from
    code = f"import sys; sys.path.insert(0, {here!r}); from test_vector_env import batched_digest; print(batched_digest(11))"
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
    with pytest.raises(TypeError, match="unexpected keyword argument"):
        batched(2, dtt=1)
    with pytest.raises(RuntimeError, match="reset"):
        ScaraRRPVectorEnv(2).step(np.zeros((2, 3), np.float32))


def test_bad_reset_options_are_named_and_change_nothing():
    venv = ScaraRRPVectorEnv(3, start="random")
    obs, _ = venv.reset(seed=0)
    q, qd, k = venv._q.copy(), venv._qd.copy(), venv._k.copy()
    state = [rng.bit_generator.state for rng in venv._rngs]
    bad = [
        ({"options": {"start_noise": -1}}, "start_noise must be a finite number >= 0, got -1"),
        ({"options": {"start_noise": float("nan")}}, "start_noise must be a finite number >= 0"),
        ({"options": {"start": "left"}}, "start must be one of"),
        ({"options": {"q0": [1, 2]}}, r"q0 must be finite numbers of shape \(3,\) or \(3, 3\), got \[1, 2\]"),
        ({"options": {"qd0": [np.nan, 0, 0]}}, "qd0 must be finite numbers"),
        ({"options": {"q0": [1000.0, 0, 0]}}, r"initial state of env 0 q0=\[1000.0, 0.0, 0.0\].* lies outside"),
        ({"options": {"reset_mask": [True, False, True]}}, "reset_mask must be a numpy bool array of shape"),
        ({"options": {"reset_mask": np.zeros(3, bool)}}, "with at least one True"),
        ({"options": {"dtt": 1}}, r"unknown reset option\(s\) \['dtt'\]"),
        ({"seed": 1.5}, "reset seed must be None, an int >= 0 or a sequence of 3 ints >= 0 or None, got 1.5"),
        ({"seed": [1, 2]}, "reset seed must be None, an int >= 0 or a sequence of 3"),
        ({"seed": -1}, "reset seed must be None or an integer >= 0, got -1"),
        ({"seed": [0, -1, 2]}, r"reset seed must be None, an int >= 0 .*got \[0, -1, 2\]"),
        ({"options": "random"}, "reset options must be None or a dict with keys among .*got 'random'"),
        ({"options": {"q0": ["1", "2", "3"]}}, "q0 must be finite numbers of shape"),
    ]
    for kwargs, message in bad:
        with pytest.raises(ValueError, match=message):
            venv.reset(**kwargs)
    np.testing.assert_array_equal(venv._q, q)
    np.testing.assert_array_equal(venv._qd, qd)
    np.testing.assert_array_equal(venv._k, k)
    assert [rng.bit_generator.state for rng in venv._rngs] == state
    for value in (0, -1, 2.5, "x", True):
        with pytest.raises(ValueError, match=f"max_episode_steps must be None or an integer >= 1, got {value!r}"):
            ScaraRRPVectorEnv(2, max_episode_steps=value)


def test_sb3_trains_ppo_on_the_batched_env():
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_checker import check_env  # noqa: F401
    from stable_baselines3.common.vec_env import VecEnv

    from sarf_gym.rl.vec_env import make_sb3_vec_env

    torch.set_num_threads(1)
    venv = make_sb3_vec_env(4, start="random", horizon=0.05)
    assert isinstance(venv, VecEnv)
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(512)
    obs = venv.reset()
    actions, _ = model.predict(obs, deterministic=True)
    obs, rewards, dones, infos = venv.step(actions)
    assert obs.shape == (4, 15) and rewards.shape == (4,) and len(infos) == 4


@pytest.mark.parametrize(
    "kw",
    [
        {"scenario": "noisy", "start": "random", "horizon": 0.1},  # time-limit ends
        {"scenario": "payload", "dt": 0.03, "start": "reference", "horizon": 3.0},  # divergence ends
    ],
)
def test_sb3_vec_env_steps_as_a_dummy_vec_env_of_single_envs(kw):
    """Same observations, float32 rewards, dones, terminal observations and TimeLimit.truncated flags."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    from sarf_gym.rl.vec_env import make_sb3_vec_env

    n = 3
    ours = make_sb3_vec_env(n, **kw)
    dummy = DummyVecEnv([lambda: gym.make("ScaraRRP-v0", **kw) for _ in range(n)])
    ours.seed(5)
    dummy.seed(5)
    np.testing.assert_array_equal(ours.reset(), dummy.reset())
    rng = np.random.default_rng(2)
    ends = {True: 0, False: 0}
    for _ in range(250):
        a = rng.uniform(-1.2, 1.2, (n, 3)).astype(np.float32)
        o1, r1, d1, i1 = ours.step(a)
        o2, r2, d2, i2 = dummy.step(a)
        np.testing.assert_array_equal(o1, o2)
        assert r1.dtype == r2.dtype == np.float32
        np.testing.assert_array_equal(r1, r2)
        np.testing.assert_array_equal(d1, d2)
        for i in np.flatnonzero(d2):
            np.testing.assert_array_equal(i1[i]["terminal_observation"], i2[i]["terminal_observation"])
            assert i1[i]["TimeLimit.truncated"] == i2[i]["TimeLimit.truncated"]
            ends[i2[i]["TimeLimit.truncated"]] += 1
    assert ends[True] > 0 if kw["scenario"] == "noisy" else ends[False] > 0


def test_sb3_vec_env_names_a_wrong_action_shape():
    from sarf_gym.rl.vec_env import make_sb3_vec_env

    venv = make_sb3_vec_env(2)
    venv.reset()
    with pytest.raises(ValueError, match=r"actions must have shape \(2, 3\), got \(6,\)"):
        venv.step(np.zeros(6, np.float32))


@pytest.mark.parametrize("backend", BACKENDS)
def test_an_overflowing_step_terminates_both_envs_alike(backend):
    """A 0.5 s period overflows inside RK4 (math.sin of inf raises in Python floats); both envs end the
    episode with the last finite state clipped to the box, never NaN."""
    kw = {"scenario": "payload", "dt": 0.5, "substeps": 10, "horizon": 100.0, "start": "reference"}
    venv, sync = batched(2, backend=backend, **kw), singles(2, **kw)
    r = lockstep(venv, sync, [np.ones((2, 3), np.float32)] * 200, until=lambda r: r[2].all())
    assert r[2].all() and r[4]["diverged"].all() and np.isfinite(r[0]).all()


@pytest.mark.parametrize("backend", BACKENDS)
def test_limits_up_to_float32_max_end_as_diverged_with_finite_observations(backend):
    from sarf_gym.tasks.scenarios import FLOAT32_MAX

    kw = {
        "dt": 0.05,
        "horizon": 100.0,
        "position_limit": FLOAT32_MAX,
        "velocity_limit": FLOAT32_MAX,
        "reward_weights": {"position": 0.0, "velocity": 0.0, "torque": 1.0},
        "start": "reference",
    }
    venv = batched(3, backend=backend, autoreset_mode="same_step", **kw)
    venv.reset(seed=0)
    for _ in range(2000):
        obs, reward, terminated, _, info = venv.step(np.ones((3, 3), np.float32))
        assert np.all(np.isfinite(obs)) and np.all(np.isfinite(reward))
        assert all(venv.single_observation_space.contains(row) for row in obs)
        if terminated.any():
            break
    assert terminated.all() and info["final_info"]["diverged"].all()
    assert np.all(np.isfinite(info["final_obs"]))


def test_the_randomised_scenario_draws_a_reference_and_an_arm_per_env_and_episode():
    venv = ScaraRRPVectorEnv(8, scenario="randomised", horizon=0.05, autoreset_mode="same_step")
    venv.reset(seed=5)
    first = [(r, p.m2, p.m3) for r, p in zip(venv.references, venv.plants)]
    assert len({r for r, _, _ in first}) >= 5 and len({m2 for _, m2, _ in first}) == 8
    assert all(abs(m2 - 0.801) <= 0.1 and abs(m3 - 0.5) <= 0.1 for _, m2, m3 in first)
    np.testing.assert_array_equal(venv._constants[:, 3], [m3 for _, _, m3 in first])  # per-arm physics
    for _ in range(50):  # the 50 ms episodes end: every env draws anew
        venv.step(np.zeros((8, 3), np.float32))
    assert all(r != r0 for r, (r0, _, _) in zip(venv.references, first))
    venv.reset(seed=5)
    assert [(r, p.m2, p.m3) for r, p in zip(venv.references, venv.plants)] == first  # seeded
