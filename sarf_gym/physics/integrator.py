"""Fixed-step RK4 integration of the SCARA dynamics, torque held constant over a control period.

Two transcriptions of the same arithmetic:

- :func:`rk4_step` works on numpy arrays of any batch shape ``(..., 3)``. It calls
  :meth:`ScaraPlant.forward_dynamics` and is the reference.
- :func:`rk4_period` (with :func:`rk4_substep` and :func:`substep_disturbance`) is the same RK4 written
  out on scalars, one arm: the environments' hot path (numpy on 3-vectors costs ~4x more than the
  arithmetic itself). A test holds it to :func:`rk4_step` within 1e-12. It is written once and runs three
  ways: on Python floats (the single env's numpy backend, :func:`make_scalar_stepper`), on numpy arrays of
  shape ``(N,)`` (the same code objects with numpy's ufuncs in place of ``math``: the batched env's numpy
  backend), and compiled by numba, for one arm (:func:`rk4_period_compiled`: the single env's default
  backend) or inside :func:`advance_arms_compiled` (the batched env's default backend). All three
  do the same IEEE operations in the same order, so they agree bit for bit where their trigonometry
  does: numba calls libm as ``math`` does, and numpy's float64 sin/cos equal libm's on the machines
  measured so far; ``tests/envs/test_vector_env.py`` would show a platform where they do not. At an
  infinite argument ``math`` raises where numpy and numba return NaN; the envs treat both as a
  non-finite state.

The Coulomb term ``coulomb sign(q')`` is discontinuous at ``q' = 0``. Within one RK4 substep the sign is
frozen at its value at the start of the substep (``sign(0) = 0``), so the right-hand side is smooth
inside the substep and RK4 keeps its fourth order away from velocity reversals; at a reversal the local
error is O(coulomb h / m) in the velocity (the sign is wrong for the rest of the substep): with the paper's
0.02 N m, about 4e-5 (rad/s or m/s) per crossing at the 1 ms default and 1e-8 in the position (one step
across a mid-substep reversal of joint 3, against 2000 substeps). No event location or
stiction model: the paper's Coulomb level is tiny next to the viscous term. The stiffness of the viscous
term (largest eigenvalue of viscous M^-1 is about 169 1/s) keeps h*lambda near 0.17 at the 1 ms default,
far inside RK4's stability region (2.78).
"""

from __future__ import annotations

import functools
import math
import types
from math import cos, sin
from typing import Callable

import numpy as np

from sarf_gym.physics.backends import compiled_kernel
from sarf_gym.physics.plant import ScaraPlant

__all__ = [
    "rk4_step",
    "integrate",
    "plant_constants",
    "substep_disturbance",
    "rk4_substep",
    "rk4_period",
    "make_scalar_stepper",
    "saturate",
    "constants_rows",
    "advance_arms",
    "advance_arms_compiled",
    "rk4_period_compiled",
]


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


def plant_constants(plant: ScaraPlant) -> tuple[float, ...]:
    """The plant's numbers in the order :func:`rk4_substep` and :func:`substep_disturbance` read them."""
    return (
        float(plant.a),
        float(plant.b),
        float(plant.c),
        float(plant.m3),
        float(-plant.m3 * plant.g),
        float(plant.viscous),
        float(plant.coulomb),
        float(plant.friction_disturbance),
        float(plant.friction_disturbance_frequency),
        float(plant.disturbance_sign * plant.disturbance_amplitude),
        float(plant.disturbance_frequency),
    )


def _sign(x):
    return (x > 0.0) - (x < 0.0)


def substep_disturbance(p, h, ts):
    """The friction wobble plus Gamma_d (the same on every joint) at the start, middle and end of a substep."""
    # one unpacking of the whole tuple is the cheapest way to read it in CPython (this is a hot path)
    _, _, _, _, _, _, _, wobble_amp, wobble_freq, dist_amp, dist_freq = p
    w0 = wobble_amp * sin(wobble_freq * ts) + dist_amp * sin(dist_freq * ts)
    tm = ts + 0.5 * h
    wh = wobble_amp * sin(wobble_freq * tm) + dist_amp * sin(dist_freq * tm)
    te = ts + h
    w1 = wobble_amp * sin(wobble_freq * te) + dist_amp * sin(dist_freq * te)
    return w0, wh, w1


