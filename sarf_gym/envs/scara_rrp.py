"""``ScaraRRP-v0``: trajectory tracking with the paper's 3-DOF RRP SCARA arm.

The spec (action, observation, reward, start, episode end, info, options, version history) is the
docstring of :class:`ScaraRRPEnv`, as Gymnasium's classic-control envs have it; the functions here are
shared with the batched env (:mod:`sarf_gym.envs.scara_rrp_vector`).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from sarf_gym._utils.validation import non_negative
from sarf_gym.envs.signature import with_option_signature
from sarf_gym.physics.backends import resolve_backend
from sarf_gym.physics.integrator import make_scalar_stepper, saturate
from sarf_gym.physics.plant import ScaraPlant
from sarf_gym.tasks.cost import inertia_constants, tracking_cost
from sarf_gym.tasks.features import (
    disturbance_bound,
    disturbance_estimate,
    error_integral_step,
    feature_bounds,
    integral_decay,
    tracking_features,
    velocity_memory_step,
)
from sarf_gym.tasks.references import SineFamily, fit_to_torque_limit, make_reference, paper_reference
from sarf_gym.tasks.scenarios import REWARD_TERMS, START_MODES, ScaraRRPConfig, make_config

__all__ = [
    "ScaraRRPEnv",
    "PrivilegedTerms",
    "RESET_OPTIONS",
    "STEP_BUFFER",
    "initial_state",
    "check_reset_options",
    "draw_episode",
    "reference_bounds",
    "options_dict",
    "check_seed",
    "NOISE_BLOCK",
    "noise_block",
]

RESET_OPTIONS = ("q0", "qd0", "start", "start_noise")
#: Half-widths of a "mixed" start on the reference: rad (m), rad/s (m/s).
MIXED_START_SPREAD = (0.05, 0.5)
#: Observation noise is drawn from the env's generator in blocks of this many observations (6 standard
#: normals each), so that the batched env draws once per block per env instead of once per step per env.
NOISE_BLOCK = 64
#: Where each array of a step's ``info`` lies in the one float64 buffer of 21 that holds them all
#: (``info[name]`` is ``buffer[STEP_BUFFER[name]]``, a view): the rollout records that buffer whole.
STEP_BUFFER = {
    "q": slice(0, 3),
    "qd": slice(3, 6),
    "q_des": slice(6, 9),
    "qd_des": slice(9, 12),
    "qdd_des": slice(12, 15),
    "tracking_error": slice(15, 18),
    "torque": slice(18, 21),
}


class PrivilegedTerms(Mapping):
    """The true ``M``, ``C``, ``G``, ``F`` and ``disturbance`` of one state, computed on first read.

    Computing them eagerly would double the cost of a step for every user who never reads them.
    """

    __slots__ = ("_plant", "_q", "_qd", "_t", "_cache")
    _KEYS = ("M", "C", "G", "F", "disturbance")

    def __init__(self, plant: ScaraPlant, q: np.ndarray, qd: np.ndarray, t: float):
        self._plant, self._q, self._qd, self._t, self._cache = plant, q, qd, t, None

    def __getitem__(self, key):
        if self._cache is None:  # made on first read: most steps are never read
            self._cache = {}
        if key not in self._cache:
            if key == "M":
                value = self._plant.mass_matrix(self._q)
            elif key == "C":
                value = self._plant.coriolis_matrix(self._q, self._qd)
            elif key == "G":
                value = self._plant.gravity(self._q)
            elif key == "F":
                value = self._plant.friction(self._qd, self._t)
            elif key == "disturbance":
                value = self._plant.disturbance(self._t)
            else:
                raise KeyError(f"{key!r}: privileged terms are {list(self._KEYS)}")
            self._cache[key] = value
        return self._cache[key]

    def __iter__(self):
        return iter(self._KEYS)

    def __len__(self):
        return len(self._KEYS)

    def __eq__(self, other):
        # the terms are a function of the plant and the state: compare those (dict equality of the
        # arrays would be ambiguous)
        if not isinstance(other, PrivilegedTerms):
            return NotImplemented
        return (
            self._plant == other._plant
            and self._t == other._t
            and np.array_equal(self._q, other._q)
            and np.array_equal(self._qd, other._qd)
        )

    __hash__ = None

    def __repr__(self):
        return f"PrivilegedTerms(t={self._t!r}, keys={list(self._KEYS)})"


def initial_state(reference, start: str, noise: float, rng: np.random.Generator, reference_share: float = 0.5):
    """``(q0, qd0)`` for a start mode, drawing from ``rng`` (the single and the batched env share this)."""
    if start == "mixed":
        start = "near-reference" if rng.random() < reference_share else "random"
    if start == "rest":
        q0, qd0 = np.zeros(3), np.zeros(3)
    elif start == "reference":
        ref0 = reference.at(0.0)
        q0, qd0 = np.array(ref0[:3]), np.array(ref0[3:6])
    elif start == "near-reference":
        ref0 = reference.at(0.0)
        q0 = np.array(ref0[:3]) + rng.uniform(-MIXED_START_SPREAD[0], MIXED_START_SPREAD[0], size=3)
        qd0 = np.array(ref0[3:6]) + rng.uniform(-MIXED_START_SPREAD[1], MIXED_START_SPREAD[1], size=3)
    else:  # random: within the reference's range, widened
        pos_amp, vel_amp, _ = reference.bounds()
        offsets = np.asarray(reference.offsets)
        q0 = rng.uniform(offsets - pos_amp - 0.5, offsets + pos_amp + 0.5)
        qd0 = rng.uniform(-vel_amp, vel_amp)
    if noise > 0:
        q0 = q0 + rng.uniform(-noise, noise, size=3)
        qd0 = qd0 + rng.uniform(-noise, noise, size=3)
    return q0, qd0


def start_extent(reference, start: str, noise: float) -> tuple[float, float]:
    """The largest ``|q0|`` and ``|q0'|`` that :func:`initial_state` can draw for a start mode (for a family
    of references: for any reference it can draw)."""
    if start == "rest":
        return noise, noise
    low, high, vel_amp, _ = reference_bounds(reference)
    peak_q = np.maximum(np.abs(low), np.abs(high))
    if start == "reference" and not isinstance(reference, SineFamily):
        ref0 = reference.at(0.0)
        q, qd = np.abs(ref0[:3]), np.abs(ref0[3:6])
    elif start == "reference":
        q, qd = peak_q, np.asarray(vel_amp)
    else:  # random, or mixed (near the reference, or random)
        q = peak_q + max(0.5, MIXED_START_SPREAD[0] if start == "mixed" else 0.5)
        qd = np.asarray(vel_amp) + (MIXED_START_SPREAD[1] if start == "mixed" else 0.0)
    return float(np.max(q)) + noise, float(np.max(qd)) + noise


def noise_block(rng: np.random.Generator) -> np.ndarray:
    """The standard normals of the next :data:`NOISE_BLOCK` observations, ``(NOISE_BLOCK, 6)``: row ``j`` is
    the noise of the ``j``-th observation of the block (q, then q'), before scaling by the noise's std."""
    return rng.standard_normal((NOISE_BLOCK, 6))


def options_dict(options) -> dict:
    """Reset ``options`` as a new dict: ``None`` or a mapping, else a ValueError naming the value."""
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise ValueError(f"reset options must be None or a dict with keys among {list(RESET_OPTIONS)}, got {options!r}")
    return dict(options)


def check_seed(seed) -> None:
    """A reset seed is None or an integer >= 0 (Gymnasium's rule), else a ValueError naming the value."""
    if seed is not None and (isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)) or seed < 0):
        raise ValueError(f"reset seed must be None or an integer >= 0, got {seed!r}")


