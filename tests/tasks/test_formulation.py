"""The learning formulation's env options: features, the log reward and its terms, the increment penalty,
mixed starts, random references and masses (seeded, within the arm's limits), and the held-out chirp."""

import dataclasses
import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import sarf_gym  # noqa: F401
from sarf_gym.envs.scara_rrp import MIXED_START_SPREAD
from sarf_gym.tasks.features import error_integral_step, feature_size, integral_decay, tracking_features
from sarf_gym.tasks.references import (
    REFERENCE_FAMILIES,
    ChirpReference,
    SineFamily,
    SineReference,
    chirp_reference,
    paper_reference,
)
from sarf_gym.tasks.scenarios import SCENARIOS, make_config

FORMULATION = {"reward": "log", "reward_weights": {"increment": 0.3}, "tracking_features": True, "observe_previous_action": True}


def test_check_env_passes_with_every_formulation_option():
    for kw in (
        FORMULATION,
        {**FORMULATION, "scenario": "randomised"},
        {"scenario": "chirp"},
        {"scenario": "noisy", "tracking_features": True, "reference": "random-sines"},
        {**FORMULATION, "observe_error_integral": True},
        {"tracking_features": True, "observe_error_integral": True},
        {**FORMULATION, "scenario": "randomised", "invariant_positions": True},
        {"tracking_features": True, "observe_error_integral": True, "invariant_positions": True},
        {**FORMULATION, "scenario": "randomised", "scheduled_errors": True},
        {"tracking_features": True, "observe_error_integral": True, "invariant_positions": True, "scheduled_errors": True},
        {**FORMULATION, "observe_velocity_change": True, "scenario": "noisy"},
        {"tracking_features": True, "observe_error_integral": True, "observe_velocity_change": True},
        {**FORMULATION, "observe_velocity_change": True, "observe_disturbance_estimate": True, "scenario": "randomised"},
    ):
        env = gym.make("ScaraRRP-v0", **kw)
        check_env(env.unwrapped, skip_render_check=True)
        obs, _ = env.reset(seed=0)
        expected = feature_size(
            kw.get("observe_previous_action", False),
            kw.get("observe_error_integral", False),
            kw.get("invariant_positions", False),
            kw.get("scheduled_errors", False),
            kw.get("observe_velocity_change", False),
            kw.get("observe_disturbance_estimate", False),
        )
        assert obs.shape == (expected if kw.get("tracking_features") else 15,)


@pytest.mark.parametrize("scenario", ["paper-disturbed", "noisy"])
def test_features_are_what_an_agent_computes_from_the_standard_observation(scenario):
    """The env option and an agent on the standard env compute the same bits (noise included)."""
    plain = gym.make("ScaraRRP-v0", scenario=scenario, start="random")
    featured = gym.make(
        "ScaraRRP-v0",
        scenario=scenario,
        start="random",
        tracking_features=True,
        observe_previous_action=True,
        feature_scales=(0.01, 0.1),
    )
    o1, _ = plain.reset(seed=3)
    o2, _ = featured.reset(seed=3)
    previous = np.zeros(3, np.float32)
    rng = np.random.default_rng(0)
    for _ in range(50):
        np.testing.assert_array_equal(o2, tracking_features(o1, previous, (0.01, 0.1)))
        assert featured.observation_space.contains(o2)
        a = rng.uniform(-1.5, 1.5, 3).astype(np.float32)
        o1, r1, *_ = plain.step(a)
        o2, r2, *_ = featured.step(a)
        previous = np.clip(a, -1, 1)
        assert r1 == r2
    e = o1[0:3].astype(float) - o1[6:9]
    np.testing.assert_array_equal(o2[15:18], e.astype(np.float32))
    np.testing.assert_allclose(o2[21:24], np.tanh(e / 0.01), rtol=1e-6)
    np.testing.assert_array_equal(o2[27:30], previous)


