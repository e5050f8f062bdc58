"""Tracking-error features for learning agents, computed from the standard 15-entry observation.

One function, :func:`tracking_features`, serves both sides of the formulation:

- the env option ``tracking_features=True`` (single and batched env) appends them to the observation it
  returns in training;
- a trained agent (:class:`sarf_gym.rl.sb3_agent.SB3Agent`) computes them itself at evaluation from the
  standard observation and its own previous action, so that every agent is evaluated on the same env and
  sees nothing another agent could not compute.

The features are computed from the float32 observation (what any agent receives), in float64, and
returned as float32: the env option and the agent give the same bits. With ``e = q - q_d`` and
``e' = q' - q_d'`` (from the observation, noise included)::

    [obs (15), e (3), e' (3), tanh(e / s_e) (3), tanh(e' / s_v) (3), scheduled errors (6, optional),
     previous action (3, optional), error integral (3, optional)]

The ``tanh`` entries zoom on small errors (``s_e = 0.02`` rad by default), which input normalisation alone
cannot do for a signal that spans 1e-3 to 1.

With ``invariant_positions`` the absolute positions ``q`` and ``q_d`` (entries 0-2 and 6-8) are replaced by
``cos q2, sin q2``: the arm's dynamics (M, C, G, F of :mod:`sarf_gym.physics.plant`) do not depend on ``q1`` or
``q3``, nor on ``q2`` but through its cosine and sine, and the errors carry what tracking needs of the
reference. A policy that sees only these cannot tell a reference from the same reference shifted in q1 or
q3, so it need not have seen those offsets to track about them (q2's it still needs)::

    [cos q2, sin q2, q' (3), q_d' (3), q_d'' (3), e, e', tanh(e / s_e), tanh(e' / s_v), ...]   (23 entries)

With ``scheduled_errors`` six entries follow the zoomed errors: ``cos q2 tanh(e / s_e)`` and
``cos q2 tanh(e' / s_v)``. The inertia is affine in cos q2 (``M(q) = M_0 + cos q2 M_1``, :mod:`sarf_gym.physics.plant`),
so a stiffness that follows the arm's inertia, as a model-based law's ``M(q) K`` does, is linear in these
entries and the zoomed errors; without them a policy must build the product in its hidden layers. They are
a function of the observation, no model parameter::

    [..., tanh(e / s_e), tanh(e' / s_v), cos q2 tanh(e / s_e), cos q2 tanh(e' / s_v), previous action, ...]

The error integral is the one entry with memory (option ``observe_error_integral``): a leaky integral of the
zoomed error, normalised to [-1, 1],

    u_k = a u_{k-1} + (1 - a) tanh(e_k / s_e),   a = exp(-h / tau),   u_{-1} = 0,

advanced once per agent step ``h`` (the env's ``dt``; a trained agent's own decision period) with the time
constant ``tau`` (``error_integral_time``). A memoryless policy leaves an error of about ``d / K`` against a
disturbance ``d`` it cannot see; the integral lets it cancel ``d`` as a PI law does. The zoom bounds the wind-up
after a large error (a start at rest), and the leak forgets it in a few ``tau``. :func:`error_integral_step`
is the one definition, used by the single env, the batched env and :class:`sarf_gym.rl.sb3_agent.SB3Agent`.

The velocity change is a frame of memory (option ``observe_velocity_change``): the observed ``q'`` minus the
one observed at the agent's previous step (0 on an episode's first observation), last in the vector. Over
one decision it is the arm's acceleration times the decision period, so with the previous action (the
torque that caused it) a policy can see the disturbance, as a disturbance observer does, within one step
instead of through the error it leaves. A trained agent takes its previous decision's observation.

The disturbance estimate (option ``observe_disturbance_estimate``, with the previous action and the velocity
change) is that reading done with the nominal model, as a disturbance observer does it: the torque held over
the last decision minus what the nominal arm needed for the motion it made,

    d^ = (u_{k-1} diag(torque_limit) - M^(q) (q'_k - q'_{k-1}) / h - C^(q, q') q' - G^ - F^(q')) / torque_limit

per joint, in units of the torque limit (on an episode's first observation no action was held and the change
is 0: it is then minus the nominal C, G and F terms). It is a function of what the policy
observes and of ``env.unwrapped.nominal_plant``, the model every classical agent is given; over a decision
period ``h`` it lags the true disturbance by about ``h / 2`` (the velocity change averages the
acceleration). :func:`disturbance_estimate` is its one definition, used by both envs and by trained agents.
"""

from __future__ import annotations

from types import MappingProxyType

import numpy as np

__all__ = [
    "tracking_features",
    "error_integral_step",
    "integral_decay",
    "feature_size",
    "feature_bounds",
    "observation_options",
    "velocity_memory_step",
    "disturbance_estimate",
    "disturbance_bound",
    "OBS_SIZE",
    "OBSERVATION_OPTIONS",
    "OBSERVATION_DEFAULTS",
    "FEATURE_ONLY_OPTIONS",
]

