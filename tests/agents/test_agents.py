"""The agents on the paper-disturbed scenario, 5 s at 1 kHz: what the baseline must show."""

import struct

import gymnasium as gym
import numpy as np
import pytest

from sarf_gym import agents
from sarf_gym.agents.classical import DEFAULT_K_MAX
from sarf_gym.agents.integral_smc import REACH_TIME
from sarf_gym.agents.rbf_fuzzy_vsc import PAPER_NETWORK
from sarf_gym.evaluation import episode_metrics, make_eval_env, rollout
from sarf_gym.evaluation.table2 import per_second_mse
from sarf_gym.physics.backends import numba_available


def run(name, start, scenario="paper-disturbed", seed=0, **kwargs):
    env = make_eval_env(scenario, seed, start)
    return rollout(env, agents.make(name, env, **kwargs), seed)


@pytest.fixture(scope="module")
def vsc_reference():
    return run("rbf-fuzzy-vsc", "reference")


@pytest.fixture(scope="module")
def vsc_rest():
    return run("rbf-fuzzy-vsc", "rest")


def test_registry_names_and_errors():
    assert {
        "rbf-fuzzy-vsc",
        "rbf-fuzzy-vsc-kd",
        "rbf-fuzzy-vsc-ls",
        "rbf-fuzzy-vsc-ls-kd",
        "fuzzy-vsc-nominal",
        "fuzzy-vsc-nominal-kd",
        "smc-dob",
        "smc-integral",
        "smc-sign",
        "smc-sat",
        "computed-torque",
        "pd",
    } <= set(agents.names())
    env = make_eval_env("paper-disturbed", 0)
    with pytest.raises(ValueError, match=r"unknown agent 'lqr'; known agents: \[.*'pd'"):
        agents.make("lqr", env)
    with pytest.raises(ValueError, match="switching"):
        agents.make("smc-sign", env, switching="tanh")
    with pytest.raises(ValueError, match="lam"):
        agents.make("rbf-fuzzy-vsc", env, lam=-1)
    with pytest.raises(ValueError, match=r"unknown network hyperparameter\(s\) \['rate'\] for learner='paper'"):
        agents.make("rbf-fuzzy-vsc", env, network={"rate": 1})
    with pytest.raises(ValueError, match=r"unknown network hyperparameter\(s\) \['q0'\] for learner='joint-ls'"):
        agents.make("rbf-fuzzy-vsc-ls", env, network={"q0": 1e-4})  # no random walk in joint least squares
    with pytest.raises(ValueError, match=r"learner must be one of \['paper', 'joint-ls'\], got 'ekf'"):
        agents.make("rbf-fuzzy-vsc", env, learner="ekf")
    with pytest.raises(ValueError, match="training='measured' .* only learner='paper'.*got learner='joint-ls'"):
        agents.make("rbf-fuzzy-vsc-measured", env, learner="joint-ls")
    with pytest.raises(ValueError, match="kappa must be a finite number > 0, got -3"):
        agents.make("rbf-fuzzy-vsc-ls", env, network={"kappa": -3})
    for option, value in (("bumpless", "yes"), ("learn_gravity", 1)):
        with pytest.raises(ValueError, match=f"{option} must be True, False or None .*, got {value!r}"):
            agents.make("rbf-fuzzy-vsc", env, **{option: value})
    with pytest.raises(ValueError, match="blend steps must be a finite number > 0, got 0"):
        agents.make("rbf-fuzzy-vsc", env, blend_steps=0)
    with pytest.raises(ValueError, match="sample_memory must be an integer >= 1, got 0.5"):
        agents.make("rbf-fuzzy-vsc", env, sample_memory=0.5)
    with pytest.raises(ValueError, match="filter_time must be a finite number >= 0, got -0.002"):
        agents.make("smc-dob", env, filter_time=-0.002)
    with pytest.raises(ValueError, match="lam"):
        agents.make("smc-integral", env, lam=0)
    with pytest.raises(ValueError, match="training must be 'privileged' or 'measured'"):
        agents.make("rbf-fuzzy-vsc", env, training="oracle")
    with pytest.raises(ValueError, match="filter_time"):
        agents.make("rbf-fuzzy-vsc-measured", env, filter_time=-1)


