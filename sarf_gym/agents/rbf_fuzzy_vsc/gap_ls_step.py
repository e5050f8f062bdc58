"""One sample step of :class:`~sarf_gym.agents.rbf_fuzzy_vsc.gap_ls.GapLsRBF`, in two transcriptions of the same
arithmetic: :func:`step_numpy` (the reference, numpy operations) and :func:`step_numba` (explicit loops
compiled by numba, about 1-3 us a step). Neither calls BLAS nor numpy's SIMD ``exp``
(:mod:`sarf_gym._utils.reproducible`): sums run in order, so both give the same bits on every x86-64 CPU.
``tests/agents/rbf_fuzzy_vsc/test_learners.py`` holds them to the same decisions and outputs.

Both take the network's arrays (centres ``mu (cap, nx)``, widths ``sigma (cap,)``, output weights
``w (cap + 1, ny)`` whose row 0 is the bias unit, the amplitude covariance ``p (cap + 1, cap + 1)``), the
live number of Gaussian units ``n >= 0``, the sample ``(x, y)``, and the ring buffer of kept samples
(``buf_x (memory, nx)``, ``buf_y (memory, ny)`` and their basis rows ``buf_phi (memory, cap + 1)``; row
``slot`` is overwritten with this sample: centres and widths never move, so a kept row stays exact), the
sufficient statistics of the kept samples ``stats = [F^T F, F^T Y]`` (``(cap + 1, cap + 1 + ny)``: the
overwritten sample leaves them when the buffer is ``full``, this one enters), the settings packed in one
float array (:data:`SETTINGS`) and the sample count. They
write the a-priori ``error``, the a-posteriori output ``posterior`` at ``x`` and the squared norms of the
a-priori and a-posteriori errors into ``sq`` (the second not after growth) and return ``(code, d)``:

- ``GROW``: the growth test passed (``d > eps_n`` and the new unit's influence
  ``|e| v_new / (sum_k v_k + v_new) > e_growth`` with ``v = (1.8 width)^nexp``); nothing was changed
  but the buffer, ``posterior`` holds the output before growth; the caller adds the unit and refits.
  ``d`` is the distance to the nearest centre (``inf`` without units).
- ``ADJUST``: one recursive-least-squares step on all amplitudes jointly (no forgetting)::

      k = P phi / (r + phi^T P phi);   W += k e^T;   P -= (P phi)(P phi)^T / (r + phi^T P phi)
"""

from __future__ import annotations

import math

import numpy as np

from sarf_gym._utils.reproducible import libm_exp, sequential_sum
from sarf_gym.physics.backends import compiled_kernel, resolve_backend

ADJUST, GROW = 0, 1
#: the entries of the ``settings`` array, in order (max_neurons inf for no cap)
SETTINGS = ("eps_max", "log_decay", "eps_min", "kappa", "r", "e_growth", "influence_exponent", "max_neurons")


def step_numpy(mu, sigma, w, p, n, x, y, buf_x, buf_y, buf_phi, slot, full, stats, settings, n_samples, posterior, error, sq):
    eps_max, log_decay, eps_min, kappa, r_noise, e_growth, nexp, max_neurons = settings
    eps_n = max(eps_max * math.exp(log_decay * n_samples), eps_min)
    can_grow = n < max_neurons
    nb = n + 1
    cap1 = stats.shape[0]
    if full:  # the sample this one overwrites leaves the kept statistics
        old = buf_phi[slot, :nb]
        stats[:nb, :nb] -= np.outer(old, old)
        stats[:nb, cap1:] -= np.outer(old, buf_y[slot])
    buf_x[slot] = x
    buf_y[slot] = y
    diff = x - mu[:n]
    d2 = sequential_sum(diff * diff, axis=1)
    phi = buf_phi[slot, :nb]
    phi[0] = 1.0
    phi[1:] = libm_exp(-d2 / (sigma[:n] * sigma[:n]))
    stats[:nb, :nb] += np.outer(phi, phi)
    stats[:nb, cap1:] += np.outer(phi, y)
    yhat = sequential_sum(phi[:, None] * w[:nb], axis=0)
    error[:] = y - yhat
    sq[0] = float(sequential_sum(error * error))
    d = math.sqrt(float(d2.min())) if n else math.inf
    if can_grow and d > eps_n:
        if n:
            new_vol = (1.8 * kappa * d) ** nexp
            share = new_vol / (float(sequential_sum((1.8 * sigma[:n]) ** nexp)) + new_vol)
        else:
            share = 1.0
        if math.sqrt(float(sequential_sum(error * error))) * share > e_growth:
            posterior[:] = yhat
            return GROW, d
    pn = p[:nb, :nb]
    pphi = sequential_sum(pn * phi[None, :], axis=1)
    quad = float(sequential_sum(phi * pphi))
    denom = r_noise + quad
    w[:nb] += np.outer(pphi / denom, error)
    pn -= np.outer(pphi, pphi) / denom
    posterior[:] = yhat + (quad / denom) * error
    left = y - posterior
    sq[1] = float(sequential_sum(left * left))
    return ADJUST, d


