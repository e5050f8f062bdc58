"""Bad input at every public entry point, as a table: each row is refused up front with an error that names
the value given (and what is allowed), and changes no state. Entry points: env options (``gym.make``),
reset options and seeds, ``step`` (single and batched), ``make_vec``, ``agents.make`` and each agent's
keyword arguments, ``SB3Agent.load``, and the evaluation and training CLIs (usage error, exit 2, no
traceback)."""

from __future__ import annotations

import json
import pickle
import shutil
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import sarf_gym  # noqa: F401
from sarf_gym import agents
from sarf_gym.envs.scara_rrp import ScaraRRPEnv
from sarf_gym.envs.scara_rrp_vector import ScaraRRPVectorEnv
from sarf_gym.tasks.references import SineFamily

ROOT = Path(__file__).resolve().parents[2]
NAN, INF = float("nan"), float("inf")


def make(**options):
    return gym.make("ScaraRRP-v0", **options)


def stepped(action):
    env = make()
    env.reset(seed=0)
    return env.step(action)


def reset(**kwargs):
    return make().reset(**kwargs)


def vec_step(actions, n=2):
    venv = ScaraRRPVectorEnv(n)
    venv.reset(seed=0)
    return venv.step(actions)


def vec_reset(**kwargs):
    return ScaraRRPVectorEnv(3).reset(**kwargs)


def agent(name, **kwargs):
    return agents.make(name, make(), **kwargs)


