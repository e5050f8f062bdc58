"""One GAP-EKF sample step on a network's arrays, in two transcriptions of the same arithmetic.

:func:`step_numpy` is the reference, written with numpy array operations. :func:`step_numba` is the same
algorithm as explicit loops compiled by numba: a step of the reference costs ~40 numpy calls (~40 us),
the compiled one about 1 us, which is what lets the controller run its networks at 1 kHz many times
faster than real time. ``tests/agents/rbf_fuzzy_vsc/test_gap_ekf.py`` holds the two to the same events and to 1e-10.

Both take the network's arrays (``mu (cap, nx)``, ``sigma (cap,)``, ``a (cap, ny)``, ``p (cap, z, z)``),
the live size ``n >= 1``, the bias unit (``bias (ny,)`` and its covariance ``pb (ny, ny)``, used only if
``use_bias``), the output map ``h`` (``m x ny``: the sample is ``y = h yhat(x)``, the identity for plain
regression), the settings packed in one float array (:data:`SETTINGS`, so that a call passes few
arguments: numba's dispatch costs about 0.1 us per argument) and the sample count. They adjust neuron
``r`` (and the bias) in place when that is the decision, write the a-priori ``error``, the a-posteriori
output ``posterior`` at ``x`` and the squared norms of both errors into ``sq`` (the second only when they
adjust or prune: after growth the caller knows the posterior), and return ``(code, r, d)``: ``ADJUST``
(EKF on the nearest neuron r), ``GROW`` (the caller adds a neuron at x with amplitude
``p0 h^T (p0 h h^T + r I)^-1 error`` (``error`` itself for the identity) and width ``kappa d``;
``posterior`` holds the output before it) or ``PRUNE`` (EKF done, then the caller removes r;
``posterior`` already excludes it).

The bias unit (a departure, off by default) is one more block of the block-diagonal EKF, updated with
the nearest neuron from the same innovation (decoupled EKF): with ``B_b = h``,
``S = R I + B_r^T P_r B_r + h P_b h^T``, ``K_r = P_r B_r S^-1``, ``K_b = P_b h^T S^-1``. It has no
random-walk term: it is the constant part of the target, not something to track.
"""

from __future__ import annotations

import math

import numpy as np

from sarf_gym.physics.backends import compiled_kernel, numba_available, resolve_backend  # noqa: F401  (numba_available: kept importable here)

ADJUST, GROW, PRUNE = 0, 1, 2
#: the entries of the ``settings`` array, in order (flags as 0.0 / 1.0; max_neurons inf for no cap)
SETTINGS = (
    "eps_max",
    "log_decay",
    "eps_min",
    "kappa",
    "r",
    "q0",
    "e_growth",
    "e_prune",
    "sigma_min",
    "influence_exponent",
    "max_neurons",
    "use_bias",
    "prune_printed",
    "adapt_shape",
)


def _measurement_jacobian(a_r, s_r, phi_r, diff_r, d2_r, h):
    """``B^T``: the derivative of the measurement ``H yhat`` by the nearest unit's ``w = [a_r, mu_r, sigma_r]``."""
    ny, nx = a_r.shape[0], diff_r.shape[0]
    z = ny + nx + 1
    bt = np.zeros((ny, z))  # d yhat / d w
    bt[np.arange(ny), np.arange(ny)] = phi_r
    g = 2.0 * phi_r / (s_r * s_r)
    bt[:, ny : ny + nx] = np.outer(a_r, g * diff_r)
    bt[:, z - 1] = a_r * (g * d2_r / s_r)
    return h @ bt


