"""``rbf-fuzzy-vsc``: the paper's controller (Section IV), packaged as a deterministic agent.

Sliding-mode control (:mod:`sarf_gym.agents.sliding`) whose model terms come from four RBF networks
trained online (eqs. 28-32) and whose switching gain K comes from the fuzzy table (eq. 33)::

    Gamma = f_M(q) q''_r + f_C(q, q') q'_r + G^ + f_F(q') - K(s, s') sw(s) - k_d s

============  ==============================  ==============================================  ========
network       input (normalised to ~[0, 1])   outputs learned (the entries that can be         scale
                                              non-zero)
============  ==============================  ==============================================  ========
f_M           q                               M11, M12 (= M21), M22, M33                      4 kg m^2
f_C           q, q'                           C11, C12, C21 (C22 = 0, row/column 3 = 0)        4
f_F           q'                              F1, F2, F3                                      50 N m
f_G           q  (if learn_gravity)           G3 (G1 = G2 = 0)                                10 N
============  ==============================  ==============================================  ========

Inputs are normalised as ``(q + 0.5) / 3`` and ``(q' + 6) / 12`` (the reference spans q in [0, 2],
q' in [-pi, pi]); outputs are divided by the scale so that the learner's defaults apply.

**Gravity is learned by default** (``learn_gravity=True``). The paper says "G remains constant and does
not need to be estimated", which holds only when the true masses are the nominal ones: with a payload
on joint 3 the nominal G3 is wrong by ``payload * g`` (4.9 N per 0.5 kg), no other network can absorb
it, and the nominal law fails under a 2 kg payload. ``learn_gravity=False`` uses the nominal G, as the
paper does.

**The learner** (``learner=``):

- ``"paper"``: :class:`~sarf_gym.agents.rbf_fuzzy_vsc.GapEkfRBF`, the paper's GAP-EKF (typos corrected), with the
  settings :data:`NETWORK_DEFAULTS`. Three departures from the paper feed its growth, each measured on
  paper-disturbed (the README, "What the networks learn, and where the floor is"): growth is not gated
  for the first second (``eps_max`` 0.3 and ``gamma`` 0.995 instead of 1.0 and 0.999: with 1.0 against a
  data extent of about 1.15, the threshold was still 0.51 at 0.67 s), a bias unit per network (``bias=True``: the
  constant entries M22 = c and M33 = m3 no longer ride on the same bumps as M11), and the influence
  exponent 1 instead of the input dimension (``(1.8 sigma)^3`` on a 3-D input whose samples lie on a
  curve made new neurons look a hundred times less influential than they are). With them, ``eps_min``
  0.2 and ``kappa`` 2.5 (settings the paper leaves free) were chosen by a small search on paper-disturbed
  and heavy-payload, for smooth torques on both. The learner still tracks more than it learns (frozen M
  about 3e-4 against 3e-2 without the departures, C about 1e-2).
  :data:`PAPER_NETWORK` holds the settings without these departures (``network=PAPER_NETWORK``).

  With ``training="measured"`` the defaults are the paper's, :data:`PAPER_NETWORK`, with one departure
  (:data:`MEASURED_NETWORK`: the EKF adjusts amplitudes only, below), the nominal G and no blend. The
  measured loop is marginal under measurement noise (about 700 torque reversals a second, F grows 70-80
  neurons in 1.5 s); on ``noisy`` from the reference start each of the three changes tipped it
  into divergence on some seed (RMS 3.9 with the departures; 0.83 on one of three seeds with the blend
  alone, 0.55 with the learned G alone), while without them all three seeds track within 7e-4 (these
  figures with the neurons' shape adjusted, before :data:`MEASURED_NETWORK`). Its torque
  steps by 0.2 N m at most on paper-disturbed without the blend. A constant gravity error can still be
  absorbed by its f_F (joint 3's entry is a function of q' that may hold an offset).

- ``"joint-ls"``: :class:`~sarf_gym.agents.rbf_fuzzy_vsc.GapLsRBF`, GAP growth with fixed units, a bias unit and all
  amplitudes fitted jointly by recursive least squares, refitted exactly at each growth
  (:data:`LS_NETWORK_DEFAULTS`). It learns the map rather than following its target.

Training signals (``training=``):

- ``"privileged"`` (the paper's): each step, each network is updated with the true M, C, F (and G) of the
  current state read from ``info["privileged"]``: a supervised signal that only a simulation has. (When
  that is the env's own lazily computed mapping, the agent evaluates the same terms of the same arm at
  the same state in floats, :class:`~sarf_gym.agents.model_terms.ModelTerms`: 14 us a step less.)
- ``"measured"`` (``learner="paper"`` only): only what a real robot has. The networks learn
  *corrections* to the nominal model (``M^ = M_nom + f_M``, likewise C, F, G), so that the controller
  starts as the nominal one: with empty networks learning the whole M from a torque residual, ``M^ = 0``
  at the start and the loop diverged within 10 steps. Each step, q' and the torque applied over the last
  period pass the same first-order filter (``filter_time``, 50 ms: with 10 ms the noisy scenario's q'
  noise, differenced, diverged the networks, while the noise-free scenarios tracked 4x better); the
  filtered q' is differenced into q''; the torque residual
  ``rho = Gamma_f - (M^ q''_f + C^ q'_f + G^ + F^)`` is shared by the networks in turn (F, C, M, then G),
  each taking one EKF step *through its output map* (q''_f for M, q'_f for C, the identity for F;
  :meth:`GapEkfRBF.update` with ``output_map``), and the next network sees what is left. Gamma_d and the
  3 sin 3t wobble end up in f_F, which can follow them only as functions of q'. This is a departure
  from the paper, which trains on the true terms. (The arithmetic of each step, compiled and as its numpy
  reference: :mod:`sarf_gym.agents.rbf_fuzzy_vsc.measured_signal`; on the numba backend the whole step, the networks'
  steps included, runs as one compiled call with the same bits: :mod:`sarf_gym.agents.rbf_fuzzy_vsc.measured_step`.)

  **Amplitudes only** (``adapt_shape=False`` in :data:`MEASURED_NETWORK`). With privileged training the
  EKF adjusts the nearest neuron's amplitude, centre and width, as the paper does. Done through the
  torque residual, that diverged the loop on smooth references the arm can follow: the residual holds Gamma_d =
  5 sin 2t and the filters' mismatch, which are functions of time and not of the networks' inputs, so
  where q' hardly moves (the reference's acceleration near 0) the EKF followed them by moving the one
  neuron's centre and shrinking its width (F's width 0.87 -> 0.003 between 0.9 and 1.4 s on the two-sine
  reference), until the neuron no longer covered the input (phi = 1e-23): its 5 N m output and its
  gradient were gone, and what it had carried fell on M through an acceleration near 0, where M's
  amplitudes ran from 0.008 to 12 in 150 ms. Neurons of M drifted off the input alike, each growth that
  followed taking the whole residual through the weak map (M33 flipping between -2.9 and 10.3 kg m^2 from
  one step to the next on held-out reference 16). With centres and widths fixed where growth put them
  the network is linear in what the EKF adjusts, the regressor ``H phi(x)`` is known, and the step is
  the Kalman filter of a linear model (the linearly parameterised RBF law of adaptive control, Sanner &
  Slotine 1992), which cannot hide an error by moving its basis. A floor on the widths (``sigma_min``
  = ``kappa eps_min``) held the reference start but not the centres' drift from rest. With the widths
  fixed, the overlap ``kappa`` is the controller's 2.5 (:data:`NETWORK_DEFAULTS`): with the paper's 0.87
  the fixed basis left paper-disturbed at twice its error from the reference start, and 0.5 diverged.

  **Learning near the surface** (``learn_band``, by default ``s_scale``: the edge of the fuzzy gain's
  universe, where K reaches k_max). The networks learn only while every ``|s_i|`` is within it; further
  out, in the reaching phase from rest, only the filters run and the control uses the networks as they
  are. The networks learn along the arm's own motion, q' and q''_f, but act through q'_r = q'_d - lam e
  and q''_r: far from the surface these differ from q' by ``|s|``, up to 60 rad/s where the arm moves at
  1, so an error of C learned along q' acts many times over through q'_r; on held-out references the
  paper's law does not reach from rest (12 and 15: 1.4-2.5 rad of error throughout with the nominal
  model), what the networks learned in that phase made it worse (RMS after 1 s 1.95 and 2.80 against
  the nominal model's 1.42 and 2.26; ``docs/controller.md`` has the figures and their command).

Each step the networks learn first and the control uses their a-posteriori outputs. **Bumpless
structural changes** (``bumpless=True``, the default with privileged training; not in the paper): when a
network grows, prunes or hands the update over to another nearest neuron, its output at the current
state jumps (a new neuron carries the whole a-priori error as its amplitude: a 15.9 N m torque step at
0.668 s with the paper's settings). The jump "model torque before minus after" enters a
:class:`~sarf_gym.agents.rbf_fuzzy_vsc.bumpless.BumplessBlend` offset that decays by ``exp(-1 / blend_steps)`` per
step, so the torque stays continuous.

The a-priori and a-posteriori errors on each new sample are in ``telemetry`` (``prior_mse``,
``posterior_mse``); the last ``sample_memory`` training samples are kept so that
:meth:`RbfFuzzyVscAgent.frozen_errors` can score the networks as they are at the end.
"""