# (entry point, call, the text the message must hold: the value given, or a named part of it)
ENV_OPTIONS = [
    ("dt=0", lambda: make(dt=0), "dt must be a finite number > 0, got 0"),
    ("dt='0.001'", lambda: make(dt="0.001"), "got '0.001'"),
    ("dt=True", lambda: make(dt=True), "dt must be a finite number > 0, got True"),
    ("horizon=-1", lambda: make(horizon=-1), "got -1"),
    ("horizon/dt too many steps", lambda: make(horizon=1e300, dt=1e-300), "1e+300 s / 1e-300 s"),
    ("substeps=1.5", lambda: make(substeps=1.5), "substeps must be an integer >= 1, got 1.5"),
    ("substeps=True", lambda: make(substeps=True), "got True"),
    ("disturbance=1", lambda: make(disturbance=1), "disturbance must be True or False, got 1"),
    ("disturbance_sign=0", lambda: make(disturbance_sign=0), "disturbance_sign must be +1 or -1, got 0"),
    ("friction='yes'", lambda: make(friction="yes"), "got 'yes'"),
    ("mass_uncertainty=-0.8", lambda: make(mass_uncertainty=-0.8), "mass_uncertainty must be a finite number > -0.8, got -0.8"),
    ("payload=nan", lambda: make(payload=NAN), "payload must be a finite number >= 0, got nan"),
    (
        "payload=1e30 (singular M)",
        lambda: make(payload=1e30),
        "payload=1e+30 and mass_uncertainty=0.001 make the arm's mass matrix numerically singular",
    ),
    (
        "torque_limit=[1, 2]",
        lambda: make(torque_limit=[1, 2]),
        "torque_limit must be a number or 3 finite numbers > 0, got [1, 2]",
    ),
    ("torque_limit='100'", lambda: make(torque_limit="100"), "got '100'"),
    ("torque_limit=[1, [2, 3]]", lambda: make(torque_limit=[1, [2, 3]]), "got [1, [2, 3]]"),
    ("position_noise=-1", lambda: make(position_noise=-1), "position_noise must be a finite number >= 0, got -1"),
    ("velocity_noise=inf", lambda: make(velocity_noise=INF), "got inf"),
    ("reward_weights={'pos': 1}", lambda: make(reward_weights={"pos": 1}), "unknown reward_weights key(s) ['pos']"),
    (
        "reward_weights position=-1",
        lambda: make(reward_weights={"position": -1}),
        "reward_weights['position'] must be a finite number >= 0, got -1",
    ),
    ("reward_weights=[1]", lambda: make(reward_weights=[1]), "got [1]"),
    ("reward_weights overflow", lambda: make(reward_weights={"position": 1e305}), "can make the reward overflow"),
    ("reference='moon'", lambda: make(reference="moon"), "got 'moon'"),
    ("start='left'", lambda: make(start="left"), "start must be one of ['rest', 'reference', 'random', 'mixed'], got 'left'"),
    ("start_noise=inf", lambda: make(start_noise=INF), "start_noise must be a finite number >= 0, got inf"),
    (
        "start_noise past the box",
        lambda: make(position_limit=3.0, start_noise=3.25),
        "start='rest' with start_noise=3.25 draws |q0| up to 3.25",
    ),
    (
        "position_limit=1e39",
        lambda: make(position_limit=1e39),
        "position_limit must be a finite number > 0 and <= 3.4028234663852886e+38, got 1e+39",
    ),
    ("velocity_limit=1e300", lambda: make(velocity_limit=1e300), "got 1e+300"),
    ("velocity_limit=0", lambda: make(velocity_limit=0), "velocity_limit must be a finite number > 0"),
    ("plant='paper'", lambda: make(plant="paper"), "plant must be a sarf_gym.physics.plant.ScaraPlant, got str"),
    ("scenario='mars'", lambda: make(scenario="mars"), "unknown scenario 'mars'"),
    ("render_mode='x'", lambda: ScaraRRPEnv(render_mode="x"), "got 'x'"),
    ("unknown option", lambda: make(dtt=1), "got an unexpected keyword argument 'dtt'"),
    # the learning formulation (issue 10)
    ("reward='LOG'", lambda: make(reward="LOG"), "reward must be one of ['quadratic', 'log'], got 'LOG'"),
    ("reward=['log']", lambda: make(reward=["log"]), "got ['log']"),
    ("reward_sigma=0", lambda: make(reward="log", reward_sigma=0), "reward_sigma must be a finite number > 0, got 0"),
    ("reward_sigma='0.01'", lambda: make(reward_sigma="0.01"), "got '0.01'"),
    ("reward_sigma=1e-309 (log overflows)", lambda: make(reward="log", reward_sigma=1e-309), "reward='log', reward_sigma=1e-309"),
    ("reward_scale=-1", lambda: make(reward_scale=-1), "reward_scale must be a finite number > 0, got -1"),
    ("reward_scale=True", lambda: make(reward_scale=True), "reward_scale must be a finite number > 0, got True"),
    ("reward_scale=1e308 (overflows)", lambda: make(reward_scale=1e308), "reward_scale=1e+308"),
    (
        "reward overflows before its scale",
        lambda: make(reward_weights={"position": 0.0, "velocity": 1e300}, velocity_limit=2023.0, reward_scale=0.25, horizon=0.04),
        "reward_scale=0.25, position_limit=100.0, velocity_limit=2023.0 and 40 steps can make the reward overflow",
    ),
    (
        "reward_weights increment=-1",
        lambda: make(reward_weights={"increment": -1}),
        "reward_weights['increment'] must be a finite number >= 0, got -1",
    ),
    ("reward_weights increment='1'", lambda: make(reward_weights={"increment": "1"}), "got '1'"),
    ("tracking_features=1", lambda: make(tracking_features=1), "tracking_features must be True or False, got 1"),
    (
        "observe_previous_action='yes'",
        lambda: make(observe_previous_action="yes"),
        "observe_previous_action must be True or False, got 'yes'",
    ),
    (
        "observe_error_integral=1",
        lambda: make(tracking_features=True, observe_error_integral=1),
        "observe_error_integral must be True or False, got 1",
    ),
    (
        "observe_error_integral without features",
        lambda: make(observe_error_integral=True),
        "observe_error_integral=True needs tracking_features=True",
    ),
    ("error_integral_time=0", lambda: make(error_integral_time=0), "error_integral_time must be a finite number > 0, got 0"),
    (
        "error_integral_time=nan",
        lambda: make(error_integral_time=float("nan")),
        "error_integral_time must be a finite number > 0, got nan",
    ),
    (
        "error_integral_time='1'",
        lambda: make(error_integral_time="1"),
        "error_integral_time must be a finite number > 0, got '1'",
    ),
    (
        "feature_scales='11'",
        lambda: make(feature_scales="11"),
        "feature_scales must be two finite numbers > 0 (error, velocity error), got '11'",
    ),
    ("feature_scales=(0.1,)", lambda: make(feature_scales=(0.1,)), "got (0.1,)"),
    ("feature_scales={0.1: 1, 0.2: 2}", lambda: make(feature_scales={0.1: 1, 0.2: 2}), "got {0.1: 1, 0.2: 2}"),
    ("feature_scales=(0.02, -1)", lambda: make(feature_scales=(0.02, -1)), "got (0.02, -1)"),
    (
        "feature_scales 5e-324 (overflows)",
        lambda: make(tracking_features=True, feature_scales=(0.02, 5e-324)),
        "feature_scales=(0.02, 5e-324) are too small",
    ),
    (
        "mass_randomisation='00'",
        lambda: make(mass_randomisation="00"),
        "mass_randomisation must be two finite numbers >= 0 (kg on m2, m3), got '00'",
    ),
    ("mass_randomisation=0.1", lambda: make(mass_randomisation=0.1), "got 0.1"),
    ("mass_randomisation=(True, False)", lambda: make(mass_randomisation=(True, False)), "got (True, False)"),
    ("mass_randomisation=['0.1', '0.1']", lambda: make(mass_randomisation=["0.1", "0.1"]), "got ['0.1', '0.1']"),
    (
        "mass_randomisation=(0.9, 0)",
        lambda: make(mass_randomisation=(0.9, 0)),
        "mass_randomisation (0.9, 0.0) could make m2 or m3 <= 0",
    ),
    (
        "reference_start_share=1.5",
        lambda: make(reference_start_share=1.5),
        "reference_start_share must be a number in [0, 1], got 1.5",
    ),
    ("reference_start_share=nan", lambda: make(reference_start_share=NAN), "got nan"),
    ("reference_start_share='0.5'", lambda: make(reference_start_share="0.5"), "got '0.5'"),
    (
        "reference='random-sines', torque_limit=10",
        lambda: make(reference="random-sines", torque_limit=10),
        "torque_limit=(10.0, 10.0, 10.0) is too small for reference='random-sines'",
    ),
    (
        "scenario='randomised', torque_limit=(100, 100, 16)",
        lambda: make(scenario="randomised", torque_limit=(100, 100, 16)),
        "torque_limit=(100.0, 100.0, 16.0) is too small",
    ),
    (
        "random-sines start past the box",
        lambda: make(reference="random-sines", start="random", position_limit=2.6),
        "start='random' with start_noise=0.0 draws |q0| up to 3",
    ),
    (
        "start='mixed' past the box",
        lambda: make(start="mixed", position_limit=2.2),
        "start='mixed' with start_noise=0.0 draws |q0| up to 2.5",
    ),
    (
        "SineFamily(max_components=0)",
        lambda: make(reference=SineFamily(max_components=0)),
        "SineFamily.max_components must be an integer >= 1, got 0",
    ),
    (
        "SineFamily(omega=(7.5, 0.8))",
        lambda: SineFamily(omega=(7.5, 0.8)),
        "SineFamily.omega must be (low, high) with low <= high, got (7.5, 0.8)",
    ),
    (
        "SineFamily(omega=(0, 0))",
        lambda: SineFamily(omega=(0.0, 0.0)),
        "SineFamily.omega must be 2 finite numbers > 0, got (0.0, 0.0)",
    ),
    ("SineFamily(amplitude=(nan, 1))", lambda: SineFamily(amplitude=(NAN, 1.0)), "got (nan, 1.0)"),
    ("SineFamily(offset='01')", lambda: SineFamily(offset="01"), "SineFamily.offset must be 2 finite numbers, got '01'"),
    (
        "SineFamily(paper_share='x')",
        lambda: SineFamily(paper_share="x"),
        "SineFamily.paper_share must be a finite number >= 0 and <= 1, got 'x'",
    ),
    (
        "SineFamily(max_speed=-1)",
        lambda: SineFamily(max_speed=-1.0),
        "SineFamily.max_speed must be a finite number > 0, got -1.0",
    ),
    (
        "reference='sweep'",
        lambda: make(reference="sweep"),
        "reference must be one of ['chirp', 'multi-sine', 'paper', 'random-sines', 'random-sines-wide']",
    ),
]
RESETS = [
    ("options='random'", lambda: reset(options="random"), "reset options must be None or a dict with keys among"),
    ("options=[('start', 'rest')]", lambda: reset(options=[("start", "rest")]), "got [('start', 'rest')]"),
    ("start='left'", lambda: reset(options={"start": "left"}), "got 'left'"),
    (
        "start_noise=-1",
        lambda: reset(options={"start_noise": -1}),
        "reset option start_noise must be a finite number >= 0, got -1",
    ),
    ("q0=[1, 2]", lambda: reset(options={"q0": [1, 2]}), "reset option q0 must be 3 finite numbers, got [1, 2]"),
    ("q0='abc'", lambda: reset(options={"q0": "abc"}), "got 'abc'"),
    ("q0=['1', '2', '3']", lambda: reset(options={"q0": ["1", "2", "3"]}), "got ['1', '2', '3']"),
    ("qd0=[nan, 0, 0]", lambda: reset(options={"qd0": [NAN, 0, 0]}), "got [nan, 0, 0]"),
    ("q0 outside the box", lambda: reset(options={"q0": [1000.0, 0, 0]}), "q0=(1000.0, 0.0, 0.0)"),
    (
        "start_noise past the box",
        lambda: reset(options={"start": "random", "start_noise": 99.0}),
        "start='random' with start_noise=99.0 draws |q0| up to 101.5",
    ),
    ("unknown reset option", lambda: reset(options={"foo": 1}), "unknown reset option(s) ['foo']"),
    (
        "start='mixed' past the box",
        lambda: reset(options={"start": "mixed", "start_noise": 98.0}),
        "start='mixed' with start_noise=98.0 draws |q0| up to 100.5",
    ),
    ("seed=-1", lambda: reset(seed=-1), "reset seed must be None or an integer >= 0, got -1"),
    ("seed='0'", lambda: reset(seed="0"), "got '0'"),
    ("seed=1.5", lambda: reset(seed=1.5), "got 1.5"),
]
STEPS = [
    ("action 'abc'", lambda: stepped("abc"), "got 'abc'"),
    ("action b'abc'", lambda: stepped(b"abc"), "got b'abc'"),
    ("action ['0.5'] * 3", lambda: stepped(["0.5"] * 3), "got ['0.5', '0.5', '0.5']"),
    ("action of strings", lambda: stepped(np.array(["a", "b", "c"])), "got array(['a', 'b', 'c']"),
    ("action of objects", lambda: stepped(np.array([0.1, None, 0.2], dtype=object)), "got array([0.1, None, 0.2]"),
    ("action None", lambda: stepped(None), "got None"),
    ("action nan", lambda: stepped(np.array([NAN, 0, 0], np.float32)), "action must be finite, got array([nan"),
    ("action inf", lambda: stepped([INF, 0.0, 0.0]), "got array([inf,  0.,  0.])"),
    ("action shape (4,)", lambda: stepped(np.zeros(4, np.float32)), "got shape (4,)"),
    ("action shape (1, 3)", lambda: stepped(np.zeros((1, 3), np.float32)), "got shape (1, 3)"),
    ("batched shape (3,)", lambda: vec_step(np.zeros(3, np.float32)), "actions must have shape (2, 3), got (3,)"),
    ("batched strings", lambda: vec_step(np.array([["a"] * 3] * 2)), "actions must be real numbers, got dtype <U1"),
    (
        "batched nan",
        lambda: vec_step(np.array([[0, 0, 0], [0, NAN, 0]], np.float32)),
        "action of env 1 must be finite, got array([ 0., nan,  0.]",
    ),
    ("batched reset_mask list", lambda: vec_reset(options={"reset_mask": [True, False, True]}), "got [True, False, True]"),
    ("batched seeds [0, -1, 2]", lambda: vec_reset(seed=[0, -1, 2]), "got [0, -1, 2]"),
    ("batched options 'random'", lambda: vec_reset(options="random"), "got 'random'"),
    ("batched q0 strings", lambda: vec_reset(options={"q0": ["1", "2", "3"]}), "got ['1', '2', '3']"),
]
MAKE_VEC = [
    ("num_envs=0", lambda: ScaraRRPVectorEnv(0), "num_envs must be an integer >= 1, got 0"),
    ("num_envs=2.5", lambda: gym.make_vec("ScaraRRP-v0", num_envs=2.5, vectorization_mode="vector_entry_point"), "got 2.5"),
    (
        "backend='gpu'",
        lambda: ScaraRRPVectorEnv(2, backend="gpu"),
        "backend must be one of ['auto', 'numba', 'numpy'], got 'gpu'",
    ),
    ("autoreset_mode='never'", lambda: ScaraRRPVectorEnv(2, autoreset_mode="never"), "got 'never'"),
    (
        "max_episode_steps=0",
        lambda: ScaraRRPVectorEnv(2, max_episode_steps=0),
        "max_episode_steps must be None or an integer >= 1, got 0",
    ),
    ("render_mode='human'", lambda: ScaraRRPVectorEnv(2, render_mode="human"), "got 'human'"),
    (
        "make_vec unknown option",
        lambda: gym.make_vec("ScaraRRP-v0", num_envs=2, vectorization_mode="vector_entry_point", dtt=1),
        "argument 'dtt'",
    ),
    (
        "make_vec reward='l1'",
        lambda: gym.make_vec("ScaraRRP-v0", num_envs=2, vectorization_mode="vector_entry_point", reward="l1"),
        "got 'l1'",
    ),
    ("make_vec feature_scales='11'", lambda: ScaraRRPVectorEnv(2, feature_scales="11"), "got '11'"),
    (
        "make_vec random-sines torque_limit=10",
        lambda: ScaraRRPVectorEnv(2, reference="random-sines", torque_limit=10),
        "torque_limit=(10.0, 10.0, 10.0) is too small",
    ),
    (
        "make_vec position_limit=1e39",
        lambda: gym.make_vec("ScaraRRP-v0", num_envs=2, vectorization_mode="vector_entry_point", position_limit=1e39),
        "got 1e+39",
    ),
]
AGENTS = [
    ("unknown agent", lambda: agent("nope"), "unknown agent 'nope'; known agents: ['rbf-fuzzy-vsc'"),
    ("agent name 3", lambda: agent(3), "unknown agent 3"),
    ("agent on Pendulum", lambda: agents.make("pd", gym.make("Pendulum-v1")), "agents drive one ScaraRRP-v0 env"),
    ("agent on a vector env", lambda: agents.make("pd", ScaraRRPVectorEnv(2)), "a vector env"),
    (
        "unknown kwarg",
        lambda: agent("smc-sign", k_p=1),
        "agent 'smc-sign' got unknown keyword argument(s) ['k_p']; allowed: ['lam'",
    ),
    ("preset unknown kwarg", lambda: agent("smc-sat", s_scale=1), "agent 'smc-sat' got unknown keyword argument(s) ['s_scale']"),
    ("pd k_p=-1", lambda: agent("pd", k_p=-1), "k_p must be a number or 3 finite numbers > 0, got -1"),
    ("pd k_p='400'", lambda: agent("pd", k_p="400"), "got '400'"),
    ("pd k_v=[1, 2]", lambda: agent("pd", k_v=[1, 2]), "k_v must be a number or 3 finite numbers >= 0, got [1, 2]"),
    ("computed-torque k_p=nan", lambda: agent("computed-torque", k_p=NAN), "got nan"),
    ("smc-sign lam=0", lambda: agent("smc-sign", lam=0), "lam must be a number or 3 finite numbers > 0, got 0"),
    ("smc-sign k_max=-1", lambda: agent("smc-sign", k_max=-1), "k_max must be a number or 3 finite numbers >= 0, got -1"),
    ("smc-sign switching='tanh'", lambda: agent("smc-sign", switching="tanh"), "switching must be 'sign' or 'sat', got 'tanh'"),
    ("smc-sat boundary=0", lambda: agent("smc-sat", boundary=0), "boundary must be a number or 3 finite numbers > 0, got 0"),
    ("fuzzy s_scale=0", lambda: agent("fuzzy-vsc-nominal", s_scale=0), "s_scale must be a number or 3 finite numbers > 0, got 0"),
    ("fuzzy ds_scale='x'", lambda: agent("fuzzy-vsc-nominal", ds_scale="x"), "got 'x'"),
    ("rbf training='x'", lambda: agent("rbf-fuzzy-vsc", training="x"), "training must be 'privileged' or 'measured', got 'x'"),
    (
        "rbf learn_gravity=1",
        lambda: agent("rbf-fuzzy-vsc", learn_gravity=1),
        "learn_gravity must be True, False or None (the training mode's default), got 1",
    ),
    ("rbf network={'foo': 1}", lambda: agent("rbf-fuzzy-vsc", network={"foo": 1}), "unknown network hyperparameter(s) ['foo']"),
    (
        "rbf filter_time=-1",
        lambda: agent("rbf-fuzzy-vsc-measured", filter_time=-1),
        "filter_time must be a finite number >= 0, got -1",
    ),
    ("rbf-kd k_d=-1", lambda: agent("rbf-fuzzy-vsc-kd", k_d=-1), "k_d must be a number or 3 finite numbers >= 0, got -1"),
    (
        "rbf-ls learner='x'",
        lambda: agent("rbf-fuzzy-vsc-ls", learner="x"),
        "learner must be one of ['paper', 'joint-ls'], got 'x'",
    ),
    ("rbf sample_memory=-1", lambda: agent("rbf-fuzzy-vsc", sample_memory=-1), "sample_memory must be an integer >= 1, got -1"),
    ("rbf bumpless=2", lambda: agent("rbf-fuzzy-vsc", bumpless=2), "got 2"),
    (
        "fuzzy-nominal-kd unknown kwarg",
        lambda: agent("fuzzy-vsc-nominal-kd", learner="paper"),
        "agent 'fuzzy-vsc-nominal-kd' got unknown keyword argument(s) ['learner']",
    ),
    ("smc-dob filter_time=-1", lambda: agent("smc-dob", filter_time=-1), "filter_time must be a finite number >= 0, got -1"),
    ("smc-integral k_max=-1", lambda: agent("smc-integral", k_max=-1), "k_max must be a number or 3 finite numbers > 0, got -1"),
    (
        "smc-integral unknown kwarg",
        lambda: agent("smc-integral", boundary=0.1),
        "agent 'smc-integral' got unknown keyword argument(s) ['boundary']",
    ),
    ("register name ''", lambda: agents.register("", lambda env: None), "agent name must be a non-empty string, got ''"),
    ("register factory 3", lambda: agents.register("x", 3), "got 3"),
    ("predict of a list", lambda: agent("pd").predict([0.0] * 15), "got list"),
    ("predict of strings", lambda: agent("pd").predict(np.array(["0"] * 15)), "dtype <U1"),
]
TABLE = ENV_OPTIONS + RESETS + STEPS + MAKE_VEC + AGENTS


