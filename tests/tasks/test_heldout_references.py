"""The held-out reference distribution (:mod:`sarf_gym.tasks.heldout`): seeded, at least 20 draws, every
draw inside the arm's position, speed and torque envelope, derivatives that are the positions' own, and
disjoint from every training family."""

import hashlib
import math
import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import sarf_gym  # noqa: F401
from sarf_gym.envs.scara_rrp import initial_state, reference_bounds, start_extent
from sarf_gym.tasks.heldout import (
    BAND,
    FAST_SINE,
    HELDOUT_COUNT,
    HELDOUT_KINDS,
    SLOW_SINE,
    envelope_violations,
    heldout_envelope,
    heldout_kind,
    heldout_reference,
    heldout_references,
)
from sarf_gym.tasks.references import (
    REFERENCE_FAMILIES,
    REFERENCES,
    ChirpReference,
    MinimumJerkReference,
    SineFamily,
    SineReference,
    make_reference,
)
from sarf_gym.tasks.scenarios import ScaraRRPConfig

ROOT = Path(__file__).resolve().parents[2]
HORIZON = 5.0
FINE_DT = 2.5e-4  # four points per control period of the env
TIMES = np.arange(0.0, HORIZON + 0.5 * FINE_DT, FINE_DT)


@pytest.fixture(scope="module")
def draws():
    """Seed 0's draws (the unit tier); the integration tier checks seeds 1 to 4 as well."""
    return {0: heldout_references(0)}


@pytest.fixture(scope="module")
def more_draws():
    return {seed: heldout_references(seed) for seed in range(1, 5)}


def digest(references) -> str:
    t = np.arange(0.0, HORIZON, 0.01)
    return hashlib.sha256(b"".join(a.tobytes() for r in references for a in r.evaluate(t))).hexdigest()


def test_twenty_draws_by_default_in_a_fixed_mix_of_the_three_kinds(draws):
    assert len(heldout_references(3, n=23)) == 23
    for references in draws.values():
        assert HELDOUT_COUNT == 20 and len(references) == 20
        kinds = [heldout_kind(i) for i in range(20)]
        assert kinds == [HELDOUT_KINDS[i % 3] for i in range(20)] and [kinds.count(k) for k in HELDOUT_KINDS] == [7, 7, 6]
        for kind, reference in zip(kinds, references):
            assert isinstance(reference, MinimumJerkReference if kind == "minimum-jerk" else SineReference)
            if kind != "minimum-jerk":
                assert {len(joint) for joint in reference.components} == ({16} if kind == "band-limited" else {1})


def test_the_same_seed_gives_the_same_references(draws):
    again = heldout_references(0)
    assert again == draws[0] and digest(again) == digest(draws[0])
    assert heldout_references(0, n=5) == draws[0][:5]  # the i-th draw does not depend on n
    assert all(heldout_reference(0, i) == draws[0][i] for i in (0, 7, 19))
    assert all(a != b for a, b in zip(draws[0], heldout_references(1, n=6)))


@pytest.mark.integration
def test_the_same_seed_gives_the_same_references_in_another_process(draws):
    code = (
        "from sarf_gym.tasks.heldout import heldout_references; import sys; sys.path.insert(0, sys.argv[1]); "
        "from test_heldout_references import digest; print(digest(heldout_references(0)))"
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]), "PYTHONHASHSEED": "123"}
    other = subprocess.run(
        [sys.executable, "-c", code, str(Path(__file__).parent)], env=env, capture_output=True, text=True, check=True, cwd=ROOT
    )
    assert other.stdout.strip() == digest(draws[0])


def test_every_draw_lies_inside_the_envelope_on_a_fine_grid(draws):
    check_envelope(draws)


@pytest.mark.integration
def test_the_draws_of_more_seeds_lie_inside_the_envelope(more_draws):
    check_envelope(more_draws)
    check_derivatives(more_draws)
    check_minimum_jerk(more_draws)
    check_outside_the_families(more_draws)