from __future__ import annotations

import inspect

import numpy as np

from sarf_gym._utils.validation import three_positive
from sarf_gym.agents.classical import DEFAULT_DS_SCALE, DEFAULT_K_MAX, DEFAULT_LAMBDA, DEFAULT_S_SCALE
from sarf_gym.agents.fuzzy import FuzzyGain
from sarf_gym.agents.model_terms import ModelTerms
from sarf_gym.agents.rbf_fuzzy_vsc import measured_signal
from sarf_gym.agents.rbf_fuzzy_vsc.bumpless import BumplessBlend
from sarf_gym.agents.rbf_fuzzy_vsc.gap_ekf import GapEkfRBF
from sarf_gym.agents.rbf_fuzzy_vsc.gap_ls import GapLsRBF
from sarf_gym.agents.rbf_fuzzy_vsc.window import SampleWindow
from sarf_gym.agents.sliding import SlidingModeAgent
from sarf_gym.envs.scara_rrp import PrivilegedTerms
from sarf_gym.physics.plant import ScaraPlant

__all__ = ["RbfFuzzyVscAgent", "NETWORK_DEFAULTS", "PAPER_NETWORK", "MEASURED_NETWORK", "LS_NETWORK_DEFAULTS", "LEARNERS"]

Q_OFFSET, Q_RANGE = 0.5, 3.0
QD_OFFSET, QD_RANGE = 6.0, 12.0
SCALES = {"M": 4.0, "C": 4.0, "F": 50.0, "G": 10.0}
#: flat indices of the learned entries in the true 3x3 M (M11, M12, M22, M33) and C (C11, C12, C21)
_M_ENTRIES = np.array([0, 1, 4, 8])
_C_ENTRIES = np.array([0, 1, 3])
#: 1 / scale of each entry of ModelTerms.entries (M 4, C 3, F 3, G3)
_INVERSE_SCALES = np.array([1.0 / SCALES["M"]] * 4 + [1.0 / SCALES["C"]] * 3 + [1.0 / SCALES["F"]] * 3 + [1.0 / SCALES["G"]])
_ZEROS = (0.0, 0.0, 0.0, 0.0)
#: network -> (input, number of outputs)
SHAPES = {"M": ("q", 4), "C": ("qc", 3), "F": ("qd", 3), "G": ("q", 1)}
#: squared scale over the number of outputs: a normalised squared error -> physical MSE over the entries
_MSE_FACTOR = {name: SCALES[name] ** 2 / shape[1] for name, shape in SHAPES.items()}
#: The measured loop's torque maps of F and G: constant (the learners only read the maps they are given)
_F_MAP = np.eye(3) * SCALES["F"]
_G_MAP = np.array([[0.0], [0.0], [1.0]]) * SCALES["G"]
_NO_PRIOR = np.zeros(0)  # the G network's prior when there is none
#: the input normalisation and the map scales, packed for the measured signal (measured_signal's order)
_MEASURED_CONSTANTS = np.array((Q_OFFSET, Q_RANGE, QD_OFFSET, QD_RANGE, SCALES["C"], SCALES["M"]))