@pytest.mark.integration
def test_rbf_fuzzy_vsc_tracks_smoothly_from_the_reference(vsc_reference):
    m = episode_metrics(vsc_reference)
    assert m["rms_error_after_1s"].max() <= 2e-3
    assert np.all(m["torque_tv_per_s"] <= 200)
    assert np.all(m["torque_reversals_per_s"] <= 50)
    assert not vsc_reference.diverged


def test_sign_smc_at_the_same_k_max_chatters():
    traj = run("smc-sign", "reference", k_max=DEFAULT_K_MAX)
    m = episode_metrics(traj)
    assert np.all(m["torque_tv_per_s"] > 5000)  # rbf-fuzzy-vsc: below 200
    assert np.all(m["torque_reversals_per_s"] > 300)  # rbf-fuzzy-vsc: below 50
    assert np.all(m["torque_hf_share"] > 0.1)


def test_from_rest_the_paper_law_reaches_slowly(vsc_rest):
    settling = episode_metrics(vsc_rest)["settling_time"]
    assert settling.max() > 2.0  # no linear term in s: K saturates at k_max far from the surface
    assert np.all(np.isfinite(settling))


def test_the_linear_term_option_reaches_within_one_second_without_chattering():
    traj = run("rbf-fuzzy-vsc-kd", "rest")
    m = episode_metrics(traj)
    after_1s = traj.t >= 1.0
    assert np.abs(traj.q - traj.q_des)[after_1s].max() < 1e-2
    assert np.all(m["torque_tv_per_s"] <= 200)
    assert np.all(m["torque_reversals_per_s"] <= 50)


def test_the_papers_learner_tracks_its_targets(vsc_reference):
    t = vsc_reference.step_times
    for net in ("M", "C", "F"):
        prior = per_second_mse(t, vsc_reference.telemetry["prior_mse"][net])
        posterior = per_second_mse(t, vsc_reference.telemetry["posterior_mse"][net])
        frozen = per_second_mse(t, vsc_reference.extras["frozen_mse"][net])
        assert np.all(np.isfinite(prior)) and np.all(np.isfinite(frozen))
        assert prior[-1] < prior[0]  # online, the a-priori error falls as the network adapts
        assert np.all(posterior <= prior)
        # even with its departures the GAP-EKF, frozen at the end, has not learned the trajectory: it tracked it
        assert frozen[1:].mean() > 10 * prior[1:].mean()
    sizes = vsc_reference.telemetry["n_neurons"]
    assert all(sizes[n][-1] >= 1 for n in ("M", "C", "F"))


def test_telemetry_exposes_s_k_and_network_outputs(vsc_reference):
    tel = vsc_reference.telemetry
    for key in ("s", "K", "M_hat", "C_hat", "F_hat", "n_neurons", "prior_mse"):
        assert key in tel
    assert tel["s"].shape == (5000, 3) and tel["K"].shape == (5000, 3) and tel["M_hat"].shape == (5000, 4)
    assert np.all(tel["K"] >= 0) and np.all(tel["K"] <= DEFAULT_K_MAX)
    # M_hat's first column is M11 in kg m^2 (the telemetry's entry order and scale): within 5 % of the true
    # M11 along the run. (Not a test of learning: the nominal M11 is as close here; see the Table 2 tests.)
    m_true = make_eval_env("paper-disturbed").unwrapped.plant.mass_matrix(vsc_reference.q[:-1])
    np.testing.assert_allclose(tel["M_hat"][1000:, 0], m_true[1000:, 0, 0], rtol=0.05)


@pytest.mark.parametrize("name", ["rbf-fuzzy-vsc", "smc-sat"])
def test_two_runs_with_one_seed_give_identical_torques(name):
    a = run(name, "reference", scenario="noisy", seed=3)
    b = run(name, "reference", scenario="noisy", seed=3)
    np.testing.assert_array_equal(a.torque, b.torque)


def test_nan_observation_is_a_clear_error():
    env = make_eval_env("paper-disturbed", 0)
    obs, info = env.reset(seed=0)
    for name in agents.names():
        agent = agents.make(name, env)
        agent.reset()
        bad = obs.copy()
        bad[4] = np.nan
        with pytest.raises(ValueError, match="observation entry 4 is nan"):
            agent.act(bad, info)
        with pytest.raises(ValueError, match=r"shape \(15,\)"):
            agent.act(obs[:10], info)