def check_envelope(draws):
    """Written out here from the config and the training family, not from the module's envelope: positions
    within what random-sines reaches and position_limit, speeds and accelerations within its caps and
    velocity_limit, and the nominal arm's torque within 80 % of the limit less the disturbances' 8."""
    config, family = ScaraRRPConfig(), SineFamily()
    low, high, _, _ = family.range()
    plant, available = config.nominal_plant(), 0.8 * np.asarray(config.torque_limit) - 8.0
    assert config.true_plant().disturbance_amplitude + config.true_plant().friction_disturbance == 8.0
    for references in draws.values():
        for reference in references:
            q, qd, qdd = reference.evaluate(TIMES)
            assert np.all(q >= low) and np.all(q <= high) and np.all(np.abs(q) <= config.position_limit)
            assert np.all(np.abs(qd) <= min(family.max_speed, config.velocity_limit))
            assert np.all(np.abs(qdd) <= family.max_acceleration)
            assert np.all(np.abs(plant.inverse_dynamics(q, qd, qdd, TIMES)) <= available)
            # the env's observation bounds and start modes hold it too
            ref_low, ref_high, speed, acceleration = reference_bounds(reference)
            assert np.all(q >= ref_low - 1e-12) and np.all(q <= ref_high + 1e-12)
            assert np.all(np.abs(qd) <= speed + 1e-12) and np.all(np.abs(qdd) <= acceleration + 1e-12)
            q0, qd0 = initial_state(reference, "reference", 0.0, np.random.default_rng(0))
            assert q0.tolist() == list(reference.at(0.0)[:3]) and start_extent(reference, "random", 0.0)[0] < 100
        assert all(envelope_violations(r, heldout_envelope(), FINE_DT) == [] for r in references)


def test_a_config_with_lower_torque_limits_gets_draws_within_them():
    config = ScaraRRPConfig(torque_limit=(40.0, 30.0, 40.0))
    available = 0.8 * np.array([40.0, 30.0, 40.0]) - 8.0
    references = heldout_references(0, n=9, config=config)
    need = [np.abs(config.nominal_plant().inverse_dynamics(*r.evaluate(TIMES), TIMES)).max(axis=0) for r in references]
    assert np.all(np.array(need) <= available)
    assert references != heldout_references(0, n=9)  # some default draws needed more: scaled down or drawn again


def test_derivatives_match_finite_differences_and_at_matches_evaluate(draws):
    check_derivatives(draws)


def check_derivatives(draws):
    """Central differences with h = 1e-5: the velocity to 1e-6 (truncation h² |q'''| / 6 < 1e-8, rounding
    < 1e-10); the acceleration to 1e-6 away from a move's ends (h² |q''''| / 6 < 1e-7), and to 1e-3 across
    them, where the minimum-jerk profile's jerk steps (by 60 |delta| / T^3, below 120: an error of at most a
    quarter of h times the step, 3e-4)."""
    h, t = 1e-5, np.linspace(0.0, HORIZON, 2001)
    for references in draws.values():
        for reference in references:
            (qp, vp, _), (qm, vm, _) = reference.evaluate(t + h), reference.evaluate(t - h)
            q, qd, qdd = reference.evaluate(t)
            np.testing.assert_allclose((qp - qm) / (2 * h), qd, rtol=0, atol=1e-6)
            smooth = np.ones_like(t, dtype=bool)
            if isinstance(reference, MinimumJerkReference):
                knots = np.array([*reference.starts, *(s + d for s, d in zip(reference.starts, reference.durations))])
                smooth = np.abs(t[:, None] - knots).min(axis=1) > 2 * h
            np.testing.assert_allclose(((vp - vm) / (2 * h))[smooth], qdd[smooth], rtol=0, atol=1e-6)
            np.testing.assert_allclose((vp - vm) / (2 * h), qdd, rtol=0, atol=1e-3)
            # the single env's at(t) and the batched env's evaluate(t): the same bits
            np.testing.assert_array_equal(np.concatenate([q, qd, qdd], axis=1), np.array([reference.at(x) for x in t]))


def test_the_minimum_jerk_moves_rest_at_their_waypoints(draws):
    check_minimum_jerk(draws)