# Kept whole (81 lines): the single env runs it on floats at every step, where each extra Python call costs
# ~0.1 us, and numba compiles it into the batched kernel; its four stages read as the textbook RK4.
def rk4_substep(p, h, q1, q2, q3, v1, v2, v3, tau1, tau2, tau3, w0, wh, w1):
    """One RK4 substep of length ``h`` of one arm; ``w0, wh, w1`` from :func:`substep_disturbance`.

    ``M^-1`` is applied in closed form: joints 1-2 form a 2x2 block, joint 3 is decoupled.
    """
    a, b, c, m3, gravity3, viscous, coulomb, _, _, _, _ = p
    half = 0.5 * h
    sixth = h / 6.0
    # torque minus everything that does not depend on the stage state (Coulomb sign frozen)
    u1 = tau1 - coulomb * _sign(v1)
    u2 = tau2 - coulomb * _sign(v2)
    u3 = tau3 - gravity3 - coulomb * _sign(v3)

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

    return (
        q1 + sixth * (v1 + 2.0 * s1 + 2.0 * t1 + f1),
        q2 + sixth * (v2 + 2.0 * s2 + 2.0 * t2 + f2),
        q3 + sixth * (v3 + 2.0 * s3 + 2.0 * t3 + f3),
        v1 + sixth * (k1a1 + 2.0 * k2a1 + 2.0 * k3a1 + k4a1),
        v2 + sixth * (k1a2 + 2.0 * k2a2 + 2.0 * k3a2 + k4a2),
        v3 + sixth * (k1a3 + 2.0 * k2a3 + 2.0 * k3a3 + k4a3),
    )


def rk4_period(p, h, substeps, q1, q2, q3, v1, v2, v3, tau1, tau2, tau3, t):
    """One control period of ``substeps`` RK4 substeps of length ``h`` from time ``t``, torque held."""
    for j in range(substeps):
        w0, wh, w1 = substep_disturbance(p, h, t + j * h)
        q1, q2, q3, v1, v2, v3 = rk4_substep(p, h, q1, q2, q3, v1, v2, v3, tau1, tau2, tau3, w0, wh, w1)
    return q1, q2, q3, v1, v2, v3


def _rebound(functions, **names) -> dict:
    """The same code objects with some globals replaced (``math.sin`` by ``np.sin``...), calling each other.

    This is how one transcription runs on floats and on arrays without being written twice.
    """
    namespace = {**globals(), **names}
    out = {f.__name__: types.FunctionType(f.__code__, namespace, f.__name__, f.__defaults__) for f in functions}
    namespace.update(out)
    return out


_ARRAY_TRANSCRIPTION = _rebound((substep_disturbance, rk4_substep, rk4_period), sin=np.sin, cos=np.cos, _sign=np.sign)
rk4_period_arrays = _ARRAY_TRANSCRIPTION["rk4_period"]


def make_scalar_stepper(
    plant: ScaraPlant, dt: float, substeps: int, *, vectorised: bool = False, compiled: bool = False
) -> Callable:
    """A fast ``step(q1, q2, q3, v1, v2, v3, tau1, tau2, tau3, t) -> (q1, q2, q3, v1, v2, v3)``.

    Advances one control period ``dt`` in ``substeps`` RK4 substeps with the torque held, in Python
    floats (:func:`rk4_period`). It performs the same floating-point operations as :func:`rk4_step` up to
    the association of a few sums, so the two agree to about 1e-15 relative. With ``compiled=True`` the
    same code runs compiled (:func:`rk4_period_compiled`, the same bits), with ``vectorised=True`` on numpy
    arrays of shape ``(N,)`` (one entry per arm, ``t`` an array or a float).
    """
    if vectorised and compiled:
        raise ValueError("a stepper is vectorised (numpy arrays) or compiled (one arm), not both")
    period = rk4_period_arrays if vectorised else (rk4_period_compiled() if compiled else rk4_period)
    # a partial, not a closure: one Python call less per step on the single env's hot path
    return functools.partial(period, plant_constants(plant), dt / substeps, substeps)