OBS_SIZE = 15
#: The env options that shape what a policy observes, with their defaults (the standard observation) as
#: plain JSON values: a trained agent's metadata records them, and one saved before an option existed was
#: trained with its default.
OBSERVATION_DEFAULTS = MappingProxyType(
    {
        "tracking_features": False,
        "feature_scales": [0.02, 0.2],
        "observe_previous_action": False,
        "observe_error_integral": False,
        "error_integral_time": 1.0,
        "invariant_positions": False,
        "scheduled_errors": False,
        "observe_velocity_change": False,
        "observe_disturbance_estimate": False,
    }
)
OBSERVATION_OPTIONS = tuple(OBSERVATION_DEFAULTS)
#: The options that change the featured observation only: each needs ``tracking_features``.
FEATURE_ONLY_OPTIONS = (
    "observe_error_integral",
    "invariant_positions",
    "scheduled_errors",
    "observe_velocity_change",
    "observe_disturbance_estimate",
)
#: Entries of the standard observation that an invariant observation keeps: q', q_d', q_d''.
_KEPT_BY_INVARIANT = np.r_[3:6, 9:15]


def observation_options(config) -> dict:
    """The observation options of a :class:`~sarf_gym.tasks.scenarios.ScaraRRPConfig`, as plain JSON values (each
    of its default's type)."""
    return {name: type(default)(getattr(config, name)) for name, default in OBSERVATION_DEFAULTS.items()}


def feature_size(
    previous_action: bool,
    error_integral: bool = False,
    invariant_positions: bool = False,
    scheduled_errors: bool = False,
    velocity_change: bool = False,
    disturbance_estimate: bool = False,
) -> int:
    """Length of the observation with the features (27, or 23 with invariant positions; 3 more with the
    previous action, 3 with the integral, 6 with the scheduled errors, 3 with the velocity change, 3 with
    the disturbance estimate)."""
    base = OBS_SIZE - 4 if invariant_positions else OBS_SIZE
    return (
        base
        + 12
        + (3 if previous_action else 0)
        + (3 if error_integral else 0)
        + (6 if scheduled_errors else 0)
        + (3 if velocity_change else 0)
        + (3 if disturbance_estimate else 0)
    )