@pytest.mark.parametrize("what, call, named", TABLE, ids=[row[0] for row in TABLE])
def test_bad_input_is_refused_with_the_value_named(what, call, named):
    with pytest.raises((ValueError, TypeError)) as info:
        call()
    assert named in str(info.value), f"{what}: {info.value}"


@pytest.mark.parametrize(
    "options",
    [
        {"scenario": "noisy", "start": "random"},
        {
            "scenario": "randomised",
            "tracking_features": True,
            "observe_previous_action": True,
            "observe_error_integral": True,
            "reward": "log",
            "position_noise": 1e-3,
        },
    ],
    ids=["noisy", "randomised-formulation"],
)
def test_a_refused_step_or_reset_changes_nothing(options):
    env = make(**options)
    env.reset(seed=3)
    env.step(np.full(3, 0.5))
    base = env.unwrapped
    before = (base._state, base._k, base._previous, base.np_random.bit_generator.state, base.reference, base.plant)
    for bad in ("abc", [NAN, 0, 0], np.zeros(4)):
        with pytest.raises(ValueError):
            env.step(bad)
    for kwargs in (
        {"options": "random"},
        {"seed": -1},
        {"options": {"start_noise": -1}},
        {"options": {"q0": "abc"}},
        {"options": {"q0": [1e3, 0, 0]}},
        {"seed": 5, "options": {"qd0": [1e9, 0, 0]}},
    ):
        with pytest.raises(ValueError):
            env.reset(**kwargs)
    assert (base._state, base._k, base._previous, base.np_random.bit_generator.state, base.reference, base.plant) == before


