"""The arithmetic of ``rbf-fuzzy-vsc``'s measured training signal (``training="measured"``), in two
transcriptions with the same bits.

Each control step the measured loop filters q' and the applied torque, builds the output maps through which
the networks see the torque (q''_f for M, q'_f for C), subtracts the nominal model and the networks'
a-priori outputs, and passes what is left from network to network (the agent's module,
:mod:`sarf_gym.agents.rbf_fuzzy_vsc`, describes the method). On 3-vectors this is some 35 numpy calls a
step (about 60 us); compiled, the same operations take 8 calls of about 1 us around the networks' own steps.

:data:`NUMPY` is the reference; ``select("numba")`` gives the same functions compiled by numba (on first
use). Their matrix-vector products are :func:`matvec`, a sum over the columns from left to right of exactly
rounded elementwise products, the same operations in the same order in numpy and in numba, and so the same
bits on every CPU. A BLAS ``dgemv`` (``np.dot``, ``@``) rounds by the kernel that OpenBLAS picks for the CPU
(``OPENBLAS_CORETYPE``: its Haswell and SkylakeX kernels part on these products), so no BLAS call is made.
``tests/agents/rbf_fuzzy_vsc/test_measured_signal.py`` holds the two transcriptions equal on random samples
and over whole episodes; ``tests/reliability/test_cpu_independence.py`` holds an episode equal under either
kernel.

``constants`` packs the networks' input normalisation and the maps' scales:
``(q offset, q range, q' offset, q' range, C scale, M scale)``.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from sarf_gym.physics.backends import compiled_kernel, resolve_backend

__all__ = ["NUMPY", "select", "CHAIN", "matvec"]

#: the order in which the networks share the torque residual, each seeing what the ones before it left
CHAIN = ("F", "C", "M", "G")


def matvec(a, v):
    """``a @ v`` for a 2-D ``a``: the products of each column summed from left to right, as numba and numpy
    both round them, whatever BLAS kernel the CPU would pick."""
    out = a[:, 0] * v[0]
    for j in range(1, a.shape[1]):
        out = out + a[:, j] * v[j]
    return out


def filtered_sample(q, qd, v_prev, tau_filtered, tau_prev, alpha, dt, constants):
    """One step of the first-order filters and what the networks see: ``(v, tau, xq, xv, xc, map_c, map_m)``
    (filtered q' and torque, the M/G, F and C networks' inputs, the C and M output maps)."""
    q_offset, q_range, qd_offset, qd_range = constants[0], constants[1], constants[2], constants[3]
    c_scale, m_scale = constants[4], constants[5]
    v = v_prev + alpha * (qd - v_prev)
    acc = (v - v_prev) / dt
    tau = tau_filtered + alpha * (tau_prev - tau_filtered)
    xq = (q + q_offset) / q_range
    xv = (v + qd_offset) / qd_range
    xc = np.concatenate((xq, xv))
    map_c = np.zeros((3, 3))  # [[v1, v2, 0], [0, 0, v1], [0, 0, 0]] C_scale
    map_c[0, 0], map_c[0, 1], map_c[1, 2] = v[0] * c_scale, v[1] * c_scale, v[0] * c_scale
    map_m = np.zeros((3, 4))  # [[a1, a2, 0, 0], [0, a1, a2, 0], [0, 0, 0, a3]] M_scale
    map_m[0, 0], map_m[0, 1] = acc[0] * m_scale, acc[1] * m_scale
    map_m[1, 1], map_m[1, 2], map_m[2, 3] = acc[0] * m_scale, acc[1] * m_scale, acc[2] * m_scale
    return v, tau, xq, xv, xc, map_c, map_m


def torque_residual(tau, nominal, g_nom, map_m, map_c, map_f, map_g, prior_m, prior_c, prior_f, prior_g, constants):
    """``tau - (nominal model torque) - sum of H f(x)`` over the networks M, C, F and, if ``prior_g`` is not
    empty, G (in that order, the networks' own). ``nominal`` is the nominal model's entries at (q, v)
    (:meth:`~sarf_gym.agents.model_terms.ModelTerms.entries`, as an array)."""
    c_scale, m_scale = constants[4], constants[5]
    nominal_torque = (
        matvec(map_m, nominal[0:4]) / m_scale
        + matvec(map_c, nominal[4:7]) / c_scale
        + nominal[7:10]
        + np.array((0.0, 0.0, g_nom))
    )
    learned = 0.0 + matvec(map_m, prior_m)  # the order of Python's sum(), which starts from 0
    learned = learned + matvec(map_c, prior_c)
    learned = learned + matvec(map_f, prior_f)
    if prior_g.shape[0] > 0:
        learned = learned + matvec(map_g, prior_g)
    return tau - nominal_torque - learned


def seen_through(residual, h, prior):
    """The target a network is given: what is left of the torque, plus its own a-priori share ``h prior``."""
    return residual + matvec(h, prior)


def left_after(residual, h, posterior, prior):
    """What is left for the next network once this one has moved from ``prior`` to ``posterior``."""
    return residual - matvec(h, posterior - prior)


NUMPY = SimpleNamespace(
    backend="numpy",
    filtered_sample=filtered_sample,
    torque_residual=torque_residual,
    seen_through=seen_through,
    left_after=left_after,
)
_numba = None


def _compiled() -> SimpleNamespace:
    global _numba
    if _numba is None:
        import types

        from numba.extending import register_jitable

        names = {**globals(), "matvec": register_jitable(matvec)}

        def jit(function):  # inf and nan as numpy gives them, never an exception
            body = types.FunctionType(function.__code__, names, function.__name__, function.__defaults__)
            return compiled_kernel(body, error_model="numpy")

        _numba = SimpleNamespace(
            backend="numba",
            filtered_sample=jit(filtered_sample),
            torque_residual=jit(torque_residual),
            seen_through=jit(seen_through),
            left_after=jit(left_after),
        )
    return _numba


def select(backend: str) -> SimpleNamespace:
    """The transcription that :func:`~sarf_gym.physics.backends.resolve_backend` picks for ``backend``."""
    return NUMPY if resolve_backend(backend) == "numpy" else _compiled()