def check_minimum_jerk(draws):
    moves = [r for references in draws.values() for r in references if isinstance(r, MinimumJerkReference)]
    assert len(moves) == 7 * len(draws)
    zero = (0.0,) * 6
    for r in moves:
        ends = [s + d for s, d in zip(r.starts, r.durations)]
        assert 0.0 <= r.starts[0] <= 0.4 and r.starts[-1] < HORIZON and len(r.starts) >= 2
        assert all(d >= 0.8 for d in r.durations) and all(0.2 <= b - a <= 0.6 for a, b in zip(ends, r.starts[1:]))
        assert r.at(-1.0) == (*r.waypoints[0], *zero) and r.at(1e3) == (*r.waypoints[-1], *zero)
        for k, (start, end) in enumerate(zip(r.starts, ends)):
            assert r.at(start) == (*r.waypoints[k], *zero) and r.at(end) == (*r.waypoints[k + 1], *zero)
            if k + 1 < len(r.starts):  # at rest through the dwell
                assert r.at(0.5 * (end + r.starts[k + 1])) == (*r.waypoints[k + 1], *zero)
            # C2 at both ends, monotone in between and never past the waypoints
            for edge in (r.at(start + 1e-7), r.at(end - 1e-7)):
                assert np.allclose(edge[3:], 0.0, atol=1e-4)
            q, qd, _ = r.evaluate(np.linspace(start, end, 201))
            delta = np.subtract(r.waypoints[k + 1], r.waypoints[k])
            assert np.all(qd * delta >= 0) and np.all((q - r.waypoints[k]) * delta >= 0)
            assert np.all((r.waypoints[k + 1] - q) * delta >= 0)
        _, speed, acceleration = r.bounds()
        assert np.all(speed <= 2.5 + 1e-9) and np.all(acceleration <= 10.0 * 1.0001)


def test_the_draws_are_outside_every_training_family(draws):
    check_outside_the_families(draws)