def test_invariant_positions_replace_q_and_q_d_by_cos_and_sin_of_q2():
    """The invariant observation is cos q2, sin q2, then the standard entries but the positions, then the
    features as without the option; it is the same for two states that differ by a shift of q1, q3 (and
    of q2 by 2 pi) applied to the arm and the reference alike, which the plain features tell apart."""
    obs = np.random.default_rng(2).uniform(-2, 2, (4, 15)).astype(np.float32)
    previous = np.full((4, 3), 0.25, np.float32)
    plain = tracking_features(obs, previous, (0.01, 0.1))
    invariant = tracking_features(obs, previous, (0.01, 0.1), invariant_positions=True)
    assert invariant.shape == (4, feature_size(True, False, True)) == (4, 26)
    q2 = obs[:, 1].astype(np.float64)
    np.testing.assert_array_equal(invariant[:, 0], np.cos(q2).astype(np.float32))
    np.testing.assert_array_equal(invariant[:, 1], np.sin(q2).astype(np.float32))
    np.testing.assert_array_equal(invariant[:, 2:11], obs[:, [3, 4, 5, 9, 10, 11, 12, 13, 14]])
    np.testing.assert_array_equal(invariant[:, 11:], plain[:, 15:])
    shifted = obs.copy()
    for column, shift in ((0, 1.5), (2, -0.75), (1, 2 * np.pi)):
        shifted[:, column] += shift
        shifted[:, 6 + column] += shift
    np.testing.assert_allclose(
        tracking_features(shifted, previous, (0.01, 0.1), invariant_positions=True), invariant, atol=2e-6
    )  # float32 rounding of the shifted positions
    assert np.abs(tracking_features(shifted, previous, (0.01, 0.1))[:, :15] - plain[:, :15]).max() > 1.0


def test_the_observation_defaults_are_the_configs():
    from sarf_gym.tasks.features import OBSERVATION_DEFAULTS, OBSERVATION_OPTIONS, observation_options

    assert observation_options(make_config()) == dict(OBSERVATION_DEFAULTS)
    assert OBSERVATION_OPTIONS == tuple(OBSERVATION_DEFAULTS)


def test_scheduled_errors_are_the_zoomed_errors_times_cos_q2_after_them():
    """Six entries after the zoomed errors, computed by hand; the rest as without the option; a stiffness
    that follows M(q) = M_0 + cos q2 M_1 is then linear in the features."""
    obs = np.random.default_rng(5).uniform(-2, 2, (4, 15)).astype(np.float32)
    previous = np.full((4, 3), -0.5, np.float32)
    plain = tracking_features(obs, previous, (0.01, 0.1))
    scheduled = tracking_features(obs, previous, (0.01, 0.1), scheduled_errors=True)
    assert scheduled.shape == (4, feature_size(True, False, False, True)) == (4, 36)
    x = obs.astype(np.float64)
    cos_q2 = np.cos(x[:, 1:2])
    zoomed = np.concatenate([np.tanh((x[:, 0:3] - x[:, 6:9]) / 0.01), np.tanh((x[:, 3:6] - x[:, 9:12]) / 0.1)], 1)
    np.testing.assert_array_equal(scheduled[:, :27], plain[:, :27])
    np.testing.assert_array_equal(scheduled[:, 27:33], (zoomed * cos_q2).astype(np.float32))
    np.testing.assert_array_equal(scheduled[:, 33:], plain[:, 27:])
    from sarf_gym.physics.plant import ScaraPlant

    plant, gain = ScaraPlant(), np.diag([3.0, 2.0, 1.0])
    m0, m1 = (
        plant.mass_matrix([0.0, np.pi / 2, 0.0]),
        plant.mass_matrix([0.0, 0.0, 0.0]) - plant.mass_matrix([0.0, np.pi / 2, 0.0]),
    )
    for row in range(4):  # torque = M(q) K tanh(e / s_e): a fixed linear map of (zoomed, cos q2 zoomed)
        linear = m0 @ gain @ scheduled[row, 21:24] + m1 @ gain @ scheduled[row, 27:30]
        np.testing.assert_allclose(linear, plant.mass_matrix(x[row, 0:3]) @ gain @ zoomed[row, :3], rtol=1e-5)


def _integral_reference(observations, dt, tau, s_e):
    """The documented recurrence u_k = a u_(k-1) + (1 - a) tanh(e_k / s_e), written out with math."""
    a = math.exp(-dt / tau)
    u, out = [0.0, 0.0, 0.0], []
    for obs in observations:
        e = [float(obs[i]) - float(obs[6 + i]) for i in range(3)]
        u = [a * u[i] + (1.0 - a) * math.tanh(e[i] / s_e) for i in range(3)]
        out.append(u)
    return np.array(out)


