"""friction_scale, disturbance_amplitude and disturbance_frequency: they change the true arm's F and Gamma_d
(not the nominal model), act in the single and the batched env alike (bit-equal), leave the defaults' bits
as they were, and bad values are refused by name."""

import math

import gymnasium as gym
import numpy as np
import pytest
from test_vector_env import assert_steps_equal, batched, singles

import sarf_gym  # noqa: F401
from sarf_gym.physics.plant import PAPER_PLANT
from sarf_gym.tasks.scenarios import ScaraRRPConfig, make_config

BACKENDS = ["numba", "numpy"]
CHANGED = {"friction_scale": 2.5, "disturbance_amplitude": 20.0, "disturbance_frequency": 11.0}


def make(**kwargs):
    return gym.make("ScaraRRP-v0", **kwargs).unwrapped


def test_the_defaults_are_the_paper_arm_as_before():
    cfg = make_config()
    assert (cfg.friction_scale, cfg.disturbance_amplitude, cfg.disturbance_frequency) == (1.0, 5.0, 2.0)
    # the true arm as it was built before these options existed, field for field
    assert cfg.true_plant() == PAPER_PLANT.replace(m2=PAPER_PLANT.m2 + 0.001)
    assert make_config(**{k: v for k, v in zip(CHANGED, (1.0, 5.0, 2.0))}) == cfg


def test_friction_scale_multiplies_the_true_friction_only():
    env = make(friction_scale=2.5)
    default = make()
    qd, t = np.array([0.7, -0.3, 0.0]), 0.37
    np.testing.assert_allclose(env.plant.friction(qd, t), 2.5 * default.plant.friction(qd, t), rtol=1e-15)
    assert env.plant.viscous == 30.0 and env.plant.coulomb == 0.05 and env.plant.friction_disturbance == 7.5
    assert env.nominal_plant == default.nominal_plant  # the controller's model does not know the error
    assert make(friction_scale=2.5, friction=False).plant.viscous == 0.0


def test_the_disturbance_is_amplitude_times_sine_of_frequency_t():
    env = make(disturbance_amplitude=20.0, disturbance_frequency=11.0, disturbance_sign=-1)
    t = 0.41
    np.testing.assert_array_equal(env.plant.disturbance(t), np.full(3, -20.0 * math.sin(11.0 * t)))
    assert env.nominal_plant.disturbance_amplitude == 0.0
    assert make(disturbance_amplitude=20.0, disturbance=False).plant.disturbance_amplitude == 0.0


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("name", list(CHANGED))
def test_each_option_moves_the_arm(name, backend):
    """The same actions from the same state end elsewhere with the option changed: it reaches the kernel."""
    action = np.array([0.3, -0.2, 0.1], np.float32)
    ends = []
    for options in ({}, {name: CHANGED[name]}):
        env = make(backend=backend, start="reference", **options)
        env.reset(seed=0)
        for _ in range(300):
            env.step(action)
        ends.append(np.concatenate([env.q, env.qd]))
    assert np.max(np.abs(ends[1] - ends[0])) > 1e-4


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize(
    "kw",
    [
        {"scenario": "paper-disturbed", "start": "reference", **CHANGED},
        {"scenario": "noisy", "start": "random", "friction_scale": 0.0, "disturbance_amplitude": 40.0},
        {"scenario": "randomised", "disturbance_frequency": 30.0, "friction_scale": 4.0, "disturbance_sign": -1},
    ],
    ids=["all-three", "frictionless-strong", "randomised-fast"],
)
def test_the_batched_env_is_bit_equal_to_single_envs_with_the_options(kw, backend):
    n = 4
    venv = batched(n, backend=backend, horizon=0.3, **kw)
    sync = singles(n, horizon=0.3, **kw)
    np.testing.assert_array_equal(venv.reset(seed=5)[0], sync.reset(seed=5)[0])
    rng = np.random.default_rng(1)
    for _ in range(400):  # past the horizon: autoreset too
        a = rng.uniform(-1.2, 1.2, (n, 3)).astype(np.float32)
        assert_steps_equal(venv.step(a), sync.step(a))


@pytest.mark.parametrize(
    "options, message",
    [
        ({"friction_scale": -0.1}, "friction_scale must be a finite number >= 0, got -0.1"),
        ({"friction_scale": math.inf}, "friction_scale must be a finite number >= 0, got inf"),
        ({"friction_scale": True}, "friction_scale must be a finite number >= 0, got True"),
        ({"disturbance_amplitude": -5.0}, "disturbance_amplitude must be a finite number >= 0, got -5.0"),
        ({"disturbance_frequency": "2"}, "disturbance_frequency must be a finite number >= 0, got '2'"),
        ({"disturbance_frequency": math.nan}, "disturbance_frequency must be a finite number >= 0, got nan"),
    ],
)
def test_bad_values_are_refused_by_name(options, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        ScaraRRPConfig(**options)


def test_a_plant_with_its_own_disturbance_keeps_it_unless_the_options_contradict_it():
    own = PAPER_PLANT.replace(disturbance_amplitude=3.0, disturbance_frequency=4.0)
    cfg = make_config(plant=own)
    assert (cfg.disturbance_amplitude, cfg.disturbance_frequency) == (3.0, 4.0)
    assert cfg.true_plant().disturbance_amplitude == 3.0 and cfg.true_plant().disturbance_frequency == 4.0
    assert make_config(plant=own, disturbance_amplitude=3.0).disturbance_amplitude == 3.0
    with pytest.raises(ValueError, match="disturbance_amplitude=7.0 contradicts the plant's own disturbance_amplitude=3.0"):
        make_config(plant=own, disturbance_amplitude=7.0)