def _ekf_update(mu, sigma, a, p, bias, pb, h, r, bt, s_r, error, r_noise, q0, sigma_min, use_bias):
    """The EKF step of unit ``r`` (and of the bias, with its own covariance ``pb``), in place; returns the
    bias's change (zeros without a bias)."""
    ny, z = a.shape[1], bt.shape[1]
    nx, m = z - ny - 1, h.shape[0]
    pr = p[r]
    pbr = pr @ bt.T
    innov = bt @ pbr + r_noise * np.eye(m)
    if use_bias:
        pbb = pb @ h.T
        innov += h @ pbb
    gain = np.linalg.solve(innov, pbr.T).T  # P B (R I + B^T P B)^-1
    dw = gain @ error
    a[r] += dw[:ny]
    mu[r] += dw[ny : ny + nx]
    sigma[r] = max(s_r + dw[z - 1], sigma_min)
    p_new = pr - gain @ pbr.T + q0 * np.eye(z)
    p[r] = 0.5 * (p_new + p_new.T)
    db = np.zeros(ny)
    if use_bias:
        gain_b = np.linalg.solve(innov, pbb.T).T
        db = gain_b @ error
        bias += db
        pb_new = pb - gain_b @ pbb.T
        pb[:] = 0.5 * (pb_new + pb_new.T)
    return db


def step_numpy(mu, sigma, a, p, n, bias, pb, x, y, h, settings, n_samples, posterior, error, sq):
    (
        eps_max,
        log_decay,
        eps_min,
        kappa,
        r_noise,
        q0,
        e_growth,
        e_prune,
        sigma_min,
        nexp,
        max_neurons,
        use_bias,
        prune_printed,
        adapt_shape,
    ) = settings
    eps_n = max(eps_max * math.exp(log_decay * n_samples), eps_min)
    can_grow = n < max_neurons
    diff = x - mu[:n]
    d2 = np.einsum("ij,ij->i", diff, diff)
    phi = np.exp(-d2 / sigma[:n] ** 2)
    yhat = phi @ a[:n] + (bias if use_bias else 0.0)
    error[:] = y - h @ yhat
    sq[0] = float(error @ error)
    r = int(np.argmin(d2))
    d = math.sqrt(d2[r])
    vol_sum = float(((1.8 * sigma[:n]) ** nexp).sum())
    if can_grow and d > eps_n:
        new_vol = (1.8 * kappa * d) ** nexp
        if math.sqrt(float(error @ error)) * new_vol / (vol_sum + new_vol) > e_growth:
            posterior[:] = yhat
            return GROW, r, d

    a_r = a[r].copy()
    s_r = float(sigma[r])
    phi_r = float(phi[r])
    bt = _measurement_jacobian(a_r, s_r, phi_r, diff[r], d2[r], h)
    if not adapt_shape:  # the amplitude alone: the centre and width keep the values growth gave them
        bt[:, a_r.shape[0] :] = 0.0
    db = _ekf_update(mu, sigma, a, p, bias, pb, h, r, bt, s_r, error, r_noise, q0, sigma_min, use_bias)

    du = x - mu[r]
    phi_new = math.exp(-float(du @ du) / (sigma[r] * sigma[r]))
    posterior[:] = yhat - phi_r * a_r + phi_new * a[r] + db
    vol_sum += (1.8 * sigma[r]) ** nexp - (1.8 * s_r) ** nexp
    influence = math.sqrt(float(a[r] @ a[r])) * (1.8 * sigma[r]) ** nexp / vol_sum
    code = ADJUST
    if (influence > e_prune) if prune_printed else (influence < e_prune):
        posterior -= phi_new * a[r]
        code = PRUNE
    left = y - h @ posterior
    sq[1] = float(left @ left)
    return code, r, d