def test_a_refused_batched_reset_changes_nothing():
    venv = ScaraRRPVectorEnv(3, scenario="randomised", tracking_features=True, position_noise=1e-3)
    obs, _ = venv.reset(seed=3)
    venv.step(np.full((3, 3), 0.5))

    def state():
        return (
            venv._q.copy(),
            venv._qd.copy(),
            venv._k.copy(),
            venv._previous.copy(),
            list(venv.references),
            list(venv.plants),
            [rng.bit_generator.state for rng in venv._rngs],
        )

    before = state()
    for kwargs in (
        {"options": {"start_noise": 99.0}},
        {"seed": [0, 1, -1]},
        {"options": {"q0": [[1e3, 0, 0]] * 3}},
        {"seed": 5, "options": {"qd0": np.array([[0, 0, 0], [0, 0, 0], [1e9, 0, 0]])}},
    ):
        with pytest.raises(ValueError):
            venv.reset(**kwargs)
    after = state()
    for a, b in zip(before, after):
        np.testing.assert_equal(a, b)


def test_numpy_scalars_are_numbers_and_flags():
    """numpy floats and bools are accepted where Python ones are (they were refused as "not a number")."""
    config = make(
        reward="log",
        reward_sigma=np.float32(0.5),
        reward_scale=np.float64(2.0),
        tracking_features=np.True_,
        reference_start_share=np.float32(0.25),
        mass_randomisation=np.array([0.1, 0.2]),
        feature_scales=np.array([0.01, 0.1], np.float32),
    ).unwrapped.config
    assert (config.reward_sigma, config.reward_scale, config.reference_start_share) == (0.5, 2.0, 0.25)
    assert config.tracking_features is True and config.mass_randomisation == (0.1, 0.2)
    assert all(type(v) is float for v in (*config.feature_scales, config.reward_sigma, config.reference_start_share))


# --- SB3Agent.load ------------------------------------------------------------------------------------------
MODELS = ROOT / "agents" / "models"


@pytest.fixture(scope="module")
def saved():
    pytest.importorskip("stable_baselines3")
    # the small-batch labels of each algorithm (ppo's and sac's retired to agents/retired/)
    return {algo: next(MODELS.parent.glob(f"*/{algo}-tracking/randomised/seed0")) for algo in ("ppo", "sac", "td3")}


def copy_agent(src: Path, dst: Path, **meta_changes) -> Path:
    """A copy of a saved agent with its metadata changed, the manifest rewritten to match: the loader's checks of
    the content, past its checksums (which any edit fails)."""
    from sarf_gym.rl.agent_files import rehash

    shutil.copytree(src, dst)
    meta = json.loads((dst / "metadata.json").read_text())
    meta.update(meta_changes)
    (dst / "metadata.json").write_text(json.dumps(meta))
    rehash(dst)
    return dst