@pytest.mark.parametrize("scenario", ["paper-disturbed", "noisy"])
def test_the_velocity_change_is_the_observed_velocity_minus_the_last_one_reset_per_episode(scenario):
    """Last in the featured observation: q' (as observed, noise included) minus the previous observation's,
    0 at every reset; the rest of the observation is unchanged."""
    plain = gym.make("ScaraRRP-v0", scenario=scenario, start="random", dt=0.01, substeps=10)
    featured = gym.make(
        "ScaraRRP-v0",
        scenario=scenario,
        start="random",
        dt=0.01,
        substeps=10,
        tracking_features=True,
        observe_previous_action=True,
        observe_error_integral=True,
        observe_velocity_change=True,
    )
    rng = np.random.default_rng(2)
    for seed in (5, 6):
        o1, _ = plain.reset(seed=seed)
        o2, _ = featured.reset(seed=seed)
        np.testing.assert_array_equal(o2[33:36], 0.0)
        for _ in range(40):
            a = rng.uniform(-1.0, 1.0, 3).astype(np.float32)
            last = o1
            o1, *_ = plain.step(a)
            o2, *_ = featured.step(a)
            np.testing.assert_array_equal(o2[:30], tracking_features(o1, np.clip(a, -1, 1)))
            np.testing.assert_array_equal(o2[33:36], (o1[3:6].astype(float) - last[3:6]).astype(np.float32))
            assert featured.observation_space.contains(o2)
        assert np.abs(o2[33:36]).max() > 1e-3


@pytest.mark.parametrize("scenario", ["paper-disturbed", "noisy"])
def test_the_error_integral_is_the_documented_leaky_integral_reset_per_episode(scenario):
    """The env's error integral follows the recurrence on the standard observations (noise included), stays
    in [-1, 1], and starts again from 0 at every reset; the rest of the observation is unchanged."""
    tau, s_e = 0.05, 0.01
    plain = gym.make("ScaraRRP-v0", scenario=scenario, start="random", dt=0.01, substeps=10)
    featured = gym.make(
        "ScaraRRP-v0",
        scenario=scenario,
        start="random",
        dt=0.01,
        substeps=10,
        tracking_features=True,
        observe_previous_action=True,
        observe_error_integral=True,
        error_integral_time=tau,
        feature_scales=(s_e, 0.1),
    )
    rng = np.random.default_rng(1)
    for seed in (5, 6):  # two episodes: the integral must not carry over
        o1, _ = plain.reset(seed=seed)
        o2, _ = featured.reset(seed=seed)
        standard, integrals = [o1], [o2[30:33]]
        for _ in range(80):
            a = rng.uniform(-1.0, 1.0, 3).astype(np.float32)
            o1, *_ = plain.step(a)
            o2, *_ = featured.step(a)
            np.testing.assert_array_equal(o2[:30], tracking_features(o1, np.clip(a, -1, 1), (s_e, 0.1)))
            assert featured.observation_space.contains(o2)
            standard.append(o1)
            integrals.append(o2[30:33])
        np.testing.assert_allclose(np.array(integrals), _integral_reference(standard, 0.01, tau, s_e), rtol=1e-6, atol=1e-7)
        assert np.abs(np.array(integrals)).max() > 0.1  # it moved: the test can fail


def test_the_error_integral_rejects_a_constant_error_at_the_zoomed_value():
    """For a constant error the integral tends to tanh(e / s_e) as 1 - a^k: the reference of a PI law's state."""
    obs = np.zeros(15, np.float32)
    obs[0:3] = (0.001, -0.01, 0.05)
    u = np.zeros(3)
    decay = integral_decay(0.01, 0.1)
    for k in range(1, 101):
        u = error_integral_step(u, obs, decay, 0.02)
        np.testing.assert_allclose(u, (1 - decay**k) * np.tanh(obs[0:3].astype(float) / 0.02), rtol=1e-12)


