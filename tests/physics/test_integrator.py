"""The integrator: order of convergence, energy conservation, and the fast path against the reference."""

import math

import numpy as np
import pytest

from sarf_gym.physics.integrator import integrate, make_scalar_stepper, rk4_step
from sarf_gym.physics.plant import PAPER_PLANT

Q0 = np.array([0.3, -0.8, 0.2])
QD0 = np.array([2.0, -3.0, 1.0])
TORQUE = np.array([20.0, -10.0, 8.0])


def final_state(plant, h, duration=1.0, torque=TORQUE, q0=Q0, qd0=QD0):
    q, qd = integrate(plant, q0, qd0, torque, 0.0, duration, h)
    return np.concatenate([q, qd])


def observed_order(plant, steps=(8e-3, 4e-3, 2e-3, 1e-3), **kw):
    reference = final_state(plant, steps[-1] / 8, **kw)
    errors = [np.abs(final_state(plant, h, **kw) - reference).max() for h in steps]
    orders = [math.log2(errors[i] / errors[i + 1]) for i in range(len(errors) - 1)]
    return errors, orders


def test_rk4_converges_with_order_four_on_the_smooth_dynamics():
    # viscous friction and the time-varying disturbances on, Coulomb off (the only non-smooth term)
    plant = PAPER_PLANT.replace(coulomb=0.0)
    errors, orders = observed_order(plant, steps=(4e-3, 2e-3, 1e-3, 5e-4))
    assert errors[-1] < 1e-10
    for p in orders:
        assert 3.85 < p < 4.25, (errors, orders)
    assert orders[-1] < orders[0]  # tending to 4 from above: the asymptotic regime


def test_rk4_converges_at_first_order_through_coulomb_velocity_reversals():
    # the torque opposes every initial velocity: all three joints reverse once. The sign frozen over a
    # step is wrong for part of the reversing step, a velocity error of at most 2 coulomb h / m each.
    errors, orders = observed_order(PAPER_PLANT, torque=np.array([-30.0, 20.0, -12.0]), steps=(4e-3, 2e-3, 1e-3, 5e-4))
    assert errors[2] < 2 * PAPER_PLANT.coulomb * 1e-3 / 0.07  # the bound at h = 1 ms
    assert errors[2] < 5e-6
    for p in orders:
        assert 0.8 < p < 1.3, (errors, orders)


def test_energy_is_conserved_without_friction_disturbance_and_torque():
    plant = PAPER_PLANT.without_friction().without_disturbance()
    e0 = plant.energy(Q0, QD0)
    drifts = []
    for h in (4e-3, 2e-3, 1e-3):
        q, qd = integrate(plant, Q0, QD0, np.zeros(3), 0.0, 5.0, h)
        drifts.append(abs(plant.energy(q, qd) - e0))
    assert drifts[-1] < 1e-8 * abs(e0) + 1e-9, drifts
    assert drifts[0] / drifts[-1] > 8.0, drifts  # drift shrinks like a high power of h
    # and without energy conservation the check would fail: friction dissipates
    q, qd = integrate(PAPER_PLANT.without_disturbance(), Q0, QD0, np.zeros(3), 0.0, 5.0, 1e-3)
    assert abs(PAPER_PLANT.energy(q, qd) - e0) > 1.0


def test_work_energy_balance_with_torque_and_friction():
    """Energy change equals the work of torque, friction and disturbance (trapezoid on a fine grid)."""
    plant = PAPER_PLANT.replace(coulomb=0.0)
    h = 1e-4
    q, qd = Q0.copy(), QD0.copy()
    e0 = plant.energy(q, qd)
    work = 0.0

    def power(t, qd):
        return float(qd @ (TORQUE - plant.friction(qd, t) - plant.disturbance(t)))

    p_prev = power(0.0, qd)
    for k in range(5000):
        q, qd = rk4_step(plant, q, qd, TORQUE, k * h, h)
        p_now = power((k + 1) * h, qd)
        work += 0.5 * h * (p_prev + p_now)
        p_prev = p_now
    assert plant.energy(q, qd) - e0 == pytest.approx(work, rel=1e-5)


@pytest.mark.parametrize("substeps", [1, 4])
@pytest.mark.parametrize("plant", [PAPER_PLANT, PAPER_PLANT.replace(disturbance_sign=-1.0, m2=1.3)])
def test_the_compiled_period_gives_the_bits_of_python_floats(plant, substeps):
    """The single env's numba backend against its reference: the same transcription on Python floats, bit for
    bit, on ordinary states, at sign(0) and on states whose step overflows (both non-finite there; Python's
    math raises at an infinite argument where numba returns NaN, and the env treats both as divergence)."""
    rng = np.random.default_rng(11)
    python = make_scalar_stepper(plant, 1e-3, substeps)
    compiled = make_scalar_stepper(plant, 1e-3, substeps, compiled=True)
    for scale in (1.0, 1e3, 1e150):
        for _ in range(300):
            state = rng.uniform(-3, 3, 6) * np.r_[1.0, 1.0, 1.0, scale, scale, scale]
            state[rng.integers(3, 6)] = 0.0
            args = (*state.tolist(), *rng.uniform(-80, 80, 3).tolist(), float(rng.uniform(0, 5)))
            try:
                expected = python(*args)
            except (ValueError, ZeroDivisionError):
                expected = None
            got = compiled(*args)
            if expected is None or not all(np.isfinite(expected)):
                assert not all(np.isfinite(got))
            else:
                assert got == expected
    with pytest.raises(ValueError, match="vectorised .* or compiled"):
        make_scalar_stepper(plant, 1e-3, substeps, vectorised=True, compiled=True)


@pytest.mark.parametrize("substeps", [1, 4])
@pytest.mark.parametrize("plant", [PAPER_PLANT, PAPER_PLANT.replace(disturbance_sign=-1.0, m2=1.3)])
def test_scalar_fast_path_matches_the_numpy_reference(plant, substeps):
    rng = np.random.default_rng(7)
    dt = 1e-3
    step = make_scalar_stepper(plant, dt, substeps)
    for _ in range(200):
        q = rng.uniform(-3, 3, 3)
        qd = rng.uniform(-4, 4, 3)
        qd[rng.integers(0, 3)] = 0.0  # exercise sign(0) = 0
        tau = rng.uniform(-80, 80, 3)
        t = float(rng.uniform(0, 5))
        fast = np.array(step(*q.tolist(), *qd.tolist(), *tau.tolist(), t))
        ref_q, ref_qd = q, qd
        for j in range(substeps):
            ref_q, ref_qd = rk4_step(plant, ref_q, ref_qd, tau, t + j * dt / substeps, dt / substeps)
        np.testing.assert_allclose(fast, np.concatenate([ref_q, ref_qd]), rtol=1e-12, atol=1e-12)


def test_batched_rk4_equals_one_arm_at_a_time():
    rng = np.random.default_rng(3)
    q = rng.uniform(-3, 3, (16, 3))
    qd = rng.uniform(-4, 4, (16, 3))
    tau = rng.uniform(-80, 80, (16, 3))
    t = rng.uniform(0, 5, 16)
    bq, bqd = rk4_step(PAPER_PLANT, q, qd, tau, t, 1e-3)
    for i in range(16):
        sq, sqd = rk4_step(PAPER_PLANT, q[i], qd[i], tau[i], t[i], 1e-3)
        np.testing.assert_array_equal(bq[i], sq)
        np.testing.assert_array_equal(bqd[i], sqd)