def _errors(obs) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(x, e, e')`` of float32 observations ``obs``, in float64."""
    x = np.asarray(obs, dtype=np.float32)
    if x.shape[-1:] != (OBS_SIZE,):
        raise ValueError(f"tracking features need observations of {OBS_SIZE} entries, got shape {x.shape}")
    x = x.astype(np.float64)
    return x, x[..., 0:3] - x[..., 6:9], x[..., 3:6] - x[..., 9:12]


def tracking_features(
    obs,
    previous_action=None,
    scales=(0.02, 0.2),
    error_integral=None,
    invariant_positions: bool = False,
    scheduled_errors: bool = False,
    previous_velocity=None,
    disturbance=None,
) -> np.ndarray:
    """The featured observation of ``obs`` (shape ``(..., 15)``), float32, shape ``(..., feature_size)``.

    ``previous_action`` (shape ``(..., 3)``, the agent's previous clipped action; zeros before its first)
    is appended when given, then ``error_integral`` (shape ``(..., 3)``, from :func:`error_integral_step`
    on this ``obs``); ``scales`` are ``(s_e, s_v)``. ``invariant_positions`` replaces ``q`` and ``q_d`` by
    ``cos q2, sin q2``; ``scheduled_errors`` adds the zoomed errors times ``cos q2``; with
    ``previous_velocity`` (the float32 q' of the agent's previous observation; this one's before its first)
    the change ``q' - previous_velocity`` follows, then ``disturbance`` (shape ``(..., 3)``, from
    :func:`disturbance_estimate`) when given (see the module's docstring).
    """
    x, e, ed = _errors(obs)
    cos_q2 = np.cos(x[..., 1:2]) if invariant_positions or scheduled_errors else None  # per decision: only if used
    head = [x] if not invariant_positions else [cos_q2, np.sin(x[..., 1:2]), x[..., _KEPT_BY_INVARIANT]]
    zoomed = [np.tanh(e / scales[0]), np.tanh(ed / scales[1])]
    parts = [*head, e, ed, *zoomed, *([z * cos_q2 for z in zoomed] if scheduled_errors else [])]
    for extra in (previous_action, error_integral):
        if extra is not None:
            extra = np.asarray(extra, dtype=np.float64)
            parts.append(extra if extra.shape == e.shape else np.broadcast_to(extra, e.shape))
    if previous_velocity is not None:
        parts.append(x[..., 3:6] - np.asarray(previous_velocity, dtype=np.float32).astype(np.float64))
    if disturbance is not None:
        parts.append(np.asarray(disturbance, dtype=np.float64))
    return np.concatenate(parts, axis=-1).astype(np.float32)


def velocity_memory_step(last_velocity, obs) -> tuple[np.ndarray, np.ndarray]:
    """``(previous_velocity, last_velocity)`` for :func:`tracking_features` and the next call: the q' observed
    before ``obs`` (``obs``'s own when ``last_velocity`` is None, at an episode's first observation, so that the
    change starts at 0), and ``obs``'s q' (float32, a copy) to remember."""
    velocity = np.array(obs[3:6], dtype=np.float32)
    return (velocity if last_velocity is None else last_velocity), velocity


def _matvec(matrix: np.ndarray, vector: np.ndarray) -> np.ndarray:
    """``matrix @ vector`` over leading dimensions as three products and two sums in a fixed order: the
    same bits for one row as for a batch (a matmul or einsum may sum otherwise for another shape)."""
    return matrix[..., 0] * vector[..., 0:1] + matrix[..., 1] * vector[..., 1:2] + matrix[..., 2] * vector[..., 2:3]


def disturbance_estimate(plant, obs, previous_velocity, previous_action, torque_limit, period: float) -> np.ndarray:
    """The disturbance over the last decision read with the nominal ``plant`` (module docstring), float64,
    shape ``(..., 3)``, in units of ``torque_limit``.

    ``obs``: the standard float32 observations (shape ``(..., 15)``); ``previous_velocity``: the q' observed
    at the previous decision (float32, as :func:`velocity_memory_step` gives it); ``previous_action``: the
    clipped action held over it, in [-1, 1]; ``period``: the decision period h in seconds.
    """
    x, _, _ = _errors(obs)
    q, velocity = x[..., 0:3], x[..., 3:6]
    acceleration = (velocity - np.asarray(previous_velocity, dtype=np.float32).astype(np.float64)) / float(period)
    limit = np.asarray(torque_limit, dtype=np.float64)
    model = (
        _matvec(plant.mass_matrix(q), acceleration)
        + _matvec(plant.coriolis_matrix(q, velocity), velocity)
        + plant.gravity(q)
        + plant.friction(velocity, 0.0)
    )
    return (np.asarray(previous_action, dtype=np.float64) * limit - model) / limit


def integral_decay(period: float, time_constant: float) -> float:
    """The leak ``a = exp(-h / tau)`` of the error integral advanced every ``period`` h seconds."""
    return float(np.exp(-float(period) / float(time_constant)))


def error_integral_step(integral, obs, decay: float, error_scale: float) -> np.ndarray:
    """The error integral after observation ``obs`` (shape ``(..., 15)``): ``a u + (1 - a) tanh(e / s_e)``
    from the previous ``integral`` u (float64, shape ``(..., 3)``; zeros before an episode's first
    observation), with ``decay`` a from :func:`integral_decay` and ``error_scale`` s_e. A new float64 array."""
    _, e, _ = _errors(obs)
    return decay * np.asarray(integral, dtype=np.float64) + (1.0 - decay) * np.tanh(e / error_scale)


def feature_bounds(
    low: np.ndarray,
    high: np.ndarray,
    previous_action: bool,
    error_integral: bool = False,
    invariant_positions: bool = False,
    scheduled_errors: bool = False,
    velocity_change: bool = False,
    disturbance_estimate=False,
) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of the featured observation from those of the standard one (``low``, ``high`` of shape (15,));
    ``disturbance_estimate``: False, or the estimate's bound (:func:`disturbance_bound`)."""
    e_high = np.maximum(np.abs(low[0:3] - high[6:9]), np.abs(high[0:3] - low[6:9]))
    ed_high = high[3:6] + high[9:12]
    unit = np.ones(3)
    extra = [unit] * (2 * int(scheduled_errors) + int(previous_action) + int(error_integral))
    head_high = [high] if not invariant_positions else [np.ones(2), high[_KEPT_BY_INVARIANT]]
    head_low = [low] if not invariant_positions else [-np.ones(2), low[_KEPT_BY_INVARIANT]]
    hi = [*head_high, e_high, ed_high, unit, unit] + extra
    lo = [*head_low, -e_high, -ed_high, -unit, -unit] + [-u for u in extra]
    if velocity_change:
        hi.append(2.0 * high[3:6])
        lo.append(-2.0 * high[3:6])
    if disturbance_estimate is not False:  # the bound of disturbance_bound, one per joint
        hi.append(np.asarray(disturbance_estimate, dtype=np.float64) * unit)
        lo.append(-hi[-1])
    return np.concatenate(lo), np.concatenate(hi)


def disturbance_bound(plant, velocity_limit: float, torque_limit, period: float) -> np.ndarray:
    """A bound of :func:`disturbance_estimate`'s entries, per joint, for velocities within ``velocity_limit``
    (so velocity changes within twice it) read over ``period``: 1 for the held action plus the largest
    ``|M^ a| + |C^ q' q'| + |G^| + |F^|`` over the torque limit. Loose, finite: the observation's box."""
    v = float(velocity_limit)
    rows = np.array([plant.a + 2 * plant.b + plant.c + plant.b, 2 * plant.c + plant.b, plant.m3])  # row sums of |M^|
    model = rows * 2.0 * v / float(period) + np.array([3.0, 1.0, 0.0]) * plant.b * v * v
    model = model + np.array([0.0, 0.0, plant.m3 * plant.g]) + plant.viscous * v + plant.coulomb
    return 1.0 + model / np.asarray(torque_limit, dtype=np.float64)
