"""The plant is tested as physics: structure of M and C, an independent Lagrangian derivation, the
paper's printed numbers, and the bookkeeping of friction, disturbance and mass changes."""

import numpy as np
import pytest
import sympy as sp

from sarf_gym.physics.plant import PAPER_PLANT, ScaraPlant

rng = np.random.default_rng(12345)
Q = rng.uniform(-4, 4, size=(200, 3))
QD = rng.uniform(-5, 5, size=(200, 3))


def test_printed_coefficients_are_reproduced_by_the_physical_parameters():
    p = PAPER_PLANT
    assert p.a == pytest.approx(2.1240, abs=1e-12)
    assert 2 * p.b == pytest.approx(1.44, abs=1e-12)
    assert p.c == pytest.approx(184 / 375, abs=1e-12)
    assert round(p.c, 4) == 0.4907
    assert p.gravity(np.zeros(3))[2] == pytest.approx(-4.9)
    m = p.mass_matrix([0.0, 0.0, 0.0])
    assert m[0, 0] == pytest.approx(2.1240 + 1.44)
    assert m[0, 1] == pytest.approx(-0.4907 - 0.72, abs=1e-4)


def test_mass_matrix_is_symmetric_positive_definite_for_every_q2():
    q2 = np.linspace(-np.pi, np.pi, 2001)
    q = np.stack([np.zeros_like(q2), q2, np.zeros_like(q2)], axis=-1)
    m = PAPER_PLANT.mass_matrix(q)
    np.testing.assert_array_equal(m, np.swapaxes(m, -1, -2))
    eig = np.linalg.eigvalsh(m)
    assert eig.min() > 0.07  # plant-model.md: eigenvalues between about 0.071 and 3.98
    assert eig.min() == pytest.approx(0.071, abs=2e-3)
    assert eig.max() == pytest.approx(3.98, abs=1e-2)


def test_mass_matrix_depends_on_q2_only():
    base = PAPER_PLANT.mass_matrix(Q)
    shifted = PAPER_PLANT.mass_matrix(Q + np.array([1.3, 0.0, -0.7]))
    np.testing.assert_allclose(base, shifted, rtol=0, atol=1e-15)


def test_dM_dt_minus_2C_is_skew_symmetric():
    p = PAPER_PLANT
    eps = 1e-6
    # dM/dt = dM/dq2 * q2'; by central differences (exact enough for a smooth cosine)
    dm_dq2 = (p.mass_matrix(Q + [0, eps, 0]) - p.mass_matrix(Q - [0, eps, 0])) / (2 * eps)
    dm_dt = dm_dq2 * QD[:, 1, None, None]
    n = dm_dt - 2 * p.coriolis_matrix(Q, QD)
    np.testing.assert_allclose(n + np.swapaxes(n, -1, -2), 0.0, atol=1e-8)
    # and C is not trivially zero: the test can fail
    assert np.abs(p.coriolis_matrix(Q, QD)).max() > 1.0


def test_joint_3_is_decoupled_from_joints_1_and_2():
    p = PAPER_PLANT
    m = p.mass_matrix(Q)
    c = p.coriolis_matrix(Q, QD)
    np.testing.assert_array_equal(m[:, 2, :2], 0.0)
    np.testing.assert_array_equal(c[:, 2, :], 0.0)
    np.testing.assert_array_equal(c[:, :, 2], 0.0)
    torque = rng.uniform(-30, 30, size=(200, 3))
    qdd = p.forward_dynamics(Q, QD, torque, 0.7)
    other = Q.copy()
    other[:, :2] = rng.uniform(-4, 4, size=(200, 2))
    other_v = QD.copy()
    other_v[:, :2] = rng.uniform(-5, 5, size=(200, 2))
    np.testing.assert_array_equal(p.forward_dynamics(other, other_v, torque, 0.7)[:, 2], qdd[:, 2])
    expected = (torque[:, 2] + p.m3 * p.g - p.friction(QD, 0.7)[:, 2] - p.disturbance(0.7)[2]) / p.m3
    np.testing.assert_allclose(qdd[:, 2], expected, rtol=1e-14)