@pytest.mark.parametrize(
    "entries, message",
    [
        ({4: np.inf}, "observation entry 4 is inf"),
        ({2: -np.inf, 9: np.inf}, "observation entry 2 is -inf"),  # a NaN sum, the first bad entry named
        ({0: 1e308, 1: 1e308}, None),  # finite entries whose sum overflows: accepted
    ],
)
def test_split_observation_names_the_first_non_finite_entry(entries, message):
    from sarf_gym.agents.base import split_observation

    obs = np.zeros(15)
    for i, v in entries.items():
        obs[i] = v
    if message is None:
        assert split_observation(obs) == obs.tolist()
    else:
        with pytest.raises(ValueError, match=message):
            split_observation(obs)


def test_predict_follows_sb3_and_refuses_without_info():
    env = make_eval_env("paper-disturbed", 0)
    obs, info = env.reset(seed=0)
    for name in ("pd", "computed-torque", "smc-sign", "smc-sat", "fuzzy-vsc-nominal"):
        action, state = agents.make(name, env).predict(obs, deterministic=True)
        assert action.shape == (3,) and action.dtype == np.float32 and state is None
    with pytest.raises(TypeError, match="needs the env's info"):
        agents.make("rbf-fuzzy-vsc", env).predict(obs)
    with pytest.raises(ValueError, match="needs info"):
        agents.make("rbf-fuzzy-vsc", env).act(obs, {})


def test_arms_for_a_new_batch_size_are_copied_without_the_old_arms(monkeypatch):
    import copy

    from sarf_gym.agents import base

    env = make_eval_env("paper-disturbed", 0)
    obs, _ = env.reset(seed=0)
    agent = agents.make("smc-sat", env)
    agent.predict(np.stack([obs] * 4))
    copied = []
    real_deepcopy = copy.deepcopy

    def recording(value, memo=None):
        copied.append(getattr(value, "_batch_arms", None))
        return real_deepcopy(value, memo)

    monkeypatch.setattr(base.copy, "deepcopy", recording)
    actions, _ = agent.predict(np.stack([obs] * 6))
    assert actions.shape == (6, 3) and copied == [None] * 5  # five new arms, none carrying the four old ones


def test_a_small_ds_scale_makes_the_fuzzy_gain_chatter():
    # the README's argument for ds_scale = 1000: with 20, s' from a 1 kHz backward difference switches K
    smooth = episode_metrics(run("fuzzy-vsc-nominal", "reference"))
    rough = episode_metrics(run("fuzzy-vsc-nominal", "reference", ds_scale=20.0))
    assert np.all(smooth["torque_reversals_per_s"] <= 50)
    assert rough["torque_reversals_per_s"][:2].min() > 300


@pytest.fixture(scope="module")
def measured_reference():
    return run("rbf-fuzzy-vsc-measured", "reference")


@pytest.mark.integration
def test_measured_training_needs_no_privileged_info_and_beats_the_nominal_model(measured_reference):
    env = make_eval_env("paper-disturbed", 0)
    agent = agents.make("rbf-fuzzy-vsc-measured", env)
    assert not agent.uses_privileged_info and not agent.needs_info
    obs, _ = env.reset(seed=0)
    action, _ = agent.predict(obs)  # no info at all
    assert action.shape == (3,)
    measured = episode_metrics(measured_reference)
    nominal = episode_metrics(run("fuzzy-vsc-nominal", "reference"))
    assert measured["rms_error_after_1s"].max() < nominal["rms_error_after_1s"].max() / 2
    assert np.all(measured["torque_tv_per_s"] <= 200) and np.all(measured["torque_reversals_per_s"] <= 50)


def test_measured_training_survives_measurement_noise():
    m = episode_metrics(run("rbf-fuzzy-vsc-measured", "reference", scenario="noisy"))
    assert m["rms_error_after_1s"].max() < 2e-3


def test_measured_training_with_the_linear_term_reaches_from_rest():
    traj = run("rbf-fuzzy-vsc-measured", "rest", k_d=10.0)
    assert np.abs(traj.q - traj.q_des)[traj.t >= 1.0].max() < 1e-2


