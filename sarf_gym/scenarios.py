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

from sarf_gym.plant import PAPER_PLANT, ScaraPlant
from sarf_gym.trajectories import REFERENCE_FAMILIES, REFERENCES, ChirpReference, SineFamily, SineReference
from sarf_gym.validation import three_positive

__all__ = ["ScaraRRPConfig", "Scenario", "SCENARIOS", "make_config", "scenario_names", "START_MODES",
           "REWARD_MODES", "REWARD_TERMS"]

START_MODES = ("rest", "reference", "random", "mixed")
REWARD_TERMS = ("position", "velocity", "torque", "increment")
REWARD_MODES = ("quadratic", "log")


@dataclass(frozen=True)
class ScaraRRPConfig:
    """Options of ``ScaraRRP-v0`` (all keyword arguments of ``gym.make``).

    ==================  ===============  ==========================================================
    option              default          meaning
    ==================  ===============  ==========================================================
    dt                  1e-3             control period, s (the torque is held over it)
    substeps            1                RK4 substeps per control period
    horizon             5.0              episode length, s (truncation after horizon/dt steps)
    disturbance         True             apply Gamma_d = 5 sin(2t) on every joint
    disturbance_sign    +1               +1: Gamma_d on the model side (M q'' + ... + Gamma_d = Gamma);
                                         -1: added to the applied torque
    friction            True             apply F = 12 q' + 0.02 sign(q') + 3 sin(3t)
    mass_uncertainty    0.001            kg added to m2 in the true plant only (the paper's Delta m2)
    payload             0.0              kg added to m3 in the true plant only
    torque_limit        (100, 100, 100)  |Gamma_i| limit, N m, N m, N; action 1.0 maps to it
    position_noise      0.0              std of Gaussian noise on observed q (rad, rad, m)
    velocity_noise      0.0              std of Gaussian noise on observed q' (rad/s, rad/s, m/s)
    reward_weights      see below        weights of the tracking cost
    reference           "paper"          "paper" (1 + sin(pi t)), "multi-sine", or a SineReference
    start               "rest"           default initial state: "rest", "reference" or "random"
    start_noise         0.0              half-width of uniform noise added to q0 and q0' at reset
    position_limit      100.0            |q_i| beyond which the run counts as diverged
    velocity_limit      1000.0           |q_i'| beyond which the run counts as diverged
    plant               PAPER_PLANT      the nominal arm (a ScaraPlant); the true one adds the mass
                                         changes above
    ==================  ===============  ==========================================================

    ``reward_weights`` defaults to ``{"position": 1.0, "velocity": 0.01, "torque": 0.001}``.

    Options of the tracking formulation for learning agents (all off by default; the evaluation envs
    keep the defaults, and a trained agent computes its own features, see :mod:`sarf_gym.features`):

    =======================  ============  ======================================================
    option                   default       meaning
    =======================  ============  ======================================================
    reference                (see above)   also a family of random references, drawn per episode:
                                           "random-sines" or a SineFamily (and "chirp")
    start                    (see above)   also "mixed": on the reference (+-0.05 rad, +-0.5
                                           rad/s) with probability reference_start_share, else
                                           "random"
    reference_start_share    0.5           share of "mixed" starts on the reference
    mass_randomisation       (0, 0)        half-widths (kg) of uniform draws added to m2 and m3 of
                                           the true plant at every reset
    reward                   "quadratic"   "quadratic": w_position |e|^2; "log": w_position
                                           sum_i log(1 + |e_i| / reward_sigma)
    reward_sigma             0.01          the log reward's error scale (rad, rad, m)
    reward_scale             1.0           the reward is multiplied by it (about 1 per step)
    tracking_features        False         append e, e', tanh(e / s_e), tanh(e' / s_v) to the
                                           observation (27 entries)
    feature_scales           (0.02, 0.2)   (s_e, s_v) of the features
    observe_previous_action  False         append the previous (clipped) action (3 more entries)
    =======================  ============  ======================================================

    ``reward_weights`` may also carry ``"increment"`` (default 0): a cost ``w |u_k - u_{k-1}|^2`` on the
    change of the clipped action from the previous step (0 before the first step).
    """

    dt: float = 1e-3
    substeps: int = 1
    horizon: float = 5.0
    disturbance: bool = True
    disturbance_sign: float = 1.0
    friction: bool = True
    mass_uncertainty: float = 0.001
    payload: float = 0.0
    torque_limit: Any = (100.0, 100.0, 100.0)
    position_noise: float = 0.0
    velocity_noise: float = 0.0
    reward_weights: Mapping[str, float] = field(
        default_factory=lambda: {"position": 1.0, "velocity": 0.01, "torque": 0.001}
    )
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
    reward_scale: float = 1.0
    tracking_features: bool = False
    feature_scales: Any = (0.02, 0.2)
    observe_previous_action: bool = False

    def __post_init__(self) -> None:
        def positive(name):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {value!r}")

        def non_negative(name):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")

        for name in ("dt", "horizon", "position_limit", "velocity_limit"):
            positive(name)
        for name in ("payload", "position_noise", "velocity_noise", "start_noise"):
            non_negative(name)
        if not isinstance(self.mass_uncertainty, (int, float)) or isinstance(self.mass_uncertainty, bool) \
                or not math.isfinite(self.mass_uncertainty) or self.plant.m2 + self.mass_uncertainty <= 0:
            raise ValueError(
                f"mass_uncertainty must be a finite number > -m2 = {-self.plant.m2}, got {self.mass_uncertainty!r}"
            )
        if isinstance(self.substeps, bool) or not isinstance(self.substeps, int) or self.substeps < 1:
            raise ValueError(f"substeps must be an integer >= 1, got {self.substeps!r}")
        if self.horizon < self.dt:
            raise ValueError(f"horizon ({self.horizon!r} s) must be at least one control period dt ({self.dt!r} s)")
        for name in ("disturbance", "friction"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name} must be True or False, got {getattr(self, name)!r}")
        if self.disturbance_sign not in (1, -1) or isinstance(self.disturbance_sign, bool):
            raise ValueError(f"disturbance_sign must be +1 or -1, got {self.disturbance_sign!r}")
        object.__setattr__(self, "torque_limit", three_positive("torque_limit", self.torque_limit))
        object.__setattr__(self, "reward_weights", _reward_weights(self.reward_weights))
        if not (isinstance(self.reference, (SineReference, ChirpReference, SineFamily))
                or (isinstance(self.reference, str) and (self.reference in REFERENCES or self.reference in REFERENCE_FAMILIES))):
            raise ValueError(
                f"reference must be one of {sorted(REFERENCES) + sorted(REFERENCE_FAMILIES)}, a SineReference, "
                f"a ChirpReference or a SineFamily, got {self.reference!r}"
            )
        if self.start not in START_MODES:
            raise ValueError(f"start must be one of {list(START_MODES)}, got {self.start!r}")
        if not isinstance(self.plant, ScaraPlant):
            raise ValueError(f"plant must be a sarf_gym.plant.ScaraPlant, got {type(self.plant).__name__}")
        self._check_formulation()

    def _check_formulation(self) -> None:
        share = self.reference_start_share
        if isinstance(share, bool) or not isinstance(share, (int, float)) or not (0.0 <= share <= 1.0):
            raise ValueError(f"reference_start_share must be a number in [0, 1], got {share!r}")
        try:
            spread = tuple(float(v) for v in self.mass_randomisation)
        except (TypeError, ValueError):
            spread = ()
        if len(spread) != 2 or not all(math.isfinite(v) and v >= 0 for v in spread):
            raise ValueError(f"mass_randomisation must be two finite numbers >= 0 (kg on m2, m3), "
                             f"got {self.mass_randomisation!r}")
        if self.plant.m2 + self.mass_uncertainty - spread[0] <= 0 or self.plant.m3 + self.payload - spread[1] <= 0:
            raise ValueError(f"mass_randomisation {spread} could make m2 or m3 <= 0 "
                             f"(m2 = {self.plant.m2 + self.mass_uncertainty}, m3 = {self.plant.m3 + self.payload})")
        object.__setattr__(self, "mass_randomisation", spread)
        if self.reward not in REWARD_MODES:
            raise ValueError(f"reward must be one of {list(REWARD_MODES)}, got {self.reward!r}")
        for name in ("reward_sigma", "reward_scale"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
        for name in ("tracking_features", "observe_previous_action"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name} must be True or False, got {getattr(self, name)!r}")
        try:
            scales = tuple(float(v) for v in self.feature_scales)
        except (TypeError, ValueError):
            scales = ()
        if len(scales) != 2 or not all(math.isfinite(v) and v > 0 for v in scales):
            raise ValueError(f"feature_scales must be two finite numbers > 0 (error, velocity error), "
                             f"got {self.feature_scales!r}")
        object.__setattr__(self, "feature_scales", scales)

    @property
    def max_episode_steps(self) -> int:
        return int(round(self.horizon / self.dt))

    def nominal_plant(self) -> ScaraPlant:
        """The model a controller may know: nominal masses, the known friction coefficients, and neither
        Gamma_d nor the 3 sin(3t) wobble (disturbances are unknown by definition)."""
        plant = self.plant.replace(friction_disturbance=0.0, disturbance_amplitude=0.0)
        return plant if self.friction else plant.without_friction()

    def true_plant(self) -> ScaraPlant:
        """The simulated arm: nominal masses plus Delta m2 and the payload, with the chosen disturbances."""
        plant = self.plant.replace(
            m2=self.plant.m2 + self.mass_uncertainty,
            m3=self.plant.m3 + self.payload,
            disturbance_sign=float(self.disturbance_sign),
        )
        if not self.friction:
            plant = plant.without_friction()
        if not self.disturbance:
            plant = plant.without_disturbance()
        return plant


def _reward_weights(weights) -> dict[str, float]:
    if not isinstance(weights, Mapping):
        raise ValueError(f"reward_weights must be a mapping with keys among {list(REWARD_TERMS)}, got {weights!r}")
    unknown = sorted(set(weights) - set(REWARD_TERMS))
    if unknown:
        raise ValueError(f"unknown reward_weights key(s) {unknown}; allowed: {list(REWARD_TERMS)}")
    merged = {"position": 1.0, "velocity": 0.01, "torque": 0.001, "increment": 0.0}
    for key, value in weights.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value >= 0):
            raise ValueError(f"reward_weights[{key!r}] must be a finite number >= 0, got {value!r}")
        merged[key] = float(value)
    return merged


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
    "paper-disturbed": Scenario(
        "The paper's robustness case: Gamma_d = 5 sin 2t and Delta m2 = 0.001 kg.", dict(_DISTURBED)
    ),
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
}

# --- the learning formulation's scenarios: a held-out reference kind for the evaluation, and the training
# scenario (randomised references and masses) ---
SCENARIOS["chirp"] = Scenario(
    "paper-disturbed tracking a held-out kind of reference: a frequency sweep per joint (0.3-0.5 to 6-6.5 "
    "rad/s) about offsets outside the training family's.",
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
        raise TypeError(
            f"ScaraRRP-v0 got unknown option(s) {unknown}; allowed: {['scenario', 'render_mode', *OPTION_NAMES]}"
        )
    values: dict[str, Any] = {}
    if scenario is not None:
        if scenario not in SCENARIOS:
            raise ValueError(f"unknown scenario {scenario!r}; known scenarios: {scenario_names()}")
        values.update(SCENARIOS[scenario].options)
    values.update(options)
    return ScaraRRPConfig(**values)