def draw_episode(config: ScaraRRPConfig, reference, base_plant: ScaraPlant, nominal_plant: ScaraPlant, rng: np.random.Generator):
    """``(reference, plant)`` of a new episode: a reference drawn from a family (else ``reference`` itself),
    then the masses (else ``base_plant``), in this order from ``rng`` (the single and the batched env share
    this). A drawn reference is scaled to need at most 80 % of the torque limits, on the nominal plant, with
    the disturbances' bound (Gamma_d plus the friction wobble) on top."""
    if isinstance(reference, SineFamily):
        margin = base_plant.disturbance_amplitude + base_plant.friction_disturbance
        reference = fit_to_torque_limit(reference.sample(rng), nominal_plant, config.torque_limit, config.horizon, margin)
    spread = config.mass_randomisation
    plant = base_plant
    if spread[0] > 0 or spread[1] > 0:
        d2, d3 = (rng.uniform(-1.0, 1.0, size=2) * np.asarray(spread)).tolist()
        plant = base_plant.replace(m2=base_plant.m2 + d2, m3=base_plant.m3 + d3)
    return reference, plant


def reference_bounds(reference) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(low, high, speed, acceleration)`` per joint of a reference or a family (the observation bounds)."""
    if isinstance(reference, SineFamily):
        return reference.range()
    pos_amp, vel_amp, acc_amp = reference.bounds()
    offsets = np.asarray(reference.offsets)
    return offsets - pos_amp, offsets + pos_amp, vel_amp, acc_amp


def check_reset_options(options: dict, config: ScaraRRPConfig, extra: tuple[str, ...] = (), reference=None) -> tuple[str, float]:
    """``(start, start_noise)`` of reset ``options`` (defaults from ``config``), or a ValueError naming the
    bad option and what is allowed (the single and the batched env share these checks). With the env's
    ``reference``, a start mode whose draws could leave the box is refused before anything is drawn."""
    allowed = list(RESET_OPTIONS) + list(extra)
    unknown = sorted(set(options) - set(allowed))
    if unknown:
        raise ValueError(f"unknown reset option(s) {unknown}; allowed: {allowed}")
    start = options.get("start", config.start)
    if start not in START_MODES:
        raise ValueError(f"reset option start must be one of {list(START_MODES)}, got {start!r}")
    noise = non_negative("reset option start_noise", options.get("start_noise", config.start_noise))
    if reference is not None:
        q_max, qd_max = start_extent(reference, start, noise)
        ql, vl = config.position_limit, config.velocity_limit
        if ("q0" not in options and q_max > ql) or ("qd0" not in options and qd_max > vl):
            raise ValueError(
                f"start={start!r} with start_noise={noise!r} draws |q0| up to {q_max:.6g} and |q0'| up to "
                f"{qd_max:.6g}, outside position_limit={ql!r} or velocity_limit={vl!r}: lower start_noise "
                "or raise the limits"
            )
    return start, noise


def real_array(value):
    """``value`` as a float64 array if it holds real numbers (ints, floats, bools), else None: strings and
    bytes are not numbers here (``"0.5"`` is not read as 0.5, ``b"abc"`` not as its character codes)."""
    if not isinstance(value, np.ndarray):
        if isinstance(value, (str, bytes)):
            return None
        try:
            value = np.asarray(value)
        except (TypeError, ValueError):  # ragged
            return None
    return value.astype(np.float64) if value.dtype.kind in "fiub" else None


def _action_floats(action) -> list[float]:
    """An action that is not a float32/float64 array of shape (3,) as 3 Python floats, or a ValueError naming
    it: other real arrays and array-likes are converted; strings, bytes and objects are refused."""
    if not (isinstance(action, np.ndarray) and action.dtype.kind in "fiub"):
        given, action = action, real_array(action)
        if action is None:
            raise ValueError(f"ScaraRRP-v0: action must be 3 numbers (ints, floats or bools; shape (3,)), got {given!r}")
    if action.shape != (3,):
        raise ValueError(f"ScaraRRP-v0: action must have shape (3,), got shape {action.shape}")
    return action.astype(np.float64).tolist()


def _three_finite(name: str, value) -> tuple[float, float, float]:
    arr = real_array(value)
    if arr is None or arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"reset option {name} must be 3 finite numbers, got {value!r}")
    return float(arr[0]), float(arr[1]), float(arr[2])


def _tracking_cost_of(cfg: ScaraRRPConfig, nominal_plant: ScaraPlant):
    """The tracking cost of ``cfg``'s weights, as a function of one step's errors and actions."""
    w = cfg.reward_weights
    return functools.partial(
        tracking_cost,
        w["position"],
        w["velocity"],
        w["torque"],
        w["increment"],
        w["variation"],
        w["acceleration_variation"],
        inertia_constants(nominal_plant, cfg.torque_limit),
        cfg.reward_sigma if cfg.reward == "log" else 0.0,
        cfg.reward_tolerance,
    )


@with_option_signature
class ScaraRRPEnv(gym.Env):
    """Trajectory tracking with the paper's 3-DOF RRP SCARA arm (``ScaraRRP-v0``).

    ## Description

    The arm follows :mod:`sarf_gym.physics.plant` (the paper's model, corrected: two revolute joints and a prismatic
    one, with friction), integrated by RK4 with the torque held over each control period ``dt`` (1 ms). The
    task is to track a reference (the paper's ``q_d = 1 + sin(pi t)`` on every joint) despite friction, the
    disturbance Gamma_d = 5 sin(2t) and a mass error that the nominal model does not know. The true plant
    is ``env.unwrapped.plant``; the model a controller may know is ``env.unwrapped.nominal_plant`` (nominal
    masses, no disturbance terms). The current state is ``env.unwrapped.q``, ``env.unwrapped.qd`` and
    ``env.unwrapped.t``.

    ## Action Space

    ``Box(-1, 1, (3,), float32)``: normalised joint torques. ``action * torque_limit`` is applied (N m for
    joints 1-2, N for joint 3); 0 means no torque. Values outside [-1, 1] are clipped (the actuator
    saturates; :func:`sarf_gym.physics.integrator.saturate`); ``info["torque"]`` is what was applied. NaN/inf, a
    shape other than ``(3,)``, or anything but real numbers (strings, bytes, objects) raises a ValueError
    naming the value (at the step it is given, delayed or not).

    ``actuator_delay`` (s, a whole number ``d`` of control periods; 0 by default) puts a transport delay
    between the action and the arm: the torque applied over step ``k`` is the clipped action given at step
    ``k - d``. The actuator holds the last command that has arrived, and before the first one arrives
    (the first ``d`` steps of an episode) it has none: the torque is 0, not the first action held. Each
    reset empties the delay line.

    ## Observation Space

    ``Box((15,), float32)``, what a real controller measures plus the reference the paper's controller uses:

    =======  ===============  ======================================  ===============================
    index    symbol           meaning                                 unit
    =======  ===============  ======================================  ===============================
    0-2      q                joint positions (with position_noise)   rad, rad, m
    3-5      q'               joint velocities (with velocity_noise)  rad/s, rad/s, m/s
    6-8      q_d              reference position                      rad, rad, m
    9-11     q_d'             reference velocity                      rad/s, rad/s, m/s
    12-14    q_d''            reference acceleration                  rad/s^2, rad/s^2, m/s^2
    =======  ===============  ======================================  ===============================

    Bounds: ``|q| <= position_limit``, ``|q'| <= velocity_limit`` (both at most float32's maximum, so that
    every observation is finite); the reference entries are bounded by the reference's amplitudes (by the
    family's range for a family of random references). The noise of q and q' comes from the env's generator
    in blocks: after the start state, ``NOISE_BLOCK`` (64) rows of 6 standard normals, row ``j`` for the
    ``j``-th observation since the block began, times the std, then clipped to the bounds (the batched env
    draws the same blocks per env).

    ``sensor_delay`` (s, a whole number ``d`` of control periods; 0 by default) delays the measurement: the
    q and q' entries of the observation at step ``k`` are those measured at step ``k - d``, noise and clip
    included (the noise is drawn at the measurement, so the stream above is the same with or without
    delay). Before ``d`` steps have passed, the measurement taken at reset is repeated. The reference
    entries q_d, q_d', q_d'' are not delayed: the controller knows its own reference at every step. The
    tracking features below are computed from the delayed q and q' (``e = q(k - d) - q_d(k)``), as a
    controller computes them from what it measures.

    With ``tracking_features=True`` the observation has 27 entries (30 with ``observe_previous_action``): the
    15 above, then ``e = q - q_d``, ``e' = q' - q_d'``, ``tanh(e / s_e)``, ``tanh(e' / s_v)``
    (``feature_scales``) and the previous clipped action, computed from the 15 by
    :func:`sarf_gym.tasks.features.tracking_features`, the function a trained agent calls itself on the standard
    observation at evaluation. ``observe_error_integral=True`` appends 3 more: a leaky integral of
    ``tanh(e / s_e)`` in [-1, 1] with time constant ``error_integral_time``, advanced once per step
    (:func:`sarf_gym.tasks.features.error_integral_step`). ``invariant_positions=True`` replaces the six
    positions ``q``, ``q_d`` by ``cos q2, sin q2`` (23 entries before the options), what the dynamics depend
    on of them. ``scheduled_errors=True`` puts 6 more after the zoomed errors: ``tanh(e / s_e)`` and
    ``tanh(e' / s_v)`` times ``cos q2``, in which a stiffness that follows the inertia ``M(q)`` is linear.
    ``observe_velocity_change=True`` appends 3 more: the observed ``q'`` minus the previous step's (0
    after a reset), one frame of memory from which, with the previous action, the disturbance can be read.
    ``observe_disturbance_estimate=True`` (with both of these) appends that reading, last: the held torque
    minus the nominal arm's ``M^ (q'_k - q'_k-1) / dt + C^ q' + G^ + F^``, over the torque limit
    (:func:`sarf_gym.tasks.features.disturbance_estimate`).

    ## Rewards

    A tracking cost with a control-effort weight, per control step, with ``e = q - q_d``, ``u = action``
    clipped to [-1, 1], ``u_prev`` the previous step's (0 after a reset) and the weights ``reward_weights``::

        r = -reward_scale * (w_position * P(e) + w_velocity * |e'|^2 + w_torque * |u|^2 + w_increment * |u - u_prev|^2
                             + w_variation * sum_i |u_i - u_prev,i| + w_acceleration_variation * sum_i |x_i|)

    with ``x = M̂(q)^-1 diag(torque_limit) (u - u_prev) / 400`` (the acceleration the change gives the nominal arm,
    over 400 rad/s²), ``P(e) = |e|^2`` (``reward="quadratic"``, the default) or ``P(e) = sum_i log(1 + |e_i| / reward_sigma)``
    (``reward="log"``), each ``|e_i|`` less ``reward_tolerance`` (0 by default) and not below 0.
    Default weights 1, 0.01, 0.001, 0, 0, 0; ``reward_scale`` 1. The reward uses the true
    state, not the noisy or delayed observation, and ``u`` is the action given at this step, the command,
    also with ``actuator_delay`` (which delays the torque it becomes). ``info["reward_terms"]`` holds each
    term's share of the reward (``position``, ``velocity``, ``torque``, ``increment``, the last with the three
    change costs; they sum to the reward up to rounding). The one definition of the cost is
    :func:`sarf_gym.tasks.cost.tracking_cost`. A diverged step costs that step's cost times the steps left in
    the episode (see Episode End), so ending early never pays.

    ## Starting State

    Set by ``reset(seed, options)``; the paper gives none. ``start="rest"`` (the default) is q = 0, q' = 0;
    ``"reference"`` puts the arm on the reference at t = 0 (``q = q_d(0)``, ``q' = q_d'(0)``); ``"random"``
    draws q uniformly within the reference's range widened by 0.5 and q' within +-the reference's peak
    speed; ``"mixed"`` starts on the reference within +-0.05 rad (m) and +-0.5 rad/s (m/s) with probability
    ``reference_start_share``, else as ``"random"``. ``start_noise`` adds uniform noise of that half-width
    to q and q'. ``options`` may carry ``start``, ``start_noise``, and explicit ``q0`` and ``qd0`` (3
    numbers each; they replace the start state and take no noise). A start that could leave the box is
    refused before anything is drawn.

    Per episode, from the env's generator and in this order: the reference, when ``reference`` is a family
    (``"random-sines"``: :class:`sarf_gym.tasks.references.SineFamily`, scaled to need at most 80 % of the
    torque limits with the disturbances' bound on top), the masses, when ``mass_randomisation`` is not zero
    (``env.unwrapped.plant`` is then that episode's arm), then the start state.

    ## Episode End

    =============  ===============================================================================
    terminated     the state left the box ``|q| <= position_limit``, ``|q'| <= velocity_limit`` or
                   became non-finite: ``info["diverged"] = True``, the observation holds the last
                   finite state clipped to the box, and the reward is that step's cost times the steps
                   left in the episode (so ending early never pays)
    truncated      after ``horizon / dt`` steps (5000 by default): the env's own limit, the only one
                   (the registration adds no TimeLimit, so ``gym.make(..., horizon=10)`` runs 10 s).
                   A ``max_episode_steps`` given to ``gym.make`` adds Gymnasium's TimeLimit on top; it
                   can only end the episode earlier, and the divergence penalty still counts the
                   steps to the horizon: shorten an episode with ``horizon`` instead.
    =============  ===============================================================================

    ## Info

    ``t``, ``q``, ``qd`` (true state), ``q_des``, ``qd_des``, ``qdd_des``, ``tracking_error`` (q - q_des),
    ``torque`` (applied, after limits and ``actuator_delay``: 0 while no command has arrived), ``saturated``
    (any joint of the applied torque at its limit), ``diverged``,
    ``reward_terms`` (see Rewards; zeros after a reset), and ``privileged``: a read-only mapping with the
    true ``M``, ``C``, ``G``, ``F`` and the ``disturbance`` torque (Gamma_d as it enters the left-hand side)
    at the reported state. It is computed only when read, and it is never part of the observation: only
    simulation has it. ``q``, ``qd``, ``tracking_error`` and ``privileged`` are privileged truth: the state at
    this step, never delayed by ``sensor_delay`` nor noisy. The arrays from ``q`` to ``torque`` are views of
    one new float64 buffer per step (:data:`STEP_BUFFER` says where each lies), so a caller may keep them.

    ## Arguments

    ``gym.make("ScaraRRP-v0", render_mode=None, scenario=None, backend="auto", **options)``:

    ``render_mode``
        ``None``, ``"rgb_array"`` (headless) or ``"human"`` (a pygame window).
    ``scenario``
        a name of :data:`sarf_gym.tasks.scenarios.SCENARIOS` (each with a description of what it tests), or
        ``None`` for the defaults; explicit options override its values.
    ``backend``
        ``"auto"`` (the default), ``"numba"`` or ``"numpy"``, by the one rule of
        :func:`sarf_gym.physics.backends.resolve_backend`: "numba" runs each control period's RK4 compiled
        (:func:`sarf_gym.physics.integrator.rk4_period_compiled`, about 5x faster), "numpy", the reference, the
        same transcription on Python floats. Tests hold the two bit-equal.
    ``options``
        every field of :class:`sarf_gym.tasks.scenarios.ScaraRRPConfig`, keyword-only (``inspect.signature``
        lists them with their defaults). Its table follows.

    OPTIONS_TABLE

    ## Version History

    * v0: the only version. Within it, changes that left a default episode's numbers as they were: the
      options of the tracking formulation (off by default; the invariant positions the latest),
      ``info["reward_terms"]``, the horizon as the
      only time limit (the registration's 5000-step TimeLimit removed: a default episode still ends at
      step 5000), the explicit signature built from ``ScaraRRPConfig``, the ``backend`` option (the compiled step
      gives the reference's bits), ``actuator_delay`` and ``sensor_delay`` (0 by default).
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 50}

    def __init__(self, render_mode: str | None = None, scenario: str | None = None, backend: str = "auto", **options):
        self.config: ScaraRRPConfig = make_config(scenario, **options)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.backend = resolve_backend(backend)
        self.render_mode = render_mode
        self.scenario = scenario
        cfg = self.config
        self.dt = cfg.dt
        self.max_episode_steps = cfg.max_episode_steps
        self._base_plant = self.plant = cfg.true_plant()
        self.nominal_plant = cfg.nominal_plant()
        self._reference_option = make_reference(cfg.reference)
        # a family draws its reference at each reset; until then the env stands on the paper's
        family = isinstance(self._reference_option, SineFamily)
        self.reference = paper_reference() if family else self._reference_option
        self._redraws = family or cfg.mass_randomisation != (0.0, 0.0)
        self._step_fn = self._stepper(self.plant)
        self._torque_limit = cfg.torque_limit
        self._cost = _tracking_cost_of(cfg, self.nominal_plant)
        self._reward_scale = cfg.reward_scale
        self._q_lim = cfg.position_limit
        self._v_lim = cfg.velocity_limit
        self._noisy = cfg.position_noise > 0 or cfg.velocity_noise > 0
        self._noise_std = np.repeat([cfg.position_noise, cfg.velocity_noise], 3)
        # the delay lines: the clipped actions not yet applied (a list of d, made at reset) and the last d + 1
        # measurements of q and q' (filled at reset), None without a delay
        self._actuator_delay = cfg.actuator_delay_steps
        self._commands = None
        self._sensor_delay = cfg.sensor_delay_steps
        self._measured = np.empty((self._sensor_delay + 1, 6)) if self._sensor_delay else None
        self._features = cfg.tracking_features

        self.action_space = spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)
        low, high = self._observation_bounds(cfg)
        self._integral = np.zeros(3) if cfg.observe_error_integral else None
        self._observed_velocity = None  # the last observation's q' (observe_velocity_change)
        self._decay = integral_decay(cfg.dt, cfg.error_integral_time)
        self.observation_space = spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)

        check_reset_options({}, cfg, reference=self._reference_option)  # a default start that could leave the box
        self._state: tuple[float, ...] | None = None
        self._previous = (0.0, 0.0, 0.0)
        self._k = 0
        self._renderer = None
        self._last_reference = (0.0, 0.0, 0.0)

    def _observation_bounds(self, cfg: ScaraRRPConfig) -> tuple[np.ndarray, np.ndarray]:
        """The observation's bounds: the state within the divergence limits, the reference within its own
        bounds (padded), then the features'; the standard 15 entries' are kept for the features."""
        ref_low, ref_high, vel_amp, acc_amp = reference_bounds(self._reference_option)
        pad = 1e-6
        high = np.concatenate(
            [
                np.full(3, self._q_lim),
                np.full(3, self._v_lim),
                ref_high + pad,
                vel_amp + pad,
                acc_amp + pad,
            ]
        )
        low = np.concatenate([-high[:6], ref_low - pad, -high[9:]])
        self._obs_low = low
        self._obs_high = high
        if self._features:
            low, high = feature_bounds(
                low,
                high,
                cfg.observe_previous_action,
                cfg.observe_error_integral,
                cfg.invariant_positions,
                cfg.scheduled_errors,
                cfg.observe_velocity_change,
                cfg.observe_disturbance_estimate
                and disturbance_bound(self.nominal_plant, self._v_lim, self._torque_limit, cfg.dt),
            )
        return low, high

    # --- state access ------------------------------------------------------------------------------
    @property
    def q(self) -> np.ndarray:
        self._require_reset("q")
        return np.array(self._state[:3])

    @property
    def qd(self) -> np.ndarray:
        self._require_reset("qd")
        return np.array(self._state[3:])

    @property
    def t(self) -> float:
        return self._k * self.dt

    def _require_reset(self, what: str) -> None:
        if self._state is None:
            raise gym.error.ResetNeeded(f"ScaraRRP-v0: call reset() before {what}")

    # --- gymnasium API -----------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        check_seed(seed)
        options = options_dict(options)
        start, noise = check_reset_options(options, self.config, reference=self._reference_option)
        given = {key: _three_finite(key, options[key]) for key in ("q0", "qd0") if key in options}
        # a start drawn outside the box is refused after the draw: the generator is put back as it was
        generator = (
            self._np_random,
            self._np_random_seed,
            None if self._np_random is None else self._np_random.bit_generator.state,
        )
        super().reset(seed=seed)

        reference, plant = self.reference, self.plant  # the episode's, committed once the start is inside
        if self._redraws:
            reference, plant = draw_episode(
                self.config, self._reference_option, self._base_plant, self.nominal_plant, self.np_random
            )
        ref0 = reference.at(0.0)
        q0, qd0 = initial_state(reference, start, noise, self.np_random, self.config.reference_start_share)
        q0 = given.get("q0", tuple(float(v) for v in q0))
        qd0 = given.get("qd0", tuple(float(v) for v in qd0))
        if max(abs(v) for v in q0) > self._q_lim or max(abs(v) for v in qd0) > self._v_lim:
            self._np_random, self._np_random_seed = generator[:2]
            if generator[2] is not None:
                self._np_random.bit_generator.state = generator[2]
            raise ValueError(
                f"initial state q0={q0}, qd0={qd0} lies outside |q| <= position_limit={self._q_lim}, "
                f"|q'| <= velocity_limit={self._v_lim}"
            )
        if plant is not self.plant:
            self.plant = plant
            self._step_fn = self._stepper(plant)
        self.reference = reference
        self._state = q0 + qd0
        self._k = 0
        self._previous = (0.0, 0.0, 0.0)
        if self._actuator_delay:  # no command has arrived yet: no torque
            self._commands = [(0.0, 0.0, 0.0, False)] * self._actuator_delay
        if self._integral is not None:
            self._integral = np.zeros(3)
        self._observed_velocity = None
        obs, info = self._observe(0.0, ref0, (0.0, 0.0, 0.0), False)
        info["reward_terms"] = dict.fromkeys(REWARD_TERMS, 0.0)
        if self.render_mode == "human":
            self.render()
        return obs, info

    def _stepper(self, plant):
        """One control period of ``plant`` on this env's backend (compiled, or the Python-float reference)."""
        return make_scalar_stepper(plant, self.config.dt, self.config.substeps, compiled=self.backend == "numba")

    def step(self, action):
        if self._state is None:
            raise gym.error.ResetNeeded("ScaraRRP-v0: call reset() before step()")
        a1, a2, a3, saturated = self._clipped_action(action)  # the actuator saturates: clip, then scale
        k = self._k
        tau1, tau2, tau3, saturated = self._applied_torque(k, a1, a2, a3, saturated)
        previous = self._state
        try:
            new = self._step_fn(*previous, tau1, tau2, tau3, k * self.dt)
        except (ValueError, ZeroDivisionError):  # sin/cos of an overflowed stage, or worse: not finite
            new = (math.nan,) * 6
        self._k = k = k + 1
        t = k * self.dt
        ql, vl = self._q_lim, self._v_lim
        # written so that NaN fails the test
        inside = (
            -ql <= new[0] <= ql
            and -ql <= new[1] <= ql
            and -ql <= new[2] <= ql
            and -vl <= new[3] <= vl
            and -vl <= new[4] <= vl
            and -vl <= new[5] <= vl
        )
        if inside:
            self._state = new
        else:
            finite = all(math.isfinite(v) for v in new)
            src = new if finite else previous
            self._state = tuple(min(max(v, -lim_), lim_) for v, lim_ in zip(src, (ql, ql, ql, vl, vl, vl)))
        ref = self.reference.at(t)
        p1, p2, p3 = self._previous
        self._previous = (a1, a2, a3)
        q1, q2, q3, v1, v2, v3 = self._state
        e1, e2, e3 = q1 - ref[0], q2 - ref[1], q3 - ref[2]
        obs, info = self._observe(t, ref, (tau1, tau2, tau3), saturated, (e1, e2, e3))
        position, velocity, effort, increment = self._cost(
            e1, e2, e3, v1 - ref[3], v2 - ref[4], v3 - ref[5], a1, a2, a3, p1, p2, p3, q2
        )
        terminated = not inside
        # ending early never pays: a diverged step costs as much as the steps left in the episode
        factor = float(1 + max(self.max_episode_steps - k, 0)) if terminated else 1.0
        if terminated:
            info["diverged"] = True
        scale = self._reward_scale
        reward = -((position + velocity + effort + increment) * factor) * scale
        share = -(factor * scale)  # each term's share of the reward
        info["reward_terms"] = {
            "position": position * share,
            "velocity": velocity * share,
            "torque": effort * share,
            "increment": increment * share,
        }
        truncated = k >= self.max_episode_steps and not terminated
        if self.render_mode == "human" and k % max(int(round(1.0 / (self.metadata["render_fps"] * self.dt))), 1) == 0:
            self.render()
        return obs, reward, terminated, truncated, info

    def _applied_torque(self, k: int, a1: float, a2: float, a3: float, saturated: bool) -> tuple[float, float, float, bool]:
        """The torque applied at step ``k`` and whether its command saturated: this step's clipped action, or
        with an actuator delay the one of d steps ago (the slot's last write), this one waiting in its place."""
        lim = self._torque_limit
        if self._commands is not None:
            slot = k % self._actuator_delay
            (a1, a2, a3, saturated), self._commands[slot] = self._commands[slot], (a1, a2, a3, saturated)
        return a1 * lim[0], a2 * lim[1], a3 * lim[2], saturated

    def _clipped_action(self, action) -> tuple[float, float, float, bool]:
        """The action clipped by :func:`~sarf_gym.physics.integrator.saturate` and whether a joint is at its limit, or a
        ValueError naming an action that is not 3 finite real numbers."""
        # tolist() yields Python numbers in one C call (iterating yields numpy scalars: 2.5x slower); those of
        # a float32 or float64 array of shape (3,), the usual action, are floats already
        if isinstance(action, np.ndarray) and action.dtype.char in "fd" and action.shape == (3,):
            a1, a2, a3 = action.tolist()
        else:
            a1, a2, a3 = _action_floats(action)
        # The usual case, strictly inside (-1, 1), is its own clip and puts no joint at its limit: it skips the
        # finiteness test (NaN fails every comparison) and saturate() (together ~0.7 us of a ~9 us step).
        # tests/envs/test_env_fast_paths.py holds this path equal to saturate() on every kind of action.
        if -1.0 < a1 < 1.0 and -1.0 < a2 < 1.0 and -1.0 < a3 < 1.0:
            return a1, a2, a3, False
        if not (math.isfinite(a1) and math.isfinite(a2) and math.isfinite(a3)):
            shown = action if isinstance(action, np.ndarray) else real_array(action)  # named as an array
            raise ValueError(f"ScaraRRP-v0: action must be finite, got {shown!r}")
        a1, a2, a3 = saturate(a1, a2, a3)
        return a1, a2, a3, a1 in (-1.0, 1.0) or a2 in (-1.0, 1.0) or a3 in (-1.0, 1.0)

    def _observe(self, t: float, ref, torque, saturated: bool, error=None):
        # one fresh float64 buffer per step: the info arrays are views of it, so a caller may keep them
        s = self._state
        if error is None:
            error = (s[0] - ref[0], s[1] - ref[1], s[2] - ref[2])
        buf = np.array(s + ref + error + torque, float)
        q = buf[0:3]
        qd = buf[3:6]
        if self._noisy:
            row = self._k % NOISE_BLOCK
            if row == 0:  # the block's noise, scaled once: the same products as one row at a time
                self._noise = self._noise_std * noise_block(self.np_random)
            obs64 = buf[:15].copy()
            obs64[0:6] += self._noise[row]
            # np.clip's bits without its Python wrapper (no bound is 0, where the two differ in the sign of a zero)
            np.minimum(np.maximum(obs64, self._obs_low, out=obs64), self._obs_high, out=obs64)
            if self._measured is not None:
                self._delay_measurement(obs64)
            obs = obs64.astype(np.float32)
        elif self._measured is not None:
            obs64 = buf[:15].copy()
            self._delay_measurement(obs64)
            obs = obs64.astype(np.float32)
        else:
            obs = buf[:15].astype(np.float32)
        if self._features:
            cfg = self.config
            if self._integral is not None:
                self._integral = error_integral_step(self._integral, obs, self._decay, cfg.feature_scales[0])
            previous_velocity = disturbance = None
            if cfg.observe_velocity_change:
                previous_velocity, self._observed_velocity = velocity_memory_step(self._observed_velocity, obs)
            if cfg.observe_disturbance_estimate:
                disturbance = disturbance_estimate(
                    self.nominal_plant, obs, previous_velocity, self._previous, self._torque_limit, self.dt
                )
            obs = tracking_features(
                obs,
                self._previous if cfg.observe_previous_action else None,
                cfg.feature_scales,
                self._integral,
                cfg.invariant_positions,
                cfg.scheduled_errors,
                previous_velocity,
                disturbance,
            )
        self._last_reference = ref
        info = {
            "t": t,
            "q": q,
            "qd": qd,
            "q_des": buf[6:9],
            "qd_des": buf[9:12],
            "qdd_des": buf[12:15],
            "tracking_error": buf[15:18],
            "torque": buf[18:21],
            "saturated": saturated,
            "diverged": False,
            "privileged": PrivilegedTerms(self.plant, q, qd, t),
        }
        return obs, info

    def _delay_measurement(self, obs64) -> None:
        """Put this step's measurement (``obs64[0:6]``: q, q' with their noise) into the sensor's delay line and
        the one of ``sensor_delay`` steps ago in its place; a reset fills the line with its own."""
        line, k = self._measured, self._k
        if k == 0:
            line[:] = obs64[0:6]
        else:
            d1 = line.shape[0]  # d + 1 rows: row k % (d + 1) was last written at step k - d
            line[k % d1] = obs64[0:6]
            obs64[0:6] = line[(k + 1) % d1]

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("ScaraRRP-v0: render() called without a render_mode; pass render_mode='rgb_array'")
            return None
        self._require_reset("render()")
        if self._renderer is None:
            from sarf_gym.envs.rendering import ArmRenderer

            lo = min(0.0, self.reference.offsets[2] - self.reference.bounds()[0][2])
            hi = self.reference.offsets[2] + self.reference.bounds()[0][2]
            self._renderer = ArmRenderer(self.plant, self.render_mode, self.metadata["render_fps"], (lo, hi + 0.2))
        return self._renderer.draw(self._state[:3], self._last_reference[:3])

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