# Kept whole (about 170 lines): numba compiles it into one kernel of ~1 us a sample; the loops transcribe
# step_numpy line for line (tests/agents/rbf_fuzzy_vsc/test_gap_ekf.py holds them to 1e-10), and helpers would add calls.
def _step_loops(mu, sigma, a, p, n, bias, pb, x, y, h, settings, n_samples, posterior, error, sq):
    eps_max, log_decay, eps_min, kappa = settings[0], settings[1], settings[2], settings[3]
    r_noise, q0, e_growth, e_prune, sigma_min = settings[4], settings[5], settings[6], settings[7], settings[8]
    nexp, max_neurons, use_bias, prune_printed = settings[9], settings[10], settings[11] != 0.0, settings[12] != 0.0
    adapt_shape = settings[13] != 0.0
    eps_n = max(eps_max * math.exp(log_decay * n_samples), eps_min)
    can_grow = n < max_neurons
    nx = x.shape[0]
    ny = a.shape[1]
    m = h.shape[0]
    z = ny + nx + 1
    nb = ny if use_bias else 0
    yhat = np.zeros(ny)
    for j in range(nb):
        yhat[j] = bias[j]
    best = np.inf
    r = 0
    phi_r = 0.0
    vol_sum = 0.0
    for k in range(n):
        d2 = 0.0
        for i in range(nx):
            t = x[i] - mu[k, i]
            d2 += t * t
        ph = math.exp(-d2 / (sigma[k] * sigma[k]))
        for j in range(ny):
            yhat[j] += ph * a[k, j]
        if d2 < best:
            best = d2
            r = k
            phi_r = ph
        vol_sum += (1.8 * sigma[k]) ** nexp
    e2 = 0.0
    for i in range(m):
        acc = 0.0
        for j in range(ny):
            acc += h[i, j] * yhat[j]
        error[i] = y[i] - acc
        e2 += error[i] * error[i]
    sq[0] = e2
    d = math.sqrt(best)
    if can_grow and d > eps_n:
        new_vol = (1.8 * kappa * d) ** nexp
        if math.sqrt(e2) * new_vol / (vol_sum + new_vol) > e_growth:
            for j in range(ny):
                posterior[j] = yhat[j]
            return GROW, r, d

    s_r = sigma[r]
    a_r = a[r].copy()
    g = 2.0 * phi_r / (s_r * s_r)
    bf = np.zeros((ny, z))  # d yhat / d w
    for j in range(ny):
        bf[j, j] = phi_r
        if adapt_shape:  # else the amplitude alone (step_numpy)
            for i in range(nx):
                bf[j, ny + i] = a_r[j] * g * (x[i] - mu[r, i])
            bf[j, z - 1] = a_r[j] * (g * best / s_r)
    bt = np.zeros((m, z))  # B^T of the measurement y = H yhat
    for i in range(m):
        for k in range(z):
            acc = 0.0
            for j in range(ny):
                acc += h[i, j] * bf[j, k]
            bt[i, k] = acc
    pr = p[r]
    # rows 0..z-1: P_r B_r; rows z..z+nb-1: P_b h^T (the bias block)
    pbm = np.zeros((z + nb, m))
    for i in range(z):
        for j in range(m):
            acc = 0.0
            for k in range(z):
                acc += pr[i, k] * bt[j, k]
            pbm[i, j] = acc
    for i in range(nb):
        for j in range(m):
            acc = 0.0
            for k in range(ny):
                acc += pb[i, k] * h[j, k]
            pbm[z + i, j] = acc
    innov = np.zeros((m, m))
    for i in range(m):
        for j in range(m):
            acc = 0.0
            for k in range(z):
                acc += bt[i, k] * pbm[k, j]
            for k in range(nb):
                acc += h[i, k] * pbm[z + k, j]
            innov[i, j] = acc
        innov[i, i] += r_noise
    # Cholesky of the (symmetric positive definite) innovation covariance, then gain^T = innov^-1 pbm^T
    chol = np.zeros((m, m))
    for i in range(m):
        for j in range(i + 1):
            acc = innov[i, j]
            for k in range(j):
                acc -= chol[i, k] * chol[j, k]
            chol[i, j] = math.sqrt(acc) if i == j else acc / chol[j, j]
    gain_t = np.zeros((m, z + nb))
    for col in range(z + nb):
        for i in range(m):  # forward substitution
            acc = pbm[col, i]
            for k in range(i):
                acc -= chol[i, k] * gain_t[k, col]
            gain_t[i, col] = acc / chol[i, i]
        for i in range(m - 1, -1, -1):  # back substitution
            acc = gain_t[i, col]
            for k in range(i + 1, m):
                acc -= chol[k, i] * gain_t[k, col]
            gain_t[i, col] = acc / chol[i, i]
    dw = np.zeros(z + nb)
    for i in range(z + nb):
        acc = 0.0
        for j in range(m):
            acc += gain_t[j, i] * error[j]
        dw[i] = acc
    for j in range(ny):
        a[r, j] += dw[j]
    for i in range(nx):
        mu[r, i] += dw[ny + i]
    sigma[r] = max(s_r + dw[z - 1], sigma_min)
    p_new = np.empty((z, z))
    for i in range(z):
        for k in range(z):
            acc = pr[i, k]
            for j in range(m):
                acc -= gain_t[j, i] * pbm[k, j]
            p_new[i, k] = acc
        p_new[i, i] += q0
    for i in range(z):
        for k in range(z):
            pr[i, k] = 0.5 * (p_new[i, k] + p_new[k, i])
    if nb > 0:
        pb_new = np.empty((nb, nb))
        for i in range(nb):
            bias[i] += dw[z + i]
            for k in range(nb):
                acc = pb[i, k]
                for j in range(m):
                    acc -= gain_t[j, z + i] * pbm[z + k, j]
                pb_new[i, k] = acc
        for i in range(nb):
            for k in range(nb):
                pb[i, k] = 0.5 * (pb_new[i, k] + pb_new[k, i])

    du2 = 0.0
    for i in range(nx):
        t = x[i] - mu[r, i]
        du2 += t * t
    phi_new = math.exp(-du2 / (sigma[r] * sigma[r]))
    a2 = 0.0
    for j in range(ny):
        posterior[j] = yhat[j] - phi_r * a_r[j] + phi_new * a[r, j]
        if nb > 0:
            posterior[j] += dw[z + j]
        a2 += a[r, j] * a[r, j]
    vol_sum += (1.8 * sigma[r]) ** nexp - (1.8 * s_r) ** nexp
    influence = math.sqrt(a2) * (1.8 * sigma[r]) ** nexp / vol_sum
    code = ADJUST
    if (influence > e_prune) if prune_printed else (influence < e_prune):
        for j in range(ny):
            posterior[j] -= phi_new * a[r, j]
        code = PRUNE
    left2 = 0.0
    for i in range(m):
        acc = y[i]
        for j in range(ny):
            acc -= h[i, j] * posterior[j]
        left2 += acc * acc
    sq[1] = left2
    return code, r, d


