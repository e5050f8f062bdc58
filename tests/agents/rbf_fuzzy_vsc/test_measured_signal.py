"""The measured training signal's compiled arithmetic has the numpy reference's bits (``measured_signal``)."""

import numpy as np
import pytest

from sarf_gym import agents
from sarf_gym.agents.rbf_fuzzy_vsc import measured_signal
from sarf_gym.agents.rbf_fuzzy_vsc.controller import _F_MAP, _G_MAP, _MEASURED_CONSTANTS, _NO_PRIOR
from sarf_gym.evaluation import make_eval_env
from sarf_gym.physics.backends import numba_available

pytestmark = pytest.mark.skipif(not numba_available(), reason="numba not installed")


def same_bits(a, b) -> bool:
    """Equal to the last bit, the sign of zero included (np.array_equal takes -0.0 for 0.0)."""
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


def random_sample(rng):
    scale = 10.0 ** rng.uniform(-6, 3)  # accelerations span decades: differenced, filtered noise
    vec = lambda n: rng.standard_normal(n) * scale * rng.integers(0, 2, n)  # noqa: E731  (some entries exactly 0)
    return dict(
        q=rng.uniform(-1, 3, 3),
        qd=vec(3),
        v_prev=vec(3),
        tau_filtered=vec(3) * 20,
        tau_prev=vec(3) * 20,
        alpha=float(rng.uniform(0.01, 1.0)),
        dt=1e-3,
    )


def test_the_filtered_sample_and_the_residual_are_the_references_bits():
    compiled, reference = measured_signal.select("numba"), measured_signal.NUMPY
    assert compiled.backend == "numba"
    rng = np.random.default_rng(11)
    for _ in range(3000):
        s = random_sample(rng)
        sample = compiled.filtered_sample(*s.values(), _MEASURED_CONSTANTS)
        expected = reference.filtered_sample(*s.values(), _MEASURED_CONSTANTS)
        assert all(same_bits(a, b) for a, b in zip(sample, expected))
        v, tau, _, _, _, map_c, map_m = expected
        nominal = rng.standard_normal(10) * 10.0 ** rng.uniform(-3, 2)
        priors = [rng.standard_normal(n) for n in (4, 3, 3)]
        prior_g = rng.standard_normal(1) if rng.integers(0, 2) else _NO_PRIOR
        args = (tau, nominal, -4.9, map_m, map_c, _F_MAP, _G_MAP, *priors, prior_g, _MEASURED_CONSTANTS)
        residual = reference.torque_residual(*args)
        assert same_bits(compiled.torque_residual(*args), residual)
        for h, prior in ((map_m, priors[0]), (map_c, priors[1]), (_F_MAP, priors[2])):
            posterior = prior + rng.standard_normal(len(prior)) * 1e-3
            assert same_bits(compiled.seen_through(residual, h, prior), reference.seen_through(residual, h, prior))
            assert same_bits(
                compiled.left_after(residual, h, posterior, prior), reference.left_after(residual, h, posterior, prior)
            )


def test_the_agent_takes_the_transcription_of_its_backend():
    env = make_eval_env("paper-disturbed", 0, "reference")
    assert agents.make("rbf-fuzzy-vsc-measured", env, backend="numpy")._measured_glue is measured_signal.NUMPY
    assert agents.make("rbf-fuzzy-vsc-measured", env, backend="numba")._measured_glue.backend == "numba"
    with pytest.raises(ValueError, match="backend must be one of"):
        agents.make("rbf-fuzzy-vsc-measured", env, backend="cuda")


def test_a_non_finite_sample_stays_non_finite_on_both():
    s = random_sample(np.random.default_rng(0))
    s["qd"][1] = np.inf
    for glue in (measured_signal.NUMPY, measured_signal.select("numba")):
        v, tau, *_ = glue.filtered_sample(*s.values(), _MEASURED_CONSTANTS)
        assert np.isinf(v[1]) and np.all(np.isfinite(tau))


def episode(scenario, start, glue, **kwargs):
    env = make_eval_env(scenario, 0, start, horizon=1.5, max_episode_steps=1500)
    agent = agents.make("rbf-fuzzy-vsc-measured", env, **kwargs)
    agent._measured_glue = glue
    agent._whole_step = False  # by parts, each part on the transcription under test (the whole step: test_measured_step)
    obs, info = env.reset(seed=0)
    agent.reset()
    actions, estimates, done = [], [], False
    while not done:
        action = agent.act(obs, info)
        actions.append(action)
        estimates.append(repr(agent.telemetry["M_hat"]) + repr(agent.telemetry["F_hat"]))
        obs, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
    return np.array(actions), estimates, {name: net.n_grown for name, net in agent.networks.items()}


@pytest.mark.parametrize(
    "scenario, start, kwargs",
    [
        ("noisy", "reference", {}),
        ("paper-disturbed", "rest", {"learn_band": 1e9}),  # learning from the first step: networks growing
        ("paper-disturbed", "rest", {"k_d": 10.0}),  # learning from where the arm reaches the surface
        ("payload", "rest", {"learn_gravity": True, "bumpless": True, "learn_band": 1e9}),
    ],
)
def test_the_measured_agent_acts_with_the_same_bits_on_either_transcription(scenario, start, kwargs):
    """Whole episodes, with the networks growing and pruning: the compiled signal changes no action."""
    compiled = episode(scenario, start, measured_signal.select("numba"), **kwargs)
    reference = episode(scenario, start, measured_signal.NUMPY, **kwargs)
    assert same_bits(compiled[0], reference[0])
    assert compiled[1] == reference[1] and compiled[2] == reference[2]
    assert sum(compiled[2].values()) > 3  # the episode exercised growth