def test_log_reward_increment_penalty_and_scale_are_the_documented_cost():
    sigma, w = 0.02, {"position": 2.0, "velocity": 0.1, "torque": 0.01, "increment": 0.5, "variation": 0.7}
    env = gym.make("ScaraRRP-v0", start="random", reward="log", reward_sigma=sigma, reward_weights=w, reward_scale=0.3)
    _, info = env.reset(seed=1)
    assert info["reward_terms"] == {"position": 0.0, "velocity": 0.0, "torque": 0.0, "increment": 0.0}
    previous = np.zeros(3)
    for a in ([0.2, -0.4, 1.7], [0.1, 0.1, 0.1], [-0.3, 0.0, 0.2]):
        _, reward, _, _, info = env.step(np.array(a, np.float32))
        u = np.clip(np.array(a, np.float32).astype(float), -1, 1)
        e, ed = info["tracking_error"], info["qd"] - info["qd_des"]
        terms = {
            "position": w["position"] * np.sum(np.log1p(np.abs(e) / sigma)),
            "velocity": w["velocity"] * ed @ ed,
            "torque": w["torque"] * u @ u,
            "increment": w["increment"] * (u - previous) @ (u - previous) + w["variation"] * np.sum(np.abs(u - previous)),
        }
        for key, value in terms.items():
            assert info["reward_terms"][key] == pytest.approx(-0.3 * value, rel=1e-12)
        assert reward == pytest.approx(-0.3 * sum(terms.values()), rel=1e-12)
        assert reward == pytest.approx(sum(info["reward_terms"].values()), rel=1e-12)
        previous = u


@pytest.mark.parametrize("reward", ["log", "quadratic"])
def test_the_reward_tolerance_prices_only_the_error_beyond_it(reward):
    tolerance, sigma = 2e-3, 0.01
    env = gym.make(
        "ScaraRRP-v0",
        start="reference",
        reward=reward,
        reward_sigma=sigma,
        reward_tolerance=tolerance,
        reward_weights={"velocity": 0.0, "torque": 0.0},
    )
    env.reset(seed=0, options={"q0": [1.0 + 0.001, 1.0 - 0.01, 1.0 + 0.0015], "qd0": [np.pi, np.pi, 0.0]})
    seen = []
    for _ in range(30):  # the arm drifts off the reference: errors inside and beyond the tolerance
        _, reward_value, _, _, info = env.step(np.zeros(3, np.float32))
        beyond = np.maximum(np.abs(info["tracking_error"]) - tolerance, 0.0)
        expected = np.sum(np.log1p(beyond / sigma)) if reward == "log" else beyond @ beyond
        assert -reward_value == pytest.approx(expected, rel=1e-12, abs=1e-300)
        seen.append(np.abs(info["tracking_error"]) <= tolerance)
    assert np.any(seen) and not np.all(seen)  # both sides of the tolerance were priced


def test_a_zero_reward_tolerance_keeps_the_reward_bit_for_bit():
    rewards = []
    for options in ({}, {"reward_tolerance": 0.0}):
        env = gym.make("ScaraRRP-v0", start="random", reward="log", **options)
        env.reset(seed=4)
        rewards.append([env.step(np.full(3, 0.1 * k, np.float32))[1] for k in range(-5, 5)])
    assert rewards[0] == rewards[1]


def test_the_log_reward_pays_for_precision_where_the_quadratic_does_not():
    """From 1e-2 to 1e-3 the log reward gains about 2/3 of its value per joint; the quadratic one 1e-4."""

    def cost(mode, error):
        env = gym.make(
            "ScaraRRP-v0", reward=mode, disturbance=False, friction=False, reward_weights={"velocity": 0.0, "torque": 0.0}
        )
        env.reset(seed=0, options={"q0": [1 + error] * 3, "qd0": [0.0, 0.0, 0.0]})  # q_d(0) = 1, q_d'(0) = pi
        # the first step changes e by q_d' dt = pi 1e-3: compare the errors the reward sees
        _, _, _, _, info = env.step(np.zeros(3, np.float32))
        return -info["reward_terms"]["position"], np.abs(info["tracking_error"])

    (log_far, e_far), (log_near, e_near) = cost("log", 0.05), cost("log", 0.006)
    (quad_far, _), (quad_near, _) = cost("quadratic", 0.05), cost("quadratic", 0.006)
    assert e_far.min() > 0.04 and e_near.max() < 0.004
    assert log_far == pytest.approx(np.sum(np.log1p(e_far / 0.01)), rel=1e-12)
    # ten times the error costs the log reward at most ~6x; the quadratic one more than 100x
    assert log_far / log_near < 8 < 100 < quad_far / quad_near


