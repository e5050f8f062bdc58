"""The 3-DOF RRP SCARA arm of the paper (Section V), corrected to a physically consistent model.

    M(q) q'' + C(q, q') q' + G(q) + F(q', t) + s_d Gamma_d(t) = Gamma

Everything is derived from the physical parameters in :class:`ScaraPlant` (a frozen dataclass), so a
mass change (the paper's Delta m2, a payload on joint 3) changes M and C consistently. Links 1 and 2 are
uniform thin rods; link 3 is a point mass carried at the tip of link 2. Joint 2's axis points down
(DH alpha1 = pi), so in the top view link 2 points along the angle ``q1 - q2``; joint 3 moves down
(``q3 > 0`` lowers the tool), so ``G3 = -m3 g``. Units: q1, q2 in rad, q3 in m; torques in N m, the
joint-3 force in N.

With ``a = (m1/3 + m2 + m3) l1^2 + (m2/3 + m3) l2^2``, ``b = (m2/2 + m3) l1 l2``,
``c = (m2/3 + m3) l2^2`` and ``h = b sin q2``::

    M = [[a + 2b cos q2, -(c + b cos q2), 0],      C = [[-h q2',  h (q2' - q1'), 0],
         [-(c + b cos q2), c,             0],           [ h q1',  0,             0],
         [0,               0,            m3]]           [ 0,      0,             0]]
    G = [0, 0, -m3 g]
    F_i = viscous q_i' + coulomb sign(q_i') + friction_disturbance sin(friction_disturbance_frequency t)
    Gamma_d,i = disturbance_amplitude sin(disturbance_frequency t)

Departures from the printed paper (eqs. 36-39), all forced by physics (the README's "The plant, corrected" has the derivation):

======  =====================  ====================  ==================================================
entry   printed                here                  why
======  =====================  ====================  ==================================================
M22     -0.4907                +c = 0.490667         a diagonal inertia entry must be positive
M33     0                      m3 = 0.5              the prismatic joint moves 0.5 kg; M must be invertible
C11     1.44 q2' sin q2        -h q2'                Christoffel symbols of M
C12     -0.72 q2' sin q2       h (q2' - q1')         Christoffel symbols of M
C21     0                      h q1'                 centrifugal term of joint 2 from joint 1
C22     -0.72 q2' sin q2       0                     M22 is constant
======  =====================  ====================  ==================================================

The printed M11, M12 and G3 are reproduced exactly by m1 = 1, m2 = 0.8, m3 = 0.5, l1 = 1, l2 = 0.8,
g = 9.8 (a = 2.124, 2b = 1.44, c = 0.4907 rounded). Choices the paper leaves open:

- ``sign(0) = 0`` in the Coulomb term (numpy's convention).
- Where Gamma_d enters: ``disturbance_sign = +1`` puts it on the model side, as written above (the form of
  the paper's ref. [1], Lewis et al.); ``-1`` adds it to the applied torque.
- ``3 sin(3t)`` is kept inside F as the paper prints it, although it is a disturbance: an estimator of F
  whose only input is q' cannot learn it.

All functions here are pure numpy and broadcast over leading batch dimensions: ``q`` of shape ``(..., 3)``
gives ``M`` of shape ``(..., 3, 3)``. They are the reference implementation; the single environment steps a
scalar-float transcription of the same equations (:mod:`sarf_gym.physics.integrator`), tested against these.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from sarf_gym._utils.validation import finite, non_negative, positive

__all__ = ["ScaraPlant", "PAPER_PLANT"]


@dataclass(frozen=True)
class ScaraPlant:
    """Physical parameters of the RRP SCARA arm, and its dynamics as methods.

    ======================================  ==========  ===============================================
    field                                   default     meaning
    ======================================  ==========  ===============================================
    m1, m2, m3                              1, 0.8, .5  link masses, kg (m3 includes any payload)
    l1, l2                                  1.0, 0.8    link lengths, m
    g                                       9.8         gravity, m/s^2
    viscous                                 12.0        viscous friction, N m s/rad (N s/m on joint 3)
    coulomb                                 0.02        Coulomb friction, N m (N)
    friction_disturbance                    3.0         amplitude of the 3 sin(3t) term in F, N m (N)
    friction_disturbance_frequency          3.0         its angular frequency, rad/s
    disturbance_amplitude                   5.0         amplitude of Gamma_d = 5 sin(2t), N m (N)
    disturbance_frequency                   2.0         its angular frequency, rad/s
    disturbance_sign                        +1.0        +1: Gamma_d on the model side; -1: added to Gamma
    ======================================  ==========  ===============================================
    """

    m1: float = 1.0
    m2: float = 0.8
    m3: float = 0.5
    l1: float = 1.0
    l2: float = 0.8
    g: float = 9.8
    viscous: float = 12.0
    coulomb: float = 0.02
    friction_disturbance: float = 3.0
    friction_disturbance_frequency: float = 3.0
    disturbance_amplitude: float = 5.0
    disturbance_frequency: float = 2.0
    disturbance_sign: float = 1.0

    def __post_init__(self) -> None:
        for name in ("m1", "m2", "m3", "l1", "l2"):
            positive(f"ScaraPlant.{name}", getattr(self, name))
        for name in ("viscous", "coulomb"):  # friction coefficients
            non_negative(f"ScaraPlant.{name}", getattr(self, name))
        for field in dataclasses.fields(self):
            finite(f"ScaraPlant.{field.name}", getattr(self, field.name))
        if self.disturbance_sign not in (1.0, -1.0):
            raise ValueError(f"disturbance_sign must be +1 or -1, got {self.disturbance_sign!r}")

    # --- coefficients derived from the bodies -------------------------------------------------------
    @property
    def a(self) -> float:
        """Constant part of M11: (m1/3 + m2 + m3) l1^2 + (m2/3 + m3) l2^2."""
        return (self.m1 / 3 + self.m2 + self.m3) * self.l1**2 + (self.m2 / 3 + self.m3) * self.l2**2

    @property
    def b(self) -> float:
        """Coupling coefficient: (m2/2 + m3) l1 l2 (M11 carries 2b cos q2, M12 carries -b cos q2)."""
        return (self.m2 / 2 + self.m3) * self.l1 * self.l2

    @property
    def c(self) -> float:
        """M22: (m2/3 + m3) l2^2, the inertia of link 2 and the tip mass about joint 2."""
        return (self.m2 / 3 + self.m3) * self.l2**2

    def replace(self, **changes) -> "ScaraPlant":
        """A copy with some fields changed (``dataclasses.replace``)."""
        return dataclasses.replace(self, **changes)

    def without_friction(self) -> "ScaraPlant":
        return self.replace(viscous=0.0, coulomb=0.0, friction_disturbance=0.0)

    def without_disturbance(self) -> "ScaraPlant":
        return self.replace(disturbance_amplitude=0.0)

    # --- dynamics terms (numpy, broadcasting over leading dimensions) -------------------------------
    def mass_matrix(self, q) -> np.ndarray:
        """Inertia matrix M(q), shape (..., 3, 3); symmetric positive definite for every q."""
        q = np.asarray(q, dtype=float)
        c2 = np.cos(q[..., 1])
        m = np.zeros(q.shape[:-1] + (3, 3))
        m[..., 0, 0] = self.a + 2 * self.b * c2
        m[..., 0, 1] = m[..., 1, 0] = -(self.c + self.b * c2)
        m[..., 1, 1] = self.c
        m[..., 2, 2] = self.m3
        return m

    def coriolis_matrix(self, q, qd) -> np.ndarray:
        """Coriolis/centrifugal matrix C(q, q') from the Christoffel symbols of M, shape (..., 3, 3).

        With this choice dM/dt - 2C is skew-symmetric.
        """
        q = np.asarray(q, dtype=float)
        qd = np.asarray(qd, dtype=float)
        h = self.b * np.sin(q[..., 1])
        cm = np.zeros(np.broadcast_shapes(q.shape, qd.shape)[:-1] + (3, 3))
        cm[..., 0, 0] = -h * qd[..., 1]
        cm[..., 0, 1] = h * (qd[..., 1] - qd[..., 0])
        cm[..., 1, 0] = h * qd[..., 0]
        return cm

    def gravity(self, q) -> np.ndarray:
        """Gravity vector G(q) = [0, 0, -m3 g], shape (..., 3)."""
        q = np.asarray(q, dtype=float)
        gv = np.zeros(q.shape)
        gv[..., 2] = -self.m3 * self.g
        return gv

    def friction(self, qd, t, coulomb_direction=None) -> np.ndarray:
        """Friction F(q', t) = viscous q' + coulomb sign(q') + friction_disturbance sin(w t), shape (..., 3).

        ``coulomb_direction`` replaces sign(q') when given: the integrator holds it over a substep.
        """
        qd = np.asarray(qd, dtype=float)
        direction = np.sign(qd) if coulomb_direction is None else coulomb_direction
        wobble = self.friction_disturbance * np.sin(self.friction_disturbance_frequency * np.asarray(t, float))
        return self.viscous * qd + self.coulomb * direction + np.asarray(wobble)[..., None]

    def disturbance(self, t) -> np.ndarray:
        """External disturbance Gamma_d(t) = disturbance_amplitude sin(disturbance_frequency t) on every
        joint, shape (..., 3), as it enters the left-hand side (``disturbance_sign`` applied)."""
        value = self.disturbance_sign * self.disturbance_amplitude * np.sin(self.disturbance_frequency * np.asarray(t, float))
        return np.repeat(np.asarray(value)[..., None], 3, axis=-1)

    def inverse_dynamics(self, q, qd, qdd, t, coulomb_direction=None) -> np.ndarray:
        """The torque that produces acceleration qdd: M q'' + C q' + G + F + Gamma_d."""
        q, qd, qdd = (np.asarray(x, dtype=float) for x in (q, qd, qdd))
        return (
            np.einsum("...ij,...j->...i", self.mass_matrix(q), qdd)
            + np.einsum("...ij,...j->...i", self.coriolis_matrix(q, qd), qd)
            + self.gravity(q)
            + self.friction(qd, t, coulomb_direction)
            + self.disturbance(t)
        )

    def forward_dynamics(self, q, qd, torque, t, coulomb_direction=None) -> np.ndarray:
        """Joint accelerations q'' = M^-1 (Gamma - C q' - G - F - Gamma_d), shape (..., 3).

        Uses the closed-form inverse of M (the 2x2 block of joints 1-2, and m3 for joint 3): it is
        exact, cheaper than ``np.linalg.solve`` and broadcasts over any batch shape.
        """
        q, qd, torque = (np.asarray(x, dtype=float) for x in (q, qd, torque))
        rhs = torque - (
            np.einsum("...ij,...j->...i", self.coriolis_matrix(q, qd), qd)
            + self.gravity(q)
            + self.friction(qd, t, coulomb_direction)
            + self.disturbance(t)
        )
        c2 = np.cos(q[..., 1])
        m11 = self.a + 2 * self.b * c2
        m12 = -(self.c + self.b * c2)
        m22 = self.c
        det = m11 * m22 - m12 * m12
        qdd = np.empty(rhs.shape)
        qdd[..., 0] = (m22 * rhs[..., 0] - m12 * rhs[..., 1]) / det
        qdd[..., 1] = (m11 * rhs[..., 1] - m12 * rhs[..., 0]) / det
        qdd[..., 2] = rhs[..., 2] / self.m3
        return qdd

    # --- energy ------------------------------------------------------------------------------------
    def kinetic_energy(self, q, qd) -> np.ndarray:
        """T = 1/2 q'^T M(q) q'."""
        qd = np.asarray(qd, dtype=float)
        return 0.5 * np.einsum("...i,...ij,...j->...", qd, self.mass_matrix(q), qd)

    def potential_energy(self, q) -> np.ndarray:
        """V = -m3 g q3 (only joint 3 moves along gravity; q3 > 0 is down)."""
        return -self.m3 * self.g * np.asarray(q, dtype=float)[..., 2]

    def energy(self, q, qd) -> np.ndarray:
        """Total mechanical energy T + V."""
        return self.kinetic_energy(q, qd) + self.potential_energy(q)

    # --- kinematics, for rendering -----------------------------------------------------------------
    def joint_positions(self, q) -> tuple[np.ndarray, np.ndarray]:
        """Top-view (x, y) of the elbow and of the tip; link 2 points along q1 - q2 (joint 2 axis down)."""
        q = np.asarray(q, dtype=float)
        elbow = self.l1 * np.stack([np.cos(q[..., 0]), np.sin(q[..., 0])], axis=-1)
        angle2 = q[..., 0] - q[..., 1]
        tip = elbow + self.l2 * np.stack([np.cos(angle2), np.sin(angle2)], axis=-1)
        return elbow, tip


#: The paper's arm: its printed coefficients come from these parameters.
PAPER_PLANT = ScaraPlant()