def saturate(a1, a2, a3):
    """The actuator's saturation: each normalised action clipped to [-1, 1] (the one clip of every env).

    Written with ``min``/``max`` so that it runs on floats (the single env), on arrays (``np.minimum``,
    ``np.maximum`` in their place: the numpy backend) and compiled (numba), with the same result.
    """
    return min(max(a1, -1.0), 1.0), min(max(a2, -1.0), 1.0), min(max(a3, -1.0), 1.0)


saturate_arrays = _rebound((saturate,), min=np.minimum, max=np.maximum)["saturate"]


def constants_rows(plants) -> np.ndarray:
    """:func:`plant_constants` of one plant (shape ``(1, 11)``: shared by every arm) or of one plant per arm
    (``(N, 11)``), as the batched kernels take them."""
    return np.array([plant_constants(plant) for plant in plants], dtype=np.float64)


# --- N arms, one control period: the batched env's hot path ------------------------------------------


def advance_arms(
    constants,
    h,
    substeps,
    dt,
    k,
    actions,
    torque_limit,
    position_limit,
    velocity_limit,
    q,
    qd,
    clipped,
    torque,
    saturated,
    inside,
):
    """Advance N arms one control period from normalised actions; numpy reference of the compiled kernel.

    ``constants`` is :func:`constants_rows`: one row shared by every arm, or one row per arm (randomised
    plants). ``actions (N, 3)`` are saturated (:func:`saturate`) into ``clipped`` and scaled by
    ``torque_limit`` into ``torque``; arm i starts at time ``k[i] * dt``. ``q`` and ``qd`` ``(N, 3)`` are advanced in place. An
    arm whose new state leaves the box ``|q| <= position_limit``, ``|q'| <= velocity_limit`` (or is not
    finite) gets ``inside[i] = False`` and is held on the box: its new state clipped, or its previous state
    clipped when the new one is not finite. ``saturated[i]`` is True when any joint's action was clipped
    to +-1. Returns -1, or the index of the first arm whose action is not finite (then nothing is touched).
    """
    finite_actions = np.isfinite(actions).all(axis=1)
    if not finite_actions.all():
        return int(np.flatnonzero(~finite_actions)[0])
    clipped[:, 0], clipped[:, 1], clipped[:, 2] = saturate_arrays(actions[:, 0], actions[:, 1], actions[:, 2])
    np.multiply(clipped, torque_limit, out=torque)
    t = k * dt
    p = tuple(constants[0].tolist()) if constants.shape[0] == 1 else tuple(constants.T)
    with np.errstate(over="ignore", invalid="ignore"):  # a diverging arm is caught below, not warned about
        new = rk4_period_arrays(
            p, h, substeps, q[:, 0], q[:, 1], q[:, 2], qd[:, 0], qd[:, 1], qd[:, 2], torque[:, 0], torque[:, 1], torque[:, 2], t
        )
    new_q = np.stack(new[:3], axis=1)
    new_qd = np.stack(new[3:], axis=1)
    # written so that NaN fails the test
    inside[:] = (np.abs(new_q) <= position_limit).all(axis=1) & (np.abs(new_qd) <= velocity_limit).all(axis=1)
    if not inside.all():
        finite = np.isfinite(new_q).all(axis=1) & np.isfinite(new_qd).all(axis=1)
        keep = ~finite[:, None]
        new_q = np.clip(np.where(keep, q, new_q), -position_limit, position_limit)
        new_qd = np.clip(np.where(keep, qd, new_qd), -velocity_limit, velocity_limit)
    q[:] = new_q
    qd[:] = new_qd
    saturated[:] = (np.abs(clipped) == 1.0).any(axis=1)
    return -1


def _clip(x, low, high):
    return low if x < low else (high if x > high else x)