# Kept whole (about 80 lines): numba compiles it into one kernel; it transcribes step_numpy loop for loop
# (tests/agents/rbf_fuzzy_vsc/test_learners.py holds them together).
def _step_loops(mu, sigma, w, p, n, x, y, buf_x, buf_y, buf_phi, slot, full, stats, settings, n_samples, posterior, error, sq):
    eps_max, log_decay, eps_min, kappa = settings[0], settings[1], settings[2], settings[3]
    r_noise, e_growth, nexp, max_neurons = settings[4], settings[5], settings[6], settings[7]
    eps_n = max(eps_max * math.exp(log_decay * n_samples), eps_min)
    can_grow = n < max_neurons
    nx = x.shape[0]
    ny = w.shape[1]
    nb = n + 1
    cap1 = stats.shape[0]
    phi = buf_phi[slot]
    if full:  # the sample this one overwrites leaves the kept statistics
        for i in range(nb):
            for k in range(nb):
                stats[i, k] -= phi[i] * phi[k]
            for j in range(ny):
                stats[i, cap1 + j] -= phi[i] * buf_y[slot, j]
    for i in range(nx):
        buf_x[slot, i] = x[i]
    for j in range(ny):
        buf_y[slot, j] = y[j]
    phi[0] = 1.0
    best = np.inf
    vol_sum = 0.0
    for k in range(n):
        d2 = 0.0
        for i in range(nx):
            t = x[i] - mu[k, i]
            d2 += t * t
        phi[k + 1] = math.exp(-d2 / (sigma[k] * sigma[k]))
        if d2 < best:
            best = d2
        vol_sum += (1.8 * sigma[k]) ** nexp
    for i in range(nb):
        for k in range(nb):
            stats[i, k] += phi[i] * phi[k]
        for j in range(ny):
            stats[i, cap1 + j] += phi[i] * y[j]
    e2 = 0.0
    for j in range(ny):
        acc = 0.0
        for k in range(nb):
            acc += phi[k] * w[k, j]
        posterior[j] = acc
        error[j] = y[j] - acc
        e2 += error[j] * error[j]
    sq[0] = e2
    d = math.sqrt(best)
    if can_grow and d > eps_n:
        share = 1.0
        if n > 0:
            new_vol = (1.8 * kappa * d) ** nexp
            share = new_vol / (vol_sum + new_vol)
        if math.sqrt(e2) * share > e_growth:
            return GROW, d
    pphi = np.empty(nb)
    quad = 0.0
    for i in range(nb):
        acc = 0.0
        for k in range(nb):
            acc += p[i, k] * phi[k]
        pphi[i] = acc
        quad += phi[i] * acc
    denom = r_noise + quad
    for i in range(nb):
        g = pphi[i] / denom
        for j in range(ny):
            w[i, j] += g * error[j]
        for k in range(nb):
            p[i, k] -= pphi[i] * pphi[k] / denom  # as numpy's outer(pphi, pphi) / denom: symmetric
    share = quad / denom
    left2 = 0.0
    for j in range(ny):
        posterior[j] += share * error[j]
        t = y[j] - posterior[j]
        left2 += t * t
    sq[1] = left2
    return ADJUST, d


_compiled = None


def compiled_step():
    """The loop transcription compiled by numba (on first use; cached on disk by numba)."""
    global _compiled
    if _compiled is None:
        _compiled = compiled_kernel(_step_loops, error_model="numpy")  # inf/nan, as numpy, never raise
    return _compiled


def step_numba(*args):
    return compiled_step()(*args)


def select_backend(backend: str):
    """``(name, step function)`` of the backend :func:`~sarf_gym.physics.backends.resolve_backend` picks."""
    if resolve_backend(backend) == "numpy":
        return "numpy", step_numpy
    return "numba", compiled_step()
