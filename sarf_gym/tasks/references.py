"""Reference trajectories q_d(t) with their first and second derivatives.

A reference is a sum of sines per joint::

    q_d,i(t) = offset_i + sum_k amplitude_ik sin(omega_ik t + phase_ik)

The paper's (eq. 41) is ``1 + sin(pi t)`` on all three joints (joint 3 in metres). ``at(t)`` returns nine
Python floats for the single environment's hot path; ``evaluate(t)`` takes an array of times for the
batched environment and for plots. Both evaluate the same expression.

Three more kinds:

- :class:`SineFamily`: random sums of sines, one reference drawn per episode (``reference="random-sines"``,
  the training family; a share of the draws is the paper's reference). Draws are kept within speed and
  acceleration caps and, by :func:`fit_to_torque_limit`, within the arm's torque limits.
- :class:`ChirpReference`: a frequency sweep per joint, a kind of reference outside that family (the
  held-out evaluation scenario ``chirp``).
- :class:`MinimumJerkReference`: rest-to-rest moves between waypoints, each the quintic minimum-jerk
  profile, with dwells between them; another kind outside the family (the held-out distribution of
  :mod:`sarf_gym.tasks.heldout` draws it).
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np

from sarf_gym._utils.validation import integer, positive, real, reals

__all__ = [
    "SineReference",
    "ChirpReference",
    "MinimumJerkReference",
    "SineFamily",
    "paper_reference",
    "multisine_reference",
    "chirp_reference",
    "make_reference",
    "fit_to_torque_limit",
    "time_scaled",
    "sine_rows",
    "REFERENCES",
    "REFERENCE_FAMILIES",
]


@dataclass(frozen=True)
class SineReference:
    """Per joint ``offset + sum_k amplitude[k] sin(omega[k] t + phase[k])``.

    ``components[i]`` is a tuple of ``(amplitude, omega, phase)`` triples for joint ``i`` (units: rad or m,
    rad/s, rad).
    """

    offsets: tuple[float, float, float]
    components: tuple[tuple[tuple[float, float, float], ...], ...]

    def __post_init__(self) -> None:
        if len(self.offsets) != 3 or len(self.components) != 3:
            raise ValueError("a SCARA reference needs an offset and a list of components for each of 3 joints")
        values = list(self.offsets) + [v for joint in self.components for comp in joint for v in comp]
        if not all(math.isfinite(v) for v in values):
            raise ValueError(f"reference parameters must be finite, got {self}")
        object.__setattr__(
            self,
            "_flat",
            tuple((i, float(amp), float(om), float(ph)) for i, joint in enumerate(self.components) for amp, om, ph in joint),
        )
        single = [joint[0] for joint in self.components if len(joint) == 1]
        shared = len(single) == 3 and single[0] == single[1] == single[2]
        object.__setattr__(self, "_shared", (tuple(float(o) for o in self.offsets), *map(float, single[0])) if shared else None)

    def at(self, t: float) -> tuple[float, ...]:
        """``(q1, q2, q3, qd1, qd2, qd3, qdd1, qdd2, qdd3)`` at time ``t``, as Python floats."""
        if self._shared is not None:
            # every joint follows the same single sine (the paper's case): evaluate it once
            (o1, o2, o3), amp, om, ph = self._shared
            arg = om * t + ph
            p = amp * math.sin(arg)
            v = amp * om * math.cos(arg)
            a = -om * om * p
            return (o1 + p, o2 + p, o3 + p, v, v, v, a, a, a)
        pos = list(self.offsets)
        vel = [0.0, 0.0, 0.0]
        acc = [0.0, 0.0, 0.0]
        for i, amp, om, ph in self._flat:
            arg = om * t + ph
            s = amp * math.sin(arg)
            pos[i] += s
            vel[i] += amp * om * math.cos(arg)
            acc[i] -= om * om * s
        return (pos[0], pos[1], pos[2], vel[0], vel[1], vel[2], acc[0], acc[1], acc[2])

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity and acceleration for an array of times, each of shape ``t.shape + (3,)``."""
        t = np.asarray(t, dtype=float)
        pos = np.broadcast_to(np.asarray(self.offsets, float), t.shape + (3,)).copy()
        vel = np.zeros(t.shape + (3,))
        acc = np.zeros(t.shape + (3,))
        for i, amp, om, ph in self._flat:
            arg = om * t + ph
            s = amp * np.sin(arg)
            pos[..., i] += s
            vel[..., i] += amp * om * np.cos(arg)
            acc[..., i] -= om * om * s
        return pos, vel, acc

    def bounds(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per-joint bounds ``|q_d - offset|``, ``|q_d'|``, ``|q_d''|`` can never exceed (sums of amplitudes)."""
        pos = np.zeros(3)
        vel = np.zeros(3)
        acc = np.zeros(3)
        for i, amp, om, _ in self._flat:
            pos[i] += abs(amp)
            vel[i] += abs(amp * om)
            acc[i] += abs(amp * om * om)
        return pos, vel, acc

    def scaled(self, factor: float) -> "SineReference":
        """The same reference with every amplitude times ``factor`` (offsets kept)."""
        return SineReference(
            self.offsets, tuple(tuple((amp * factor, om, ph) for amp, om, ph in joint) for joint in self.components)
        )

    def padded(self, width: int) -> np.ndarray:
        """``(3, 1 + 3 width)``: per joint the offset, then amplitudes, omegas and phases, zero-padded to
        ``width`` components (a zero component adds exactly 0), as :func:`sine_rows` takes them."""
        out = np.zeros((3, 1 + 3 * width))
        for i, joint in enumerate(self.components):
            if len(joint) > width:
                raise ValueError(f"joint {i} has {len(joint)} components, more than width={width}")
            out[i, 0] = self.offsets[i]
            for k, (amp, om, ph) in enumerate(joint):
                out[i, 1 + k], out[i, 1 + width + k], out[i, 1 + 2 * width + k] = amp, om, ph
        return out


def sine_rows(params: np.ndarray, t: np.ndarray) -> np.ndarray:
    """References of N envs at their own times: ``params (N, 3, 1 + 3 K)`` from :meth:`SineReference.padded`,
    ``t (N,)``; returns ``(N, 9)`` (q_d, q_d', q_d''), bit-equal to each reference's :meth:`~SineReference.at`
    (the same operations in the same order, components in order)."""
    width = (params.shape[2] - 1) // 3
    tt = np.asarray(t, dtype=float)[:, None]
    pos = params[:, :, 0].copy()
    vel = np.zeros_like(pos)
    acc = np.zeros_like(pos)
    for k in range(width):
        amp, om, ph = params[:, :, 1 + k], params[:, :, 1 + width + k], params[:, :, 1 + 2 * width + k]
        arg = om * tt + ph
        s = amp * np.sin(arg)
        pos += s
        vel += amp * om * np.cos(arg)
        acc -= om * om * s
    return np.concatenate([pos, vel, acc], axis=1)


@dataclass(frozen=True)
class ChirpReference:
    """Per joint a frequency sweep ``offset + amplitude sin(phi(t))`` whose angular frequency rises linearly
    from ``omega0`` to ``omega1`` over ``duration`` seconds and stays at ``omega1`` after it.

    ``joints[i] = (offset, amplitude, omega0, omega1, duration, phase)`` (rad or m, rad/s, s, rad).
    """

    joints: tuple[tuple[float, float, float, float, float, float], ...]

    def __post_init__(self) -> None:
        if len(self.joints) != 3 or any(len(j) != 6 for j in self.joints):
            raise ValueError("a chirp needs (offset, amplitude, omega0, omega1, duration, phase) for each of 3 joints")
        if not all(math.isfinite(v) for j in self.joints for v in j) or any(j[4] <= 0 for j in self.joints):
            raise ValueError(f"chirp parameters must be finite with durations > 0, got {self.joints}")
        object.__setattr__(self, "joints", tuple(tuple(float(v) for v in j) for j in self.joints))

    @property
    def offsets(self) -> tuple[float, float, float]:
        return tuple(j[0] for j in self.joints)

    def at(self, t: float) -> tuple[float, ...]:
        """``(q1, q2, q3, qd1, qd2, qd3, qdd1, qdd2, qdd3)`` at time ``t``, as Python floats."""
        pos, vel, acc = [0.0] * 3, [0.0] * 3, [0.0] * 3
        for i, (off, amp, w0, w1, dur, ph) in enumerate(self.joints):
            rate = (w1 - w0) / dur
            if t < dur:
                arg, omega, domega = ph + (w0 + 0.5 * rate * t) * t, w0 + rate * t, rate
            else:
                arg, omega, domega = ph + (w0 + 0.5 * rate * dur) * dur + w1 * (t - dur), w1, 0.0
            s, c = amp * math.sin(arg), amp * math.cos(arg)
            pos[i], vel[i], acc[i] = off + s, c * omega, c * domega - s * omega * omega
        return (*pos, *vel, *acc)

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity and acceleration for an array of times, each of shape ``t.shape + (3,)``."""
        t = np.asarray(t, dtype=float)
        pos, vel, acc = (np.zeros(t.shape + (3,)) for _ in range(3))
        for i, (off, amp, w0, w1, dur, ph) in enumerate(self.joints):
            rate = (w1 - w0) / dur
            sweeping = t < dur
            arg = np.where(sweeping, ph + (w0 + 0.5 * rate * t) * t, ph + (w0 + 0.5 * rate * dur) * dur + w1 * (t - dur))
            omega = np.where(sweeping, w0 + rate * t, w1)
            domega = np.where(sweeping, rate, 0.0)
            s, c = amp * np.sin(arg), amp * np.cos(arg)
            pos[..., i], vel[..., i], acc[..., i] = off + s, c * omega, c * domega - s * omega * omega
        return pos, vel, acc

    def bounds(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per-joint bounds of ``|q_d - offset|``, ``|q_d'|``, ``|q_d''|``."""
        pos, vel, acc = np.zeros(3), np.zeros(3), np.zeros(3)
        for i, (_, amp, w0, w1, dur, _) in enumerate(self.joints):
            top = max(abs(w0), abs(w1))
            pos[i], vel[i], acc[i] = abs(amp), abs(amp) * top, abs(amp) * (abs(w1 - w0) / dur + top * top)
        return pos, vel, acc


#: Peaks of the minimum-jerk profile ``p(s) = 10 s^3 - 15 s^4 + 6 s^5`` on [0, 1]: ``p'`` at s = 1/2 (15/8) and
#: ``|p''|`` at s = 1/2 -+ sqrt(3)/6 (10/sqrt(3)), the latter rounded up so that it bounds the float values.
MINIMUM_JERK_PEAK_SPEED = 1.875
MINIMUM_JERK_PEAK_ACCELERATION = 5.7736


@dataclass(frozen=True)
class MinimumJerkReference:
    """Rest-to-rest point-to-point moves: move ``k`` goes from ``waypoints[k]`` to ``waypoints[k + 1]`` over
    ``[starts[k], starts[k] + durations[k]]`` along ``q = w_k + (w_k+1 - w_k) p(s)``, ``s`` the share of the
    move done, with the minimum-jerk profile ``p(s) = 10 s^3 - 15 s^4 + 6 s^5``; between moves (and before the
    first, after the last) the reference rests at its waypoint.

    ``p``, ``p'`` and ``p''`` are 0 at s = 0 and 1, 0 and 0 at s = 1: q_d, q_d' and q_d'' are continuous (C2),
    with q_d' = q_d'' = 0 exactly at every waypoint. All three joints move together (one duration per move).
    ``waypoints``: tuples of 3 positions (rad, rad, m); ``starts``, ``durations``: one per move (s).
    """

    waypoints: tuple[tuple[float, float, float], ...]
    starts: tuple[float, ...]
    durations: tuple[float, ...]

    def __post_init__(self) -> None:
        points, starts, durations = self.waypoints, self.starts, self.durations
        if (
            len(points) < 1
            or any(len(w) != 3 for w in points)
            or len(starts) != len(points) - 1
            or len(durations) != len(points) - 1
        ):
            raise ValueError(
                f"a minimum-jerk reference needs 1 or more waypoints of 3 positions and a start and a "
                f"duration for each move between them, got waypoints={points!r}, starts={starts!r}, "
                f"durations={durations!r}"
            )
        values = [v for w in points for v in w] + list(starts) + list(durations)
        if not all(math.isfinite(v) for v in values) or any(d <= 0 for d in durations):
            raise ValueError(
                f"waypoints and starts must be finite and durations finite and > 0, got waypoints={points!r}, "
                f"starts={starts!r}, durations={durations!r}"
            )
        ends = [s + d for s, d in zip(starts, durations)]
        if any(end > later for end, later in zip(ends, starts[1:])):
            raise ValueError(f"a move must end before the next one starts, got starts={starts!r} and durations={durations!r}")
        points = tuple(tuple(float(v) for v in w) for w in points)
        object.__setattr__(self, "waypoints", points)
        object.__setattr__(self, "starts", tuple(float(s) for s in starts))
        object.__setattr__(self, "durations", tuple(float(d) for d in durations))
        # per move: the start, the displacement, and the displacement over T and T^2 (q_d' = delta p' / T ...)
        moves = []
        for k, duration in enumerate(self.durations):
            delta = tuple(b - a for a, b in zip(points[k], points[k + 1]))
            moves.append((points[k], delta, tuple(d / duration for d in delta), tuple(d / (duration * duration) for d in delta)))
        object.__setattr__(self, "_moves", tuple(moves))
        object.__setattr__(self, "_ends", tuple(s + d for s, d in zip(self.starts, self.durations)))
        object.__setattr__(
            self, "_arrays", tuple(np.array(part, dtype=float).reshape(-1, 3) for part in zip(*moves)) if moves else None
        )

    @property
    def offsets(self) -> tuple[float, float, float]:
        """The middle of the waypoints' range per joint (the reference stays within :meth:`bounds` of it)."""
        return tuple(0.5 * (min(w[i] for w in self.waypoints) + max(w[i] for w in self.waypoints)) for i in range(3))

    def at(self, t: float) -> tuple[float, ...]:
        """``(q1, q2, q3, qd1, qd2, qd3, qdd1, qdd2, qdd3)`` at time ``t``, as Python floats."""
        k = bisect.bisect_right(self.starts, t) - 1
        if k < 0:
            return (*self.waypoints[0], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        if t >= self._ends[k]:  # from starts[k] + durations[k] on, exactly at the waypoint
            return (*self.waypoints[k + 1], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        s = (t - self.starts[k]) / self.durations[k]
        p = s * s * s * (10.0 + s * (-15.0 + 6.0 * s))
        dp = 30.0 * s * s * (1.0 - s) * (1.0 - s)
        ddp = 60.0 * s * (1.0 - s) * (1.0 - 2.0 * s)
        (a1, a2, a3), (d1, d2, d3), (v1, v2, v3), (c1, c2, c3) = self._moves[k]
        return (a1 + d1 * p, a2 + d2 * p, a3 + d3 * p, v1 * dp, v2 * dp, v3 * dp, c1 * ddp, c2 * ddp, c3 * ddp)

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity and acceleration for an array of times, each of shape ``t.shape + (3,)`` (the
        same operations as :meth:`at`, so the same bits)."""
        t = np.asarray(t, dtype=float)
        rest = np.broadcast_to(np.asarray(self.waypoints[0]), t.shape + (3,)).copy()
        if self._arrays is None:
            return rest, np.zeros(t.shape + (3,)), np.zeros(t.shape + (3,))
        start, delta, speed, accel = self._arrays
        k = np.searchsorted(np.asarray(self.starts), t, side="right") - 1
        m = np.maximum(k, 0)
        s = ((t - np.asarray(self.starts)[m]) / np.asarray(self.durations)[m])[..., None]
        p = s * s * s * (10.0 + s * (-15.0 + 6.0 * s))
        dp = 30.0 * s * s * (1.0 - s) * (1.0 - s)
        ddp = 60.0 * s * (1.0 - s) * (1.0 - 2.0 * s)
        done = ((k >= 0) & (t >= np.asarray(self._ends)[m]))[..., None]
        moving = (k >= 0)[..., None] & ~done
        rest = np.where(done, np.asarray(self.waypoints)[m + 1], rest)
        pos = np.where(moving, start[m] + delta[m] * p, rest)
        return pos, np.where(moving, speed[m] * dp, 0.0), np.where(moving, accel[m] * ddp, 0.0)

    def bounds(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per-joint bounds of ``|q_d - offset|`` (half the waypoints' range: a move never overshoots),
        ``|q_d'|`` and ``|q_d''|`` (the profile's peaks over each move's duration)."""
        points = np.asarray(self.waypoints)
        low, high = points.min(axis=0), points.max(axis=0)
        offsets = np.asarray(self.offsets)
        pos = np.maximum(high - offsets, offsets - low)
        if self._arrays is None:
            return pos, np.zeros(3), np.zeros(3)
        _, _, speed, accel = self._arrays
        return (
            pos,
            MINIMUM_JERK_PEAK_SPEED * np.abs(speed).max(axis=0),
            MINIMUM_JERK_PEAK_ACCELERATION * np.abs(accel).max(axis=0),
        )


@dataclass(frozen=True)
class SineFamily:
    """Random references, one per episode: with probability ``paper_share`` the paper's; otherwise per
    joint 1 to ``max_components`` sines with omega uniform in ``omega``, amplitudes splitting a total
    uniform in ``amplitude``, phases uniform in [0, 2 pi), an offset uniform in ``offset``; then every
    amplitude of a joint is scaled down (if needed) so that the joint's peak speed is at most ``max_speed``
    and its peak acceleration at most ``max_acceleration``.
    """

    paper_share: float = 0.25
    max_components: int = 3
    omega: tuple[float, float] = (0.8, 7.5)
    amplitude: tuple[float, float] = (0.2, 1.2)
    offset: tuple[float, float] = (0.3, 1.3)
    max_speed: float = 3.5
    max_acceleration: float = 30.0

    def __post_init__(self) -> None:
        # checked here, not at the first reset: a bad family would fail there with numpy's messages
        real("SineFamily.paper_share", self.paper_share, ge=0, le=1)
        integer("SineFamily.max_components", self.max_components)
        for name, gt in (("omega", 0), ("amplitude", 0), ("offset", None)):
            value = getattr(self, name)
            low, high = reals(f"SineFamily.{name}", value, 2, gt=gt)
            if low > high:
                raise ValueError(f"SineFamily.{name} must be (low, high) with low <= high, got {value!r}")
            object.__setattr__(self, name, (low, high))
        for name in ("max_speed", "max_acceleration"):
            positive(f"SineFamily.{name}", getattr(self, name))

    def sample(self, rng: np.random.Generator) -> SineReference:
        """One reference drawn from ``rng`` (a fixed number of draws per joint, so that streams stay aligned)."""
        if rng.random() < self.paper_share:
            return paper_reference()
        offsets, joints = [], []
        for _ in range(3):
            n = int(rng.integers(1, self.max_components + 1))
            omegas = rng.uniform(*self.omega, size=n)
            split = rng.uniform(0.2, 1.0, size=n)
            total = rng.uniform(*self.amplitude)
            phases = rng.uniform(0.0, 2 * math.pi, size=n)
            offsets.append(float(rng.uniform(*self.offset)))
            amps = total * split / split.sum()
            factor = min(
                1.0, self.max_speed / float(np.sum(amps * omegas)), self.max_acceleration / float(np.sum(amps * omegas * omegas))
            )
            joints.append(tuple((float(a * factor), float(w), float(p)) for a, w, p in zip(amps, omegas, phases)))
        return SineReference(tuple(offsets), tuple(joints))

    @property
    def offsets(self) -> tuple[float, float, float]:
        """The middle of the offsets' range (where an env stands before its first draw)."""
        return (0.5 * (self.offset[0] + self.offset[1]),) * 3

    def range(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(low, high, speed, acceleration)`` per joint bounding every draw (the paper's included): q_d in
        [low, high], ``|q_d'| <= speed``, ``|q_d''| <= acceleration``."""
        paper_pos, paper_vel, paper_acc = paper_reference().bounds()
        paper_off = np.asarray(paper_reference().offsets)
        low = np.minimum(self.offset[0] - self.amplitude[1], paper_off - paper_pos)
        high = np.maximum(self.offset[1] + self.amplitude[1], paper_off + paper_pos)
        return low, high, np.maximum(self.max_speed, paper_vel), np.maximum(self.max_acceleration, paper_acc)


def fit_to_torque_limit(
    reference: SineReference, plant, torque_limit, horizon: float, margin: float, share: float = 0.8, dt: float = 0.01
) -> SineReference:
    """``reference`` with its amplitudes scaled down (by 0.85 at a time) until the torque it needs stays
    within ``share`` of ``torque_limit`` on every joint over ``[0, horizon]``: ``plant``'s inverse dynamics
    along it (sampled every ``dt``) plus ``margin`` for the disturbances. Deterministic: no random draws."""
    limit = share * np.asarray(torque_limit, dtype=float) - margin
    if np.any(limit <= 0):
        raise ValueError(f"margin {margin} leaves no torque within {share} of the limit {torque_limit}")
    t = np.arange(0.0, horizon + 0.5 * dt, dt)
    for _ in range(40):
        q, qd, qdd = reference.evaluate(t)
        need = np.abs(plant.inverse_dynamics(q, qd, qdd, t)).max(axis=0)
        if np.all(need <= limit):
            return reference
        reference = reference.scaled(0.85)
    raise ValueError(f"reference {reference} does not fit the torque limits {torque_limit} even scaled down")


def time_scaled(reference, speed: float):
    """``reference`` played ``speed`` times faster, ``q_d(speed t)``: the same path, its velocities times
    ``speed`` and its accelerations times ``speed^2`` (a :class:`SineReference` with every omega times
    ``speed``, a :class:`MinimumJerkReference` with its starts and durations over ``speed``)."""
    speed = positive("speed", speed)
    if isinstance(reference, SineReference):
        return SineReference(
            reference.offsets, tuple(tuple((amp, om * speed, ph) for amp, om, ph in joint) for joint in reference.components)
        )
    if isinstance(reference, MinimumJerkReference):
        return MinimumJerkReference(
            reference.waypoints, tuple(s / speed for s in reference.starts), tuple(d / speed for d in reference.durations)
        )
    raise ValueError(f"reference must be a SineReference or a MinimumJerkReference, got {reference!r}")


def paper_reference() -> SineReference:
    """The paper's eq. (41): ``q_d = 1 + sin(pi t)`` on every joint."""
    one = ((1.0, math.pi, 0.0),)
    return SineReference(offsets=(1.0, 1.0, 1.0), components=(one, one, one))


def multisine_reference() -> SineReference:
    """A robustness reference no agent is tuned on: three incommensurate sines per joint, different on
    each joint, with peak speeds of the paper's order (at most 2.6, 2.5 and 1.9 against pi) and
    richer frequency content (up to 7 rad/s against pi)."""
    return SineReference(
        offsets=(1.0, 0.5, 0.8),
        components=(
            ((0.5, 1.3, 0.0), (0.3, 3.1, 1.0), (0.2, 5.3, 2.0)),
            ((0.6, 1.7, 0.5), (0.3, 2.9, 0.0), (0.1, 6.1, 1.5)),
            ((0.4, 1.1, 0.3), (0.2, 3.7, 2.5), (0.1, 7.0, 0.7)),
        ),
    )


def chirp_reference() -> ChirpReference:
    """The held-out reference: a sweep per joint from below the training family's lowest frequency
    (0.3-0.5 rad/s against 0.8) up to 6-6.5 rad/s over the 5 s, about offsets outside the family's
    [0.3, 1.3] (1.8, -0.4, 0.1; inside random-sines-wide's [-1, 2]). A frequency that changes with time is
    a kind neither family has."""
    return ChirpReference(
        (
            (1.8, 0.35, 0.5, 6.0, 5.0, 0.0),
            (-0.4, 0.3, 0.3, 6.5, 5.0, 1.0),
            (0.1, 0.3, 0.4, 6.0, 5.0, 0.5),
        )
    )


REFERENCES = {"paper": paper_reference, "multi-sine": multisine_reference, "chirp": chirp_reference}
#: Families of random references: one reference drawn per episode from the env's generator.
#: ``random-sines-wide`` spreads the offsets over 3 rad instead of 1, so that joint 2 (the only position the
#: dynamics depend on) meets angles about -1 to 3 rad as often as the narrow family meets 0.3-1.3.
REFERENCE_FAMILIES = {"random-sines": SineFamily(), "random-sines-wide": SineFamily(offset=(-1.0, 2.0))}


def make_reference(reference):
    """A fixed reference from its name (one of :data:`REFERENCES`), a :class:`SineReference`, a
    :class:`ChirpReference` or a :class:`MinimumJerkReference` itself, or a family (a name of
    :data:`REFERENCE_FAMILIES` or a :class:`SineFamily`)."""
    if isinstance(reference, (SineReference, ChirpReference, MinimumJerkReference, SineFamily)):
        return reference
    if isinstance(reference, str) and reference in REFERENCES:
        return REFERENCES[reference]()
    if isinstance(reference, str) and reference in REFERENCE_FAMILIES:
        return REFERENCE_FAMILIES[reference]
    raise ValueError(
        f"reference must be one of {sorted(REFERENCES) + sorted(REFERENCE_FAMILIES)}, a SineReference, a "
        f"ChirpReference, a MinimumJerkReference or a SineFamily, got {reference!r}"
    )
