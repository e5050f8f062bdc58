"""``rbf-fuzzy-vsc``'s measured learning step (``training="measured"``) compiled whole, with the bits of the
step by parts.

By parts (``RbfFuzzyVscAgent._learn_by_parts``), a control step runs the filters, the nominal model, the
networks' a-priori outputs, the torque residual, each network's EKF step in turn (F, C, M, then G) and the
networks' outputs for the control as some twenty calls of compiled kernels of about 1 us, each behind
Python: about 60 us a step. :func:`learn` is one numba function (about 15 us) that makes
the same calls to the same compiled functions (:mod:`~sarf_gym.agents.rbf_fuzzy_vsc.measured_signal`'s, and
:mod:`~sarf_gym.agents.rbf_fuzzy_vsc.gap_ekf_step`'s step and prediction) inside one call, so that the arithmetic, and
therefore every bit, is the same. ``tests/agents/rbf_fuzzy_vsc/test_measured_step.py`` holds whole episodes of the agent equal
on the two paths, the networks growing and pruning, and :func:`nominal_entries` to
:meth:`~sarf_gym.agents.model_terms.ModelTerms.entries` (its Python-float reference).

What stays in Python, where the step by parts takes over: a structural change (the call stops at the
network that grows or prunes, and the learner completes it with its own methods), and a network without a
neuron (its first sample).

The buffer ``sample`` the call fills, in :data:`SAMPLE` order, holds what Python needs when it takes over
and what the control reads after a complete step. The agent's whole act went from about 105 to 80 us a step
on paper-disturbed (``python experiments/scale/act_profile.py rbf-fuzzy-vsc-measured``). Compiling :func:`learn`
takes about 9 s, once per checkout: numba caches it on disk, and a process then loads it in about 0.4 s.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from sarf_gym.agents.rbf_fuzzy_vsc.gap_ekf_step import ADJUST, compiled_predict, compiled_step
from sarf_gym.agents.rbf_fuzzy_vsc.measured_signal import select
from sarf_gym.physics.backends import compiled_kernel

__all__ = ["learn", "model_array", "nominal_entries", "SAMPLE", "SAMPLE_SIZE", "DONE", "NOT_FINITE"]


def _layout(fields) -> dict:
    out, start = {}, 0
    for name, size in fields:
        out[name] = (start, start + size)
        start += size
    return out


#: ``(start, stop)`` of each field of the ``sample`` buffer; ``result`` is (code, r, d) of each network's step
SAMPLE = _layout(
    (
        ("v", 3),
        ("tau", 3),
        ("xq", 3),
        ("xv", 3),
        ("xc", 6),
        ("residual", 3),
        ("target", 3),
        ("result", 12),
        ("out_M", 4),
        ("out_C", 3),
        ("out_F", 3),
        ("out_G", 1),
        ("nominal", 11),
        ("prior_M", 4),
        ("prior_C", 3),
        ("prior_F", 3),
        ("prior_G", 1),
    )
)
SAMPLE_SIZE = max(stop for _, stop in SAMPLE.values())
#: what :func:`learn` returns besides the index (in ``measured_signal.CHAIN``) of the network that changed structure
DONE, NOT_FINITE = -1, -2
# the fields as numba reads them (module-level ints are compile-time constants)
_V, _TAU, _XQ, _XV, _XC = SAMPLE["v"][0], SAMPLE["tau"][0], SAMPLE["xq"][0], SAMPLE["xv"][0], SAMPLE["xc"][0]
_RESIDUAL, _TARGET, _RESULT = SAMPLE["residual"][0], SAMPLE["target"][0], SAMPLE["result"][0]
_OUT_M, _OUT_C, _OUT_F, _OUT_G = SAMPLE["out_M"][0], SAMPLE["out_C"][0], SAMPLE["out_F"][0], SAMPLE["out_G"][0]
_NOMINAL, _PRIOR_M, _PRIOR_C = SAMPLE["nominal"][0], SAMPLE["prior_M"][0], SAMPLE["prior_C"][0]
_PRIOR_F, _PRIOR_G = SAMPLE["prior_F"][0], SAMPLE["prior_G"][0]


def model_array(terms) -> np.ndarray:
    """The constants of a :class:`~sarf_gym.agents.model_terms.ModelTerms` in :func:`nominal_entries`' order."""
    return np.array(
        (terms.a, terms.b, terms.c, terms.m3, terms.g3, terms.viscous, terms.coulomb, terms.wobble, terms.wobble_frequency)
    )