def lagrangian_model(m1, m2, m3, l1, l2, g):
    """M, C, G from the bodies' energies, derived with sympy (not from the closed form)."""
    t = sp.symbols("t")
    q = [sp.Function(f"q{i}")(t) for i in (1, 2, 3)]
    qd = [sp.diff(qi, t) for qi in q]
    th2 = q[0] - q[1]  # joint 2's axis points down: link 2's heading in the top view
    elbow = sp.Matrix([l1 * sp.cos(q[0]), l1 * sp.sin(q[0]), 0])
    com1 = elbow / 2
    com2 = elbow + sp.Matrix([l2 / 2 * sp.cos(th2), l2 / 2 * sp.sin(th2), 0])
    tip = elbow + sp.Matrix([l2 * sp.cos(th2), l2 * sp.sin(th2), -q[2]])  # q3 > 0 moves down
    v1, v2, v3 = (sp.diff(x, t) for x in (com1, com2, tip))
    kinetic = (
        sp.Rational(1, 2) * m1 * v1.dot(v1)
        + sp.Rational(1, 2) * (m1 * l1**2 / 12) * qd[0] ** 2
        + sp.Rational(1, 2) * m2 * v2.dot(v2)
        + sp.Rational(1, 2) * (m2 * l2**2 / 12) * sp.diff(th2, t) ** 2
        + sp.Rational(1, 2) * m3 * v3.dot(v3)
    )
    potential = m3 * g * tip[2]
    qs = sp.symbols("x1:4")
    vs = sp.symbols("v1:4")
    subs = {qd[i]: vs[i] for i in range(3)}
    subs.update({q[i]: qs[i] for i in range(3)})
    T = sp.expand(kinetic.subs(subs))
    V = potential.subs(subs)
    M = sp.Matrix(3, 3, lambda i, j: sp.simplify(sp.diff(T, vs[i], vs[j])))
    C = sp.zeros(3, 3)
    for k in range(3):
        for j in range(3):
            C[k, j] = sp.simplify(
                sum(
                    sp.Rational(1, 2) * (sp.diff(M[k, j], qs[i]) + sp.diff(M[k, i], qs[j]) - sp.diff(M[i, j], qs[k])) * vs[i]
                    for i in range(3)
                )
            )
    G = sp.Matrix([sp.diff(V, x) for x in qs])
    return sp.lambdify([qs, vs], M), sp.lambdify([qs, vs], C), sp.lambdify([qs], G)


@pytest.mark.parametrize("plant", [PAPER_PLANT, ScaraPlant(m1=2.3, m2=0.5, m3=1.7, l1=0.6, l2=1.1, g=9.81)])
def test_closed_form_equals_a_sympy_lagrangian_derivation(plant):
    M, C, G = lagrangian_model(plant.m1, plant.m2, plant.m3, plant.l1, plant.l2, plant.g)
    for q, qd in zip(Q[:25], QD[:25]):
        np.testing.assert_allclose(plant.mass_matrix(q), np.array(M(q, qd), float), atol=1e-12)
        np.testing.assert_allclose(plant.coriolis_matrix(q, qd), np.array(C(q, qd), float), atol=1e-12)
        np.testing.assert_allclose(plant.gravity(q), np.array(G(q), float).ravel(), atol=1e-12)


