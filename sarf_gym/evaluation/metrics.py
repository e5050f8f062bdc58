"""Control metrics, per joint, computed from one episode's sampled signals.

Every function takes arrays sampled at the control instants ``t_k = k dt`` (shape ``(T,)`` for time,
``(T, 3)`` for signals) and returns one value per joint (shape ``(3,)``) unless said otherwise. The torque
sample ``torque[k]`` is the torque held over ``[t_k, t_k + dt)``. Integrals are Riemann sums over the
control period (the torque is piecewise constant; errors are sampled at the same instants).
This is the only place metrics are defined: the evaluation, the tests and the training callbacks call it.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "rms",
    "rms_after",
    "max_abs_after",
    "iae",
    "ise",
    "settling_time",
    "rms_torque",
    "control_energy",
    "torque_total_variation_rate",
    "high_frequency_share",
    "increment_reversal_rate",
    "saturation_share",
    "largest_torque_step",
    "significant_reversal_rate",
    "TRANSIENT",
    "REVERSAL_TOLERANCE",
    "STEP_WINDOW_START",
    "SIGNIFICANT_INCREMENT_SHARE",
    "DIVERGED",
    "metric_rows",
]

#: The transient excluded by the "after" metrics, s (the paper: errors converge "after 1 s").
TRANSIENT = 1.0
#: Torque increments at most this large (N m) count as no change when counting reversals.
REVERSAL_TOLERANCE = 1e-6
#: An increment counts for :func:`significant_reversal_rate` when it exceeds this share of the joint's mean
#: absolute increment after the transient: half the torque's own typical step. A smooth torque's increments
#: fall below it only near its extrema, where they keep their sign anyway; wiggles far below the typical
#: step do not count; a sign law's switches are much larger than its mean increment, so they always count.
SIGNIFICANT_INCREMENT_SHARE = 0.5
#: The largest torque step is taken over increments from t >= this, s: the first 50 ms hold the controller's
#: own start-up (its first step from zero torque, the first samples of its filters), not a step of learning.
STEP_WINDOW_START = 0.05


def _after(t, x, t0):
    keep = np.asarray(t) >= t0 - 1e-12
    if not keep.any():
        raise ValueError(f"no samples at or after t = {t0} s (the episode ends at {float(np.max(t)):.3f} s)")
    return np.asarray(x)[keep]


def rms(x) -> np.ndarray:
    """Root mean square over the whole episode: ``sqrt(mean(x^2))``."""
    x = np.asarray(x, dtype=float)
    return np.sqrt(np.mean(x * x, axis=0))


def rms_after(t, x, t0: float = TRANSIENT) -> np.ndarray:
    """RMS over the samples with ``t >= t0`` (after the transient)."""
    return rms(_after(t, x, t0))


def max_abs_after(t, x, t0: float = TRANSIENT) -> np.ndarray:
    """``max |x|`` over the samples with ``t >= t0``."""
    return np.abs(_after(t, x, t0)).max(axis=0)


def iae(x, dt: float) -> np.ndarray:
    """Integral of absolute error, ``sum |x_k| dt``."""
    return np.abs(np.asarray(x, dtype=float)).sum(axis=0) * dt


def ise(x, dt: float) -> np.ndarray:
    """Integral of squared error, ``sum x_k^2 dt``."""
    x = np.asarray(x, dtype=float)
    return (x * x).sum(axis=0) * dt


def settling_time(t, x, band: float) -> np.ndarray:
    """The first sample time after which ``|x|`` stays ``<= band`` to the end; ``inf`` if the last sample is
    outside the band, ``t[0]`` if it never leaves it."""
    t = np.asarray(t, dtype=float)
    outside = np.abs(np.asarray(x, dtype=float)) > band
    result = np.empty(outside.shape[1])
    for j in range(outside.shape[1]):
        idx = np.flatnonzero(outside[:, j])
        if idx.size == 0:
            result[j] = t[0]
        elif idx[-1] == len(t) - 1:
            result[j] = np.inf
        else:
            result[j] = t[idx[-1] + 1]
    return result


def rms_torque(torque) -> np.ndarray:
    """RMS of the applied torque (N m, N)."""
    return rms(torque)


def control_energy(torque, dt: float) -> np.ndarray:
    """``sum torque_k^2 dt`` (N^2 m^2 s): the quadratic control effort."""
    return ise(torque, dt)


def torque_total_variation_rate(t, torque, t0: float = TRANSIENT) -> np.ndarray:
    """Total variation of the torque per second after ``t0``: ``sum |torque_{k+1} - torque_k| / duration``.

    A smooth torque of amplitude A at f Hz scores about 4 A f; chattering scores orders of magnitude more.
    """
    t_after = _after(t, t, t0)
    x = _after(t, torque, t0)
    duration = t_after[-1] - t_after[0]
    if duration <= 0:
        raise ValueError("need at least two samples after the transient")
    return np.abs(np.diff(x, axis=0)).sum(axis=0) / duration


def high_frequency_share(t, torque, cutoff: float = 5.0, t0: float = TRANSIENT) -> np.ndarray:
    """Share of the torque's energy above ``cutoff`` Hz after ``t0``: periodogram (mean removed) of the
    samples; ``sum_{f > cutoff} |X(f)|^2 / sum_{f > 0} |X(f)|^2``; 0 for a constant torque."""
    t_after = _after(t, t, t0)
    x = _after(t, torque, t0)
    dt = float(np.median(np.diff(t_after)))
    x = x - x.mean(axis=0)
    power = np.abs(np.fft.rfft(x, axis=0)) ** 2
    freq = np.fft.rfftfreq(x.shape[0], dt)
    total = power[freq > 0].sum(axis=0)
    high = power[freq > cutoff].sum(axis=0)
    return np.divide(high, total, out=np.zeros_like(total), where=total > 0)


def increment_reversal_rate(t, torque, t0: float = TRANSIENT, tol: float = REVERSAL_TOLERANCE) -> np.ndarray:
    """Sign reversals of the torque increment per second after ``t0``.

    Increments with ``|torque_{k+1} - torque_k| <= tol`` are dropped (no change); a reversal is a sign
    change between consecutive remaining increments. A smooth torque reverses its increment at its
    extrema only (about 2 f per second); a chattering one at almost every step.
    """
    t_after = _after(t, t, t0)
    x = _after(t, torque, t0)
    duration = t_after[-1] - t_after[0]
    if duration <= 0:
        raise ValueError("need at least two samples after the transient")
    inc = np.diff(x, axis=0)
    out = np.empty(inc.shape[1])
    for j in range(inc.shape[1]):
        signs = np.sign(inc[np.abs(inc[:, j]) > tol, j])
        out[j] = np.count_nonzero(signs[1:] != signs[:-1]) / duration
    return out


def significant_reversal_rate(t, torque, t0: float = TRANSIENT, share: float = SIGNIFICANT_INCREMENT_SHARE) -> np.ndarray:
    """Sign reversals per second after ``t0`` of the torque increments that are large for this torque.

    :func:`increment_reversal_rate` drops only increments below 1e-6 N m, so it counts wiggles of a
    millinewton metre on a torque of tens as chattering. Here an increment counts when it exceeds ``share``
    times the joint's mean ``|torque_{k+1} - torque_k|`` after ``t0`` (and 1e-6): a smooth torque reverses at
    its extrema only (about 2 f per second, however it is dithered below half its typical step), a
    sign law at almost every step (its swings are its typical step). The total variation
    (:func:`torque_total_variation_rate`) gives the size, this the rhythm."""
    t_after = _after(t, t, t0)
    x = _after(t, torque, t0)
    duration = t_after[-1] - t_after[0]
    if duration <= 0:
        raise ValueError("need at least two samples after the transient")
    inc = np.diff(x, axis=0)
    scale = np.abs(inc).mean(axis=0)
    out = np.empty(inc.shape[1])
    for j in range(inc.shape[1]):
        signs = np.sign(inc[np.abs(inc[:, j]) > max(share * scale[j], REVERSAL_TOLERANCE), j])
        out[j] = np.count_nonzero(signs[1:] != signs[:-1]) / duration
    return out


def largest_torque_step(t, torque, t0: float = STEP_WINDOW_START) -> np.ndarray:
    """``max_k |torque_{k+1} - torque_k|`` over the increments from samples with ``t_k >= t0`` (N m, N).

    A smooth torque of amplitude A at f Hz steps by about ``2 pi f A dt`` per sample (0.15 N m for the
    paper's reference at 1 kHz); a model that changes structure at once shows its jump here.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(torque, dtype=float)
    keep = t[:-1] >= t0 - 1e-12
    if not keep.any():
        raise ValueError(f"no torque increment from t >= {t0} s (the episode ends at {float(np.max(t)):.3f} s)")
    return np.abs(np.diff(x, axis=0))[keep].max(axis=0)


def saturation_share(torque, torque_limit, rtol: float = 1e-9) -> np.ndarray:
    """Share of control periods in which the torque is at its limit (``|torque| >= limit (1 - rtol)``)."""
    limit = np.asarray(torque_limit, dtype=float)
    return np.mean(np.abs(np.asarray(torque, dtype=float)) >= limit * (1 - rtol), axis=0)


#: Band of the settling time, rad or m (|e| must stay below it).
SETTLING_BAND = 1e-2

#: Metric names of :func:`episode_metrics`, in table order, with units.
METRIC_UNITS = {
    "rms_error": "rad|m",
    "rms_error_after_1s": "rad|m",
    "max_error_after_1s": "rad|m",
    "rms_velocity_error": "rad/s|m/s",
    "rms_velocity_error_after_1s": "rad/s|m/s",
    "iae": "rad s|m s",
    "ise": "rad^2 s|m^2 s",
    "settling_time": "s",
    "rms_torque": "N m|N",
    "control_energy": "N^2 m^2 s|N^2 s",
    "torque_tv_per_s": "N m/s|N/s",
    "torque_hf_share": "1",
    "torque_reversals_per_s": "1/s",
    "torque_significant_reversals_per_s": "1/s",
    "max_torque_step_after_50ms": "N m|N",
    "saturation_share": "1",
    "compute_time_per_step_us": "us",
}


def _or_nan(fn, *args, **kwargs):
    try:
        return fn(*args, **kwargs)
    except ValueError:  # the episode ended (diverged) before the window
        return np.full(3, np.nan)


def episode_metrics(traj) -> dict[str, np.ndarray]:
    """Every metric of one :class:`~sarf_gym.evaluation.rollout.Trajectory`: name -> per-joint values
    (shape (3,)); ``compute_time_per_step_us`` (the agent's mean ``act`` time) is one value for all joints.
    Windows "after 1 s" are ``t >= TRANSIENT``; chattering metrics use the same window; the largest torque
    step is over increments from ``t >= STEP_WINDOW_START`` (50 ms)."""
    t, e, ed, tau, dt = traj.step_times, traj.error, traj.velocity_error, traj.torque, traj.dt
    return {
        "rms_error": rms(e),
        "rms_error_after_1s": _or_nan(rms_after, t, e),
        "max_error_after_1s": _or_nan(max_abs_after, t, e),
        "rms_velocity_error": rms(ed),
        "rms_velocity_error_after_1s": _or_nan(rms_after, t, ed),
        "iae": iae(e, dt),
        "ise": ise(e, dt),
        "settling_time": settling_time(traj.t, traj.q - traj.q_des, SETTLING_BAND),
        "rms_torque": rms_torque(tau),
        "control_energy": control_energy(tau, dt),
        "torque_tv_per_s": _or_nan(torque_total_variation_rate, t, tau),
        "torque_hf_share": _or_nan(high_frequency_share, t, tau),
        "torque_reversals_per_s": _or_nan(increment_reversal_rate, t, tau),
        "torque_significant_reversals_per_s": _or_nan(significant_reversal_rate, t, tau),
        "max_torque_step_after_50ms": _or_nan(largest_torque_step, t, tau),
        "saturation_share": saturation_share(tau, traj.torque_limit),
        "compute_time_per_step_us": np.full(3, 1e6 * float(np.mean(traj.compute_time))),
    }


#: The metric of an episode on a held-out reference (the robustness battery's): 1 on every joint if the arm
#: left its box, else 0; the battery's success rule needs the divergence itself.
DIVERGED = "diverged"


def metric_rows(episode, traj, train_seed: str) -> list[tuple]:
    """The rows of one episode of the benchmark, ``(agent, scenario, start, seed, joint, metric, value,
    train_seed)``: :func:`episode_metrics` of its trajectory, and :data:`DIVERGED` for an episode on a
    held-out reference (``episode.reference`` set)."""
    metrics = episode_metrics(traj)
    if episode.reference is not None:
        metrics[DIVERGED] = np.full(3, float(traj.diverged))
    return [
        (episode.agent, episode.scenario, episode.start, episode.seed, joint, metric, float(value), train_seed)
        for metric, values in metrics.items()
        for joint, value in enumerate(values, start=1)
    ]
