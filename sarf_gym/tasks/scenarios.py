"""Environment options and the named scenarios built from them.

:class:`ScaraRRPConfig` is the one list of options ``gym.make("ScaraRRP-v0", **options)`` accepts; a
scenario is a named set of option values (declarative, as in safe-control-gym), selected with
``scenario=`` and overridden by any option given next to it::

    gym.make("ScaraRRP-v0", scenario="paper-nominal", start="reference")

The option defaults are the ``paper-disturbed`` scenario: the paper's headline simulation.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from sarf_gym._utils.validation import flag, integer, is_real, non_negative, positive, real, reals, three_positive
from sarf_gym.physics.plant import PAPER_PLANT, ScaraPlant
from sarf_gym.tasks.cost import inertia_constants
from sarf_gym.tasks.features import FEATURE_ONLY_OPTIONS
from sarf_gym.tasks.references import (
    REFERENCE_FAMILIES,
    REFERENCES,
    ChirpReference,
    MinimumJerkReference,
    SineFamily,
    SineReference,
    make_reference,
)

__all__ = [
    "ScaraRRPConfig",
    "Scenario",
    "SCENARIOS",
    "make_config",
    "scenario_names",
    "START_MODES",
    "REWARD_MODES",
    "REWARD_TERMS",
    "REWARD_WEIGHT_KEYS",
]

START_MODES = ("rest", "reference", "random", "mixed")
#: The largest float32: position_limit and velocity_limit bound the observation, a float32 Box.
FLOAT32_MAX = float(np.finfo(np.float32).max)
#: The longest actuator_delay and sensor_delay: in s, and in control periods (their delay lines hold that many).
MAX_DELAY = 0.1
MAX_DELAY_PERIODS = 1000
#: Episodes longer than this (2**53) would lose the exactness of t = k dt and overflow the step counters.
MAX_EPISODE_STEPS = 2**53
REWARD_TERMS = ("position", "velocity", "torque", "increment")
#: The keys of ``reward_weights``: one per term, and "variation" and "acceleration_variation", parts of the
#: increment term.
REWARD_WEIGHT_KEYS = (*REWARD_TERMS, "variation", "acceleration_variation")
REWARD_MODES = ("quadratic", "log")


@dataclass(frozen=True)
class ScaraRRPConfig:
    """Options of ``ScaraRRP-v0`` (all keyword arguments of ``gym.make``).

    =====================  ===============  ==========================================================
    option                 default          meaning
    =====================  ===============  ==========================================================
    dt                     1e-3             control period, s (the torque is held over it)
    substeps               1                RK4 substeps per control period
    horizon                5.0              episode length, s (truncation after horizon/dt steps)
    disturbance            True             apply Gamma_d = A sin(omega t) on every joint (A and omega
                                            the next two options: the paper's 5 sin(2t))
    disturbance_amplitude  5.0              A, N m (N); a finite number >= 0
    disturbance_frequency  2.0              omega, rad/s; a finite number >= 0
    disturbance_sign       +1               +1: Gamma_d on the model side (M q'' + ... + Gamma_d = Gamma);
                                            -1: added to the applied torque
    friction               True             apply F = friction_scale (12 q' + 0.02 sign(q') + 3 sin(3t))
    friction_scale         1.0              multiplies the true arm's F (all three terms) and not the
                                            nominal model's: a friction error the controller does not
                                            know; a finite number >= 0 (above about 16 the viscous
                                            term can be too stiff for RK4 at dt = 1 ms with one
                                            substep, h lambda > 2.78 where the arm is stretched)
    mass_uncertainty       0.001            kg added to m2 in the true plant only (the paper's Delta m2)
    payload                0.0              kg added to m3 in the true plant only
    torque_limit           (100, 100, 100)  ``|Gamma_i|`` limit, N m, N m, N; action 1.0 maps to it
    position_noise         0.0              std of Gaussian noise on observed q (rad, rad, m)
    velocity_noise         0.0              std of Gaussian noise on observed q' (rad/s, rad/s, m/s)
    actuator_delay         0.0              s, a whole number d of control periods (at most 0.1 s): the
                                            torque of step k is the action of step k - d (0 before d
                                            actions were given)
    sensor_delay           0.0              s, a whole number d of control periods (at most 0.1 s): the
                                            observed q and q' (noise included) are those measured d
                                            steps earlier (the reset's before that); q_d is not delayed
    reward_weights         see below        weights of the tracking cost
    reference              "paper"          "paper" (1 + sin(pi t)), "multi-sine", or a SineReference
    start                  "rest"           default initial state: "rest", "reference" or "random"
    start_noise            0.0              half-width of uniform noise added to q0 and q0' at reset
    position_limit         100.0            ``|q_i|`` beyond which the run counts as diverged (at most
                                            float32's maximum, so that the observation stays finite)
    velocity_limit         1000.0           ``|q_i'|`` beyond which the run counts as diverged (idem)
    plant                  PAPER_PLANT      the nominal arm (a ScaraPlant); the true one adds the mass
                                            changes, the friction scale and Gamma_d above (a plant
                                            with its own Gamma_d keeps it while these options keep
                                            the paper's 5 and 2)
    =====================  ===============  ==========================================================

    ``reward_weights`` defaults to ``{"position": 1.0, "velocity": 0.01, "torque": 0.001}``.

    Every value is checked here, before an env exists (:mod:`sarf_gym._utils.validation`), and so are the
    combinations that would break the env's contract: a horizon of more than 2**53 steps, a reference
    or limits past float32, weights and limits whose largest cost could overflow the reward, and masses
    that make the mass matrix numerically singular.

    Options of the tracking formulation for learning agents (all off by default; the evaluation envs
    keep the defaults, and a trained agent computes its own features, see :mod:`sarf_gym.tasks.features`):

    ============================  ============  ======================================================
    option                        default       meaning
    ============================  ============  ======================================================
    reference                     (see above)   also a family of random references, drawn per episode:
                                                "random-sines", "random-sines-wide"
                                                (offsets over -1 to 2) or a SineFamily (and "chirp")
    start                         (see above)   also "mixed": on the reference (+-0.05 rad, +-0.5
                                                rad/s) with probability reference_start_share, else
                                                "random"
    reference_start_share         0.5           share of "mixed" starts on the reference
    mass_randomisation            (0, 0)        half-widths (kg) of uniform draws added to m2 and m3 of
                                                the true plant at every reset
    reward                        "quadratic"   "quadratic": ``w_position |e|^2``; "log":
                                                ``w_position sum_i log(1 + |e_i| / reward_sigma)``
    reward_sigma                  0.01          the log reward's error scale (rad, rad, m)
    reward_tolerance              0.0           either position term prices ``max(|e_i| - tolerance, 0)``:
                                                precision within it earns nothing more (rad, rad, m)
    reward_scale                  1.0           the reward is multiplied by it (about 1 per step)
    tracking_features             False         append e, e', tanh(e / s_e), tanh(e' / s_v) to the
                                                observation (27 entries)
    feature_scales                (0.02, 0.2)   (s_e, s_v) of the features
    observe_previous_action       False         append the previous (clipped) action (3 more entries)
    observe_error_integral        False         append a leaky integral of tanh(e / s_e), in [-1, 1]
                                                (3 more entries, after the previous action; needs
                                                tracking_features): a memory of the errors
    error_integral_time           1.0           the integral's time constant tau (s)
    invariant_positions           False         replace q and q_d in the features by cos q2, sin q2
                                                (23 entries; the dynamics depend on nothing else of
                                                them; needs tracking_features)
    scheduled_errors              False         append tanh(e / s_e), tanh(e' / s_v) times cos q2 (6
                                                more entries, after the zoomed errors; needs
                                                tracking_features): the inertia is affine in cos q2
    observe_velocity_change       False         append q' minus the q' observed at the previous step (3
                                                more entries; needs tracking_features): one frame
                                                of memory, the acceleration over a step
    observe_disturbance_estimate  False         append the disturbance over the last step read with the
                                                nominal model from the held action and the velocity
                                                change (3 more entries, last; needs
                                                observe_previous_action and observe_velocity_change)
    ============================  ============  ======================================================

    ``reward_weights`` may also carry ``"increment"`` (default 0): a cost ``w |u_k - u_{k-1}|^2`` on the
    change of the clipped action from the previous step (0 before the first step), and ``"variation"``
    (default 0): a cost ``w sum_i |u_k,i - u_{k-1},i|``, the change's total variation, and
    ``"acceleration_variation"`` (default 0): a cost ``w sum_i |x_i|`` on the acceleration the change gives the
    nominal arm, ``x = M̂(q)^-1 diag(torque_limit) (u_k - u_{k-1}) / 400`` (rad/s² over 400), which prices a
    torque step of joint 1 or 2 about 5x higher where the arm is stretched (q2 = 0: 1.5 and 4.2 per unit of
    change at the default limits) than at q2 = pi/2 (0.31 and 0.82) (all three in the ``increment`` reward
    term; :func:`sarf_gym.tasks.cost.tracking_cost`).
    """

    dt: float = 1e-3
    substeps: int = 1
    horizon: float = 5.0
    disturbance: bool = True
    disturbance_amplitude: float = 5.0
    disturbance_frequency: float = 2.0
    disturbance_sign: float = 1.0
    friction: bool = True
    friction_scale: float = 1.0
    mass_uncertainty: float = 0.001
    payload: float = 0.0
    torque_limit: Any = (100.0, 100.0, 100.0)
    position_noise: float = 0.0
    velocity_noise: float = 0.0
    actuator_delay: float = 0.0
    sensor_delay: float = 0.0
    reward_weights: Mapping[str, float] = field(default_factory=lambda: {"position": 1.0, "velocity": 0.01, "torque": 0.001})
    reference: Any = "paper"
    start: str = "rest"
    start_noise: float = 0.0
    position_limit: float = 100.0
    velocity_limit: float = 1000.0
    plant: ScaraPlant = PAPER_PLANT
    # --- the tracking formulation for learning agents ---
    reference_start_share: float = 0.5
    mass_randomisation: Any = (0.0, 0.0)
    reward: str = "quadratic"
    reward_sigma: float = 0.01
    reward_tolerance: float = 0.0
    reward_scale: float = 1.0
    tracking_features: bool = False
    feature_scales: Any = (0.02, 0.2)
    observe_previous_action: bool = False
    observe_error_integral: bool = False
    error_integral_time: float = 1.0
    invariant_positions: bool = False
    scheduled_errors: bool = False
    observe_velocity_change: bool = False
    observe_disturbance_estimate: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.plant, ScaraPlant):
            raise ValueError(f"plant must be a sarf_gym.physics.plant.ScaraPlant, got {type(self.plant).__name__}")
        for name in ("dt", "horizon"):
            positive(name, getattr(self, name))
        for name in ("position_limit", "velocity_limit"):  # so that every observation fits the float32 space
            real(name, getattr(self, name), gt=0, le=FLOAT32_MAX)
        for name in ("payload", "position_noise", "velocity_noise", "start_noise"):
            non_negative(name, getattr(self, name))
        real("mass_uncertainty", self.mass_uncertainty, gt=-self.plant.m2)
        integer("substeps", self.substeps)
        if self.horizon < self.dt:
            raise ValueError(f"horizon ({self.horizon!r} s) must be at least one control period dt ({self.dt!r} s)")
        if not self.horizon / self.dt <= MAX_EPISODE_STEPS:
            raise ValueError(f"horizon / dt ({self.horizon!r} s / {self.dt!r} s) must be at most {MAX_EPISODE_STEPS} steps")
        for name in ("actuator_delay", "sensor_delay"):
            object.__setattr__(self, name, _delay(name, getattr(self, name), self.dt))
        for name in ("disturbance", "friction"):
            flag(name, getattr(self, name))
        object.__setattr__(self, "friction_scale", non_negative("friction_scale", self.friction_scale))
        for name in ("disturbance_amplitude", "disturbance_frequency"):
            object.__setattr__(self, name, _disturbance_wave(name, getattr(self, name), self.plant))
        if not is_real(self.disturbance_sign) or self.disturbance_sign not in (1, -1):
            raise ValueError(f"disturbance_sign must be +1 or -1, got {self.disturbance_sign!r}")
        object.__setattr__(self, "torque_limit", three_positive("torque_limit", self.torque_limit))
        object.__setattr__(self, "reward_weights", _reward_weights(self.reward_weights))
        if not (
            isinstance(self.reference, (SineReference, ChirpReference, MinimumJerkReference, SineFamily))
            or (isinstance(self.reference, str) and (self.reference in REFERENCES or self.reference in REFERENCE_FAMILIES))
        ):
            raise ValueError(
                f"reference must be one of {sorted(REFERENCES) + sorted(REFERENCE_FAMILIES)}, a SineReference, "
                f"a ChirpReference, a MinimumJerkReference or a SineFamily, got {self.reference!r}"
            )
        if self.start not in START_MODES:
            raise ValueError(f"start must be one of {list(START_MODES)}, got {self.start!r}")
        self._check_formulation()
        _check_worst_cost(self)
        _check_family_torque(self)
        _check_inertia(self)

    def _check_formulation(self) -> None:
        object.__setattr__(
            self,
            "reference_start_share",
            real("reference_start_share", self.reference_start_share, ge=0, le=1, what="a number in [0, 1]"),
        )
        spread = reals("mass_randomisation", self.mass_randomisation, 2, ge=0, what="two finite numbers >= 0 (kg on m2, m3)")
        if self.plant.m2 + self.mass_uncertainty - spread[0] <= 0 or self.plant.m3 + self.payload - spread[1] <= 0:
            raise ValueError(
                f"mass_randomisation {spread} could make m2 or m3 <= 0 "
                f"(m2 = {self.plant.m2 + self.mass_uncertainty}, m3 = {self.plant.m3 + self.payload})"
            )
        object.__setattr__(self, "mass_randomisation", spread)
        if not isinstance(self.reward, str) or self.reward not in REWARD_MODES:
            raise ValueError(f"reward must be one of {list(REWARD_MODES)}, got {self.reward!r}")
        for name in ("reward_sigma", "reward_scale"):
            object.__setattr__(self, name, positive(name, getattr(self, name)))
        object.__setattr__(self, "reward_tolerance", non_negative("reward_tolerance", self.reward_tolerance))
        for name in (
            "tracking_features",
            "observe_previous_action",
            "observe_error_integral",
            "invariant_positions",
            "scheduled_errors",
            "observe_velocity_change",
            "observe_disturbance_estimate",
        ):
            object.__setattr__(self, name, flag(name, getattr(self, name)))
        object.__setattr__(self, "error_integral_time", positive("error_integral_time", self.error_integral_time))
        for name in FEATURE_ONLY_OPTIONS:
            if getattr(self, name) and not self.tracking_features:
                raise ValueError(
                    f"{name}=True needs tracking_features=True (it changes the featured "
                    "observation; the standard one stays as it is for every agent)"
                )
        if self.observe_disturbance_estimate and not (self.observe_previous_action and self.observe_velocity_change):
            raise ValueError(
                "observe_disturbance_estimate=True needs observe_previous_action=True and "
                "observe_velocity_change=True (it is read from the action held and the velocity change), got "
                f"observe_previous_action={self.observe_previous_action!r}, "
                f"observe_velocity_change={self.observe_velocity_change!r}"
            )
        scales = reals("feature_scales", self.feature_scales, 2, gt=0, what="two finite numbers > 0 (error, velocity error)")
        object.__setattr__(self, "feature_scales", scales)

    @property
    def max_episode_steps(self) -> int:
        return int(round(self.horizon / self.dt))

    @property
    def actuator_delay_steps(self) -> int:
        """``actuator_delay`` in control periods."""
        return int(round(self.actuator_delay / self.dt))

    @property
    def sensor_delay_steps(self) -> int:
        """``sensor_delay`` in control periods."""
        return int(round(self.sensor_delay / self.dt))

    def nominal_plant(self) -> ScaraPlant:
        """The model a controller may know: nominal masses, the known friction coefficients, and neither
        Gamma_d nor the 3 sin(3t) wobble (disturbances are unknown by definition)."""
        plant = self.plant.replace(friction_disturbance=0.0, disturbance_amplitude=0.0)
        return plant if self.friction else plant.without_friction()

    def true_plant(self) -> ScaraPlant:
        """The simulated arm: nominal masses plus Delta m2 and the payload, its friction times friction_scale,
        with the chosen disturbances."""
        p, scale = self.plant, self.friction_scale
        # x * 1.0 is x in IEEE arithmetic: the default scale leaves every coefficient's bits as they were
        plant = p.replace(
            m2=p.m2 + self.mass_uncertainty,
            m3=p.m3 + self.payload,
            viscous=scale * p.viscous,
            coulomb=scale * p.coulomb,
            friction_disturbance=scale * p.friction_disturbance,
            disturbance_amplitude=self.disturbance_amplitude,
            disturbance_frequency=self.disturbance_frequency,
            disturbance_sign=float(self.disturbance_sign),
        )
        if not self.friction:
            plant = plant.without_friction()
        if not self.disturbance:
            plant = plant.without_disturbance()
        return plant


def _delay(name: str, value, dt: float) -> float:
    """A delay as a float: a whole number of control periods ``dt`` (within 1e-9 of the value), from 0 to
    :data:`MAX_DELAY` s and :data:`MAX_DELAY_PERIODS` periods, else a ValueError naming the value and what is
    allowed."""
    allowed = (
        f"a whole number of control periods dt = {dt!r} s (0, {dt!r}, {2 * dt!r}, ...), "
        f"at most {MAX_DELAY} s and {MAX_DELAY_PERIODS} periods"
    )
    delay = real(name, value, ge=0, le=MAX_DELAY, what=allowed)
    periods = delay / dt
    if abs(delay - round(periods) * dt) > 1e-9 * delay or round(periods) > MAX_DELAY_PERIODS:
        raise ValueError(f"{name} must be {allowed}, got {value!r} ({periods:.6g} periods)")
    return delay


def _disturbance_wave(name: str, value, plant: ScaraPlant) -> float:
    """``disturbance_amplitude`` or ``disturbance_frequency`` as a float (a finite number >= 0). A ``plant``
    whose own Gamma_d differs from the paper's keeps it while the option keeps its default (the paper's);
    an option that differs from both is refused: Gamma_d would have two values."""
    value = non_negative(name, value)
    own, paper = getattr(plant, name), getattr(PAPER_PLANT, name)
    if own == paper or value == own:
        return value
    if value == paper:
        return float(own)
    raise ValueError(
        f"{name}={value!r} contradicts the plant's own {name}={own!r}: give Gamma_d through the options "
        f"(a plant with the paper's {paper!r}) or through the plant (leave {name} at {paper!r})"
    )


def _reward_weights(weights) -> dict[str, float]:
    if not isinstance(weights, Mapping):
        raise ValueError(f"reward_weights must be a mapping with keys among {list(REWARD_WEIGHT_KEYS)}, got {weights!r}")
    unknown = sorted(set(weights) - set(REWARD_WEIGHT_KEYS))
    if unknown:
        raise ValueError(f"unknown reward_weights key(s) {unknown}; allowed: {list(REWARD_WEIGHT_KEYS)}")
    merged = {
        "position": 1.0,
        "velocity": 0.01,
        "torque": 0.001,
        "increment": 0.0,
        "variation": 0.0,
        "acceleration_variation": 0.0,
    }
    for key, value in weights.items():
        merged[key] = non_negative(f"reward_weights[{key!r}]", value)
    return merged


def _check_inertia(cfg: ScaraRRPConfig) -> None:
    """The true arm's mass matrix stays invertible in float64: at q2 = 0, where det(M) is smallest, the
    determinant the integrator computes (M11 M22 - M12^2) must keep 1e-8 of M11 M22. A payload or mass error
    a hundred million times the links' masses would cancel it to 0 (a division by zero in the dynamics)."""
    plant = cfg.true_plant()
    m11, m12, m22 = plant.a + 2.0 * plant.b, -(plant.c + plant.b), plant.c
    ratio = (m11 * m22 - m12 * m12) / (m11 * m22)
    if not ratio >= 1e-8:
        raise ValueError(
            f"payload={cfg.payload!r} and mass_uncertainty={cfg.mass_uncertainty!r} make the arm's mass "
            f"matrix numerically singular (det(M) at q2 = 0 is {ratio:.1e} of M11 M22, at least 1e-8 is "
            "needed): keep payload and mass_uncertainty below about 1e7 kg"
        )


def _largest_acceleration_variation(cfg: ScaraRRPConfig) -> float:
    """A bound on the ``acceleration_variation`` cost of one step (action changes of at most 2 per joint): the
    nominal mass matrix's 2x2 block has its smallest determinant at cos q2 = +-1 and its entries are at most
    a + 2b, c + b and c in size."""
    a, b, c, m3, s1, s2, s3 = inertia_constants(cfg.nominal_plant(), cfg.torque_limit)
    det = a * c - c**2 - b**2
    entries = (c * s1 + (c + b) * (s1 + s2) + (a + 2.0 * b) * s2) / det
    return 2.0 * (entries + s3 / m3)


def _check_worst_cost(cfg: ScaraRRPConfig) -> None:
    """Every observation and reward stays finite: the reference's peaks fit float32 (they bound the
    observation space), and the largest cost the bounds allow (the state on the edge of its box, the
    reference at its peak, the action at its limit), times the steps a divergence penalty counts, fits
    float64."""
    reference = make_reference(cfg.reference)
    if isinstance(reference, SineFamily):  # every drawn reference lies within the family's range
        low, high, vel_amp, acc_amp = (np.asarray(v, dtype=float) for v in reference.range())
        peak_q = np.maximum(np.abs(low), np.abs(high))
    else:
        pos_amp, vel_amp, acc_amp = (np.asarray(v, dtype=float) for v in reference.bounds())
        peak_q = np.abs(np.asarray(reference.offsets, dtype=float)) + pos_amp
    with np.errstate(over="ignore"):
        if not np.all(np.concatenate([peak_q, vel_amp, acc_amp]) <= FLOAT32_MAX):
            raise ValueError(
                f"reference {cfg.reference!r} peaks above the float32 range of the observation "
                f"(position {peak_q.tolist()}, velocity {vel_amp.tolist()}, acceleration {acc_amp.tolist()})"
            )
        weights = _reward_weights(cfg.reward_weights)
        e = cfg.position_limit + peak_q
        f = cfg.velocity_limit + vel_amp
        # the log reward's position term grows as log(e / sigma): a tiny sigma can overflow it
        tracking = float(np.sum(np.log1p(e / cfg.reward_sigma))) if cfg.reward == "log" else float(np.sum(e * e))
        cost = (
            weights["position"] * tracking
            + weights["velocity"] * float(np.sum(f * f))
            + 3.0 * weights["torque"]
            + 12.0 * weights["increment"]
            + 6.0 * weights["variation"]
            + weights["acceleration_variation"] * _largest_acceleration_variation(cfg)
        )
        # in the envs' order: the penalty's steps first, then the scale (a scale < 1 cannot undo an overflow)
        penalised = cost * (1.0 + cfg.max_episode_steps)
        cost = penalised * cfg.reward_scale if math.isfinite(penalised) else math.inf
        # tanh(e / s) of a feature would still be right (+-1), but its division would overflow, with a warning
        scaled = np.concatenate([2.0 * e / cfg.feature_scales[0], 2.0 * f / cfg.feature_scales[1]])
    if cfg.tracking_features and not np.all(np.isfinite(scaled)):
        raise ValueError(
            f"feature_scales={cfg.feature_scales!r} are too small for position_limit={cfg.position_limit!r} "
            f"and velocity_limit={cfg.velocity_limit!r}: the largest error over a scale must stay below "
            "9e307"
        )
    if not math.isfinite(cost):
        sigma = f", reward_sigma={cfg.reward_sigma!r}" if cfg.reward == "log" else ""
        raise ValueError(
            f"reward_weights {weights} with reward={cfg.reward!r}{sigma}, reward_scale={cfg.reward_scale!r}, "
            f"position_limit={cfg.position_limit!r}, velocity_limit={cfg.velocity_limit!r} and {cfg.max_episode_steps} "
            "steps can make the reward overflow (the largest cost times the steps left must stay below 1.8e308): "
            "lower the weights, the scale or the limits" + (", or raise reward_sigma" if sigma else "")
        )


def _check_family_torque(cfg: ScaraRRPConfig) -> None:
    """A family's draws are scaled down (by 0.85, at most 39 times) until they need at most 80 % of the torque
    limits less the disturbances' bound (:func:`sarf_gym.tasks.references.fit_to_torque_limit`, at every reset).
    Limits that even the most scaled-down draw could exceed would make resets fail: they are refused here,
    from a bound of ``|M q'' + C q' + G + F|`` of the nominal arm at the family's scaled speed and acceleration."""
    family = make_reference(cfg.reference)
    if not isinstance(family, SineFamily):
        return
    true, p = cfg.true_plant(), cfg.nominal_plant()
    margin = true.disturbance_amplitude + true.friction_disturbance
    _, _, speed, acceleration = family.range()
    v, a = 0.85**39 * np.asarray(speed, float), 0.85**39 * np.asarray(acceleration, float)
    b = abs(p.b)
    need = (
        np.array(
            [
                (p.a + 2 * b) * a[0] + (p.c + b) * a[1] + b * (v[0] * v[1] + (v[0] + v[1]) * v[1]),
                (p.c + b) * a[0] + p.c * a[1] + b * v[0] * v[0],
                p.m3 * a[2] + p.m3 * p.g,
            ]
        )
        + p.viscous * v
        + p.coulomb
    )
    available = 0.8 * np.asarray(cfg.torque_limit) - margin
    if not np.all(need < available):
        raise ValueError(
            f"torque_limit={cfg.torque_limit!r} is too small for reference={cfg.reference!r}: every drawn reference "
            f"must fit 80 % of the limits less the disturbances' bound ({margin:g}), and even scaled down one needs "
            f"{np.round(need, 4).tolist()}; the limits must exceed {np.round((need + margin) / 0.8, 4).tolist()}"
        )


@dataclass(frozen=True)
class Scenario:
    """A named set of option values and what it tests."""

    description: str
    options: Mapping[str, Any]


_DISTURBED = {"disturbance": True, "friction": True, "mass_uncertainty": 0.001}

SCENARIOS: dict[str, Scenario] = {
    "paper-nominal": Scenario(
        "The paper's arm with its friction (incl. 3 sin 3t); no Gamma_d, no mass error.",
        {"disturbance": False, "friction": True, "mass_uncertainty": 0.0},
    ),
    "paper-disturbed": Scenario("The paper's robustness case: Gamma_d = 5 sin 2t and Delta m2 = 0.001 kg.", dict(_DISTURBED)),
    "payload": Scenario(
        "paper-disturbed plus a 0.5 kg payload on joint 3 (m3 doubles; the nominal model does not know).",
        {**_DISTURBED, "payload": 0.5},
    ),
    "noisy": Scenario(
        "paper-disturbed with Gaussian measurement noise: 1e-3 on q, 1e-2 on q'.",
        {**_DISTURBED, "position_noise": 1e-3, "velocity_noise": 1e-2},
    ),
    "multi-sine": Scenario(
        "paper-disturbed tracking a multi-sine reference instead of 1 + sin(pi t).",
        {**_DISTURBED, "reference": "multi-sine"},
    ),
    "heavy-link": Scenario(
        "paper-disturbed with Delta m2 = 0.2 kg (25 % of m2) instead of 0.001 kg.",
        {**_DISTURBED, "mass_uncertainty": 0.2},
    ),
    "heavy-payload": Scenario(
        "paper-disturbed plus a 2 kg payload on joint 3 (m3 = 2.5 kg): the nominal G3 is 19.6 N short, which "
        "with the inertia error (2 kg x pi^2 = 19.7 N at the reference's peak) and Gamma_d is more than k_max = 20 "
        "can hold, so a controller must learn gravity (the paper's 'G is constant' holds for its masses only).",
        {**_DISTURBED, "payload": 2.0},
    ),
}

# --- the learning formulation's scenarios: a held-out reference kind for the evaluation, and the training
# scenario (randomised references and masses) ---
SCENARIOS["chirp"] = Scenario(
    "paper-disturbed tracking a held-out kind of reference: a frequency sweep per joint (0.3-0.5 to 6-6.5 "
    "rad/s) about offsets outside the random-sines family's.",
    {**_DISTURBED, "reference": "chirp"},
)
SCENARIOS["randomised"] = Scenario(
    "Training: paper-disturbed with a random reference per episode (random-sines: 25 % the paper's), "
    "m2 and m3 drawn within +-0.1 kg per episode, and mixed starts.",
    {**_DISTURBED, "reference": "random-sines", "mass_randomisation": (0.1, 0.1), "start": "mixed"},
)


def scenario_names() -> list[str]:
    return list(SCENARIOS)


OPTION_NAMES = tuple(f.name for f in dataclasses.fields(ScaraRRPConfig))


def make_config(scenario: str | None = None, **options) -> ScaraRRPConfig:
    """Options of a scenario (or the defaults), overridden by ``options``; every name is checked."""
    unknown = sorted(set(options) - set(OPTION_NAMES))
    if unknown:
        # Python's own wording first: clients such as torchrl's GymEnv recognise "got an unexpected keyword
        # argument 'frameskip'" and retry without it; then every unknown name and the allowed ones
        more = f" (unknown options: {unknown})" if len(unknown) > 1 else ""
        raise TypeError(
            f"ScaraRRP-v0 got an unexpected keyword argument {unknown[0]!r}{more}; "
            f"allowed: {['scenario', 'render_mode', *OPTION_NAMES]}"
        )
    values: dict[str, Any] = {}
    if scenario is not None:
        if scenario not in SCENARIOS:
            raise ValueError(f"unknown scenario {scenario!r}; known scenarios: {scenario_names()}")
        values.update(SCENARIOS[scenario].options)
    values.update(options)
    return ScaraRRPConfig(**values)