# --- the jointly least-squares learner, bumpless changes, the strongest classical references ---------
LEARNING_AGENTS = ("rbf-fuzzy-vsc", "rbf-fuzzy-vsc-kd", "rbf-fuzzy-vsc-measured", "rbf-fuzzy-vsc-ls", "rbf-fuzzy-vsc-ls-kd")


@pytest.fixture(scope="module")
def ls_reference():
    return run("rbf-fuzzy-vsc-ls", "reference")


def test_the_joint_ls_learner_learns_the_map(ls_reference):
    # issue 11's aims: frozen at the end of the 5 s, scored on the run after the first 2 s (physical units:
    # kg^2 m^4 for M, kg^2 m^4 / s^2 for C), and the frozen score within 10x of the a-priori one
    t = ls_reference.step_times
    frozen = {n: v[t >= 2.0].mean() for n, v in ls_reference.extras["frozen_mse"].items()}
    prior = {n: v[t >= 2.0].mean() for n, v in ls_reference.telemetry["prior_mse"].items()}
    assert frozen["M"] <= 1e-7 and frozen["C"] <= 1e-6
    for net in ("M", "C"):
        assert frozen[net] <= 10 * prior[net]
    m = episode_metrics(ls_reference)
    assert m["rms_error_after_1s"].max() <= 2e-3 and np.all(m["torque_reversals_per_s"] <= 5)


@pytest.mark.parametrize("name", LEARNING_AGENTS)
def test_learning_makes_no_torque_steps(name):
    # issue 11's aim on paper-disturbed: largest one-step torque change after 50 ms <= 1 N m, <= 5 reversals/s
    m = episode_metrics(run(name, "reference"))
    assert m["max_torque_step_after_50ms"].max() <= 1.0
    assert m["torque_reversals_per_s"].max() <= 5.0


def replay(agent, steps):
    agent.reset()
    return np.array([agent.act(obs, info) for obs, info in steps])


BLEND_CASES = {  # the paper's GAP-EKF settings step the torque at growth (15.9 N m at 0.668 s); joint-ls barely
    "paper-settings": ("rbf-fuzzy-vsc", {"network": PAPER_NETWORK, "learn_gravity": False}, 0.05),
    "joint-ls": ("rbf-fuzzy-vsc-ls", {}, 0.0),
}


@pytest.mark.parametrize("case", BLEND_CASES)
def test_the_bumpless_blend_leaves_the_steady_output_unchanged(case):
    name, kwargs, raw_step_at_least = BLEND_CASES[case]
    env = make_eval_env("paper-disturbed", 0, "reference")
    driver = agents.make(name, env, **kwargs)
    obs, info = env.reset(seed=0)
    driver.reset()
    steps, changes = [], []
    for _ in range(5000):
        steps.append((obs, info))
        obs, _, _, _, info = env.step(driver.act(obs, info))
        changes.append(any(net.last_structure_change for net in driver.networks.values()))
    # the same observations into a blended and an unblended agent: the networks learn the same (the
    # privileged targets do not depend on the torque), the outputs differ only by the decaying offset
    blended = replay(agents.make(name, env, **kwargs), steps)
    raw = replay(agents.make(name, env, bumpless=False, **kwargs), steps)
    changes = np.array(changes)
    # steady: no structural change in the last 500 steps (the offset has decayed by exp(-25))
    recent = np.convolve(changes, np.ones(500), mode="full")[: len(changes)] > 0
    steady = ~recent
    assert changes.sum() >= 5 and steady.sum() >= 100
    np.testing.assert_allclose(blended[steady], raw[steady], rtol=0, atol=1e-7)  # to the float32 action's last bit
    assert np.abs(blended[~steady] - raw[~steady]).max() > 1e-4  # it did blend something in
    # at the structural changes after the first 50 ms: the raw torque steps, the blended one stays < 1 N m
    at = np.flatnonzero(changes[50:]) + 50
    step = {k: np.abs(v[at] - v[at - 1]).max() for k, v in (("raw", raw), ("blended", blended))}
    assert step["raw"] >= raw_step_at_least and step["blended"] <= 0.01  # actions: 1 N m = 0.01