LOAD_CASES = [
    ("algo 'sac' for a PPO policy", "ppo", {"algo": "sac"}, None, "holds a 'ppo' policy, but its metadata.json says algo 'sac'"),
    ("algo 'a2c'", "ppo", {"algo": "a2c"}, None, "algo must be one of ['ppo', 'sac', 'td3', 'ppo_lstm'], got 'a2c'"),
    ("action_repeat 0", "ppo", {"action_repeat": 0}, None, "action_repeat must be an integer >= 1, got 0"),
    ("action_repeat -1", "sac", {"action_repeat": -1}, None, "got -1"),
    ("action_repeat 'ten'", "td3", {"action_repeat": "ten"}, None, "got 'ten'"),
    ("action_repeat 5 against ActionRepeat(10)", "ppo", {"action_repeat": 5}, None, "got 5"),
    ("seed -1", "ppo", {"seed": -1}, None, "seed must be an integer >= 0, got -1"),
    ("label 7", "ppo", {"label": 7}, None, "label must be a non-empty string, got 7"),
    ("residual base 'nope'", "ppo", {"residual": {"base": "nope", "scale": 0.2}}, None, "residual must be null or"),
    ("residual scale 0", "ppo", {"residual": {"base": "pd", "scale": 0}}, None, "scale is a finite number > 0"),
    ("normalizer holds other keys", "ppo", {}, ("normalizer.json", b'{"obs_rms": 1}'), "must be a JSON object of format"),
    ("normalizer negative variance", "ppo", {}, ("normalizer.json", "var"), "variances are >= 0"),
    ("normalizer empty", "ppo", {}, ("normalizer.json", b""), "corrupt normalisation file"),
    ("weights empty", "sac", {}, ("policy.safetensors", b""), "empty (0 bytes)"),
    ("weights not safetensors", "td3", {}, ("policy.safetensors", b"not a safetensors file"), "not a safetensors file"),
    ("weights of another net", "td3", {}, ("policy.safetensors", "sac"), "does not fit the policy"),
    ("metadata not an object", "ppo", None, ("metadata.json", b"[1, 2]"), "must be a JSON object, got list"),
]
#: SB3's pickled files, loaded with trust_pickle=True: the zip's structure is checked before anything is unpickled.
PICKLED_CASES = [
    ("algo 'sac' for a PPO zip", "ppo", {"algo": "sac"}, None, "holds a ppo model, but its metadata.json says algo 'sac'"),
    (
        "vecnormalize holds a dict",
        "ppo",
        {},
        ("vecnormalize.pkl", pickle.dumps({"obs_rms": 1})),
        "holds a dict, not the stable_baselines3 VecNormalize",
    ),
    ("vecnormalize empty", "ppo", {}, ("vecnormalize.pkl", b""), "corrupt normalisation file"),
    ("model.zip empty", "sac", {}, ("model.zip", b""), "empty (0 bytes)"),
    ("model.zip not a zip", "td3", {}, ("model.zip", b"not a zip"), "not a zip archive"),
]


def _replacement(path: Path, name: str, content, saved) -> bytes:
    """The bytes ``content`` stands for: as given, a normaliser with a negative variance, or another agent's weights."""
    if content == "var":
        stats = json.loads((path / name).read_text())
        stats["obs_rms"]["var"][0] = -1.0
        return json.dumps(stats).encode()
    if content == "sac":
        return (saved["sac"] / name).read_bytes()
    return content


@pytest.mark.parametrize("what, algo, meta, replace, named", LOAD_CASES, ids=[c[0] for c in LOAD_CASES])
def test_a_bad_saved_agent_is_refused_naming_the_file_and_value(saved, tmp_path, what, algo, meta, replace, named):
    from sarf_gym.rl.agent_files import rehash
    from sarf_gym.rl.sb3_agent import SB3Agent

    path = copy_agent(saved[algo], tmp_path / "agent", **(meta or {}))
    if replace is not None:
        (path / replace[0]).write_bytes(_replacement(path, *replace, saved))
        rehash(path, [replace[0]])
    with pytest.raises(ValueError) as info:
        SB3Agent.load(path, env=make())
    assert named in str(info.value) and str(path) in str(info.value), f"{what}: {info.value}"


@pytest.mark.parametrize("what, algo, meta, replace, named", PICKLED_CASES, ids=[c[0] for c in PICKLED_CASES])
def test_a_bad_pickled_agent_is_refused_naming_the_file_and_value(saved, pickled_agent, what, algo, meta, replace, named):
    import warnings

    from sarf_gym.rl.sb3_agent import SB3Agent

    path = pickled_agent(saved[algo])
    meta_file = path / "metadata.json"
    meta_file.write_text(json.dumps({**json.loads(meta_file.read_text()), **(meta or {})}))
    if replace is not None:
        (path / replace[0]).write_bytes(replace[1])
    with warnings.catch_warnings(), pytest.raises(ValueError) as info:
        warnings.filterwarnings("ignore", r".*\(trust_pickle=True\)", UserWarning)
        SB3Agent.load(path, env=make(), trust_pickle=True)
    assert named in str(info.value) and str(path) in str(info.value), f"{what}: {info.value}"


def test_load_takes_sb3s_order_and_the_old_one_with_a_warning(saved):
    from sarf_gym.rl.sb3_agent import SB3Agent

    env = make()
    new = SB3Agent.load(saved["td3"], env=env)
    with pytest.warns(DeprecationWarning, match=r"use SB3Agent.load\(path, env=env\)"):
        old = SB3Agent.load(env, saved["td3"])
    obs, _ = env.reset(seed=0)
    np.testing.assert_array_equal(new.act(obs, None), old.act(obs, None))
    with pytest.raises(ValueError, match="needs env"):
        SB3Agent.load(saved["td3"])
    with pytest.raises(ValueError, match="path must be a directory .*got 3"):
        SB3Agent.load(3, env=env)


# --- the CLIs: a usage error (exit 2), the value named, no traceback, before any work -------------------------
EVALUATE = [
    (["--seeds", "0", "-1"], "argument --seeds: must be an integer >= 0, got -1"),
    (["--seeds", "x"], "got 'x'"),
    (["--seeds", "0", "0"], "--seeds names 0 more than once"),
    (["--agents", "nope"], "unknown agent 'nope'"),
    (["--agents", "pd", "pd"], "--agents names pd more than once"),
    (["--scenarios", "moon"], "unknown scenario 'moon'"),
    (["--starts", "left"], "invalid choice: 'left'"),
    (["--out", "README.md"], "--out 'README.md': exists and is not a directory"),
    (["--out", "README.md/sub"], "README.md is a file, not a directory"),
    (["--out", "."], "which are not results"),
    (["--models", "/nonexistent-sarf"], "--models '/nonexistent-sarf' is not a directory"),
]


@pytest.mark.parametrize("argv, named", EVALUATE, ids=[" ".join(a) for a, _ in EVALUATE])
def test_evaluation_cli_refuses_bad_arguments_before_any_work(argv, named, capsys, monkeypatch):
    from sarf_gym.evaluation import cli

    monkeypatch.chdir(ROOT)
    monkeypatch.setattr(cli, "run_episodes", lambda *a, **k: pytest.fail("work started"))
    with pytest.raises(SystemExit) as info:
        cli.main(argv, root=ROOT)
    err = capsys.readouterr().err
    assert info.value.code == 2 and named in err and "Traceback" not in err, err


