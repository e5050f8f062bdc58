"""Fixed-step RK4 integration of the SCARA dynamics, torque held constant over a control period.

Two transcriptions of the same arithmetic:

- :func:`rk4_step` works on numpy arrays of any batch shape ``(..., 3)``. It calls
  :meth:`ScaraPlant.forward_dynamics` and is the reference (and the batched path).
- :func:`make_scalar_stepper` returns a closure over Python floats for one arm: the single
  environment's hot path (numpy on 3-vectors costs ~4x more than the arithmetic itself). A test holds it
  to :func:`rk4_step` within 1e-12.

The Coulomb term ``coulomb sign(q')`` is discontinuous at ``q' = 0``. Within one RK4 substep the sign is
frozen at its value at the start of the substep (``sign(0) = 0``), so the right-hand side is smooth
inside the substep and RK4 keeps its fourth order away from velocity reversals; at a reversal the local
error is O(h * coulomb), i.e. about 2e-5 h per crossing with the paper's 0.02 N m. No event location or
stiction model: the paper's Coulomb level is tiny next to the viscous term. The stiffness of the viscous
term (largest eigenvalue of viscous M^-1 is about 169 1/s) keeps h*lambda near 0.17 at the 1 ms default,
far inside RK4's stability region (2.78).
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from sarf_gym.plant import ScaraPlant

__all__ = ["rk4_step", "integrate", "make_scalar_stepper"]


def rk4_step(plant: ScaraPlant, q, qd, torque, t, h: float):
    """One classical RK4 step of length ``h`` from time ``t``; returns ``(q, qd)`` at ``t + h``.

    Arrays broadcast over leading batch dimensions; ``t`` may be a scalar or of shape ``(...)``.
    """
    q = np.asarray(q, dtype=float)
    qd = np.asarray(qd, dtype=float)
    t = np.asarray(t, dtype=float)
    direction = np.sign(qd)
    half = 0.5 * h

    def accel(qs, vs, ts):
        return plant.forward_dynamics(qs, vs, torque, ts, coulomb_direction=direction)

    k1v = accel(q, qd, t)
    k1q = qd
    k2q = qd + half * k1v
    k2v = accel(q + half * k1q, k2q, t + half)
    k3q = qd + half * k2v
    k3v = accel(q + half * k2q, k3q, t + half)
    k4q = qd + h * k3v
    k4v = accel(q + h * k3q, k4q, t + h)
    sixth = h / 6.0
    q_next = q + sixth * (k1q + 2.0 * k2q + 2.0 * k3q + k4q)
    qd_next = qd + sixth * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
    return q_next, qd_next


def integrate(plant: ScaraPlant, q, qd, torque, t0: float, duration: float, h: float, substeps: int = 1):
    """Integrate with a constant torque (or ``torque(t, q, qd)`` callable, held over each period h)."""
    q = np.asarray(q, dtype=float)
    qd = np.asarray(qd, dtype=float)
    n_steps = int(round(duration / h))
    sub = h / substeps
    t = t0
    for k in range(n_steps):
        tau = torque(t, q, qd) if callable(torque) else torque
        for j in range(substeps):
            q, qd = rk4_step(plant, q, qd, tau, t + j * sub, sub)
        t = t0 + (k + 1) * h
    return q, qd


def _sign_float(x: float) -> float:
    return (x > 0.0) - (x < 0.0)


def make_scalar_stepper(plant: ScaraPlant, dt: float, substeps: int, *, vectorised: bool = False) -> Callable:
    """A fast ``step(q1, q2, q3, v1, v2, v3, tau1, tau2, tau3, t) -> (q1, q2, q3, v1, v2, v3)``.

    Advances one control period ``dt`` in ``substeps`` RK4 substeps with the torque held, in Python
    floats. It performs the same floating-point operations as :func:`rk4_step` up to the association of
    a few sums, so the two agree to about 1e-15 relative.

    With ``vectorised=True`` the same code runs on numpy arrays of shape ``(N,)`` (one entry per arm,
    ``t`` an array too): the batched environment uses it, so single and batched envs share one
    transcription of the dynamics and differ at most by numpy's and libm's last-ulp trigonometry.
    """
    a, b, c, m3 = plant.a, plant.b, plant.c, plant.m3
    gravity3 = -m3 * plant.g
    viscous, coulomb = plant.viscous, plant.coulomb
    wobble_amp, wobble_freq = plant.friction_disturbance, plant.friction_disturbance_frequency
    dist_amp = plant.disturbance_sign * plant.disturbance_amplitude
    dist_freq = plant.disturbance_frequency
    h = dt / substeps
    half = 0.5 * h
    sixth = h / 6.0
    cos, sin, sgn = (np.cos, np.sin, np.sign) if vectorised else (math.cos, math.sin, _sign_float)

    def step(q1, q2, q3, v1, v2, v3, tau1, tau2, tau3, t):
        for j in range(substeps):
            ts = t + j * h
            d1 = coulomb * sgn(v1)
            d2 = coulomb * sgn(v2)
            d3 = coulomb * sgn(v3)
            # torque minus everything that does not depend on the stage state
            u1 = tau1 - d1
            u2 = tau2 - d2
            u3 = tau3 - gravity3 - d3
            # the friction wobble and Gamma_d act on every joint alike
            w0 = wobble_amp * sin(wobble_freq * ts) + dist_amp * sin(dist_freq * ts)
            tm = ts + half
            wh = wobble_amp * sin(wobble_freq * tm) + dist_amp * sin(dist_freq * tm)
            te = ts + h
            w1 = wobble_amp * sin(wobble_freq * te) + dist_amp * sin(dist_freq * te)

            # stage 1
            c2 = cos(q2)
            hb = b * sin(q2)
            m11 = a + 2.0 * b * c2
            m12 = -(c + b * c2)
            det = m11 * c - m12 * m12
            r1 = u1 - (-hb * v2 * v1 + hb * (v2 - v1) * v2) - viscous * v1 - w0
            r2 = u2 - hb * v1 * v1 - viscous * v2 - w0
            k1a1 = (c * r1 - m12 * r2) / det
            k1a2 = (m11 * r2 - m12 * r1) / det
            k1a3 = (u3 - viscous * v3 - w0) / m3

            # stage 2
            s1 = v1 + half * k1a1
            s2 = v2 + half * k1a2
            s3 = v3 + half * k1a3
            p2 = q2 + half * v2
            c2 = cos(p2)
            hb = b * sin(p2)
            m11 = a + 2.0 * b * c2
            m12 = -(c + b * c2)
            det = m11 * c - m12 * m12
            r1 = u1 - (-hb * s2 * s1 + hb * (s2 - s1) * s2) - viscous * s1 - wh
            r2 = u2 - hb * s1 * s1 - viscous * s2 - wh
            k2a1 = (c * r1 - m12 * r2) / det
            k2a2 = (m11 * r2 - m12 * r1) / det
            k2a3 = (u3 - viscous * s3 - wh) / m3

            # stage 3
            t1 = v1 + half * k2a1
            t2 = v2 + half * k2a2
            t3 = v3 + half * k2a3
            p2 = q2 + half * s2
            c2 = cos(p2)
            hb = b * sin(p2)
            m11 = a + 2.0 * b * c2
            m12 = -(c + b * c2)
            det = m11 * c - m12 * m12
            r1 = u1 - (-hb * t2 * t1 + hb * (t2 - t1) * t2) - viscous * t1 - wh
            r2 = u2 - hb * t1 * t1 - viscous * t2 - wh
            k3a1 = (c * r1 - m12 * r2) / det
            k3a2 = (m11 * r2 - m12 * r1) / det
            k3a3 = (u3 - viscous * t3 - wh) / m3

            # stage 4
            f1 = v1 + h * k3a1
            f2 = v2 + h * k3a2
            f3 = v3 + h * k3a3
            p2 = q2 + h * t2
            c2 = cos(p2)
            hb = b * sin(p2)
            m11 = a + 2.0 * b * c2
            m12 = -(c + b * c2)
            det = m11 * c - m12 * m12
            r1 = u1 - (-hb * f2 * f1 + hb * (f2 - f1) * f2) - viscous * f1 - w1
            r2 = u2 - hb * f1 * f1 - viscous * f2 - w1
            k4a1 = (c * r1 - m12 * r2) / det
            k4a2 = (m11 * r2 - m12 * r1) / det
            k4a3 = (u3 - viscous * f3 - w1) / m3

            q1 = q1 + sixth * (v1 + 2.0 * s1 + 2.0 * t1 + f1)
            q2 = q2 + sixth * (v2 + 2.0 * s2 + 2.0 * t2 + f2)
            q3 = q3 + sixth * (v3 + 2.0 * s3 + 2.0 * t3 + f3)
            v1 = v1 + sixth * (k1a1 + 2.0 * k2a1 + 2.0 * k3a1 + k4a1)
            v2 = v2 + sixth * (k1a2 + 2.0 * k2a2 + 2.0 * k3a2 + k4a2)
            v3 = v3 + sixth * (k1a3 + 2.0 * k2a3 + 2.0 * k3a3 + k4a3)
        return q1, q2, q3, v1, v2, v3

    return step