def nominal_entries(model, q, v, t, out) -> None:
    """:meth:`~sarf_gym.agents.model_terms.ModelTerms.entries` into ``out`` (11), the same operations in the
    same order (Coulomb's sign as a float: ``c * 1.0`` is ``c * True``)."""
    a, b, c, m3, g3 = model[0], model[1], model[2], model[3], model[4]
    visc, coul, wobble_amplitude, wobble_frequency = model[5], model[6], model[7], model[8]
    cos2, h = math.cos(q[1]), b * math.sin(q[1])
    wobble = wobble_amplitude * math.sin(wobble_frequency * t)
    out[0] = a + 2.0 * b * cos2
    out[1] = -(c + b * cos2)
    out[2] = c
    out[3] = m3
    out[4] = -h * v[1]
    out[5] = h * (v[1] - v[0])
    out[6] = h * v[0]
    for j in range(3):
        sign = 1.0 if v[j] > 0.0 else (-1.0 if v[j] < 0.0 else 0.0)
        out[7 + j] = visc * v[j] + coul * sign + wobble
    out[10] = g3


_jit = functools.partial(compiled_kernel, error_model="numpy")  # inf and nan as numpy gives them, never an exception
_glue = select("numba")
_filtered_sample, _torque_residual = _glue.filtered_sample, _glue.torque_residual
_seen_through, _left_after = _glue.seen_through, _glue.left_after
_step, _predict, _entries = compiled_step(), compiled_predict(), _jit(nominal_entries)