def check_outside_the_families(draws):
    """No family holds the held-out kinds: every sine's frequency is outside every family's omega range, the
    band-limited sums have more components than a family draws, the offset sines sit outside random-sines'
    offsets (or on the paper's), and a minimum-jerk reference rests between moves, which no sum of sines
    does."""
    assert REFERENCE_FAMILIES == {"random-sines": SineFamily(), "random-sines-wide": SineFamily(offset=(-1.0, 2.0))}
    assert not set(HELDOUT_KINDS) & (set(REFERENCE_FAMILIES) | set(REFERENCES)) and "heldout" not in REFERENCE_FAMILIES
    families = list(REFERENCE_FAMILIES.values())
    assert all(BAND[0] > f.omega[1] and SLOW_SINE[1] < f.omega[0] and FAST_SINE[0] > f.omega[1] for f in families)
    narrow = REFERENCE_FAMILIES["random-sines"].offset
    for references in draws.values():
        for i, reference in enumerate(references):
            kind = heldout_kind(i)
            if kind == "minimum-jerk":
                assert not isinstance(reference, (SineReference, ChirpReference))
                dwell = np.linspace(reference.starts[0] + reference.durations[0], reference.starts[1], 50)
                assert np.all(reference.evaluate(dwell)[1] == 0.0) and np.abs(reference.evaluate(TIMES)[1]).max() > 0.5
                continue
            omegas = [om for joint in reference.components for _, om, _ in joint]
            assert all(om < f.omega[0] or om > f.omega[1] for om in omegas for f in families)
            if kind == "band-limited":
                assert all(len(joint) > f.max_components for joint in reference.components for f in families)
            else:
                assert len({joint[0][1:] for joint in reference.components}) == 1  # one omega and phase
                offsets = np.asarray(reference.offsets)
                assert np.all((offsets < narrow[0]) | (offsets > narrow[1])) or np.all(offsets == 1.0)
    paper = [r for references in draws.values() for r in references[2::3] if r.offsets == (1.0, 1.0, 1.0)]
    slow = [r for r in paper if r.components[0][0][1] < 0.8]
    assert slow and all(r.components[0][0] == (1.0, r.components[0][0][1], 0.0) for r in slow)  # 1 + sin(w t)


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: heldout_references(-1), "seed must be an integer >= 0, got -1"),
        (lambda: heldout_references(1.5), "seed must be an integer >= 0, got 1.5"),
        (lambda: heldout_references("0"), "seed must be an integer >= 0, got '0'"),
        (lambda: heldout_references(0, n=0), "n must be an integer >= 1, got 0"),
        (lambda: heldout_references(0, n=True), "n must be an integer >= 1, got True"),
        (lambda: heldout_reference(0, -2), "index must be an integer >= 0, got -2"),
        (lambda: heldout_reference(0, None), "index must be an integer >= 0, got None"),
        (lambda: heldout_kind(2.0), "index must be an integer >= 0, got 2.0"),
        (lambda: heldout_reference(0, 0, config="paper"), "config must be a ScaraRRPConfig or None, got 'paper'"),
        (lambda: heldout_reference(0, 0, config=ScaraRRPConfig(torque_limit=12.0)), r"torque_limit=\(12.0, 12.0, 12.0\)"),
        (lambda: heldout_reference(0, 0, config=ScaraRRPConfig(position_limit=2.0)), "position_limit=2.0 is below"),
        (lambda: heldout_reference(0, 0, config=ScaraRRPConfig(velocity_limit=3.0)), "velocity_limit=3.0 is below"),
        (
            lambda: heldout_reference(0, 0, config=ScaraRRPConfig(torque_limit=(100.0, 100.0, 16.7))),
            r"torque_limit=\(100.0, 100.0, 16.7\) leaves \[72.0, 72.0, 5.36\] .* still needs \(\[0.52, 0.52, 5.42\]\)",
        ),
        (lambda: MinimumJerkReference(((0, 0, 0), (1, 1, 1)), (0.0,), (0.0,)), r"durations finite and > 0.*durations=\(0.0,\)"),
        (
            lambda: MinimumJerkReference(((0, 0, 0), (1, 1, 1), (0, 0, 0)), (0.0, 0.5), (1.0, 1.0)),
            r"must end before the next one starts, got starts=\(0.0, 0.5\) and durations=\(1.0, 1.0\)",
        ),
        (lambda: MinimumJerkReference(((0, 0, math.nan),), (), ()), r"must be finite.*waypoints=\(\(0, 0, nan\),\)"),
        (lambda: MinimumJerkReference(((0, 0),), (), ()), r"3 positions.*waypoints=\(\(0, 0\),\)"),
        (lambda: MinimumJerkReference(((0, 0, 0), (1, 1, 1)), (), ()), r"a start and a duration for each move.*starts=\(\)"),
    ],
)
def test_bad_arguments_are_refused_naming_the_value(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_a_reference_at_rest_and_make_reference_take_the_new_kind():
    still = MinimumJerkReference(((0.5, -0.2, 1.0),), (), ())
    assert still.at(3.0) == (0.5, -0.2, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    q, qd, qdd = still.evaluate(np.zeros((2, 4)))
    assert q.shape == (2, 4, 3) and np.all(q == [0.5, -0.2, 1.0]) and not qd.any() and not qdd.any()
    assert [b.tolist() for b in still.bounds()] == [[0.0] * 3] * 3
    assert make_reference(still) is still


@pytest.mark.integration
def test_the_env_runs_each_kind_and_the_nominal_model_tracks_it():
    """smc-sat (the nominal model) tracks a draw of each kind from the reference without saturating, on the
    single env; the batched env gives the single env's bits on a minimum-jerk draw."""
    from sarf_gym import agents
    from sarf_gym.evaluation import episode_metrics, rollout

    for reference in heldout_references(0, n=3):
        env = gym.make("ScaraRRP-v0", reference=reference, start="reference")
        metrics = episode_metrics(rollout(env, agents.make("smc-sat", env), 0))
        assert np.max(metrics["rms_error_after_1s"]) < 5e-3 and np.max(metrics["saturation_share"]) == 0.0
        assert np.array_equal(env.unwrapped.reference.evaluate(TIMES)[0], reference.evaluate(TIMES)[0])
    reference = heldout_reference(0, 0)
    env = gym.make("ScaraRRP-v0", reference=reference, start="reference")
    venv = gym.make_vec(
        "ScaraRRP-v0", num_envs=2, vectorization_mode="vector_entry_point", reference=reference, start="reference"
    )
    obs, _ = env.reset(seed=1)
    batched, _ = venv.reset(seed=1)
    action = np.array([0.1, -0.2, 0.3], np.float32)
    for _ in range(2000):
        assert np.array_equal(obs, batched[0]) and env.observation_space.contains(obs)
        obs, reward, *_ = env.step(action)
        batched, rewards, *_ = venv.step(np.stack([action, action]))
        assert reward == rewards[0]