def test_the_blend_offset_decays_over_its_steps():
    from sarf_gym.agents.rbf_fuzzy_vsc.bumpless import BumplessBlend

    blend = BumplessBlend(20)
    assert blend.step((1.0, 2.0, 3.0)) == (1.0, 2.0, 3.0)  # no change: the output passes unchanged
    assert blend.step((1.0, 2.0, 3.0), jump=(-5.0, 0.0, 0.5)) == (-4.0, 2.0, 3.5)  # the jump is held back
    for _ in range(20):
        out = blend.step((1.0, 2.0, 3.0))
    np.testing.assert_allclose(out, (1.0 - 5.0 * np.exp(-1.0), 2.0, 3.0 + 0.5 * np.exp(-1.0)), rtol=1e-12)


def test_frozen_errors_keep_a_bounded_window():
    env = make_eval_env("paper-disturbed", 0, "reference")
    agent = agents.make("rbf-fuzzy-vsc-ls", env, sample_memory=1000)
    traj = rollout(env, agent, 0)
    frozen = traj.extras["frozen_mse"]
    assert set(frozen) == {"M", "C", "F", "G"} and all(len(v) == 1000 for v in frozen.values())
    xs, ys = agent.kept_samples()["M"]
    m_true = env.unwrapped.plant.mass_matrix(traj.q[-1001:-1])  # the last 1000 training states
    np.testing.assert_allclose(ys[:, 0] * 4.0, m_true[:, 0, 0], rtol=1e-12)
    per_second = per_second_mse(traj.step_times, frozen["M"])
    assert np.all(np.isnan(per_second[:4])) and np.isfinite(per_second[4])  # the window is the last second


def test_the_fast_privileged_targets_equal_the_envs_terms():
    from sarf_gym.agents.model_terms import ModelTerms

    env = make_eval_env("payload", 0, "rest")
    obs, info = env.reset(seed=0)
    true_terms, nominal_terms = ModelTerms(env.unwrapped.plant), ModelTerms(env.unwrapped.nominal_plant)
    rng = np.random.default_rng(0)
    for _ in range(200):
        obs, _, _, _, info = env.step(rng.uniform(-0.3, 0.3, 3).astype(np.float32))
        p = info["privileged"]
        expected = [
            p["M"][0, 0],
            p["M"][0, 1],
            p["M"][1, 1],
            p["M"][2, 2],
            p["C"][0, 0],
            p["C"][0, 1],
            p["C"][1, 0],
            *p["F"],
            p["G"][2],
        ]
        got = true_terms.entries(info["q"].tolist(), info["qd"].tolist(), info["t"])
        np.testing.assert_allclose(got, expected, rtol=1e-13, atol=1e-13)
        x, y = rng.normal(size=3), rng.normal(size=3)
        plant = env.unwrapped.nominal_plant
        q, qd = info["q"], info["qd"]
        reference = plant.mass_matrix(q) @ x + plant.coriolis_matrix(q, qd) @ y + plant.gravity(q) + plant.friction(qd, 0.0)
        np.testing.assert_allclose(nominal_terms.torque(q.tolist(), qd.tolist(), x, y), reference, rtol=1e-13, atol=1e-12)