def test_bad_formulation_options_are_named():
    cases = [
        ({"reward": "l1"}, r"reward must be one of \['quadratic', 'log'\], got 'l1'"),
        ({"reward_sigma": 0.0}, "reward_sigma must be a finite number > 0, got 0.0"),
        ({"reward_scale": -1}, "reward_scale must be a finite number > 0, got -1"),
        ({"reward_tolerance": -1e-3}, "reward_tolerance must be a finite number >= 0, got -0.001"),
        ({"reward_tolerance": float("inf")}, "reward_tolerance must be a finite number >= 0, got inf"),
        ({"tracking_features": 1}, "tracking_features must be True or False, got 1"),
        ({"invariant_positions": True}, r"invariant_positions=True needs tracking_features=True"),
        ({"tracking_features": True, "invariant_positions": "yes"}, "invariant_positions must be True or False"),
        ({"scheduled_errors": True}, r"scheduled_errors=True needs tracking_features=True"),
        ({"tracking_features": True, "scheduled_errors": 2}, "scheduled_errors must be True or False"),
        ({"feature_scales": (0.1,)}, r"feature_scales must be two finite numbers > 0.*got \(0.1,\)"),
        ({"mass_randomisation": (0.1, -1)}, r"mass_randomisation must be two finite numbers >= 0"),
        ({"mass_randomisation": (0.9, 0.0)}, r"mass_randomisation \(0.9, 0.0\) could make m2 or m3 <= 0"),
        ({"reference_start_share": 1.5}, r"reference_start_share must be a number in \[0, 1\], got 1.5"),
        ({"reward_weights": {"increment": -1}}, r"reward_weights\['increment'\] must be a finite number >= 0"),
        ({"reward_weights": {"variation": -1}}, r"reward_weights\['variation'\] must be a finite number >= 0"),
        (
            {"reward_weights": {"jerk": 1}},
            r"unknown reward_weights key\(s\) \['jerk'\]; allowed: \['position', "
            r"'velocity', 'torque', 'increment', 'variation', "
            r"'acceleration_variation'\]",
        ),
        (
            {"reward_weights": {"acceleration_variation": float("nan")}},
            r"reward_weights\['acceleration_variation'\] must be a finite number >= 0",
        ),
    ]
    for kwargs, message in cases:
        with pytest.raises(ValueError, match=message):
            make_config(**kwargs)


def test_mixed_starts_split_between_near_reference_and_random():
    env = gym.make("ScaraRRP-v0", reference="multi-sine", start="mixed", reference_start_share=0.3)
    ref0 = np.array(env.unwrapped.reference.at(0.0))
    near = 0
    for seed in range(1000):
        _, info = env.reset(seed=seed)
        dq, dqd = np.abs(info["q"] - ref0[:3]), np.abs(info["qd"] - ref0[3:6])
        if np.all(dq <= MIXED_START_SPREAD[0]) and np.all(dqd <= MIXED_START_SPREAD[1]):
            near += 1
    assert 0.26 < near / 1000 < 0.34  # +-2.7 sd; random starts land that close with probability ~1e-4


def test_random_references_are_seeded_per_episode_and_within_the_arms_limits():
    cfg = make_config("randomised")
    env = gym.make("ScaraRRP-v0", scenario="randomised")
    base = env.unwrapped
    low, high = base.observation_space.low, base.observation_space.high
    seen, paper, t = set(), 0, np.arange(0.0, 5.0 + 1e-9, 1e-3)
    for seed in range(60):
        obs, _ = env.reset(seed=seed)
        ref = base.reference
        assert isinstance(ref, SineReference)
        seen.add(ref)
        paper += ref == paper_reference()
        q, qd, qdd = ref.evaluate(t)
        assert np.all(np.abs(qd) <= 3.5 + 1e-9) and np.all(np.abs(qdd) <= 30 + 1e-9)
        assert np.all(q >= low[6:9]) and np.all(q <= high[6:9])
        need = np.abs(base.nominal_plant.inverse_dynamics(q, qd, qdd, t)).max(axis=0)
        assert np.all(need + 8.0 <= 0.8 * np.asarray(cfg.torque_limit) * 1.02)  # sampled at 10 ms in the env
        assert abs(base.plant.m2 - 0.801) <= 0.1 and abs(base.plant.m3 - 0.5) <= 0.1
        env.reset(seed=seed)
        assert base.reference == ref  # seeded
    assert len(seen) > 40 and 5 <= paper <= 25