def test_evaluation_cli_refuses_a_corrupt_saved_agent_up_front(tmp_path, capsys, saved):
    from sarf_gym.evaluation import cli

    copy_agent(saved["ppo"], tmp_path / "models" / "ppo" / "paper-disturbed" / "seed0")
    (tmp_path / "models" / "ppo" / "paper-disturbed" / "seed0" / "policy.safetensors").write_bytes(b"")
    with pytest.raises(SystemExit) as info:
        cli.main(["--agents", "ppo-tracking", "--models", str(tmp_path / "models"), "--out", str(tmp_path / "r")])
    err = capsys.readouterr().err
    assert info.value.code == 2 and "policy.safetensors fails its checksum" in err
    (tmp_path / "models" / "ppo" / "paper-disturbed" / "seed0" / "metadata.json").write_text("{")
    with pytest.raises(SystemExit):
        cli.main(["--models", str(tmp_path / "models"), "--out", str(tmp_path / "r")])
    assert "corrupt agent metadata" in capsys.readouterr().err and not (tmp_path / "r").exists()


TRAIN = [
    (["--algo", "ppo", "--seed", "-1"], "argument --seed: must be an integer >= 0, got -1"),
    (["--algo", "ppo", "--timesteps", "0"], "argument --timesteps: must be an integer >= 1, got 0"),
    (["--algo", "ppo", "--eval-freq", "-5"], "got -5"),
    (["--algo", "ppo", "--residual", "nope"], "invalid choice: 'nope'"),
    (["--algo", "ppo", "--residual-scale", "nan"], "argument --residual-scale: must be a finite number > 0, got 'nan'"),
    (
        ["--algo", "ppo", "--residual", "rbf-fuzzy-vsc", "--batched"],
        "--batched trains a residual only on a base that needs no info",
    ),
    (["--algo", "sac", "--label", "pd"], "label 'pd' is a classical agent's name"),
    (["--algo", "sac", "--label", "../x"], "got '../x'"),
    (["--algo", "sac", "--label", "ppo-tracking-64envs"], "label 'ppo-tracking-64envs' already holds ppo agents"),
    (["--algo", "ppo", "--out", "README.md"], "--out 'README.md' exists and is not a directory"),
    (["--algo", "a2c"], "invalid choice: 'a2c'"),
    (["--algo", "ppo", "--scenario", "moon"], "invalid choice: 'moon'"),
    (["--algo", "ppo", "--hyperparams", "nope"], "--hyperparams: no hyperparameters 'nope': no file"),
    (["--algo", "ppo", "--hyperparams", "nope", "--batched"], "known: ['ppo', 'ppo-residual-fuzzy-vsc-nominal-kd'"),
    (
        ["--algo", "ppo", "--hyperparams", "ppo-tracking-integral"],
        "ppo-tracking-integral.yml: observe_error_integral with an action repeat of 10 trains only on the batched env",
    ),
    (
        ["--algo", "sac", "--hyperparams", "ppo-tracking", "--batched", "--label", "sac-probe"],
        "ppo-tracking.yml gives sac (SAC) unknown keyword argument(s) ['clip_range', 'gae_lambda', 'n_epochs']; it takes ['action_noise'",
    ),
    (
        ["--algo", "ppo", "--hyperparams", "sac-tracking", "--label", "ppo-probe"],
        "sac-tracking.yml gives ppo (PPO) unknown keyword argument(s) ['buffer_size', 'gradient_steps', 'learning_starts', 'tau', 'train_freq']",
    ),
]


@pytest.mark.parametrize("argv, named", TRAIN, ids=[" ".join(a) for a, _ in TRAIN])
def test_training_cli_refuses_bad_arguments_before_any_work(argv, named, capsys, monkeypatch):
    training = pytest.importorskip("sarf_gym.rl.training")
    monkeypatch.chdir(ROOT)
    monkeypatch.setattr(training, "train", lambda *a, **k: pytest.fail("work started"))
    with pytest.raises(SystemExit) as info:
        training.main(argv, root=ROOT)
    err = capsys.readouterr().err
    assert info.value.code == 2 and named in err and "Traceback" not in err, err


ALGO_KWARGS = [
    ("seed", "ppo", {"seed": 3}, "x.yml gives ppo (PPO) unknown keyword argument(s) ['seed']; it takes ['batch_size'"),
    ("_init_setup_model", "sac", {"_init_setup_model": False}, "unknown keyword argument(s) ['_init_setup_model']"),
    ("n_epoch (a typo)", "ppo", {"n_epoch": 5}, "['n_epoch']"),
    (
        "policy_kwargs key",
        "td3",
        {"policy_kwargs": "dict(net_arch=[64, 64], log_std_init=-1.0)"},
        "x.yml gives td3's policy unknown policy_kwargs ['log_std_init']; it takes ['activation_fn'",
    ),
    ("policy_kwargs use_sde (PPO sets it)", "ppo", {"policy_kwargs": {"use_sde": True}}, "unknown policy_kwargs ['use_sde']"),
    ("policy_kwargs a list", "ppo", {"policy_kwargs": "[64, 64]"}, "x.yml: policy_kwargs must be a dict, got [64, 64]"),
    (
        "policy 'LstmPolicy'",
        "ppo",
        {"policy": "LstmPolicy"},
        "x.yml: policy 'LstmPolicy' is not one of ppo's ['CnnPolicy', 'MlpPolicy', 'MultiInputPolicy']",
    ),
]


@pytest.mark.parametrize("what, algo, entries, named", ALGO_KWARGS, ids=[row[0] for row in ALGO_KWARGS])
def test_a_yamls_algorithm_arguments_are_checked_against_the_constructor(what, algo, entries, named):
    training = pytest.importorskip("sarf_gym.rl.training")
    kwargs = training.split_hyperparams({"n_timesteps": 100, **entries}, algo)[0]
    with pytest.raises(ValueError) as info:
        training.check_algo_kwargs(algo, kwargs, "x.yml")
    assert named in str(info.value), f"{what}: {info.value}"


def test_smooth_ppo_takes_ppos_arguments_and_its_own():
    training = pytest.importorskip("sarf_gym.rl.training")
    kwargs = training.split_hyperparams({"n_timesteps": 100, "n_epochs": 5, "policy_smoothness": {}}, "ppo")[0]
    assert training.model_class("ppo", kwargs).__name__ == "SmoothPPO"
    training.check_algo_kwargs("ppo", kwargs, "x.yml")
    with pytest.raises(ValueError, match=r"gives ppo \(SmoothPPO\) unknown keyword argument\(s\) \['tau'\]"):
        training.check_algo_kwargs("ppo", {**kwargs, "tau": 0.01}, "x.yml")