def bias_step_numpy(bias, pb, y, h, settings, n_samples, posterior, error, sq):
    """The step of a network with a bias unit and no neuron yet: grow (``GROW``: the caller adds the first
    neuron) if the error passes the growth threshold (no neuron, so ``d`` is infinite and the new neuron's
    share of the influence is 1), else a Kalman step on the bias alone (``ADJUST``)."""
    r_noise, e_growth, max_neurons = settings[4], settings[6], settings[10]
    m = h.shape[0]
    error[:] = y - h @ bias
    sq[0] = float(error @ error)
    if max_neurons > 0 and math.sqrt(sq[0]) > e_growth:
        posterior[:] = bias
        return GROW
    pbh = pb @ h.T
    innov = h @ pbh + r_noise * np.eye(m)
    gain = np.linalg.solve(innov, pbh.T).T
    bias += gain @ error
    pb_new = pb - gain @ pbh.T
    pb[:] = 0.5 * (pb_new + pb_new.T)
    posterior[:] = bias
    left = y - h @ posterior
    sq[1] = float(left @ left)
    return ADJUST


# Kept whole (about 70 lines): numba compiles it into one kernel, the bias-only step's loops with the
# Cholesky solve written out (a call to a helper would cost more than the solve of a 3 x 3 system).
def _bias_step_loops(bias, pb, y, h, settings, n_samples, posterior, error, sq):
    r_noise, e_growth, max_neurons = settings[4], settings[6], settings[10]
    m, ny = h.shape
    e2 = 0.0
    for i in range(m):
        acc = y[i]
        for j in range(ny):
            acc -= h[i, j] * bias[j]
        error[i] = acc
        e2 += acc * acc
    sq[0] = e2
    if max_neurons > 0 and math.sqrt(e2) > e_growth:
        for j in range(ny):
            posterior[j] = bias[j]
        return GROW
    pbh = np.zeros((ny, m))  # P_b h^T
    for i in range(ny):
        for j in range(m):
            acc = 0.0
            for k in range(ny):
                acc += pb[i, k] * h[j, k]
            pbh[i, j] = acc
    innov = np.zeros((m, m))
    for i in range(m):
        for j in range(m):
            acc = 0.0
            for k in range(ny):
                acc += h[i, k] * pbh[k, j]
            innov[i, j] = acc
        innov[i, i] += r_noise
    # gain^T = innov^-1 pbh^T by a Cholesky factor, as the unit step solves it: LAPACK's solve would round by
    # the kernel OpenBLAS picks for the CPU
    chol = np.zeros((m, m))
    for i in range(m):
        for j in range(i + 1):
            acc = innov[i, j]
            for k in range(j):
                acc -= chol[i, k] * chol[j, k]
            chol[i, j] = math.sqrt(acc) if i == j else acc / chol[j, j]
    gain = np.zeros((ny, m))
    for col in range(ny):
        for i in range(m):  # forward substitution
            acc = pbh[col, i]
            for k in range(i):
                acc -= chol[i, k] * gain[col, k]
            gain[col, i] = acc / chol[i, i]
        for i in range(m - 1, -1, -1):  # back substitution
            acc = gain[col, i]
            for k in range(i + 1, m):
                acc -= chol[k, i] * gain[col, k]
            gain[col, i] = acc / chol[i, i]
    for i in range(ny):
        acc = 0.0
        for j in range(m):
            acc += gain[i, j] * error[j]
        bias[i] += acc
    pb_new = np.empty((ny, ny))
    for i in range(ny):
        for k in range(ny):
            acc = pb[i, k]
            for j in range(m):
                acc -= gain[i, j] * pbh[k, j]
            pb_new[i, k] = acc
    left2 = 0.0
    for i in range(ny):
        for k in range(ny):
            pb[i, k] = 0.5 * (pb_new[i, k] + pb_new[k, i])
        posterior[i] = bias[i]
    for i in range(m):
        acc = y[i]
        for j in range(ny):
            acc -= h[i, j] * posterior[j]
        left2 += acc * acc
    sq[1] = left2
    return ADJUST


