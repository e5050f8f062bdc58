"""Reference trajectories q_d(t) with their first and second derivatives.

A reference is a sum of sines per joint::

    q_d,i(t) = offset_i + sum_k amplitude_ik sin(omega_ik t + phase_ik)

The paper's (eq. 41) is ``1 + sin(pi t)`` on all three joints (joint 3 in metres). ``at(t)`` returns nine
Python floats for the single environment's hot path; ``evaluate(t)`` takes an array of times for the
batched environment and for plots. Both evaluate the same expression.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["SineReference", "paper_reference", "multisine_reference", "make_reference", "REFERENCES"]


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
        object.__setattr__(self, "_flat", tuple(
            (i, float(amp), float(om), float(ph)) for i, joint in enumerate(self.components)
            for amp, om, ph in joint
        ))
        single = [joint[0] for joint in self.components if len(joint) == 1]
        shared = len(single) == 3 and single[0] == single[1] == single[2]
        object.__setattr__(self, "_shared", (tuple(float(o) for o in self.offsets), *map(float, single[0]))
                           if shared else None)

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


REFERENCES = {"paper": paper_reference, "multi-sine": multisine_reference}


def make_reference(reference) -> SineReference:
    """A reference from its name (one of :data:`REFERENCES`) or a :class:`SineReference` itself."""
    if isinstance(reference, SineReference):
        return reference
    if isinstance(reference, str) and reference in REFERENCES:
        return REFERENCES[reference]()
    raise ValueError(
        f"reference must be one of {sorted(REFERENCES)} or a SineReference, got {reference!r}"
    )