def yaml_commands() -> list[list[str]]:
    """Each committed YAML's own command: the ``sarf-train`` line of its header (seed 0), else ``--algo NAME``."""
    commands = []
    for path in sorted((ROOT / "sarf_gym" / "rl" / "hyperparams").glob("*.yml")):
        line = next((line for line in path.read_text().splitlines() if line.startswith("# sarf-train ")), None)
        commands.append(line[len("# sarf-train ") :].replace(" N", " 0").split() if line else ["--algo", path.stem])
    return commands


@pytest.mark.parametrize("argv", yaml_commands(), ids=" ".join)
def test_every_committed_yaml_passes_the_training_cli_checks(argv, monkeypatch):
    training = pytest.importorskip("sarf_gym.rl.training")
    calls = []
    monkeypatch.setattr(training, "train", lambda *a, **k: calls.append(k["hyperparams"]))
    assert training.main(argv, root=ROOT) == 0 and len(calls) == 1


MODELS_DIR, README = str(ROOT / "agents" / "models"), str(ROOT / "README.md")
SWEEP = [
    (
        [
            "grid",
            "--algos",
            "ppo",
            "--seeds",
            "-1",
            "--timesteps",
            "0",
            "--checkpoint-freq",
            "-5",
            "--cpus",
            "0",
            "--max-failures",
            "-1",
        ],
        "argument --seeds: must be an integer >= 0, got -1",
    ),
    (["grid", "--seeds", "0", "0"], "--seeds names 0 more than once"),
    (["grid", "--algos", "ppo", "ppo"], "--algos names ppo more than once"),
    (["grid", "--seeds", "x"], "argument --seeds: must be an integer >= 0, got 'x'"),
    (["grid", "--timesteps", "0"], "argument --timesteps: must be an integer >= 1, got 0"),
    (["grid", "--checkpoint-freq", "-5"], "argument --checkpoint-freq: must be an integer >= 0, got -5"),
    (["grid", "--cpus", "0"], "argument --cpus: must be an integer >= 1, got 0"),
    (["grid", "--cpus", "4", "--address", "auto"], "--cpus 4 sizes a local Ray instance; with --address auto"),
    (["grid", "--max-concurrent", "0"], "argument --max-concurrent: must be an integer >= 1, got 0"),
    (["grid", "--max-failures", "-2"], "argument --max-failures: must be an integer >= -1, got -2"),
    (["grid", "--eval-freq", "0"], "argument --eval-freq: must be an integer >= 1, got 0"),
    (["search", "--algo", "ppo", "--trials", "0"], "argument --trials: must be an integer >= 1, got 0"),
    (["search", "--algo", "ppo", "--seed", "-1"], "argument --seed: must be an integer >= 0, got -1"),
    (["search", "--algo", "ppo", "--yaml", "nope"], "no hyperparameters 'nope': no file"),
    (
        ["search", "--algo", "ppo", "--yaml", "sac-tracking"],
        "ppo label 'sac-tracking-search' on randomised: sac-tracking.yml gives ppo (PPO) unknown keyword argument(s) ['buffer_size'",
    ),
    (["grid", "--labels", "x:timesteps=0"], "ppo label 'x' on paper-disturbed: timesteps must be an integer >= 1, got 0"),
    (["grid", "--labels", "x:eval_freq=-5"], "eval_freq must be an integer >= 1, got -5"),
    (["grid", "--labels", "x:residual_scale=0"], "residual_scale must be a finite number > 0, got 0.0"),
    (
        ["grid", "--labels", "x:batched=maybe"],
        "label option 'batched=maybe' in 'x:batched=maybe': 'maybe' is not a valid batched",
    ),
    (["grid", "--labels", "x:yaml=nope"], "ppo label 'x' on paper-disturbed: nope.yml: no hyperparameters 'nope'"),
    (["grid", "--labels", "x:residual=nope"], "residual must be one of ['rbf-fuzzy-vsc'"),
    (["grid", "--labels", "x", "x:timesteps=5"], "--labels names x more than once"),
    (
        ["grid", "--algos", "ppo", "sac", "--labels", "x"],
        "label 'x' would hold ppo and sac agents; a label groups the seeds of one algorithm",
    ),
    (["grid", "--labels", "x:epochs=3"], "label option 'epochs=3' in 'x:epochs=3': use key=value"),
    (
        ["grid", "--algos", "ppo", "--hyperparams", "n_epoch:3"],
        "ppo.yml with --hyperparams gives ppo (PPO) unknown keyword argument(s) ['n_epoch']",
    ),
    (["grid", "--hyperparams", "n_epochs:["], "hyperparameter 'n_epochs:[': '[' is not a YAML value"),
    (["grid", "--hyperparams", "n_epochs=3"], "hyperparameter 'n_epochs=3': use key:value"),
    (["grid", "--name", "../x"], "sweep name must be letters, digits, '.', '_' or '-' (not first), got '../x'"),
    (["grid", "--storage", README], f"storage {README!r} exists and is not a directory"),
    (["grid", "--out", README], f"out {README!r} exists and is not a directory"),
    (
        ["grid", "--algos", "sac", "--labels", "ppo-tracking-64envs", "--out", MODELS_DIR],
        "sac label 'ppo-tracking-64envs' on paper-disturbed: sac.yml: label 'ppo-tracking-64envs' already holds ppo agents",
    ),
    (
        ["record-tuning", "/nonexistent-sarf.json", MODELS_DIR + "/td3-tracking"],
        "No such file or directory: '/nonexistent-sarf.json'",
    ),
]


@pytest.mark.parametrize("argv, named", SWEEP, ids=[" ".join(a) for a, _ in SWEEP])
def test_sweep_cli_refuses_bad_arguments_before_any_work(argv, named, tmp_path, capsys, monkeypatch):
    """A usage error (exit 2) naming the value, before the sweep's state is written or Ray is contacted."""
    pytest.importorskip("sarf_gym.rl.training")
    from sarf_gym.rl import sweep

    monkeypatch.setattr(sweep, "connect", lambda *a, **k: pytest.fail("Ray contacted"))
    monkeypatch.setattr(sweep, "_make_tuner", lambda *a, **k: pytest.fail("Tune started"))
    kind, *rest = argv
    # the row's own --out or --storage comes after these, and argparse keeps the last
    own = [] if kind == "record-tuning" else ["--storage", str(tmp_path / "storage"), "--out", str(tmp_path / "models")]
    with pytest.raises(SystemExit) as info:
        sweep.main([kind, *own, *rest], root=tmp_path)
    err = capsys.readouterr().err
    assert info.value.code == 2 and named in err and "Traceback" not in err, err
    assert list(tmp_path.iterdir()) == []