def predict_numpy(mu, sigma, a, bias, n, x):
    """The network's output at ``x``: ``sum_j a_j exp(-|x - mu_j|^2 / sigma_j^2) + bias`` over the ``n`` live
    units (the reference; a new array)."""
    if n == 0:
        return bias.copy()
    diff = mu[:n] - x
    phi = np.exp(-np.einsum("ij,ij->i", diff, diff) / (sigma[:n] ** 2))
    return phi @ a[:n] + bias


def _predict_loops(mu, sigma, a, bias, n, x):
    """:func:`predict_numpy` as loops (compiled: a prediction of a few units costs ~10 numpy calls, ~10 us)."""
    out = bias.copy()
    for j in range(n):
        d2 = 0.0
        for i in range(x.shape[0]):
            t = mu[j, i] - x[i]
            d2 += t * t
        phi = math.exp(-d2 / (sigma[j] * sigma[j]))
        for k in range(out.shape[0]):
            out[k] += phi * a[j, k]
    return out


_compiled = None
_compiled_bias = None
_compiled_predict = None


def compiled_step():
    """The loop transcription compiled by numba (on first use; cached on disk by numba)."""
    global _compiled
    if _compiled is None:
        _compiled = compiled_kernel(_step_loops, error_model="numpy")  # inf/nan, as numpy, never raise
    return _compiled


def step_numba(*args):
    return compiled_step()(*args)


def compiled_bias_step():
    """:func:`bias_step_numpy`'s loop transcription, compiled by numba on first use."""
    global _compiled_bias
    if _compiled_bias is None:
        _compiled_bias = compiled_kernel(_bias_step_loops, error_model="numpy")
    return _compiled_bias


def compiled_predict():
    """:func:`predict_numpy`'s loop transcription, compiled by numba on first use."""
    global _compiled_predict
    if _compiled_predict is None:
        _compiled_predict = compiled_kernel(_predict_loops, error_model="numpy")
    return _compiled_predict


def select_predict(backend: str):
    """The prediction function of the backend :func:`~sarf_gym.physics.backends.resolve_backend` picks."""
    return predict_numpy if resolve_backend(backend) == "numpy" else compiled_predict()


def select_backend(backend: str):
    """``(name, step function, bias-only step function)`` of the backend
    :func:`~sarf_gym.physics.backends.resolve_backend` picks."""
    if resolve_backend(backend) == "numpy":
        return "numpy", step_numpy, bias_step_numpy
    return "numba", compiled_step(), compiled_bias_step()