#: The paper's GAP-EKF settings with its typos corrected and no departure (inputs and outputs normalised).
PAPER_NETWORK = dict(
    eps_max=1.0,
    eps_min=0.05,
    gamma=0.999,
    kappa=0.87,
    p0=1.0,
    q0=1e-4,
    r=1e-2,
    e_growth=1e-3,
    e_prune=1e-5,
    bias=False,
    influence_exponent=None,
)
#: GAP-EKF settings of the controller: PAPER_NETWORK with the three departures named in the module docs.
NETWORK_DEFAULTS = {
    **PAPER_NETWORK,
    "eps_max": 0.3,
    "gamma": 0.995,
    "bias": True,
    "influence_exponent": 1,
    "eps_min": 0.2,
    "kappa": 2.5,
}
#: GAP-EKF settings of the measured loop: PAPER_NETWORK with the amplitudes alone adjusted and the controller's overlap
#: kappa (module docs, "Amplitudes only"): adjusting centres and widths through the torque residual diverged the loop on
#: smooth references.
MEASURED_NETWORK = {**PAPER_NETWORK, "adapt_shape": False, "kappa": NETWORK_DEFAULTS["kappa"]}
#: GapLsRBF settings of the controller (inputs and outputs normalised), chosen by measurement.
LS_NETWORK_DEFAULTS = dict(
    eps_max=0.5, eps_min=0.1, gamma=0.997, kappa=4.0, p0=100.0, r=1e-4, e_growth=1e-5, influence_exponent=1, memory=5000
)
#: learner option -> (class, default settings)
LEARNERS = {"paper": (GapEkfRBF, NETWORK_DEFAULTS), "joint-ls": (GapLsRBF, LS_NETWORK_DEFAULTS)}


def _learner_options(cls) -> list[str]:
    return sorted(name for name in inspect.signature(cls).parameters if name not in ("n_inputs", "n_outputs", "backend"))


def model_torque(m, c, f, g3, qd_r, qdd_r) -> tuple[float, float, float]:
    """``M q''_r + C q'_r + G + F`` from the learned entries (M11, M12, M22, M33), (C11, C12, C21), F, G3.
    Linear in them, so it also turns a change of the entries into a change of torque."""
    m11, m12, m22, m33 = m
    c11, c12, c21 = c
    return (
        m11 * qdd_r[0] + m12 * qdd_r[1] + c11 * qd_r[0] + c12 * qd_r[1] + f[0],
        m12 * qdd_r[0] + m22 * qdd_r[1] + c21 * qd_r[0] + f[1],
        m33 * qdd_r[2] + g3 + f[2],
    )


