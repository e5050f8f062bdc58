"""The held-out reference distribution: references of kinds and parameters that no training family holds,
drawn per seed, each inside the arm's position, speed and torque envelope. No agent trains on it: it is in
neither :data:`~sarf_gym.tasks.references.REFERENCES` nor
:data:`~sarf_gym.tasks.references.REFERENCE_FAMILIES`.

The ``i``-th reference of seed ``s`` is ``heldout_reference(s, i)`` (``heldout_references(s, n)`` is the
first ``n``, by default :data:`HELDOUT_COUNT` = 20). It comes from its own generator,
``numpy.random.default_rng([HELDOUT_STREAM, s, i])``: the same in every process, and the same whatever
``n`` is. Index ``i`` is of kind ``HELDOUT_KINDS[i % 3]``:

============  ===================================================  ========================================
kind          what                                                 against the training families
============  ===================================================  ========================================
minimum-jerk  rest-to-rest moves between uniform waypoints, each   not a sum of sines: it rests (q_d' = 0)
              ``10 s^3 - 15 s^4 + 6 s^5`` over 0.8-1.6 s (longer   at every waypoint
              if it would pass 2.5 rad/s or 10 rad/s²), with
              0.2-0.6 s dwells, until the horizon
band-limited  16 sines per joint, one in each sixteenth of 8-14    16 components (they have at most 3),
              rad/s, amplitudes ~ 1/omega, random phases, scaled   every omega above their 7.5 rad/s
              to 60-100 % of 0.95 times the family's speed and
              acceleration caps, about a uniform offset
offset-sine   the paper's shape ``o_i + A_i sin(omega t + phi)``,  omega outside their 0.8-7.5 rad/s; the
              omega and phi shared by the joints, omega in         offsets outside random-sines' 0.3-1.3
              0.3-0.7 or 8-10 rad/s; half the draws ``1 + A        (inside random-sines-wide's -1-2) but
              sin(omega t)`` (A = 1 when slow), the others         for the paper's 1
              offsets in -0.5-0.2 or 1.4-2.0
============  ===================================================  ========================================

Every draw is checked on the grid ``0, 1 ms, ..., horizon`` against :func:`heldout_envelope` of ``config``
(the env's defaults, the ``paper-disturbed`` scenario, unless given): positions 0.01 rad (m) inside those
the training family reaches (``random-sines``' ``range()``: -0.9 to 2.5 on every joint, within
``position_limit``), speeds and accelerations within its caps (3.5 and 30, within ``velocity_limit``), and
the torque of the nominal arm's inverse dynamics along it within 80 % of ``torque_limit`` less the
disturbances' bound, as :func:`~sarf_gym.tasks.references.fit_to_torque_limit` fits a training draw, less
0.5 more. A sine draw that needs more torque is scaled down as the training draws are, a minimum-jerk
one slowed down (its moves lengthened); any other miss draws again from the same generator
(deterministic).

An env takes a draw as its ``reference`` option, ``gym.make("ScaraRRP-v0", reference=heldout_reference(s,
i))``: :class:`~sarf_gym.tasks.scenarios.ScaraRRPConfig` takes the two sine kinds (they are
:class:`~sarf_gym.tasks.references.SineReference`); a
:class:`~sarf_gym.tasks.references.MinimumJerkReference` has the same interface (``at``, ``evaluate``,
``bounds``, ``offsets``) and runs once the config lists it among the reference types it accepts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sarf_gym._utils.validation import integer
from sarf_gym.physics.plant import ScaraPlant
from sarf_gym.tasks.references import (
    MINIMUM_JERK_PEAK_ACCELERATION,
    MINIMUM_JERK_PEAK_SPEED,
    REFERENCE_FAMILIES,
    MinimumJerkReference,
    SineReference,
    fit_to_torque_limit,
)
from sarf_gym.tasks.scenarios import ScaraRRPConfig

__all__ = [
    "HELDOUT_KINDS",
    "HELDOUT_COUNT",
    "HELDOUT_STREAM",
    "HeldOutEnvelope",
    "heldout_envelope",
    "heldout_kind",
    "heldout_reference",
    "heldout_references",
    "envelope_violations",
]

HELDOUT_KINDS = ("minimum-jerk", "band-limited", "offset-sine")
HELDOUT_COUNT = 20
#: The first word of every held-out generator's seed: the held-out streams share no state with the envs'.
HELDOUT_STREAM = 0x4E1D0
#: The grid step of the envelope checks (the env's default dt), s.
CHECK_DT = 1e-3
#: How far inside the envelope a draw stays on the check's grid: position (rad, m), speed (rad/s, m/s),
#: acceleration (rad/s², m/s²), torque (N m, N). Between the grid's points a draw's extremes move far less
#: (its jerk and snap stay below about 350 and 4000: 5e-5 and 5e-4 over 1 ms), so a finer grid finds it inside.
SLACK = (0.01, 0.01, 0.1, 0.5)
POSITION_SLACK, _, _, TORQUE_SLACK = SLACK
MAX_ATTEMPTS = 10

# minimum-jerk: waypoints this far inside the box; move durations, dwells and the first dwell (s); caps
WAYPOINT_INSET = 0.05
MOVE_DURATION = (0.8, 1.6)
DWELL = (0.2, 0.6)
FIRST_DWELL = (0.0, 0.4)
MOVE_SPEED = 2.5
MOVE_ACCELERATION = 10.0
# band-limited: the band (rad/s, above the training family's 7.5: below its 0.8 a band holds less than 0.6
# of a cycle in 5 s, and a sum of its sines needs amplitudes 4 to 40 times its swing, cancelling), components
# per joint, the share of the caps it uses
BAND = (8.0, 14.0)
BAND_COMPONENTS = 16
BAND_SHARE = (0.6, 1.0)
# offset-sine: slow and fast frequency bands (rad/s), offsets outside random-sines' 0.3-1.3, amplitudes
SLOW_SINE = (0.3, 0.7)
FAST_SINE = (8.0, 10.0)
LOW_OFFSETS = (-0.5, 0.2)
HIGH_OFFSETS = (1.4, 2.0)
SINE_AMPLITUDE = (0.3, 1.0)
#: Share of the speed and acceleration caps an offset sine may use before the torque fit.
CAP_SHARE = 0.95


@dataclass(frozen=True, eq=False)
class HeldOutEnvelope:
    """Where every held-out draw lies over ``[0, horizon]``, per joint: ``low <= q_d <= high``, ``|q_d'| <=
    speed``, ``|q_d''| <= acceleration`` and ``|plant.inverse_dynamics| <= torque`` (:attr:`torque`: 80 % of
    ``torque_limit`` less ``margin``, the disturbances' bound, as a training draw is fitted)."""

    low: np.ndarray
    high: np.ndarray
    speed: np.ndarray
    acceleration: np.ndarray
    torque_limit: np.ndarray
    margin: float
    plant: ScaraPlant
    horizon: float

    @property
    def torque(self) -> np.ndarray:
        return 0.8 * self.torque_limit - self.margin


def heldout_envelope(config: ScaraRRPConfig | None = None) -> HeldOutEnvelope:
    """The envelope of ``config`` (default ``ScaraRRPConfig()``): the training family's positions and caps,
    and the torque a training draw may need (80 % of the limit less the disturbances' bound), on its
    nominal arm. A config whose limits leave no room for it is refused, naming the limit."""
    if config is None:
        config = ScaraRRPConfig()
    if not isinstance(config, ScaraRRPConfig):
        raise ValueError(f"config must be a ScaraRRPConfig or None, got {config!r}")
    low, high, speed, acceleration = (np.asarray(v, dtype=float) for v in REFERENCE_FAMILIES["random-sines"].range())
    if config.position_limit < np.max(np.abs(np.concatenate([low, high]))):
        raise ValueError(
            f"position_limit={config.position_limit!r} is below the held-out references' positions "
            f"({low.tolist()} to {high.tolist()})"
        )
    if config.velocity_limit < np.max(speed):
        raise ValueError(f"velocity_limit={config.velocity_limit!r} is below the held-out references' speeds ({speed.tolist()})")
    true, plant = config.true_plant(), config.nominal_plant()
    envelope = HeldOutEnvelope(
        low,
        high,
        speed,
        acceleration,
        np.asarray(config.torque_limit, dtype=float),
        true.disturbance_amplitude + true.friction_disturbance,
        plant,
        float(config.horizon),
    )
    # holding still against gravity, and the Coulomb friction any motion adds, must leave room for a draw
    hold = np.abs(plant.inverse_dynamics(0.5 * (low + high), np.zeros(3), np.zeros(3), 0.0)) + plant.coulomb + TORQUE_SLACK
    if not np.all(hold < envelope.torque):
        raise ValueError(
            f"torque_limit={config.torque_limit!r} leaves {np.round(envelope.torque, 6).tolist()} for the "
            f"held-out references (80 % less the disturbances' bound), not more than holding the arm still "
            f"needs ({np.round(hold, 6).tolist()})"
        )
    return envelope


def heldout_kind(index: int) -> str:
    """The kind of the ``index``-th held-out reference (of every seed)."""
    return HELDOUT_KINDS[integer("index", index, minimum=0) % len(HELDOUT_KINDS)]


def heldout_references(seed: int, n: int = HELDOUT_COUNT, config: ScaraRRPConfig | None = None) -> list:
    """The first ``n`` held-out references of ``seed`` (:func:`heldout_reference` of 0 to n - 1)."""
    seed = integer("seed", seed, minimum=0)
    n = integer("n", n, minimum=1)
    envelope = heldout_envelope(config)
    return [_draw(seed, i, envelope) for i in range(n)]


def heldout_reference(seed: int, index: int, config: ScaraRRPConfig | None = None):
    """The ``index``-th held-out reference of ``seed`` (integers >= 0), inside the envelope of ``config``:
    a :class:`~sarf_gym.tasks.references.MinimumJerkReference` or a
    :class:`~sarf_gym.tasks.references.SineReference` (kind ``heldout_kind(index)``)."""
    seed = integer("seed", seed, minimum=0)
    index = integer("index", index, minimum=0)
    return _draw(seed, index, heldout_envelope(config))


def envelope_violations(reference, envelope: HeldOutEnvelope, dt: float = CHECK_DT, slack: float = 0.0) -> list[str]:
    """What of ``envelope`` ``reference`` leaves on the grid ``0, dt, ..., horizon`` (empty: nothing), with
    every limit tightened by ``slack`` times :data:`SLACK` (a draw is checked with ``slack=1``, so that a
    finer grid still finds it inside)."""
    t = np.arange(0.0, envelope.horizon + 0.5 * dt, dt)
    q, qd, qdd = reference.evaluate(t)
    need = np.abs(envelope.plant.inverse_dynamics(q, qd, qdd, t)).max(axis=0)
    position, speed, acceleration, torque = (slack * v for v in SLACK)
    checks = {
        "position below the box": q.min(axis=0) < envelope.low + position,
        "position above the box": q.max(axis=0) > envelope.high - position,
        "speed": np.abs(qd).max(axis=0) > envelope.speed - speed,
        "acceleration": np.abs(qdd).max(axis=0) > envelope.acceleration - acceleration,
        "torque": need > envelope.torque - torque,
    }
    return [f"{what} on joint(s) {np.flatnonzero(bad).tolist()}" for what, bad in checks.items() if np.any(bad)]


def _draw(seed: int, index: int, envelope: HeldOutEnvelope):
    kind = HELDOUT_KINDS[index % len(HELDOUT_KINDS)]
    rng = np.random.default_rng([HELDOUT_STREAM, seed, index])
    misses: list[str] = []
    for _ in range(MAX_ATTEMPTS):
        reference = _KINDS[kind](rng, envelope)
        if isinstance(reference, SineReference):
            try:  # scaled down as a training draw is (offsets kept: it stays inside the box)
                reference = fit_to_torque_limit(
                    reference,
                    envelope.plant,
                    envelope.torque_limit,
                    envelope.horizon,
                    envelope.margin + TORQUE_SLACK,
                    dt=CHECK_DT,
                )
            except ValueError as exc:
                misses = [str(exc)]
                continue
        else:
            reference = _slowed_to_torque_limit(reference, envelope)
        misses = envelope_violations(reference, envelope, CHECK_DT, slack=1.0)
        if not misses:
            return reference
    raise ValueError(
        f"no {kind} reference of seed {seed}, index {index} fits the envelope in {MAX_ATTEMPTS} draws "
        f"(the last: {misses}): raise torque_limit={tuple(envelope.torque_limit.tolist())}"
    )


def _minimum_jerk(rng: np.random.Generator, envelope: HeldOutEnvelope) -> MinimumJerkReference:
    """Moves between uniform waypoints until the horizon, each as long as drawn or as the caps need."""
    low, high = envelope.low + WAYPOINT_INSET, envelope.high - WAYPOINT_INSET
    points = [rng.uniform(low, high)]
    starts, durations = [], []
    t = float(rng.uniform(*FIRST_DWELL))
    while t < envelope.horizon:
        target = rng.uniform(low, high)
        distance = float(np.max(np.abs(target - points[-1])))
        duration = max(
            float(rng.uniform(*MOVE_DURATION)),
            MINIMUM_JERK_PEAK_SPEED * distance / MOVE_SPEED,
            math.sqrt(MINIMUM_JERK_PEAK_ACCELERATION * distance / MOVE_ACCELERATION),
        )
        starts.append(t)
        durations.append(duration)
        points.append(target)
        t += duration + float(rng.uniform(*DWELL))
    return MinimumJerkReference(tuple(tuple(p.tolist()) for p in points), tuple(starts), tuple(durations))


def _slowed_to_torque_limit(reference: MinimumJerkReference, envelope: HeldOutEnvelope) -> MinimumJerkReference:
    """``reference`` with its moves lengthened (by 1/0.85 at a time, at most 39 times; dwells kept, moves that
    would start after the horizon left out) until the torque it needs fits, as
    :func:`~sarf_gym.tasks.references.fit_to_torque_limit` scales a sine down."""
    t = np.arange(0.0, envelope.horizon + 0.5 * CHECK_DT, CHECK_DT)
    for _ in range(39):
        need = np.abs(envelope.plant.inverse_dynamics(*reference.evaluate(t), t)).max(axis=0)
        if np.all(need <= envelope.torque - TORQUE_SLACK):
            break
        ends = [s + d for s, d in zip(reference.starts, reference.durations)]
        dwells = [later - end for end, later in zip(ends, reference.starts[1:])]
        starts, durations = [reference.starts[0]], [d / 0.85 for d in reference.durations]
        for duration, dwell in zip(durations, dwells):
            starts.append(starts[-1] + duration + dwell)
        moves = sum(start < envelope.horizon for start in starts)
        reference = MinimumJerkReference(reference.waypoints[: moves + 1], tuple(starts[:moves]), tuple(durations[:moves]))
    return reference


def _band_limited(rng: np.random.Generator, envelope: HeldOutEnvelope) -> SineReference:
    """Per joint one sine in each of :data:`BAND_COMPONENTS` equal parts of :data:`BAND`, amplitudes ~ 1/omega,
    random phases, scaled to a drawn share of the speed and acceleration caps (bounds that hold at every t, as
    :class:`~sarf_gym.tasks.references.SineFamily` caps a draw), about an offset that keeps it in the box."""
    width = (BAND[1] - BAND[0]) / BAND_COMPONENTS
    offsets, joints = [], []
    for i in range(3):
        omegas = BAND[0] + (np.arange(BAND_COMPONENTS) + rng.uniform(0.0, 1.0, BAND_COMPONENTS)) * width
        phases = rng.uniform(0.0, 2.0 * math.pi, BAND_COMPONENTS)
        amps = BAND[0] / omegas
        amps = amps * (
            float(rng.uniform(*BAND_SHARE))
            * CAP_SHARE
            * min(envelope.speed[i] / float(np.sum(amps * omegas)), envelope.acceleration[i] / float(np.sum(amps * omegas**2)))
        )
        room = float(np.sum(amps)) + POSITION_SLACK + WAYPOINT_INSET
        offsets.append(float(rng.uniform(envelope.low[i] + room, envelope.high[i] - room)))
        joints.append(tuple((float(a), float(w), float(p)) for a, w, p in zip(amps, omegas, phases)))
    return SineReference(tuple(offsets), tuple(joints))


def _offset_sine(rng: np.random.Generator, envelope: HeldOutEnvelope) -> SineReference:
    """The paper's shape with a frequency outside the training band: ``1 + A sin(omega t)`` (half the draws;
    A = 1 when slow) or offsets outside the training offsets, one omega and phase on every joint."""
    fast, paper = bool(rng.random() < 0.5), bool(rng.random() < 0.5)
    omega = float(rng.uniform(*(FAST_SINE if fast else SLOW_SINE)))
    phase = float(rng.uniform(0.0, 2.0 * math.pi))
    sides = rng.random(3) < 0.5
    drawn = np.where(sides, rng.uniform(*LOW_OFFSETS, size=3), rng.uniform(*HIGH_OFFSETS, size=3))
    amplitudes = rng.uniform(*SINE_AMPLITUDE, size=3)
    if paper:
        drawn, amplitudes, phase = np.ones(3), np.ones(3), 0.0
    room = np.minimum(drawn - envelope.low, envelope.high - drawn) - POSITION_SLACK
    caps = CAP_SHARE * np.minimum(envelope.speed / omega, envelope.acceleration / (omega * omega))
    amplitudes = np.minimum(np.minimum(amplitudes, room), caps)
    return SineReference(tuple(drawn.tolist()), tuple(((float(a), omega, phase),) for a in amplitudes))


_KINDS = {"minimum-jerk": _minimum_jerk, "band-limited": _band_limited, "offset-sine": _offset_sine}
