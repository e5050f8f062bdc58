"""``rbf-fuzzy-vsc``: the paper's controller (Section IV), packaged as a deterministic agent.

Sliding-mode control (:mod:`sarf_gym.agents.sliding`) whose model terms come from four GAP-EKF RBF
networks trained online (eqs. 28-32) and whose switching gain K comes from the fuzzy table (eq. 33)::

    Gamma = f_M(q) q''_r + f_C(q, q') q'_r + G^ + f_F(q') - K(s, s') sw(s) - k_d s

============  ==============================  ============================================  ========
network       input (normalised to ~[0, 1])   outputs learned (the entries that can be       scale
                                              non-zero)
============  ==============================  ============================================  ========
f_M           q                               M11, M12 (= M21), M22, M33                    4 kg m^2
f_C           q, q'                           C11, C12, C21 (C22 = 0, row/column 3 = 0)      4
f_F           q'                              F1, F2, F3                                    50 N m
f_G           q  (only if learn_gravity)      G3 (G1 = G2 = 0)                              10 N
============  ==============================  ============================================  ========

Inputs are normalised as ``(q + 0.5) / 3`` and ``(q' + 6) / 12`` (the reference spans q in [0, 2],
q' in [-pi, pi]); outputs are divided by the scale so that the learner's defaults apply. By default
G^ is the nominal model's gravity, as in the paper ("G remains constant and does not need to be
estimated"); ``learn_gravity=True`` learns it.

Training signals (``training=``):

- ``"privileged"`` (the paper's): each step, each network is updated with the true M, C, F of the current
  state read from ``info["privileged"]``: a supervised signal that only a simulation has.
- ``"measured"``: only what a real robot has. The networks learn *corrections* to the nominal model
  (``M^ = M_nom + f_M``, likewise C, F, G), so that the controller starts as the nominal one: with empty
  networks learning the whole M from a torque residual, ``M^ = 0`` at the start and the loop diverged
  within 10 steps. Each step, q' and the torque applied over the last period pass the same first-order
  filter (``filter_time``, 50 ms: with 10 ms the noisy scenario's q' noise, differenced, diverged the
  networks, while the noise-free scenarios tracked 4x better); the filtered q' is differenced into q''; the torque residual
  ``rho = Gamma_f - (M^ q''_f + C^ q'_f + G^ + F^)`` is shared by the networks in turn (F, C, M, then G),
  each taking one EKF step *through its output map* (q''_f for M, q'_f for C, the identity for F;
  :meth:`GapEkfRBF.update` with ``output_map``), and the next network sees what is left. Gamma_d and the
  3 sin 3t wobble end up in f_F, which can follow them only as functions of q'. This is a departure
  from the paper, which trains on the true terms.

Each step the networks learn first and the control uses their a-posteriori outputs. The a-priori errors
on each new sample (what the paper's Table 2 seems to report) are in ``telemetry``; every training sample
is kept so that :meth:`RbfFuzzyVscAgent.frozen_errors` can score the networks as they are at the end.
"""

from __future__ import annotations

import numpy as np

from sarf_gym.agents.classical import DEFAULT_DS_SCALE, DEFAULT_K_MAX, DEFAULT_LAMBDA, DEFAULT_S_SCALE
from sarf_gym.agents.sliding import SlidingModeAgent
from sarf_gym.control.fuzzy import FuzzyGain
from sarf_gym.learning import GapEkfRBF

__all__ = ["RbfFuzzyVscAgent", "NETWORK_DEFAULTS"]

Q_OFFSET, Q_RANGE = 0.5, 3.0
QD_OFFSET, QD_RANGE = 6.0, 12.0
SCALES = {"M": 4.0, "C": 4.0, "F": 50.0, "G": 10.0}

#: GAP-EKF hyperparameters of the four networks (inputs and outputs normalised), chosen by measurement.
NETWORK_DEFAULTS = dict(eps_max=1.0, eps_min=0.05, gamma=0.999, kappa=0.87, p0=1.0, q0=1e-4, r=1e-2,
                        e_growth=1e-3, e_prune=1e-5)


