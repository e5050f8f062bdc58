"""``rbf-fuzzy-vsc-measured`` holds on the smooth references where it diverged: while its EKF adjusted the
neurons' centres and widths through the torque residual (``MEASURED_NETWORK``, the controller's module
docs, "Amplitudes only"), and while it learned far from the sliding surface ("Learning near the
surface"). Two sines per joint and held-out references, from both starts."""

import numpy as np
import pytest

from sarf_gym import agents
from sarf_gym.agents.rbf_fuzzy_vsc import MEASURED_NETWORK, PAPER_NETWORK
from sarf_gym.evaluation import episode_metrics, make_eval_env, rollout
from sarf_gym.tasks.heldout import heldout_references
from sarf_gym.tasks.references import SineReference

TWO_SINE = SineReference((1.0, 1.0, 1.0), (((0.7, 1.1, 0.3), (0.2, 2.3, 1.0)),) * 3)


def env_for(reference, start, **overrides):
    if reference == "payload":  # the scenario's own reference: 0.5 kg the nominal model does not know
        return make_eval_env("payload", 0, start, **overrides)
    ref = TWO_SINE if reference == "two-sine" else heldout_references(0)[reference]
    return make_eval_env("paper-disturbed", 0, start, reference=ref, **overrides)


def test_far_from_the_surface_only_the_filters_run():
    env = make_eval_env("paper-disturbed", 0, "rest", horizon=0.05)  # |s| = lam |e| = 40 rad/s at the start
    agent = agents.make("rbf-fuzzy-vsc-measured", env)
    traj = rollout(env, agent, 0)
    assert all(net.n_samples == 0 and net.n_neurons == 0 for net in agent.networks.values())
    v = traj.qd[0]  # the q' filter followed the arm as in a learning step: v += alpha (q' - v) from q'_0
    for qd in traj.qd[1:-1]:
        v = v + agent._alpha * (qd - v)
    np.testing.assert_allclose(agent._v_filtered, v, rtol=0, atol=1e-5)  # the observation's float32 apart
    always = agents.make("rbf-fuzzy-vsc-measured", env, learn_band=1e9)
    rollout(env, always, 0)
    assert all(net.n_samples == 49 for net in always.networks.values())
    with pytest.raises(ValueError, match="learn_band must be a number or 3 finite numbers > 0, got 0"):
        agents.make("rbf-fuzzy-vsc-measured", env, learn_band=0)


@pytest.mark.integration
def test_adjusting_the_shape_through_the_torque_residual_collapses_a_width():
    # the cause: on the two-sine reference q' stands almost still near 1.3 s (its acceleration passes 0)
    # while the residual's Gamma_d = 5 sin 2t moves on; the EKF followed it by moving F's one neuron and
    # shrinking its width (0.87 -> 0.003), its 5 N m output vanished, and M took the residual through an
    # acceleration near 0 (amplitudes 0.008 -> 12 within 150 ms)
    env = env_for("two-sine", "reference", horizon=1.45)
    shaped = agents.make("rbf-fuzzy-vsc-measured", env, network={**PAPER_NETWORK, "adapt_shape": True})  # as before
    rollout(env, shaped, 0)
    assert shaped.networks["F"].widths.min() < 0.01
    assert np.abs(shaped.networks["M"].weights).max() > 1.0  # 4 kg m^2 of correction, normalised
    fixed = agents.make("rbf-fuzzy-vsc-measured", env)
    rollout(env, fixed, 0)
    grown = MEASURED_NETWORK["kappa"] * MEASURED_NETWORK["eps_max"]
    np.testing.assert_array_equal(fixed.networks["F"].widths[:1], [grown])  # the first neuron as it was grown
    assert np.abs(fixed.networks["M"].weights).max() < 0.1


@pytest.mark.integration
@pytest.mark.parametrize(
    "reference,start",
    [
        ("two-sine", "reference"),
        (1, "reference"),
        (7, "reference"),
        (10, "reference"),
        (16, "reference"),
        (19, "reference"),
        (3, "rest"),
        (9, "rest"),
        (10, "rest"),
        (12, "rest"),
        (15, "rest"),
        (18, "rest"),
        ("payload", "rest"),
    ],
)
def test_the_measured_loop_holds_where_it_diverged(reference, start):
    # before: RMS after 1 s of 7.9 (two-sine), 11.8, 9.1, non-finite and 3.3 (held-out 1, 7, 10, 19), a
    # 133 N m torque step (16); from rest steps of 76-200 N m (3, 9, 10, 18), 4.7 rad on payload, and where
    # the law does not reach (12, 15) an error that grows while the networks learn from the reaching phase
    env = env_for(reference, start)
    m = episode_metrics(rollout(env, agents.make("rbf-fuzzy-vsc-measured", env), 0))
    if start == "reference":
        assert m["rms_error_after_1s"].max() < 1.5e-3 and m["max_torque_step_after_50ms"].max() < 5.0
    else:  # the paper's law reaches slowly from rest (K = 20 N m and no k_d): held to the nominal law's pace
        nominal = episode_metrics(rollout(env, agents.make("fuzzy-vsc-nominal", env), 0))
        assert m["rms_error_after_1s"].max() < 1.2 * nominal["rms_error_after_1s"].max()
        assert m["max_torque_step_after_50ms"].max() < 20.0
