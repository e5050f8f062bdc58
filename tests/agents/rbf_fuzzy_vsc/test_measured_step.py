"""The measured learning step compiled whole (``measured_step``) has the bits of the step by parts."""

import math

import numpy as np
import pytest

from sarf_gym import agents
from sarf_gym.agents.model_terms import ModelTerms
from sarf_gym.evaluation import make_eval_env, rollout
from sarf_gym.physics.backends import numba_available
from sarf_gym.physics.plant import ScaraPlant

pytestmark = pytest.mark.skipif(not numba_available(), reason="numba not installed")


def same_bits(a, b) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


def test_the_compiled_nominal_entries_are_model_terms_bits():
    """Every entry, the sign of zero and the Coulomb step at v = 0 included, on random states and times."""
    from sarf_gym.agents.rbf_fuzzy_vsc import measured_step

    rng = np.random.default_rng(5)
    plant = ScaraPlant()
    assert plant.friction_disturbance != 0  # the wobble: a t-dependent term
    terms = ModelTerms(plant)
    model, out = measured_step.model_array(terms), np.empty(11)
    entries = measured_step._entries
    for _ in range(3000):
        q = rng.uniform(-3, 3, 3)
        v = rng.standard_normal(3) * 10.0 ** rng.uniform(-8, 2) * rng.integers(0, 2, 3)  # some exactly 0
        if rng.integers(0, 4) == 0:
            v[rng.integers(0, 3)] = -0.0
        t = float(rng.choice([0.0, rng.uniform(0, 10)]))
        entries(model, q, v, t, out)
        expected = terms.entries(q.tolist(), v.tolist(), t)
        assert same_bits(out, np.array(expected)), (q, v, t)
        assert all(type(e) is float for e in expected)


def episode(scenario, start, whole: bool, monkeypatch, **kwargs):
    from sarf_gym.agents.rbf_fuzzy_vsc import measured_step

    env = make_eval_env(scenario, 0, start, horizon=1.5, max_episode_steps=1500)
    agent = agents.make("rbf-fuzzy-vsc-measured", env, **kwargs)
    agent._whole_step = whole
    calls, learn = [], measured_step.learn

    def counted(*args):  # the steps the compiled call took whole
        status = learn(*args)
        calls.append(status)
        return status

    with monkeypatch.context() as patch:
        patch.setattr(measured_step, "learn", counted)
        traj = rollout(env, agent, 0)
    events = {name: list(net.events) for name, net in agent.networks.items()}
    return traj, events, calls


def _same_trajectory(a, b) -> bool:
    fields = ("t", "q", "qd", "torque", "action", "reward")
    if not all(same_bits(getattr(a, f), getattr(b, f)) for f in fields):
        return False
    flat = lambda tel: {(k, sub): v for k, d in tel.items() for sub, v in (d.items() if isinstance(d, dict) else [(None, d)])}  # noqa: E731
    ta, tb = flat(a.telemetry), flat(b.telemetry)
    return ta.keys() == tb.keys() and all(same_bits(ta[k], tb[k]) for k in ta)


@pytest.mark.parametrize(
    "scenario, start, kwargs",
    [
        ("noisy", "reference", {}),
        ("paper-disturbed", "rest", {"learn_band": 1e9}),  # learning from the first step: networks growing
        ("paper-disturbed", "rest", {"k_d": 10.0}),  # learning from where the arm reaches the surface
        ("payload", "rest", {"learn_gravity": True, "bumpless": True, "learn_band": 1e9}),
        ("heavy-payload", "reference", {"network": {"bias": True, "influence_exponent": 1, "eps_max": 0.3}}),
    ],
)
def test_whole_episodes_have_the_bits_of_the_step_by_parts(scenario, start, kwargs, monkeypatch):
    """Every action, state, reward and telemetry array, and every growth and pruning at the same sample, with
    the networks growing and pruning (the compiled call stops there and the step goes on by parts)."""
    whole, events, calls = episode(scenario, start, True, monkeypatch, **kwargs)
    parts, parts_events, no_calls = episode(scenario, start, False, monkeypatch, **kwargs)
    assert not no_calls
    assert _same_trajectory(whole, parts)
    assert events == parts_events
    assert sum(len(e) for e in events.values()) > 5  # structural changes happened
    # the whole step ran on much of the episode (not while a network is empty, nor far from the surface: with
    # k_d = 10 from rest the first 0.7 s)
    assert calls.count(-1) > 0.4 * len(whole.action)
    assert any(status >= 0 for status in calls)  # and stopped at a structural change


def test_a_non_finite_residual_is_refused_alike_on_both_paths():
    messages = []
    for whole in (True, False):
        env = make_eval_env("paper-disturbed", 0, "reference")
        agent = agents.make("rbf-fuzzy-vsc-measured", env)
        agent._whole_step = whole
        obs, info = env.reset(seed=0)
        agent.reset()
        for _ in range(20):
            obs, _, _, _, info = env.step(agent.act(obs, info))
        agent._tau_prev = np.array([math.inf, 0.0, 0.0])  # an applied torque that is not finite
        with pytest.raises(FloatingPointError, match="non-finite torque residual") as error:
            agent.act(obs, info)
        messages.append(str(error.value))
    assert messages[0] == messages[1]


def test_the_numpy_backend_and_privileged_training_take_no_compiled_step():
    env = make_eval_env("paper-disturbed", 0, "reference")
    assert not agents.make("rbf-fuzzy-vsc-measured", env, backend="numpy")._whole_step
    assert not agents.make("rbf-fuzzy-vsc", env)._whole_step
    assert agents.make("rbf-fuzzy-vsc-measured", env)._whole_step


def test_an_integer_observation_compiles_no_second_step():
    """``split_observation`` takes integer observations; the compiled step must still see float64 states
    (an int64 state would compile ``learn`` a second time, about 10 s, for the same bits)."""
    from sarf_gym.agents.rbf_fuzzy_vsc import measured_step

    env = make_eval_env("paper-disturbed", 0, "reference")
    agent = agents.make("rbf-fuzzy-vsc-measured", env)
    obs, info = env.reset(seed=0)
    agent.reset(seed=0)
    for _ in range(5):  # every network has a neuron after the first steps: the whole step runs
        obs, *_, info = env.step(agent.act(obs, info))
    before = list(measured_step.learn.signatures)
    agent.act(np.rint(obs).astype(np.int64), info)
    assert list(measured_step.learn.signatures) == before