class RbfFuzzyVscAgent(SlidingModeAgent):
    """The paper's RBF-fuzzy variable-structure controller.

    ============  ==============  ================================================================
    parameter     default         meaning
    ============  ==============  ================================================================
    lam           40              sliding-surface slope lambda, 1/s
    k_max         20              fuzzy gain of KB, N m (N)
    s_scale       0.3             |s| at the edge of the fuzzy universe, rad/s (m/s)
    ds_scale      20              |s'| at the edge of the universe, rad/s^2
    k_d           0               linear term -k_d s (not in the paper), N m s/rad
    switching     "sign"          "sign" (the paper) or "sat" (boundary layer ``boundary``)
    training      "privileged"    "privileged" (paper: true M, C, F from info) or "measured"
    filter_time   0.05            measured mode: time constant of the q' and torque filter, s
    learn_gravity False           learn G with a fourth network instead of using the nominal G
    network       NETWORK_DEFAULTS overrides of the GAP-EKF hyperparameters (a dict)
    backend       "auto"          GAP-EKF step backend: "auto", "numba" or "numpy"
    ============  ==============  ================================================================
    """

    name = "rbf-fuzzy-vsc"

    def __init__(self, env, lam=DEFAULT_LAMBDA, k_max=DEFAULT_K_MAX, s_scale=DEFAULT_S_SCALE,
                 ds_scale=DEFAULT_DS_SCALE, k_d=0.0, switching="sign", boundary=0.05,
                 training: str = "privileged", learn_gravity: bool = False, network: dict | None = None,
                 backend: str = "auto", filter_time: float = 0.05):
        super().__init__(env, lam=lam, k_d=k_d, switching=switching, boundary=boundary)
        if training not in ("privileged", "measured"):
            raise ValueError(f"training must be 'privileged' or 'measured', got {training!r}")
        if not isinstance(learn_gravity, bool):
            raise ValueError(f"learn_gravity must be True or False, got {learn_gravity!r}")
        if not (isinstance(filter_time, (int, float)) and np.isfinite(filter_time) and filter_time >= 0):
            raise ValueError(f"filter_time must be a finite number >= 0, got {filter_time!r}")
        self.training = training
        self.needs_info = training == "privileged"
        self.uses_privileged_info = training == "privileged"
        self.nominal = env.unwrapped.nominal_plant
        self._alpha = self.dt / (filter_time + self.dt)
        self.learn_gravity = learn_gravity
        self.fuzzy = FuzzyGain(k_max, s_scale, ds_scale)
        unknown = sorted(set(network or {}) - set(NETWORK_DEFAULTS) - {"sigma_min", "max_neurons", "pruning"})
        if unknown:
            raise ValueError(f"unknown network hyperparameter(s) {unknown}; allowed: "
                             f"{sorted(NETWORK_DEFAULTS) + ['max_neurons', 'pruning', 'sigma_min']}")
        self.network_params = {**NETWORK_DEFAULTS, **(network or {}), "backend": backend}
        self.nominal_gravity = tuple(float(v) for v in env.unwrapped.nominal_plant.gravity(np.zeros(3)))
        self.networks: dict[str, GapEkfRBF] = {}
        self.reset()

    def reset(self, seed: int | None = None) -> None:
        """A new episode starts with empty networks, as in the paper."""
        super().reset(seed)
        p = self.network_params
        self.networks = {"M": GapEkfRBF(3, 4, **p), "C": GapEkfRBF(6, 3, **p), "F": GapEkfRBF(3, 3, **p)}
        if self.learn_gravity:
            self.networks["G"] = GapEkfRBF(3, 1, **p)
        self.samples = {name: ([], []) for name in self.networks}
        self._v_filtered = None
        self._tau_filtered = None
        self._tau_prev = None

    # --- the model terms ---------------------------------------------------------------------------
    def equivalent_torque(self, q, qd, qd_r, qdd_r, obs, info):
        xq = np.array(((q[0] + Q_OFFSET) / Q_RANGE, (q[1] + Q_OFFSET) / Q_RANGE, (q[2] + Q_OFFSET) / Q_RANGE))
        xv = np.array(((qd[0] + QD_OFFSET) / QD_RANGE, (qd[1] + QD_OFFSET) / QD_RANGE, (qd[2] + QD_OFFSET) / QD_RANGE))
        xc = np.concatenate((xq, xv))
        inputs = {"M": xq, "C": xc, "F": xv, "G": xq}
        if self.training == "privileged":
            if info is None or "privileged" not in info:
                raise ValueError("rbf-fuzzy-vsc with training='privileged' needs info['privileged'] from ScaraRRP-v0")
            out = self._learn_privileged(inputs, info["privileged"])
            m, c, f = out["M"] * SCALES["M"], out["C"] * SCALES["C"], out["F"] * SCALES["F"]
            g3 = float(out["G"][0]) * SCALES["G"] if "G" in out else self.nominal_gravity[2]
        else:
            self._learn_measured(q, qd)
            out = {name: net.predict(inputs[name]) for name, net in self.networks.items()}
            m_nom, c_nom, f_nom, g_nom = self._nominal_entries(q, qd)
            m = m_nom + out["M"] * SCALES["M"]
            c = c_nom + out["C"] * SCALES["C"]
            f = f_nom + out["F"] * SCALES["F"]
            g3 = g_nom + (float(out["G"][0]) * SCALES["G"] if "G" in out else 0.0)
        m11, m12, m22, m33 = m.tolist()
        c11, c12, c21 = c.tolist()
        f1, f2, f3 = f.tolist()
        self._estimates = (m, c, f, g3)
        return (
            m11 * qdd_r[0] + m12 * qdd_r[1] + c11 * qd_r[0] + c12 * qd_r[1] + f1,
            m12 * qdd_r[0] + m22 * qdd_r[1] + c21 * qd_r[0] + f2,
            m33 * qdd_r[2] + g3 + f3,
        )

    def switching_gains(self, s, ds):
        return self.fuzzy.gains(s, ds)

    def act(self, obs, info) -> np.ndarray:
        action = super().act(obs, info)
        if self.training == "measured":  # the torque the env will apply (it clips to the limits)
            lim = self.torque_limit
            self._tau_prev = np.array([min(max(float(a), -1.0), 1.0) * lim[j] for j, a in enumerate(action)])
        return action

    def _nominal_entries(self, q, qd):
        """The nominal model's learned entries: (M11, M12, M22, M33), (C11, C12, C21), F, G3."""
        mn = self.nominal.mass_matrix(np.asarray(q))
        cn = self.nominal.coriolis_matrix(np.asarray(q), np.asarray(qd))
        fn = self.nominal.friction(np.asarray(qd), 0.0)
        return (np.array((mn[0, 0], mn[0, 1], mn[1, 1], mn[2, 2])), np.array((cn[0, 0], cn[0, 1], cn[1, 0])),
                fn, self.nominal_gravity[2])

    def _learn_measured(self, q, qd):
        qd = np.asarray(qd, dtype=float)
        if self._v_filtered is None or self._tau_prev is None:
            self._v_filtered = qd.copy()
            return
        alpha = self._alpha
        v_prev = self._v_filtered
        v = v_prev + alpha * (qd - v_prev)
        acc = (v - v_prev) / self.dt
        if self._tau_filtered is None:
            # start the torque filter where the velocity filter starts, at an unaccelerated state: the
            # nominal torque that holds q'_0 (else the residual starts at the whole applied torque)
            m_nom, c_nom, f_nom, g_nom = self._nominal_entries(q, v_prev)
            self._tau_filtered = np.array((c_nom[0] * v_prev[0] + c_nom[1] * v_prev[1] + f_nom[0],
                                           c_nom[2] * v_prev[0] + f_nom[1], g_nom + f_nom[2]))
        tau = self._tau_filtered + alpha * (self._tau_prev - self._tau_filtered)
        self._v_filtered, self._tau_filtered = v, tau
        xq = (np.asarray(q, dtype=float) + Q_OFFSET) / Q_RANGE
        xv = (v + QD_OFFSET) / QD_RANGE
        inputs = {"M": xq, "C": np.concatenate((xq, xv)), "F": xv, "G": xq}
        maps = {
            "F": np.eye(3) * SCALES["F"],
            "C": np.array([[v[0], v[1], 0.0], [0.0, 0.0, v[0]], [0.0, 0.0, 0.0]]) * SCALES["C"],
            "M": np.array([[acc[0], acc[1], 0.0, 0.0], [0.0, acc[0], acc[1], 0.0], [0.0, 0.0, 0.0, acc[2]]]) * SCALES["M"],
            "G": np.array([[0.0], [0.0], [1.0]]) * SCALES["G"],
        }
        m_nom, c_nom, f_nom, g_nom = self._nominal_entries(q, v)
        nominal_torque = (maps["M"] @ m_nom / SCALES["M"] + maps["C"] @ c_nom / SCALES["C"] + f_nom
                          + np.array((0.0, 0.0, g_nom)))
        priors = {name: net.predict(inputs[name]) for name, net in self.networks.items()}
        residual = tau - nominal_torque - sum(maps[name] @ priors[name] for name in self.networks)
        if not np.all(np.isfinite(residual)):
            raise FloatingPointError(f"rbf-fuzzy-vsc (measured): non-finite torque residual {residual}")
        for name in ("F", "C", "M", "G"):
            if name not in self.networks:
                continue
            h = maps[name]
            posterior = self.networks[name].update_unchecked(inputs[name], residual + h @ priors[name], h)
            residual = residual - h @ (posterior - priors[name])

    def _learn(self, name, x, y):
        posterior = self.networks[name].update_unchecked(x, y)
        xs, ys = self.samples[name]
        xs.append(x)
        ys.append(y)
        return posterior

    def _learn_privileged(self, inputs, privileged):
        mt, ct, ft = privileged["M"], privileged["C"], privileged["F"]
        targets = {
            "M": np.array((mt[0, 0], mt[0, 1], mt[1, 1], mt[2, 2])) / SCALES["M"],
            "C": np.array((ct[0, 0], ct[0, 1], ct[1, 0])) / SCALES["C"],
            "F": ft / SCALES["F"],
        }
        if self.learn_gravity:
            targets["G"] = privileged["G"][2:] / SCALES["G"]
        return {name: self._learn(name, inputs[name], y) for name, y in targets.items()}

    # --- telemetry and reports ---------------------------------------------------------------------
    def _extra_telemetry(self) -> None:
        m, c, f, g3 = self._estimates
        t = self.telemetry
        t["M_hat"], t["C_hat"], t["F_hat"], t["G3_hat"] = m, c, f, g3
        t["n_neurons"] = {name: net.n_neurons for name, net in self.networks.items()}
        # a-priori squared error of each network on this step's sample, physical units, mean over outputs
        # measured mode: the a-priori torque residual each network saw, N^2 m^2
        t["prior_mse"] = {
            name: (float(net.last_error @ net.last_error) * SCALES[name] ** 2 / net.n_outputs
                   if self.training == "privileged" else float(net.last_error @ net.last_error) / len(net.last_error))
            for name, net in self.networks.items()
        }

    def frozen_errors(self) -> dict[str, np.ndarray]:
        """Per-sample mean squared error (physical units) of each network as it is now, over every sample it
        was trained on this episode, in order (one per control step with a training sample). Privileged
        training only: measured samples carry no target of the network's own."""
        if self.training != "privileged":
            return {}
        result = {}
        for name, net in self.networks.items():
            xs, ys = self.samples[name]
            if not xs:
                result[name] = np.zeros(0)
                continue
            pred = net.predict_batch(np.array(xs))
            result[name] = np.mean(((pred - np.array(ys)) * SCALES[name]) ** 2, axis=1)
        return result