@pytest.mark.parametrize("family", ["random-sines", "random-sines-wide"])
def test_an_episode_of_the_randomised_scenario_is_tracked_by_the_nominal_model(family):
    """Within the limits means trackable: smc-sat (nominal model) tracks every drawn reference from its start."""
    from sarf_gym import agents
    from sarf_gym.evaluation import episode_metrics, rollout

    env = gym.make("ScaraRRP-v0", scenario="randomised", reference=family, start="reference", horizon=2.0, max_episode_steps=2000)
    agent = agents.make("smc-sat", env)
    for seed in range(4):
        metrics = episode_metrics(rollout(env, agent, seed))
        assert np.nanmax(metrics["rms_error_after_1s"]) < 5e-3
        assert np.max(metrics["saturation_share"]) == 0.0


def test_the_held_out_chirp_is_outside_the_training_family_and_feasible():
    chirp = chirp_reference()
    family = SineFamily()
    assert isinstance(chirp, ChirpReference)
    offsets = np.asarray(chirp.offsets)
    assert np.all((offsets < family.offset[0]) | (offsets > family.offset[1]))  # offsets outside the family's
    assert min(j[2] for j in chirp.joints) < family.omega[0]  # starts below its frequencies
    t = np.arange(0.0, 6.0, 1e-3)
    q, qd, qdd = chirp.evaluate(t)
    np.testing.assert_array_equal(np.concatenate([q, qd, qdd], axis=1), np.array([chirp.at(x) for x in t]))
    np.testing.assert_allclose(np.gradient(q, t, axis=0)[5:-5], qd[5:-5], atol=2e-4)
    smooth = np.abs(t - 5.0) > 2e-3  # the sweep stops at 5 s: q_d'' steps there
    np.testing.assert_allclose(np.gradient(qd, t, axis=0)[smooth][5:-5], qdd[smooth][5:-5], atol=5e-3)
    pos, vel, acc = chirp.bounds()
    assert np.all(np.abs(q - offsets) <= pos) and np.all(np.abs(qd) <= vel) and np.all(np.abs(qdd) <= acc + 1e-9)
    plant = make_config("chirp").nominal_plant()
    assert np.all(np.abs(plant.inverse_dynamics(q, qd, qdd, t)).max(axis=0) + 8.0 < 80.0)
    assert "chirp" in SCENARIOS and SCENARIOS["chirp"].options["reference"] == "chirp"


def test_the_family_draws_the_paper_reference_at_its_share_and_covers_multisine():
    family = SineFamily()
    rng = np.random.default_rng(0)
    draws = [family.sample(rng) for _ in range(2000)]
    share = np.mean([d == paper_reference() for d in draws])
    assert abs(share - 0.25) < 0.03
    omegas = [om for d in draws for joint in d.components for _, om, _ in joint]
    assert family.omega[0] <= min(omegas) and max(omegas) <= family.omega[1]
    assert all(np.all(d.bounds()[1] <= 3.5 + 1e-9) and np.all(d.bounds()[2] <= 30 + 1e-9) for d in draws)
    assert math.isclose(max(om for d in draws for joint in d.components for _, om, _ in joint), 7.5, rel_tol=0.01)


