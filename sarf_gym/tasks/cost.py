"""The tracking task on top of the physics: its cost, written once, and the batched env's observation kernel.

:func:`tracking_cost` is the one definition of the reward's terms. Like the RK4 transcription of
:mod:`sarf_gym.physics.integrator` it runs three ways with the same operations in the same order: on Python floats
(the single env), on numpy arrays of shape ``(N,)`` (the batched env's numpy backend, through
:func:`observe`) and compiled by numba inside :func:`observe_compiled` (the default backend). The log
reward's ``log1p`` is libm's in all three: numpy's own ``log1p`` differs from libm's in the last bit for
about 1 value in 10, so the numpy backend calls libm element by element (slow, but it is the reference).

The kernels live here, beside the cost they inline; their on-disk cache follows every source they inline
(:func:`~sarf_gym.physics.backends.compiled_kernel`).
"""

from __future__ import annotations

import math
from math import cos, log1p

import numpy as np

from sarf_gym.physics.backends import compiled_kernel

__all__ = [
    "ACCELERATION_UNIT",
    "acceleration_variation",
    "excess",
    "inertia_constants",
    "tracking_cost",
    "tracking_cost_arrays",
    "observe",
    "observe_compiled",
]


def tracking_cost(
    w_pos, w_vel, w_tau, w_inc, w_var, w_acc, inertia, sigma, tolerance, e1, e2, e3, f1, f2, f3, a1, a2, a3, p1, p2, p3, q2
):
    """The cost terms ``(position, velocity, torque, increment)`` of one step.

    ``e`` is the position error, ``f`` the velocity error, ``a`` the clipped action, ``p`` the previous
    clipped action, ``q2`` joint 2's angle. The increment term is
    ``w_inc |a - p|^2 + w_var sum_i |a_i - p_i| + w_acc sum_i |x_i|``: the squared change, the change's total
    variation (which prices a small zigzag as much as one large step of the same length, where the square
    makes it nearly free), and the total variation of the acceleration that the change gives the nominal
    arm, ``x = M(q)^-1 diag(tau_lim) (a - p) / 400`` (in units of 400 rad/s²; ``inertia`` is the nominal
    ``(a, b, c, m3)`` of :class:`sarf_gym.physics.plant.ScaraPlant` and ``tau_lim / 400``): a torque step costs
    most where the arm is light, as it moves the arm most there. ``sigma = 0``: quadratic position term
    ``w_pos |e|^2``;
    ``sigma > 0``: the log term
    ``w_pos sum_i log(1 + |e_i| / sigma)`` (linear for errors well below sigma, so that precision pays;
    logarithmic for large ones, so that a transient does not swamp the return).
    ``tolerance > 0``: either term prices each ``|e_i|`` beyond it only, ``max(|e_i| - tolerance, 0)``, so
    that precision within the tolerance earns nothing more (0: every error counts, bit for bit as before).
    """
    if tolerance > 0.0:
        e1, e2, e3 = excess(e1, tolerance), excess(e2, tolerance), excess(e3, tolerance)
    if sigma > 0.0:
        position = w_pos * (log1p(abs(e1) / sigma) + log1p(abs(e2) / sigma) + log1p(abs(e3) / sigma))
    else:
        position = w_pos * (e1 * e1 + e2 * e2 + e3 * e3)
    velocity = w_vel * (f1 * f1 + f2 * f2 + f3 * f3)
    torque = w_tau * (a1 * a1 + a2 * a2 + a3 * a3)
    d1, d2, d3 = a1 - p1, a2 - p2, a3 - p3
    increment = w_inc * (d1 * d1 + d2 * d2 + d3 * d3) + w_var * (abs(d1) + abs(d2) + abs(d3))
    if w_acc > 0.0:
        increment = increment + w_acc * acceleration_variation(inertia, q2, d1, d2, d3)
    return position, velocity, torque, increment


def excess(e, tolerance):
    """``max(|e| - tolerance, 0)``: the part of an error beyond the reward's tolerance."""
    d = abs(e) - tolerance
    return d if d > 0.0 else 0.0


def _excess_arrays(e, tolerance):
    return np.maximum(np.abs(e) - tolerance, 0.0)


def acceleration_variation(inertia, q2, d1, d2, d3):
    """``sum_i |x_i|`` for ``x = M(q)^-1 diag(tau_lim / 400) d``, M the nominal arm's mass matrix at joint 2's
    angle ``q2`` (its 2x2 block inverted in closed form; see :func:`tracking_cost`). Called only when its
    weight is set, so that the cosine is not paid on every step."""
    c2 = cos(q2)
    m11 = inertia[0] + 2.0 * inertia[1] * c2
    m12 = -(inertia[2] + inertia[1] * c2)
    m22 = inertia[2]
    det = m11 * m22 - m12 * m12
    u1, u2 = inertia[4] * d1, inertia[5] * d2
    x1 = (m22 * u1 - m12 * u2) / det
    x2 = (m11 * u2 - m12 * u1) / det
    x3 = inertia[6] * d3 / inertia[3]
    return abs(x1) + abs(x2) + abs(x3)


_log1p_each = np.frompyfunc(math.log1p, 1, 1)


def _libm_log1p(x):
    return _log1p_each(x).astype(np.float64)


def inertia_constants(plant, torque_limit) -> tuple:
    """The ``inertia`` argument of :func:`tracking_cost`: the plant's ``(a, b, c, m3)`` and ``tau_lim / 400``."""
    limit = [float(v) / ACCELERATION_UNIT for v in np.broadcast_to(np.asarray(torque_limit, dtype=float), (3,))]
    return (float(plant.a), float(plant.b), float(plant.c), float(plant.m3), *limit)