def _advance_arms_loops(
    constants,
    h,
    substeps,
    dt,
    k,
    actions,
    torque_limit,
    position_limit,
    velocity_limit,
    q,
    qd,
    clipped,
    torque,
    saturated,
    inside,
):
    n = actions.shape[0]
    for i in range(n):
        for j in range(3):
            if not math.isfinite(actions[i, j]):
                return i
    ql, vl = position_limit, velocity_limit
    w = np.empty((substeps, 3))
    t_cached = math.nan
    shared = constants.shape[0] == 1
    for i in range(n):
        r = 0 if shared else i
        p = (
            constants[r, 0],
            constants[r, 1],
            constants[r, 2],
            constants[r, 3],
            constants[r, 4],
            constants[r, 5],
            constants[r, 6],
            constants[r, 7],
            constants[r, 8],
            constants[r, 9],
            constants[r, 10],
        )
        t = k[i] * dt
        # envs started together share the time: the disturbance is computed once (randomised plants share
        # their disturbance terms: only masses are drawn)
        if not t == t_cached:
            for j in range(substeps):
                w[j, 0], w[j, 1], w[j, 2] = substep_disturbance(p, h, t + j * h)
            t_cached = t
        a1, a2, a3 = saturate(float(actions[i, 0]), float(actions[i, 1]), float(actions[i, 2]))
        clipped[i, 0], clipped[i, 1], clipped[i, 2] = a1, a2, a3
        tau1, tau2, tau3 = a1 * torque_limit[0], a2 * torque_limit[1], a3 * torque_limit[2]
        torque[i, 0], torque[i, 1], torque[i, 2] = tau1, tau2, tau3
        saturated[i] = abs(a1) == 1.0 or abs(a2) == 1.0 or abs(a3) == 1.0
        old = (q[i, 0], q[i, 1], q[i, 2], qd[i, 0], qd[i, 1], qd[i, 2])
        x1, x2, x3, y1, y2, y3 = old
        for j in range(substeps):
            x1, x2, x3, y1, y2, y3 = rk4_substep(p, h, x1, x2, x3, y1, y2, y3, tau1, tau2, tau3, w[j, 0], w[j, 1], w[j, 2])
        ok = abs(x1) <= ql and abs(x2) <= ql and abs(x3) <= ql and abs(y1) <= vl and abs(y2) <= vl and abs(y3) <= vl
        inside[i] = ok
        if not ok:
            if not (
                math.isfinite(x1)
                and math.isfinite(x2)
                and math.isfinite(x3)
                and math.isfinite(y1)
                and math.isfinite(y2)
                and math.isfinite(y3)
            ):
                x1, x2, x3, y1, y2, y3 = old
            x1, x2, x3 = _clip(x1, -ql, ql), _clip(x2, -ql, ql), _clip(x3, -ql, ql)
            y1, y2, y3 = _clip(y1, -vl, vl), _clip(y2, -vl, vl), _clip(y3, -vl, vl)
        q[i, 0], q[i, 1], q[i, 2] = x1, x2, x3
        qd[i, 0], qd[i, 1], qd[i, 2] = y1, y2, y3
    return -1


_compiled_advance = None


def advance_arms_compiled():
    """:func:`advance_arms` as one compiled loop over arms (numba, compiled on first use, cached on disk).

    It calls the scalar transcription (:func:`substep_disturbance`, :func:`rk4_substep`) arm by arm, and
    lives beside it; its on-disk cache follows every source it inlines
    (:func:`~sarf_gym.physics.backends.compiled_kernel`).
    """
    global _compiled_advance
    if _compiled_advance is None:
        kernel = _rebound((_advance_arms_loops,), **_jitable_physics())["_advance_arms_loops"]
        _compiled_advance = compiled_kernel(kernel)
    return _compiled_advance


_compiled_period = None


def rk4_period_compiled():
    """:func:`rk4_period` compiled (numba, compiled on first use, cached on disk): the single env's step with
    the ``"numba"`` backend, the same bits as on Python floats at a fifth of the time (about 1.2 us against
    6 us a period here; ``tests/physics/test_integrator.py`` holds the two equal)."""
    global _compiled_period
    if _compiled_period is None:
        kernel = _rebound((rk4_period,), **_jitable_physics())["rk4_period"]
        _compiled_period = compiled_kernel(kernel)
    return _compiled_period


def _jitable_physics() -> dict:
    """The scalar transcription registered for numba's compiled kernels to call (compiled into each of them)."""
    from numba.extending import register_jitable

    # numba's np.sign on a float equals _sign except at NaN, where the state is discarded anyway
    namespace = _rebound((substep_disturbance, rk4_substep, _clip, saturate), _sign=np.sign)
    for function in namespace.values():
        register_jitable(function)
    return namespace