@pytest.mark.parametrize(
    "backend", ["numpy", pytest.param("numba", marks=pytest.mark.skipif(not numba_available(), reason="numba not installed"))]
)
@pytest.mark.parametrize("which", ["nominal", "frictionless", "heavy-payload's true arm"])
def test_the_classical_agents_nominal_torque_is_the_plant_methods_bit_for_bit(which, backend):
    """NominalTorque (the classical agents' hot path) against nominal_torque on the plant's numpy methods:
    equal bits on random states, on zero and negative-zero velocities, on float32 observation values and on
    float32 arrays, in Python floats and compiled."""
    from sarf_gym.agents.classical import NominalTorque, nominal_torque

    env = make_eval_env("heavy-payload", 0).unwrapped
    plant = {
        "nominal": env.nominal_plant,
        "frictionless": env.nominal_plant.without_friction(),
        "heavy-payload's true arm": env.plant,
    }[which]
    fast = NominalTorque(plant, backend=backend)
    assert (fast._compiled is None) == (backend == "numpy")
    rng = np.random.default_rng(3)
    for k in range(20000):
        q, qd, y, x = (rng.uniform(-lim, lim, 3) for lim in (4.0, 6.0, 6.0, 300.0))
        if k % 4 == 0:
            qd[rng.integers(3)] = (0.0, -0.0)[k % 8 // 4]
        if k % 3 == 0:  # what an agent gets from the float32 observation
            q, qd, y, x = (v.astype(np.float32).astype(float) for v in (q, qd, y, x))
        args = [v.tolist() for v in (q, qd, y, x)] if k % 5 else [v.astype(np.float32) for v in (q, qd, y, x)]
        # the bytes, so that -0.0 and 0.0 count as different
        assert struct.pack("3d", *fast(*args)) == struct.pack("3d", *nominal_torque(plant, *args)), args


def test_the_measured_loops_nominal_entries_are_the_plants_bit_for_bit():
    """The measured agent evaluates its nominal model in floats (ModelTerms); the entries are the bits of
    the plant's numpy methods, so the loop's numbers do not depend on which of the two computes them."""
    env = make_eval_env("paper-disturbed", 0, "rest")
    agent = agents.make("rbf-fuzzy-vsc-measured", env)
    plant = env.unwrapped.nominal_plant
    rng = np.random.default_rng(3)
    for _ in range(500):
        q, qd = rng.uniform(-3, 3, 3), rng.uniform(-6, 6, 3) * rng.integers(0, 2, 3)  # some q' exactly 0
        m, c, f, g3 = agent._nominal_entries(q.tolist(), qd.tolist())
        mm, cm = plant.mass_matrix(q), plant.coriolis_matrix(q, qd)
        assert m.tolist() == [mm[0, 0], mm[0, 1], mm[1, 1], mm[2, 2]]
        assert c.tolist() == [cm[0, 0], cm[0, 1], cm[1, 0]]
        assert f.tolist() == plant.friction(qd, 0.0).tolist() and g3 == plant.gravity(q)[2]


def test_the_agent_reads_any_other_privileged_mapping_as_it_is():
    env = make_eval_env("paper-disturbed", 0, "reference")
    obs, info = env.reset(seed=0)
    fast, slow = agents.make("rbf-fuzzy-vsc", env), agents.make("rbf-fuzzy-vsc", env)
    fast.reset()
    slow.reset()
    for _ in range(300):
        action = fast.act(obs, info)
        plain = {**info, "privileged": {k: np.array(v) for k, v in info["privileged"].items()}}
        np.testing.assert_allclose(slow.act(obs, plain), action, rtol=1e-9, atol=1e-9)
        obs, _, _, _, info = env.step(action)


def constant_disturbance_env(payload=0.5):
    """Only a known constant disturbance: the payload's unmodelled weight on joint 3 (-payload g), a
    constant reference started on it, no friction, no Gamma_d."""
    from sarf_gym.tasks.references import SineReference

    hold = SineReference((1.0, 1.0, 0.5), (((0.0, 1.0, 0.0),),) * 3)
    return make_eval_env("paper-nominal", 0, "reference", friction=False, payload=payload, reference=hold)


@pytest.mark.parametrize("name", ["smc-dob", "smc-integral"])
def test_a_known_constant_disturbance_is_rejected_exactly_in_steady_state(name):
    env = constant_disturbance_env()
    agent = agents.make(name, env)
    traj = rollout(env, agent, 0)
    # exact up to the float32 action: its quantum near 9.8 N is 100 N * 2^-27 = 7.5e-7 N, so the applied
    # torque (and the observer's estimate from it) can miss the weight by that much, and the arm drifts by
    # about 1e-8 before the next quantum
    error = np.abs(traj.q - traj.q_des)[traj.t >= 3.0]
    assert error.max() < 1e-7
    if name == "smc-dob":
        np.testing.assert_allclose(agent.d_hat, (0.0, 0.0, -0.5 * 9.8), atol=1e-6)
    # the same law without the observer (or the integral) keeps a steady error: K ~ 67 |s| must hold 4.9 N
    nominal = rollout(env, agents.make("fuzzy-vsc-nominal", env), 0)
    assert np.abs(nominal.q - nominal.q_des)[nominal.t >= 3.0, 2].min() > 1e-4


def test_smc_dob_tracks_to_the_observers_floor_smoothly():
    # issue 11's aims on paper-disturbed: <= 5e-6 RMS after 1 s from the reference, TV <= 100, <= 5 rev/s;
    # from rest, |e| < 1e-2 within 0.5 s without chattering
    m = episode_metrics(run("smc-dob", "reference"))
    assert m["rms_error_after_1s"].max() <= 5e-6
    assert m["torque_tv_per_s"].max() <= 100 and m["torque_reversals_per_s"].max() <= 5
    rest = episode_metrics(run("smc-dob", "rest"))
    assert rest["settling_time"].max() <= 0.5
    assert rest["torque_reversals_per_s"].max() <= 5 and rest["torque_tv_per_s"].max() <= 100


def test_smc_integral_reaches_from_rest():
    # its reaching transient sets the settling time: 0.73 s, within the transient's 0.8 s
    m = episode_metrics(run("smc-integral", "rest"))
    assert m["settling_time"].max() <= REACH_TIME and m["rms_error_after_1s"].max() <= 5e-5
    assert m["torque_reversals_per_s"].max() <= 10


def test_under_a_heavy_payload_gravity_must_be_learned():
    # +2 kg on m3: the nominal G3 is 19.6 N short, more than k_max = 20 can hold with the rest of the load
    nominal = episode_metrics(run("fuzzy-vsc-nominal", "reference", scenario="heavy-payload"))
    assert nominal["rms_error_after_1s"].max() > 0.1
    fixed_g = episode_metrics(run("rbf-fuzzy-vsc", "reference", scenario="heavy-payload", learn_gravity=False))
    assert fixed_g["rms_error_after_1s"].max() > 0.01
    for name in ("rbf-fuzzy-vsc", "rbf-fuzzy-vsc-ls"):
        learned = episode_metrics(run(name, "reference", scenario="heavy-payload"))
        assert learned["rms_error_after_1s"].max() < 2e-3


@pytest.mark.parametrize("name", [n for n in agents.names()])
def test_every_agent_without_info_runs_under_sb3_evaluate_policy(name):
    """SB3's evaluate_policy passes (n, 15) batches and episode_start masks: each arm is its own episode, so
    two arms give the same return as one."""
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    def make():
        return Monitor(gym.make("ScaraRRP-v0", scenario="paper-disturbed", start="reference", horizon=0.1))

    agent = agents.make(name, make())
    if agent.needs_info:
        with pytest.raises(TypeError, match="needs the env's info"):
            agent.predict(np.zeros(15, dtype=np.float32))
        return
    one, _ = evaluate_policy(agent, DummyVecEnv([make]), n_eval_episodes=1)
    two, spread = evaluate_policy(agents.make(name, make()), DummyVecEnv([make, make]), n_eval_episodes=2)
    assert np.isfinite(one) and two == pytest.approx(one, rel=1e-6) and spread == pytest.approx(0.0, abs=1e-6 * abs(one))


@pytest.mark.parametrize("name", agents.names())
def test_an_agent_that_records_no_telemetry_acts_alike(name):
    """``records_telemetry = False`` (a residual's base) leaves the telemetry empty and changes no action."""
    runs = []
    for records in (True, False):
        env = make_eval_env("noisy", 0, "rest", horizon=0.3)
        agent = agents.make(name, env)
        agent.records_telemetry = records
        obs, info = env.reset(seed=0)
        agent.reset(seed=0)
        actions, telemetry = [], []
        for _ in range(300):
            action = agent.act(obs, info)
            actions.append(action)
            telemetry.append(agent.telemetry)
            obs, _, terminated, truncated, info = env.step(action)
            if terminated or truncated:
                break
        runs.append((np.array(actions), telemetry))
    assert runs[0][0].tobytes() == runs[1][0].tobytes()
    assert all(t == {} for t in runs[1][1])


def test_the_training_wrappers_bases_record_no_telemetry():
    """Nothing reads the telemetry of a residual's base in training, as in evaluation (``SB3Agent``)."""
    import gymnasium as gym

    from sarf_gym.agents.batched import make_batched
    from sarf_gym.rl.wrappers import ResidualAction

    wrapper = ResidualAction(make_eval_env("paper-disturbed", 0), base="rbf-fuzzy-vsc-measured")
    assert wrapper.base.records_telemetry is False
    vector_env = gym.make_vec("ScaraRRP-v0", num_envs=2, vectorization_mode="vector_entry_point")
    looped = make_batched("rbf-fuzzy-vsc-measured", vector_env)
    assert [agent.records_telemetry for agent in looped.agents] == [False, False]