def test_forward_dynamics_inverts_inverse_dynamics():
    p = PAPER_PLANT
    torque = rng.uniform(-50, 50, size=(200, 3))
    t = rng.uniform(0, 5, size=200)
    qdd = p.forward_dynamics(Q, QD, torque, t)
    np.testing.assert_allclose(p.inverse_dynamics(Q, QD, qdd, t), torque, atol=1e-10)
    # against a generic linear solve of M qdd = rhs
    rhs = torque - np.einsum("nij,nj->ni", p.coriolis_matrix(Q, QD), QD) - p.gravity(Q) - p.friction(QD, t) - p.disturbance(t)
    np.testing.assert_allclose(qdd, np.linalg.solve(p.mass_matrix(Q), rhs[..., None])[..., 0], rtol=1e-10)


def test_friction_and_disturbance_follow_the_paper():
    p = PAPER_PLANT
    qd = np.array([0.5, -2.0, 0.0])
    t = 0.4
    np.testing.assert_allclose(p.friction(qd, t), 12 * qd + 0.02 * np.sign(qd) + 3 * np.sin(3 * t))
    assert p.friction(qd, t)[2] == pytest.approx(3 * np.sin(3 * t))  # sign(0) = 0
    np.testing.assert_allclose(p.disturbance(t), 5 * np.sin(2 * t))
    np.testing.assert_allclose(p.replace(disturbance_sign=-1.0).disturbance(t), -5 * np.sin(2 * t))
    np.testing.assert_array_equal(p.without_friction().friction(qd, t), 0.0)
    np.testing.assert_array_equal(p.without_disturbance().disturbance(t), 0.0)


def test_a_mass_change_changes_M_and_C_consistently():
    p = PAPER_PLANT
    heavier = p.replace(m2=p.m2 + 0.001)
    assert heavier.a - p.a == pytest.approx(0.001 * (p.l1**2 + p.l2**2 / 3))
    assert heavier.b - p.b == pytest.approx(0.001 * p.l1 * p.l2 / 2)
    assert heavier.c - p.c == pytest.approx(0.001 * p.l2**2 / 3)
    # the skew-symmetry (hence the Christoffel consistency) survives the change
    q, qd = Q[:5], QD[:5]
    eps = 1e-6
    dm = (heavier.mass_matrix(q + [0, eps, 0]) - heavier.mass_matrix(q - [0, eps, 0])) / (2 * eps) * qd[:, 1, None, None]
    n = dm - 2 * heavier.coriolis_matrix(q, qd)
    np.testing.assert_allclose(n + np.swapaxes(n, -1, -2), 0.0, atol=1e-8)


@pytest.mark.parametrize(
    "field,value",
    [("m1", 0.0), ("l2", -1.0), ("m3", float("nan")), ("viscous", -1.0), ("g", float("inf")), ("disturbance_sign", 0.5)],
)
def test_bad_parameters_are_rejected_by_name(field, value):
    with pytest.raises(ValueError, match=field):
        PAPER_PLANT.replace(**{field: value})


def test_power_balance_with_friction_and_torque():
    """dE/dt = q'^T (Gamma - F - Gamma_d): checked on the closed form at random states."""
    p = PAPER_PLANT
    torque = rng.uniform(-50, 50, size=(200, 3))
    t = 1.1
    qdd = p.forward_dynamics(Q, QD, torque, t)
    eps = 1e-6
    de_dt = (p.energy(Q + eps * QD, QD + eps * qdd) - p.energy(Q - eps * QD, QD - eps * qdd)) / (2 * eps)
    power = np.einsum("ni,ni->n", QD, torque - p.friction(QD, t) - p.disturbance(t))
    np.testing.assert_allclose(de_dt, power, rtol=1e-6, atol=1e-5)


def test_torques_along_the_paper_reference_have_the_documented_size():
    from sarf_gym.tasks.references import paper_reference

    t = np.linspace(0.0, 5.0, 5001)
    q, qd, qdd = paper_reference().evaluate(t)
    peak = np.abs(PAPER_PLANT.inverse_dynamics(q, qd, qdd, t)).max(axis=0)
    np.testing.assert_allclose(peak, [48.0, 47.7, 43.4], atol=0.1)  # plant-model.md: about 48, 48, 43