#: The acceleration (rad/s², m/s² on joint 3) in whose units the ``acceleration_variation`` weight prices a change.
ACCELERATION_UNIT = 400.0


def _rebound(function, **names):
    import types

    return types.FunctionType(function.__code__, {**globals(), **names}, function.__name__, function.__defaults__)


#: :func:`tracking_cost` on arrays of shape ``(N,)`` (libm's log1p element by element; numpy's cos, which
#: equals libm's on float64 here, as the batched env's backends already assume).
tracking_cost_arrays = _rebound(
    tracking_cost, log1p=_libm_log1p, excess=_excess_arrays, acceleration_variation=_rebound(acceleration_variation, cos=np.cos)
)


def observe(
    q,
    qd,
    ref,
    torque,
    clipped,
    previous,
    inside,
    k,
    weights,
    inertia,
    sigma,
    tolerance,
    scale,
    max_steps,
    buf,
    obs,
    reward,
    terms,
):
    """Fill the info buffer, the observation, the reward and its terms of N arms (numpy reference).

    ``ref`` is ``(1, 9)`` (every env at one time) or ``(N, 9)``: q_des, qd_des, qdd_des. ``buf (N, 21)``
    gets q, qd, the reference, ``q - q_des`` and the torque; ``obs (N, 15)`` float32 its first 15 columns.
    ``weights`` are the position, velocity, torque, increment, variation and acceleration-variation weights,
    ``inertia`` the nominal arm's constants of :func:`tracking_cost`, ``sigma`` the log reward's scale
    (0: quadratic), ``tolerance`` the error it does not price (0: none). ``reward (N,)`` gets ``-scale`` times
    the cost, times the steps left (plus one) for an
    arm not ``inside``; ``terms (N, 4)`` each term's share of it.
    """
    buf[:, 0:3] = q
    buf[:, 3:6] = qd
    buf[:, 6:15] = ref
    e = buf[:, 15:18]
    np.subtract(q, buf[:, 6:9], out=e)
    buf[:, 18:21] = torque
    f = qd - buf[:, 9:12]
    a, p = clipped, previous
    parts = tracking_cost_arrays(
        weights[0],
        weights[1],
        weights[2],
        weights[3],
        weights[4],
        weights[5],
        inertia,
        sigma,
        tolerance,
        e[:, 0],
        e[:, 1],
        e[:, 2],
        f[:, 0],
        f[:, 1],
        f[:, 2],
        a[:, 0],
        a[:, 1],
        a[:, 2],
        p[:, 0],
        p[:, 1],
        p[:, 2],
        q[:, 1],
    )
    factor = np.where(inside, 1.0, 1 + np.maximum(max_steps - k, 0))
    total = parts[0] + parts[1] + parts[2] + parts[3]
    reward[:] = -(total * factor) * scale
    share = -(factor * scale)
    for j in range(4):
        terms[:, j] = parts[j] * share
    obs[:] = buf[:, :15]


def _observe_loops(
    q,
    qd,
    ref,
    torque,
    clipped,
    previous,
    inside,
    k,
    weights,
    inertia,
    sigma,
    tolerance,
    scale,
    max_steps,
    buf,
    obs,
    reward,
    terms,
):
    shared = ref.shape[0] == 1
    for i in range(q.shape[0]):
        r = 0 if shared else i
        for j in range(3):
            buf[i, j] = q[i, j]
            buf[i, 3 + j] = qd[i, j]
            buf[i, 18 + j] = torque[i, j]
        for j in range(9):
            buf[i, 6 + j] = ref[r, j]
        e1, e2, e3 = q[i, 0] - ref[r, 0], q[i, 1] - ref[r, 1], q[i, 2] - ref[r, 2]
        buf[i, 15], buf[i, 16], buf[i, 17] = e1, e2, e3
        f1, f2, f3 = qd[i, 0] - ref[r, 3], qd[i, 1] - ref[r, 4], qd[i, 2] - ref[r, 5]
        position, velocity, torque_cost, increment = tracking_cost(
            weights[0],
            weights[1],
            weights[2],
            weights[3],
            weights[4],
            weights[5],
            inertia,
            sigma,
            tolerance,
            e1,
            e2,
            e3,
            f1,
            f2,
            f3,
            clipped[i, 0],
            clipped[i, 1],
            clipped[i, 2],
            previous[i, 0],
            previous[i, 1],
            previous[i, 2],
            q[i, 1],
        )
        factor = 1.0 if inside[i] else float(1 + max(max_steps - k[i], 0))
        total = position + velocity + torque_cost + increment
        reward[i] = -(total * factor) * scale
        share = -(factor * scale)
        terms[i, 0] = position * share
        terms[i, 1] = velocity * share
        terms[i, 2] = torque_cost * share
        terms[i, 3] = increment * share
        for j in range(15):
            obs[i, j] = buf[i, j]


_compiled_observe = None


def observe_compiled():
    """:func:`observe` as one compiled loop over arms (numba, compiled on first use, cached on disk)."""
    global _compiled_observe
    if _compiled_observe is None:
        from numba.extending import register_jitable

        variation = register_jitable(acceleration_variation)
        cost = register_jitable(_rebound(tracking_cost, acceleration_variation=variation, excess=register_jitable(excess)))
        _compiled_observe = compiled_kernel(_rebound(_observe_loops, tracking_cost=cost))
    return _compiled_observe