@_jit
# Kept whole: one compiled call in place of twenty, its parts the compiled functions above. The networks'
# arrays come one by one (numba's dispatch of a tuple of them costs more than of the arrays themselves).
def learn(
    state,
    x,
    v_prev,
    tau_filtered,
    tau_prev,
    alpha,
    dt,
    constants,
    model,
    g_nom,
    map_f,
    map_g,
    counts,
    has_g,
    mu_f,
    sigma_f,
    a_f,
    p_f,
    bias_f,
    pb_f,
    set_f,
    post_f,
    err_f,
    sq_f,
    mu_c,
    sigma_c,
    a_c,
    p_c,
    bias_c,
    pb_c,
    set_c,
    post_c,
    err_c,
    sq_c,
    mu_m,
    sigma_m,
    a_m,
    p_m,
    bias_m,
    pb_m,
    set_m,
    post_m,
    err_m,
    sq_m,
    mu_g,
    sigma_g,
    a_g,
    p_g,
    bias_g,
    pb_g,
    set_g,
    post_g,
    err_g,
    sq_g,
    map_c,
    map_m,
    sample,
):
    """One measured learning step, then the networks' outputs at the control's input ``x``: :data:`DONE`;
    or the index in :data:`~sarf_gym.agents.rbf_fuzzy_vsc.measured_signal.CHAIN` of the network whose step grew or
    pruned (the networks after it not stepped); or :data:`NOT_FINITE` (the torque residual). ``state`` is
    (q, q'); ``counts`` the networks' (size, sample count with this one) in that order; with ``has_g``
    False the G arrays are not read."""
    q, qd = state[0:3].copy(), state[3:6].copy()
    v, tau, xq, xv, xc, mc, mm = _filtered_sample(q, qd, v_prev, tau_filtered, tau_prev, alpha, dt, constants)
    map_c[:, :] = mc
    map_m[:, :] = mm
    sample[_V : _V + 3], sample[_TAU : _TAU + 3], sample[_XQ : _XQ + 3], sample[_XV : _XV + 3] = v, tau, xq, xv
    sample[_XC : _XC + 6] = xc
    nominal = np.empty(11)
    _entries(model, q, v, 0.0, nominal)
    prior_m = _predict(mu_m, sigma_m, a_m, bias_m, counts[4], xq)
    prior_c = _predict(mu_c, sigma_c, a_c, bias_c, counts[2], xc)
    prior_f = _predict(mu_f, sigma_f, a_f, bias_f, counts[0], xv)
    prior_g = _predict(mu_g, sigma_g, a_g, bias_g, counts[6], xq) if has_g else np.zeros(0)
    sample[_PRIOR_M : _PRIOR_M + 4], sample[_PRIOR_C : _PRIOR_C + 3], sample[_PRIOR_F : _PRIOR_F + 3] = prior_m, prior_c, prior_f
    if has_g:
        sample[_PRIOR_G : _PRIOR_G + 1] = prior_g
    residual = _torque_residual(tau, nominal, g_nom, mm, mc, map_f, map_g, prior_m, prior_c, prior_f, prior_g, constants)
    sample[_RESIDUAL : _RESIDUAL + 3] = residual
    if not np.all(np.isfinite(residual)):
        return NOT_FINITE
    for k in range(4 if has_g else 3):  # CHAIN's order: F, C, M, G
        if k == 0:
            h, prior, posterior = map_f, prior_f, post_f
            target = _seen_through(residual, h, prior)
            code, r, d = _step(
                mu_f, sigma_f, a_f, p_f, counts[0], bias_f, pb_f, xv, target, h, set_f, counts[1], post_f, err_f, sq_f
            )
        elif k == 1:
            h, prior, posterior = mc, prior_c, post_c
            target = _seen_through(residual, h, prior)
            code, r, d = _step(
                mu_c, sigma_c, a_c, p_c, counts[2], bias_c, pb_c, xc, target, h, set_c, counts[3], post_c, err_c, sq_c
            )
        elif k == 2:
            h, prior, posterior = mm, prior_m, post_m
            target = _seen_through(residual, h, prior)
            code, r, d = _step(
                mu_m, sigma_m, a_m, p_m, counts[4], bias_m, pb_m, xq, target, h, set_m, counts[5], post_m, err_m, sq_m
            )
        else:
            h, prior, posterior = map_g, prior_g, post_g
            target = _seen_through(residual, h, prior)
            code, r, d = _step(
                mu_g, sigma_g, a_g, p_g, counts[6], bias_g, pb_g, xq, target, h, set_g, counts[7], post_g, err_g, sq_g
            )
        sample[_RESULT + 3 * k], sample[_RESULT + 3 * k + 1], sample[_RESULT + 3 * k + 2] = code, r, d
        if code != ADJUST:  # Python grows or prunes, then goes on by parts
            sample[_TARGET : _TARGET + 3] = target
            return k
        residual = _left_after(residual, h, posterior, prior)
        sample[_RESIDUAL : _RESIDUAL + 3] = residual
    xq_control, xv_control = x[0:3].copy(), x[3:6].copy()
    sample[_OUT_M : _OUT_M + 4] = _predict(mu_m, sigma_m, a_m, bias_m, counts[4], xq_control)
    sample[_OUT_C : _OUT_C + 3] = _predict(mu_c, sigma_c, a_c, bias_c, counts[2], x)
    sample[_OUT_F : _OUT_F + 3] = _predict(mu_f, sigma_f, a_f, bias_f, counts[0], xv_control)
    if has_g:
        sample[_OUT_G : _OUT_G + 1] = _predict(mu_g, sigma_g, a_g, bias_g, counts[6], xq_control)
    nominal_control = np.empty(11)
    _entries(model, q, qd, 0.0, nominal_control)
    sample[_NOMINAL : _NOMINAL + 11] = nominal_control
    return DONE