class RbfFuzzyVscAgent(SlidingModeAgent):
    """The paper's RBF-fuzzy variable-structure controller.

    =============  ==============  ===============================================================
    parameter      default         meaning
    =============  ==============  ===============================================================
    lam            40              sliding-surface slope lambda, 1/s
    k_max          20              fuzzy gain of KB, N m (N)
    s_scale        0.3             ``|s|`` at the edge of the fuzzy universe, rad/s (m/s)
    ds_scale       1000            ``|s'|`` at the edge of the universe, rad/s^2
    k_d            0               linear term -k_d s (not in the paper), N m s/rad
    switching      "sign"          "sign" (the paper) or "sat" (boundary layer ``boundary``)
    boundary       0.05            width of that boundary layer, rad/s (m/s)
    training       "privileged"    "privileged" (paper: true M, C, F from info) or "measured"
    learner        "paper"         "paper" (GapEkfRBF) or "joint-ls" (GapLsRBF)
    filter_time    0.05            measured mode: time constant of the q' and torque filter, s
    learn_gravity  None            learn G with a fourth network (False: the nominal G, as the paper);
                                   None: True with privileged training, False with measured
    network        (per learner)   overrides of the learner's settings (a dict)
    bumpless       None            blend each structural change of the networks into the torque;
                                   None: True with privileged training, False with measured
    blend_steps    20              time constant of that blend, control steps
    learn_band     None            measured mode: the networks learn only while every ``|s_i|`` is within
                                   it, rad/s (m/s); None: ``s_scale`` (the fuzzy universe's edge); a
                                   large number (1e9) learns always
    sample_memory  5000            training samples kept for :meth:`frozen_errors` (the last ones)
    backend        "auto"          backend of the learner steps and the fuzzy gain: "auto", "numba" or
                                   "numpy"
    =============  ==============  ===============================================================
    """

    name = "rbf-fuzzy-vsc"

    def __init__(
        self,
        env,
        lam=DEFAULT_LAMBDA,
        k_max=DEFAULT_K_MAX,
        s_scale=DEFAULT_S_SCALE,
        ds_scale=DEFAULT_DS_SCALE,
        k_d=0.0,
        switching="sign",
        boundary=0.05,
        training: str = "privileged",
        learn_gravity: bool | None = None,
        network: dict | None = None,
        backend: str = "auto",
        filter_time: float = 0.05,
        learner: str = "paper",
        bumpless: bool | None = None,
        blend_steps: float = 20.0,
        sample_memory: int = 5000,
        learn_band=None,
    ):
        super().__init__(env, lam=lam, k_d=k_d, switching=switching, boundary=boundary)
        if training not in ("privileged", "measured"):
            raise ValueError(f"training must be 'privileged' or 'measured', got {training!r}")
        if learner not in LEARNERS:
            raise ValueError(f"learner must be one of {list(LEARNERS)}, got {learner!r}")
        if training == "measured" and learner != "paper":
            raise ValueError(
                f"training='measured' learns through output maps, which only learner='paper' "
                f"(GapEkfRBF) supports; got learner={learner!r}"
            )
        for name, value in (("learn_gravity", learn_gravity), ("bumpless", bumpless)):
            if value is not None and not isinstance(value, bool):
                raise ValueError(f"{name} must be True, False or None (the training mode's default), got {value!r}")
        if learn_gravity is None:
            learn_gravity = training == "privileged"
        if bumpless is None:
            bumpless = training == "privileged"
        if not (isinstance(filter_time, (int, float)) and np.isfinite(filter_time) and filter_time >= 0):
            raise ValueError(f"filter_time must be a finite number >= 0, got {filter_time!r}")
        if isinstance(sample_memory, bool) or not isinstance(sample_memory, int) or sample_memory < 1:
            raise ValueError(f"sample_memory must be an integer >= 1, got {sample_memory!r}")
        self.training = training
        self.learner = learner
        self.needs_info = training == "privileged"
        self.uses_privileged_info = training == "privileged"
        self.nominal = env.unwrapped.nominal_plant
        # the same formulas as the plant's numpy methods, in floats (the measured loop needs them twice a step)
        self._nominal_terms = ModelTerms(self.nominal)
        self._alpha = self.dt / (filter_time + self.dt)
        self._measured_glue = measured_signal.select(backend)
        # the measured step compiled whole on the numba backend (a flag: an agent is deep-copied per arm)
        self._whole_step = training == "measured" and self._measured_glue.backend == "numba"
        if self._whole_step:
            self._whole_step_buffers()
        self.learn_gravity = learn_gravity
        self.fuzzy = FuzzyGain(k_max, s_scale, ds_scale, backend=backend)
        self.blend = BumplessBlend(blend_steps) if bumpless else None
        self.sample_memory = sample_memory
        # measured mode: no learning far from the sliding surface (module docs, "Learning near the surface")
        self.learn_band = self.fuzzy.s_scale if learn_band is None else three_positive("learn_band", learn_band)
        cls, defaults = LEARNERS[learner]
        if training == "measured":
            # the departures diverged the measured loop under noise; adjusting the neurons' shape through the
            # torque residual diverged it on smooth references (module docs)
            defaults = MEASURED_NETWORK
        allowed = _learner_options(cls)
        unknown = sorted(set(network or {}) - set(allowed))
        if unknown:
            raise ValueError(f"unknown network hyperparameter(s) {unknown} for learner={learner!r}; allowed: {allowed}")
        self._network_class = cls
        self.network_params = {**defaults, **(network or {}), "backend": backend}
        self.nominal_gravity = tuple(float(v) for v in env.unwrapped.nominal_plant.gravity(np.zeros(3)))
        true_plant = getattr(env.unwrapped, "plant", None)
        self._true_terms = ModelTerms(true_plant) if training == "privileged" and isinstance(true_plant, ScaraPlant) else None
        self.networks: dict = {}
        self.reset()  # builds the networks: a bad setting fails here, before any step

    def _whole_step_buffers(self) -> None:
        """What ``measured_step.learn`` reads and writes besides the networks' own arrays."""
        from sarf_gym.agents.rbf_fuzzy_vsc import measured_step

        self._nominal_model = measured_step.model_array(self._nominal_terms)
        self._chain_sample = np.empty(measured_step.SAMPLE_SIZE)
        self._chain_counts = np.zeros(8, dtype=np.int64)
        self._chain_errors = [np.empty(3) for _ in measured_signal.CHAIN]  # each network's a-priori error
        self._chain_maps = {"C": np.zeros((3, 3)), "M": np.zeros((3, 4))}
        self._chain_fields = {name: slice(start, stop) for name, (start, stop) in measured_step.SAMPLE.items()}

    def reset(self, seed: int | None = None) -> None:
        """A new episode starts with empty networks, as in the paper."""
        super().reset(seed)
        names = ("M", "C", "F", "G") if self.learn_gravity else ("M", "C", "F")
        widths = {"q": 3, "qc": 6, "qd": 3}
        self.networks = {
            name: self._network_class(widths[SHAPES[name][0]], SHAPES[name][1], **self.network_params) for name in names
        }
        # one row per training sample: the normalised state (the networks' inputs) and every target
        self._target_row = np.zeros(sum(net.n_outputs for net in self.networks.values()))
        self._inverse_scales = _INVERSE_SCALES[: len(self._target_row)]
        self._network_items = [(name, net, _MSE_FACTOR[name]) for name, net in self.networks.items()]
        self._targets, start = {}, 0
        for name, net in self.networks.items():  # views into the row, in the networks' order
            self._targets[name] = self._target_row[start : start + net.n_outputs]
            start += net.n_outputs
        self.samples = SampleWindow(self.sample_memory, 6, len(self._target_row))
        if self.blend is not None:
            self.blend.reset()
        self._v_filtered = None
        self._tau_filtered = None
        self._tau_prev = None
        self._chain_arrays = None  # the networks' arrays as measured_step.learn takes them
        self._chain_names = [name for name in measured_signal.CHAIN if name in self.networks]
        self._chain_nets = [self.networks[name] for name in self._chain_names]

    # --- the model terms ---------------------------------------------------------------------------
    def equivalent_torque(self, q, qd, qd_r, qdd_r, obs, info):
        x = np.array(
            (
                (q[0] + Q_OFFSET) / Q_RANGE,
                (q[1] + Q_OFFSET) / Q_RANGE,
                (q[2] + Q_OFFSET) / Q_RANGE,
                (qd[0] + QD_OFFSET) / QD_RANGE,
                (qd[1] + QD_OFFSET) / QD_RANGE,
                (qd[2] + QD_OFFSET) / QD_RANGE,
            )
        )
        xq = x[:3]
        inputs = {"M": xq, "C": x, "F": x[3:], "G": xq}
        if self.training == "privileged":
            if info is None or "privileged" not in info:
                raise ValueError("rbf-fuzzy-vsc with training='privileged' needs info['privileged'] from ScaraRRP-v0")
            out = self._learn_privileged(inputs, info)
            before = None  # each network's output before the update is its target minus its a-priori error
            entries = self._entries(out)
            if not self.learn_gravity:
                entries = (*entries[:3], self.nominal_gravity[2])
        else:
            before = self._predict_all(inputs) if self.blend is not None else None
            band = self.learn_band
            near = abs(qd[0] - qd_r[0]) <= band[0] and abs(qd[1] - qd_r[1]) <= band[1] and abs(qd[2] - qd_r[2]) <= band[2]
            out, nominal = self._learn_measured(q, qd, x, inputs, near)
            learned = self._entries(out)
            entries = (
                [a + b for a, b in zip(learned[0], nominal[0:4])],
                [a + b for a, b in zip(learned[1], nominal[4:7])],
                [a + b for a, b in zip(learned[2], nominal[7:10])],
                learned[3] + self.nominal_gravity[2],
            )
        self._estimates = entries
        tau = model_torque(*entries, qd_r, qdd_r)
        if self.blend is None:
            return tau
        jump = None
        for name, net in self.networks.items():
            if net.last_structure_change:  # before minus after, for the networks that changed structure
                if jump is None:
                    jump = {}
                jump[name] = (before[name] if before is not None else self._targets[name] - net.last_error) - out[name]
        if jump is not None:
            jump = model_torque(*self._entries(jump), qd_r, qdd_r)
        return self.blend.step(tau, jump)

    @staticmethod
    def _entries(out):
        """Network outputs (normalised) as physical entries, lists of floats (M 4, C 3, F 3) and G3; a missing
        network gives zeros. (Unpacked and scaled one by one: this runs every control step.)"""
        m0, m1, m2, m3 = out["M"].tolist() if "M" in out else _ZEROS[:4]
        c0, c1, c2 = out["C"].tolist() if "C" in out else _ZEROS[:3]
        f0, f1, f2 = out["F"].tolist() if "F" in out else _ZEROS[:3]
        g3 = out["G"].item() * SCALES["G"] if "G" in out else 0.0
        sm, sc, sf = SCALES["M"], SCALES["C"], SCALES["F"]
        return [m0 * sm, m1 * sm, m2 * sm, m3 * sm], [c0 * sc, c1 * sc, c2 * sc], [f0 * sf, f1 * sf, f2 * sf], g3

    def _predict_all(self, inputs):
        # the inputs are built here from a checked observation (finite float64 vectors)
        return {name: net.predict_unchecked(inputs[name]) for name, net in self.networks.items()}

    def switching_gains(self, s, ds):
        return self.fuzzy.gains(s, ds)

    def act(self, obs, info) -> np.ndarray:
        action = super().act(obs, info)
        if self.training == "measured":  # the torque the env will apply (it clips to the limits)
            lim = self.torque_limit
            self._tau_prev = np.array([min(max(float(a), -1.0), 1.0) * lim[j] for j, a in enumerate(action)])
        return action

    def _nominal_entry_list(self, q, qd) -> list[float]:
        """The nominal model's 11 entries at floats q, qd
        (:meth:`~sarf_gym.agents.model_terms.ModelTerms.entries`): the model has no friction wobble, so its F
        is that of t = 0."""
        return self._nominal_terms.entries(q, qd, 0.0)

    def _nominal_entries(self, q, qd):
        """The nominal model's learned entries at floats q, qd as arrays: (M11, M12, M22, M33), (C11, C12, C21),
        F, G3."""
        e = self._nominal_entry_list(q, qd)
        return np.array(e[0:4]), np.array(e[4:7]), np.array(e[7:10]), self.nominal_gravity[2]

    def _learn_measured(self, q, qd, x, inputs, learn: bool = True):
        """One step of the measured loop (module docs); returns the networks' a-posteriori outputs at the
        control's ``inputs`` and the nominal entries at the observed (q, q'). Compiled whole
        (:mod:`~sarf_gym.agents.rbf_fuzzy_vsc.measured_step`) on the numba backend once every network has a neuron, by
        parts otherwise (and to complete a step in which a network grows or prunes): the same bits. With
        ``learn`` False (far from the sliding surface) only the filters step."""
        for net in self.networks.values():
            net.last_structure_change = False
        if self._v_filtered is None or self._tau_prev is None:
            self._v_filtered = np.array(qd, dtype=float)
        else:
            if self._tau_filtered is None:
                self._start_torque_filter(q)
            if not learn:
                self._filter_only(q, qd)
                return self._predict_all(inputs), self._nominal_entry_list(q, qd)
            if self._whole_step and all(net.n_neurons for net in self.networks.values()):
                done = self._learn_whole(q, qd, x)
                if done is not None:
                    return done
            else:
                self._learn_by_parts(q, np.asarray(qd, dtype=float))
        self._chain_arrays = None  # by parts, a network may have grown
        return self._predict_all(inputs), self._nominal_entry_list(q, qd)

    def _filter_only(self, q, qd) -> None:
        """The step of the q' and torque filters alone (the same arithmetic as in a learning step)."""
        v, tau, *_ = self._measured_glue.filtered_sample(
            np.array(q, dtype=float),
            np.asarray(qd, dtype=float),
            self._v_filtered,
            self._tau_filtered,
            self._tau_prev,
            self._alpha,
            self.dt,
            _MEASURED_CONSTANTS,
        )
        self._v_filtered, self._tau_filtered = v, tau

    def _start_torque_filter(self, q) -> None:
        """Start the torque filter where the velocity filter starts, at an unaccelerated state: the nominal
        torque that holds q'_0 (else the residual starts at the whole applied torque)."""
        v_prev = self._v_filtered
        m_nom, c_nom, f_nom, g_nom = self._nominal_entries(q, v_prev.tolist())
        self._tau_filtered = np.array(
            (c_nom[0] * v_prev[0] + c_nom[1] * v_prev[1] + f_nom[0], c_nom[2] * v_prev[0] + f_nom[1], g_nom + f_nom[2])
        )

    def _learn_by_parts(self, q, qd):
        glue = self._measured_glue
        v, tau, xq, xv, xc, map_c, map_m = glue.filtered_sample(
            np.array(q, dtype=float),
            qd,
            self._v_filtered,
            self._tau_filtered,
            self._tau_prev,
            self._alpha,
            self.dt,
            _MEASURED_CONSTANTS,
        )
        self._v_filtered, self._tau_filtered = v, tau
        inputs = {"M": xq, "C": xc, "F": xv, "G": xq}
        maps = {"F": _F_MAP, "C": map_c, "M": map_m, "G": _G_MAP}
        nominal = np.array(self._nominal_entry_list(q, v.tolist()))
        priors = self._predict_all(inputs)
        residual = glue.torque_residual(
            tau,
            nominal,
            self.nominal_gravity[2],
            map_m,
            map_c,
            _F_MAP,
            _G_MAP,
            priors["M"],
            priors["C"],
            priors["F"],
            priors.get("G", _NO_PRIOR),
            _MEASURED_CONSTANTS,
        )
        if not np.all(np.isfinite(residual)):
            raise FloatingPointError(f"rbf-fuzzy-vsc (measured): non-finite torque residual {residual}")
        self._chain_by_parts(self._chain_names, inputs, maps, priors, residual)

    def _learn_whole(self, q, qd, x):
        """:meth:`_learn_by_parts` and the control's outputs in one compiled call (``measured_step.learn``):
        ``(outputs, nominal entries)``, or None when a network grew or pruned and the step was completed by
        parts (the outputs are then to be predicted)."""
        from sarf_gym.agents.rbf_fuzzy_vsc import measured_step as step

        names, nets = self._chain_names, self._chain_nets
        counts, errors = self._chain_counts, self._chain_errors
        counts[: 2 * len(nets)] = [value for net in nets for value in (net.n_neurons, net.n_samples + 1)]
        if self._chain_arrays is None:  # the networks' arrays, until a structural change may reallocate them
            flat = []
            for net, error in zip(nets, errors):
                mu, sigma, a, p, bias, p_bias, settings, posterior, squared = net.step_arrays()
                flat += (mu, sigma, a, p, bias, p_bias, settings, posterior, error, squared)
            self._chain_arrays = flat + flat[:10] if len(nets) == 3 else flat  # G's place, not read without G
        sample, fields = self._chain_sample, self._chain_fields
        state = np.array((*q, *qd), dtype=float)  # float64 whatever the observation's type: one compiled signature
        status = step.learn(
            state,
            x,
            self._v_filtered,
            self._tau_filtered,
            self._tau_prev,
            self._alpha,
            self.dt,
            _MEASURED_CONSTANTS,
            self._nominal_model,
            self.nominal_gravity[2],
            _F_MAP,
            _G_MAP,
            counts,
            len(nets) == 4,
            *self._chain_arrays,
            self._chain_maps["C"],
            self._chain_maps["M"],
            sample,
        )
        self._v_filtered, self._tau_filtered = sample[fields["v"]].copy(), sample[fields["tau"]].copy()
        if status == step.NOT_FINITE:
            raise FloatingPointError(f"rbf-fuzzy-vsc (measured): non-finite torque residual {sample[fields['residual']]}")
        results = sample[fields["result"]].tolist()
        if status == step.DONE:  # every network adjusted its nearest neuron: the decisions recorded
            for i, net in enumerate(nets):
                net.n_samples += 1
                net.finish_step(
                    int(results[3 * i]), int(results[3 * i + 1]), results[3 * i + 2], None, None, None, False, errors[i]
                )
            out = {name: sample[fields[f"out_{name}"]] for name in self.networks}
            return out, sample[fields["nominal"]].tolist()
        self._complete_by_parts(status, names, results)
        return None

    def _complete_by_parts(self, status: int, names, results) -> None:
        """After ``measured_step.learn`` stopped at network ``names[status]``: that network grows or prunes,
        and the networks after it take their steps by parts."""
        self._chain_arrays = None
        sample = self._chain_sample
        field = {name: sample[where].copy() for name, where in self._chain_fields.items()}
        inputs = {"M": field["xq"], "C": field["xc"], "F": field["xv"], "G": field["xq"]}
        maps = {"F": _F_MAP, "C": self._chain_maps["C"].copy(), "M": self._chain_maps["M"].copy(), "G": _G_MAP}
        for i, name in enumerate(names[: status + 1]):
            net = self.networks[name]
            net.n_samples += 1
            posterior = net.finish_step(
                int(results[3 * i]),
                int(results[3 * i + 1]),
                results[3 * i + 2],
                inputs[name],
                field["target"],
                maps[name],
                False,
                self._chain_errors[i],
            )
        priors = {name: field[f"prior_{name}"] for name in names}
        h, prior = maps[names[status]], priors[names[status]]
        residual = self._measured_glue.left_after(field["residual"], h, posterior, prior)
        self._chain_by_parts(names[status + 1 :], inputs, maps, priors, residual)

    def _chain_by_parts(self, names, inputs, maps, priors, residual) -> None:
        """The networks ``names`` in turn, each stepped on what the ones before it left of ``residual``."""
        glue = self._measured_glue
        for name in names:
            h, prior = maps[name], priors[name]
            posterior = self.networks[name].update_unchecked(inputs[name], glue.seen_through(residual, h, prior), h)
            residual = glue.left_after(residual, h, posterior, prior)

    def _learn_privileged(self, inputs, info):
        """One update of each network on the true terms (into the target buffers ``self._targets``); returns
        the a-posteriori outputs (the learners' buffers, valid until the next step).

        When ``info["privileged"]`` is the env's own :class:`~sarf_gym.envs.scara_rrp.PrivilegedTerms` (the
        true arm's terms at ``info``'s true state, computed with numpy when read: about 14 us a step), the
        same terms are evaluated here in floats from the true arm (``env.unwrapped.plant``) at that state;
        any other mapping is read as it is."""
        privileged = info["privileged"]
        targets = self._targets
        if type(privileged) is PrivilegedTerms and self._true_terms is not None:
            entries = self._true_terms.entries(info["q"].tolist(), info["qd"].tolist(), info["t"])
            row = self._target_row
            np.multiply(entries[: len(row)], self._inverse_scales, out=row)  # without G3 if G is not learned
        else:
            privileged["M"].take(_M_ENTRIES, out=targets["M"])
            privileged["C"].take(_C_ENTRIES, out=targets["C"])
            np.multiply(privileged["F"], 1.0 / SCALES["F"], out=targets["F"])
            targets["M"] *= 1.0 / SCALES["M"]
            targets["C"] *= 1.0 / SCALES["C"]
            if self.learn_gravity:
                targets["G"][0] = privileged["G"][2] / SCALES["G"]
        out = {name: net.update_unchecked(inputs[name], targets[name]) for name, net in self.networks.items()}
        self.samples.append(inputs["C"], self._target_row)
        return out

    # --- telemetry and reports ---------------------------------------------------------------------
    def _extra_telemetry(self) -> None:
        m, c, f, g3 = self._estimates
        t = self.telemetry
        t["M_hat"], t["C_hat"], t["F_hat"], t["G3_hat"] = m, c, f, g3
        neurons, prior = {}, {}
        t["n_neurons"] = neurons  # filled below, in one pass over the networks with the errors
        if self.training == "privileged":
            # squared error of each network on this step's sample, physical units, mean over its outputs:
            # before the update (a priori) and after it (a posteriori)
            posterior = {}
            for name, net, k in self._network_items:
                neurons[name] = net.n_neurons
                before, after = net.last_squared_errors.tolist()
                prior[name] = before * k
                posterior[name] = after * k
            t["prior_mse"], t["posterior_mse"] = prior, posterior
        else:  # the a-priori torque residual each network saw, N^2 m^2
            for name, net, _ in self._network_items:
                neurons[name] = net.n_neurons
                prior[name] = float(net.last_error @ net.last_error) / len(net.last_error)
            t["prior_mse"] = prior
        if self.blend is not None:
            t["blend_offset"] = self.blend.offset

    def frozen_errors(self) -> dict[str, np.ndarray]:
        """Per-sample mean squared error (physical units, mean over the network's outputs) of each network as
        it is now, on the training samples kept: the last ``sample_memory`` samples of the episode (one per
        control step), oldest first. With the defaults (5000) that is every sample of a 5 s episode at 1 kHz,
        and the last 5 s of a longer one. Privileged training only: measured samples carry no target of the
        network's own."""
        if self.training != "privileged":
            return {}
        result = {}
        for name, (xs, ys) in self.kept_samples().items():
            net = self.networks[name]
            result[name] = np.mean(((net.predict_batch(xs) - ys) * SCALES[name]) ** 2, axis=1) if len(ys) else np.zeros(0)
        return result

    def kept_samples(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """The kept training samples of each network, oldest first: ``{name: (inputs, targets)}``, both
        normalised as the network sees them (privileged training)."""
        states, targets = self.samples.arrays()
        out, start = {}, 0
        for name, net in self.networks.items():
            columns = {"q": slice(0, 3), "qc": slice(0, 6), "qd": slice(3, 6)}[SHAPES[name][0]]
            out[name] = (states[:, columns], targets[:, start : start + net.n_outputs])
            start += net.n_outputs
        return out