def test_the_wide_family_is_the_narrow_one_about_offsets_over_minus_1_to_2_and_meets_the_chirps_angles():
    wide, narrow = REFERENCE_FAMILIES["random-sines-wide"], REFERENCE_FAMILIES["random-sines"]
    assert wide == dataclasses.replace(narrow, offset=(-1.0, 2.0))
    rng = np.random.default_rng(0)
    draws = [wide.sample(rng) for _ in range(2000)]
    offsets = np.array([d.offsets for d in draws if d != paper_reference()])
    assert offsets.min() >= -1.0 and offsets.max() <= 2.0 and offsets.min() < -0.95 and offsets.max() > 1.95
    t = np.arange(0.0, 5.0, 0.01)
    q2 = np.array([d.evaluate(t)[0][:, 1] for d in draws])
    low, high = chirp_reference().evaluate(t)[0][:, 1].min(), chirp_reference().evaluate(t)[0][:, 1].max()
    assert np.mean((q2 >= low) & (q2 <= high)) > 0.1  # the narrow family: 0.02
    # the chirp stays a kind outside both: a sweep, from below either family's lowest frequency
    assert min(j[2] for j in chirp_reference().joints) < wide.omega[0]


def test_the_acceleration_variation_is_the_nominal_arms_acceleration_of_the_change():
    """Against numpy's solve of the nominal mass matrix (an independent path: the plant's own M(q)), on the
    single env and the batched one, at the state the reward sees, with non-default torque limits."""
    w = {"position": 0.0, "velocity": 0.0, "torque": 0.0, "acceleration_variation": 0.7}
    limit = np.array([80.0, 60.0, 40.0])
    env = gym.make("ScaraRRP-v0", start="random", reward_weights=w, torque_limit=tuple(limit), reward_scale=0.5)
    venv = gym.make_vec(
        "ScaraRRP-v0",
        num_envs=1,
        vectorization_mode="vector_entry_point",
        start="random",
        reward_weights=w,
        torque_limit=tuple(limit),
        reward_scale=0.5,
    )
    env.reset(seed=4)
    venv.reset(seed=4)
    nominal = env.unwrapped.nominal_plant
    previous = np.zeros(3)
    for a in ([0.2, -0.4, 1.7], [0.1, 0.1, 0.1], [-0.3, 0.0, 0.2]):
        action = np.array(a, np.float32)
        _, reward, _, _, info = env.step(action)
        _, batched_reward, *_ = venv.step(action[None])
        u = np.clip(action.astype(float), -1, 1)
        x = np.linalg.solve(nominal.mass_matrix(info["q"]), limit * (u - previous)) / 400.0
        assert reward == pytest.approx(-0.5 * 0.7 * np.sum(np.abs(x)), rel=1e-12)
        assert batched_reward[0] == reward
        previous = u


def test_the_acceleration_variation_prices_a_change_most_where_the_arm_is_light():
    """A step of joint 2's torque costs 4.9x more with the arm stretched (q2 = 0) than folded to pi/2."""

    def cost(q2):
        env = gym.make(
            "ScaraRRP-v0",
            reward_weights={"position": 0.0, "velocity": 0.0, "torque": 0.0, "acceleration_variation": 1.0},
            friction=False,
            disturbance=False,
        )
        env.reset(seed=0, options={"q0": [0.0, q2, 0.0], "qd0": [0.0, 0.0, 0.0]})
        return -env.step(np.array([0.0, 0.1, 0.0], np.float32))[4]["reward_terms"]["increment"]

    assert cost(0.0) / cost(np.pi / 2) == pytest.approx(4.2180 / 0.8161, rel=1e-3)


def test_the_variation_weight_prices_a_zigzag_that_the_squared_increment_leaves_nearly_free():
    """Ten steps of +-0.02 around 0.5 against one step of 0.2: the same path length (0.2 per joint), so the
    same variation cost; the squared increment charges the zigzag a tenth of the step."""

    def increment_cost(weights, actions):
        env = gym.make("ScaraRRP-v0", reward_weights={"position": 0.0, "velocity": 0.0, "torque": 0.0, **weights})
        env.reset(seed=0)
        env.step(np.full(3, 0.5, np.float32))
        return -sum(env.step(np.full(3, a, np.float32))[4]["reward_terms"]["increment"] for a in actions)

    zigzag = [0.52, 0.5] * 5
    step = [0.7] + [0.7] * 9
    assert increment_cost({"variation": 1.0}, zigzag) == pytest.approx(increment_cost({"variation": 1.0}, step), rel=1e-6)
    assert increment_cost({"increment": 1.0}, zigzag) == pytest.approx(0.1 * increment_cost({"increment": 1.0}, step), rel=1e-5)
