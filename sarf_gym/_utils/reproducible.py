"""Array arithmetic whose rounding does not depend on the CPU: the numpy side of the learners' transcriptions.

Two things in numpy round by the machine it runs on:

- ``np.exp`` (and the other transcendental ufuncs) on float64 arrays: numpy dispatches them to AVX-512
  kernels where the CPU has AVX-512 and to the C library's ``exp`` elsewhere; the two differ in the last bit
  for about 5 % of arguments (measured on this project's CPUs; ``NPY_DISABLE_CPU_FEATURES`` switches
  the dispatch off).
- Matrix products, ``np.dot``, ``@``, ``np.linalg``: OpenBLAS picks its kernels by the CPU
  (``OPENBLAS_CORETYPE``), and its Haswell and SkylakeX kernels sum the same products in other orders.

:func:`libm_exp` calls the C library's ``exp`` element by element, which is what numba's ``math.exp``
compiles to; :func:`sequential_sum` sums along an axis from the first element to the last (``cumsum``
accumulates strictly in order), which is how the compiled loops sum. A numpy transcription built from these
and from elementwise ``+ - * /`` (exactly rounded whatever the SIMD width) has the bits of its numba twin on
every x86-64 CPU.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["libm_exp", "sequential_sum", "matmul", "dot", "solve_spd"]


def libm_exp(values) -> np.ndarray:
    """``exp`` of each element through the C library (``math.exp``), not numpy's SIMD kernels."""
    values = np.asarray(values, dtype=float)
    return np.fromiter(map(math.exp, values.ravel()), float, values.size).reshape(values.shape)


def sequential_sum(values, axis: int = -1) -> np.ndarray:
    """The sum along ``axis`` taken in order, ``((v0 + v1) + v2) + ...``, as a loop from the first element
    sums (numpy's ``sum`` is pairwise, and its blocking depends on the length)."""
    values = np.asarray(values, dtype=float)
    if values.shape[axis] == 0:
        return np.zeros(np.delete(values.shape, axis if axis >= 0 else values.ndim + axis))
    return np.take(np.cumsum(values, axis=axis), -1, axis=axis)


def matmul(a, b) -> np.ndarray:
    """``a @ b`` (``b`` a matrix or a vector) with each entry summed in order over the shared index."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if b.ndim == 1:
        return sequential_sum(a * b[None, :], axis=1)
    return sequential_sum(a[:, :, None] * b[None, :, :], axis=1)


def dot(u, v) -> float:
    """``u @ v`` of two vectors, summed in order."""
    return float(sequential_sum(np.asarray(u, dtype=float) * np.asarray(v, dtype=float)))


def solve_spd(a, b) -> np.ndarray:
    """``a^-1 b`` for a small symmetric positive definite ``a`` (``b`` a vector or a matrix of columns), by a
    Cholesky factor and two substitutions written out in Python floats (LAPACK's ``solve`` rounds by the
    kernel the CPU gets)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    m = a.shape[0]
    low = [[0.0] * m for _ in range(m)]
    for i in range(m):
        for j in range(i + 1):
            acc = float(a[i, j])
            for k in range(j):
                acc -= low[i][k] * low[j][k]
            low[i][j] = math.sqrt(acc) if i == j else acc / low[j][j]
    columns = b.reshape(m, -1)
    out = np.empty_like(columns)
    for c in range(columns.shape[1]):
        x = [0.0] * m
        for i in range(m):  # forward substitution
            acc = float(columns[i, c])
            for k in range(i):
                acc -= low[i][k] * x[k]
            x[i] = acc / low[i][i]
        for i in range(m - 1, -1, -1):  # back substitution
            acc = x[i]
            for k in range(i + 1, m):
                acc -= low[k][i] * x[k]
            x[i] = acc / low[i][i]
        out[:, c] = x
    return out.reshape(b.shape)