def test_a_sweep_name_that_holds_another_sweep_is_a_usage_error_and_changes_nothing(tmp_path, capsys, monkeypatch):
    pytest.importorskip("sarf_gym.rl.training")
    from sarf_gym.rl import sweep

    monkeypatch.setattr(sweep, "connect", lambda *a, **k: pytest.fail("Ray contacted"))
    common = ["--storage", str(tmp_path / "storage"), "--out", str(tmp_path / "models"), "--name", "mine"]
    spec = sweep.spec_from_args(sweep.build_parser("sarf-sweep").parse_args(["grid", "--algos", "ppo", "--seeds", "0"]))
    sweep._claim(tmp_path / "storage" / "mine", spec)
    record = tmp_path / "storage" / "mine" / "sarf_sweep" / "spec.json"
    before = record.read_text()
    with pytest.raises(SystemExit) as info:
        sweep.main(["grid", *common, "--algos", "ppo", "--seeds", "0", "1"], root=tmp_path)
    err = capsys.readouterr().err
    assert info.value.code == 2 and "sweep 'mine' in " in err and "was started with other trials" in err, err
    assert record.read_text() == before and not (tmp_path / "models").exists()


# the benchmarks (python -m sarf_gym.benchmarks.NAME) and baselines/table2_tracker.py: module, argv, text named
BENCHMARK_WORK = {
    "baseline": ["measure"],
    "env_step": ["steps_per_second"],
    "evaluate": ["run"],
    "observation_noise": ["rate"],
    "run_all": ["run_benchmarks"],
    "sb3_fps": ["fps"],
    "sweep": ["measure_overhead", "per_trial_costs"],
    "vector_env": ["rate", "ppo_fps"],
    "table2_tracker": ["tracker_report"],
}
BENCHMARKS = [
    ("baseline", ["--agents", "pd"], "argument --agents: invalid choice: 'pd' (choose from 'rbf-fuzzy-vsc', 'rbf-fuzzy-vsc-kd'"),
    ("baseline", ["--agents", "smc-dob"], "invalid choice: 'smc-dob'"),
    ("baseline", ["--agents", "nope"], "invalid choice: 'nope'"),
    ("baseline", ["--agents", "rbf-fuzzy-vsc", "rbf-fuzzy-vsc"], "--agents names rbf-fuzzy-vsc more than once"),
    ("baseline", ["--repeats", "0"], "argument --repeats: must be an integer >= 1, got 0"),
    ("baseline", ["--horizon", "0"], "argument --horizon: must be a finite number >= 0.001, got '0'"),
    ("baseline", ["--horizon", "nan"], "got 'nan'"),
    ("env_step", ["--steps", "0"], "argument --steps: must be an integer >= 1, got 0"),
    ("env_step", ["--repeats", "-1"], "argument --repeats: must be an integer >= 1, got -1"),
    ("evaluate", ["--workers", "0"], "argument --workers: must be an integer >= 1, got 0"),
    ("evaluate", ["--workers", "1", "1"], "--workers names 1 more than once"),
    ("observation_noise", ["--envs", "0"], "argument --envs: must be an integer >= 1, got 0"),
    ("observation_noise", ["--seconds", "0"], "argument --seconds: must be a finite number > 0, got '0'"),
    ("observation_noise", ["--repeats", "0"], "argument --repeats: must be an integer >= 1, got 0"),
    (
        "observation_noise",
        ["--backends", "gpu"],
        "argument --backends: invalid choice: 'gpu' (choose from 'auto', 'numba', 'numpy')",
    ),
    ("run_all", ["--out", "/"], "--out '/': a file to write (or - for stdout), not a directory"),
    ("run_all", ["--out", "README.md/table.md"], "not below a file"),
    ("sb3_fps", ["--steps", "0"], "argument --steps: must be an integer >= 1, got 0"),
    ("sb3_fps", ["--algos", "a2c"], "argument --algos: invalid choice: 'a2c' (choose from 'ppo', 'sac', 'td3', 'ppo_lstm')"),
    ("sweep", ["--timesteps", "1"], "argument --timesteps: must be an integer >= 2, got 1"),
    ("sweep", ["--machines", "0"], "argument --machines: must be an integer >= 1, got 0"),
    ("sweep", ["--no-measure", "--machines", "8", "8"], "--machines names 8 more than once"),
    ("vector_env", ["--sizes", "0"], "argument --sizes: must be an integer >= 1, got 0"),
    ("vector_env", ["--sizes", "8", "8"], "--sizes names 8 more than once"),
    ("vector_env", ["--sync-max", "0"], "argument --sync-max: must be an integer >= 1, got 0"),
    ("vector_env", ["--seconds", "-1"], "argument --seconds: must be a finite number > 0, got '-1'"),
    ("vector_env", ["--ppo-envs", "0"], "argument --ppo-envs: must be an integer >= 1, got 0"),
    ("vector_env", ["--ppo-steps", "0"], "argument --ppo-steps: must be an integer >= 1, got 0"),
    ("table2_tracker", ["--scenario", "nope"], "argument --scenario: invalid choice: 'nope' (choose from 'paper-nominal'"),
]


def benchmark_module(name):
    if name == "table2_tracker":  # a script of the checkout, not a module of the package
        import importlib.util

        spec = importlib.util.spec_from_file_location("table2_tracker", ROOT / "baselines" / "table2_tracker.py")
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return module
    import importlib

    return importlib.import_module(f"sarf_gym.benchmarks.{name}")


@pytest.mark.parametrize("name, argv, named", BENCHMARKS, ids=[f"{n} {' '.join(a)}" for n, a, _ in BENCHMARKS])
def test_benchmark_clis_refuse_bad_arguments_before_any_work(name, argv, named, capsys, monkeypatch):
    module = benchmark_module(name)
    monkeypatch.chdir(ROOT)
    for work in BENCHMARK_WORK[name]:
        monkeypatch.setattr(module, work, lambda *a, **k: pytest.fail("work started"))
    with pytest.raises(SystemExit) as info:
        module.main(argv)
    err = capsys.readouterr().err
    assert info.value.code == 2 and named in err and "Traceback" not in err, err


ENTRY_POINTS = [
    ("baselines/evaluate.py", ["--seeds", "0", "-1"], "got -1"),
    ("agents/train.py", ["--algo", "ppo", "--seed", "-1"], "got -1"),
    ("agents/train.py", ["--algo", "ppo", "--hyperparams", "nope"], "no hyperparameters 'nope'"),
    ("baselines/table2_tracker.py", ["--scenario", "nope"], "invalid choice: 'nope'"),
    ("benchmarks/bench_baseline.py", ["--agents", "pd"], "invalid choice: 'pd'"),
]


@pytest.mark.integration
def test_the_entry_points_exit_2_without_a_traceback():
    for script, argv, named in ENTRY_POINTS:
        result = subprocess.run([sys.executable, script, *argv], cwd=ROOT, capture_output=True, text=True, check=False)
        assert result.returncode == 2 and named in result.stderr and "Traceback" not in result.stderr, result.stderr


def test_count_of_inputs_tried():
    """The number the notes quote (rows of the tables above)."""
    total = (
        len(TABLE)
        + len(LOAD_CASES)
        + len(EVALUATE)
        + len(TRAIN)
        + len(ALGO_KWARGS)
        + len(SWEEP)
        + len(BENCHMARKS)
        + len(ENTRY_POINTS)
    )
    print(f"\nbad inputs tried: {total}")
    assert total >= 100
