"""A sequential RBF network grown and pruned online and trained by an extended Kalman filter (GAP-EKF).

This is the learner of the paper's Section III (the MRAN / GAP-RBF / SAFIS family: Li, Sundararajan &
Saratchandran 2000; Huang et al. 2004; Rong et al. 2006) with its typos corrected. One sample ``(x, y)``:

0. no neuron yet: add one (``a = y``, ``mu = x``, ``sigma = kappa eps_max``).
1. ``e = y - yhat(x)``; ``eps_n = max(eps_max gamma^n, eps_min)``; ``r`` = nearest neuron, ``d = |x - mu_r|``.
2. grow if ``d > eps_n`` and ``|e| (1.8 kappa d)^Nx / (sum_k (1.8 sigma_k)^Nx + (1.8 kappa d)^Nx) > e_growth``:
   add ``(a = e, mu = x, sigma = kappa d)`` with covariance block ``p0 I``.
3. else one EKF step on the parameters ``w = [a_r, mu_r, sigma_r]`` of neuron r alone::

       K = P_r B (R I + B^T P_r B)^-1;   w += K e;   P_r = (I - K B^T) P_r + q0 I

4. prune r if its influence ``|a_r| (1.8 sigma_r)^Nx / sum_k (1.8 sigma_k)^Nx < e_prune``.

Output: ``yhat(x) = sum_k a_k exp(-|x - mu_k|^2 / sigma_k^2)``.

Corrections to the printed equations (the README lists them with the other departures):

=========  =============================================  ============================================
eq.        printed                                        here
=========  =============================================  ============================================
(16)       ``1.8 sigma_j^Nx``                             ``(1.8 sigma_j)^Nx``
(25)       ``P = (I - K B^T B) P + q0 I``                 ``P = (I - K B^T) P + q0 I``
(26)       new block ``q0 I``                             ``p0 I`` (q0 is the random-walk term)
(27)       prune if influence ``> e_p``                   prune if ``< e_p`` (``pruning="printed"``
                                                          keeps the paper's rule, for comparison)
=========  =============================================  ============================================

Safeguards of our own (departures, documented): ``sigma`` is kept ``>= sigma_min``; ``P`` blocks are
symmetrised after each update; the Kalman gain comes from a Cholesky solve, never an inverse (written out,
with every sum in order, so that no BLAS kernel's rounding enters: :mod:`sarf_gym._utils.reproducible`); an optional
``max_neurons`` stops growth (the sample then trains the nearest neuron). Because only the nearest neuron
is adjusted, the covariance is block-diagonal (one ``z x z`` block per neuron, ``z = Ny + Nx + 1``), so an
update costs the same however large the network is, apart from the O(N) distance search.

Two options that depart from the paper, both off by default (the controller turns them on, see
:mod:`sarf_gym.agents.rbf_fuzzy_vsc`):

- ``bias=True``: an output offset ``b`` (``yhat = b + sum_k ...``), one more block of the EKF updated with
  the nearest neuron from the same innovation (no random walk). The first sample sets it instead of
  growing a neuron: to the sample itself (the paper's rule for a first neuron, its covariance left at
  ``p0 I`` as a new neuron's), or through an output map by one Kalman step from zero; later samples grow
  neurons as usual. Without it, a constant
  target (M22, M33, G3) must be carried by the same Gaussian bumps as the varying ones.
- ``influence_exponent``: the exponent of ``1.8 sigma`` in eqs. 16, 18 and 27 (the paper: ``Nx``, the
  input dimension). On inputs that move along a curve in a 3-D or 6-D space the volume ``(1.8 sigma)^Nx``
  of a new neuron is tiny against the others' and growth starves; 1 measures length along the curve.

The defaults suit inputs normalised to about [0, 1] per dimension and outputs of order 1. At a 1 kHz
sample rate ``n`` grows by 1000 a second, so ``gamma`` must be close to 1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sarf_gym._utils.reproducible import dot, libm_exp, matmul, sequential_sum, solve_spd
from sarf_gym.agents.rbf_fuzzy_vsc.gap_ekf_step import ADJUST, GROW, PRUNE, SETTINGS, select_backend, select_predict

__all__ = ["GapEkfRBF", "GapEkfEvent", "check_sample"]

_PRUNE_PRINTED = SETTINGS.index("prune_printed")


def check_sample(x, name: str, size: int) -> np.ndarray:
    """``x`` as a float64 vector of shape ``(size,)``, or a ValueError naming ``name`` and the problem."""
    x = np.asarray(x, dtype=float)
    if x.shape != (size,):
        raise ValueError(f"{name} must have shape ({size},), got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{name} must be finite, got {x}")
    return x


@dataclass(frozen=True)
class GapEkfEvent:
    """One structural change: ``kind`` is "grow" or "prune", at sample ``sample`` (1-based)."""

    sample: int
    kind: str
    n_neurons: int


class GapEkfRBF:
    """Growing-and-pruning RBF network trained sample by sample with a block-diagonal EKF.

    ==============  =========  ===========================================================
    parameter       default    meaning
    ==============  =========  ===========================================================
    eps_max         1.0        initial distance threshold for growth (input units)
    eps_min         0.1        final distance threshold
    gamma           0.999      per-sample decay of the threshold
    kappa           0.87       overlap factor: width of a new neuron = kappa * distance
    p0              1.0        initial covariance of a new neuron's parameters
    q0              1e-4       random-walk term added to P at each update
    r               0.5        measurement-noise variance R
    e_growth        1e-3       growth threshold on the new neuron's influence
    e_prune         1e-4       pruning threshold on a neuron's influence
    sigma_min       1e-3       floor on the widths (safeguard)
    max_neurons     None       optional cap on the network size
    bias            False      learn an output offset as one more EKF block (departure)
    influence_exp.  None       exponent in the influence tests; None: n_inputs (the paper)
    adapt_shape     True       the EKF adjusts the nearest neuron's centre and width with its
                               amplitude (the paper); False: the amplitude alone (departure)
    pruning         corrected  "corrected" (prune if influence < e_prune) or "printed" (the
                               paper's eq. 27, prune if > e_prune)
    backend         auto       "numpy" (the reference), "numba" (compiled, same arithmetic),
                               or "auto" (numba when importable)
    ==============  =========  ===========================================================
    """

    def __init__(
        self,
        n_inputs: int,
        n_outputs: int,
        *,
        eps_max: float = 1.0,
        eps_min: float = 0.1,
        gamma: float = 0.999,
        kappa: float = 0.87,
        p0: float = 1.0,
        q0: float = 1e-4,
        r: float = 0.5,
        e_growth: float = 1e-3,
        e_prune: float = 1e-4,
        sigma_min: float = 1e-3,
        max_neurons: int | None = None,
        pruning: str = "corrected",
        backend: str = "auto",
        bias: bool = False,
        influence_exponent: float | None = None,
        adapt_shape: bool = True,
    ):
        for name, value in (("n_inputs", n_inputs), ("n_outputs", n_outputs)):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
        positive = dict(eps_max=eps_max, eps_min=eps_min, kappa=kappa, p0=p0, r=r, sigma_min=sigma_min)
        for name, value in positive.items():
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
        for name, value in dict(q0=q0, e_growth=e_growth, e_prune=e_prune).items():
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
        if not (0 < gamma <= 1):
            raise ValueError(f"gamma must lie in (0, 1], got {gamma!r}")
        if eps_min > eps_max:
            raise ValueError(f"eps_min ({eps_min!r}) must not exceed eps_max ({eps_max!r})")
        if pruning not in ("corrected", "printed"):
            raise ValueError(f"pruning must be 'corrected' or 'printed', got {pruning!r}")
        if max_neurons is not None and (not isinstance(max_neurons, int) or max_neurons < 1):
            raise ValueError(f"max_neurons must be None or an integer >= 1, got {max_neurons!r}")
        for name, flag in (("bias", bias), ("adapt_shape", adapt_shape)):
            if not isinstance(flag, bool):
                raise ValueError(f"{name} must be True or False, got {flag!r}")
        if influence_exponent is not None and not (
            isinstance(influence_exponent, (int, float))
            and not isinstance(influence_exponent, bool)
            and math.isfinite(influence_exponent)
            and influence_exponent > 0
        ):
            raise ValueError(f"influence_exponent must be None or a finite number > 0, got {influence_exponent!r}")
        self.n_inputs = int(n_inputs)
        self.n_outputs = int(n_outputs)
        self.eps_max, self.eps_min, self.gamma, self.kappa = float(eps_max), float(eps_min), float(gamma), float(kappa)
        self.p0, self.q0, self.r = float(p0), float(q0), float(r)
        self.e_growth, self.e_prune, self.sigma_min = float(e_growth), float(e_prune), float(sigma_min)
        self.max_neurons = max_neurons
        self.use_bias = bias
        self.adapt_shape = adapt_shape
        self.influence_exponent = float(self.n_inputs if influence_exponent is None else influence_exponent)
        self.backend, self._step, self._bias_step = select_backend(backend)
        self._predict = select_predict(backend)
        self.z = self.n_outputs + self.n_inputs + 1
        self._log_eps_decay = math.log(self.gamma)
        self._identity = np.eye(self.n_outputs)
        self._settings = self._packed_settings()
        self.pruning = pruning
        self._posterior = np.empty(self.n_outputs)
        self._error = np.empty(self.n_outputs)
        self.reset()

    def _packed_settings(self) -> np.ndarray:
        """The settings in the order the compiled steps read them (``gap_ekf_step.SETTINGS``); the pruning
        rule's entry is set by :attr:`pruning`."""
        return np.array(
            [
                self.eps_max,
                self._log_eps_decay,
                self.eps_min,
                self.kappa,
                self.r,
                self.q0,
                self.e_growth,
                self.e_prune,
                self.sigma_min,
                self.influence_exponent,
                math.inf if self.max_neurons is None else self.max_neurons,
                float(self.use_bias),
                0.0,
                float(self.adapt_shape),
            ]
        )

    @property
    def pruning(self) -> str:
        """ "corrected" (prune if influence < e_prune) or "printed" (the paper's eq. 27)."""
        return self._pruning

    @pruning.setter
    def pruning(self, value: str) -> None:
        if value not in ("corrected", "printed"):
            raise ValueError(f"pruning must be 'corrected' or 'printed', got {value!r}")
        self._pruning = value
        self._settings[_PRUNE_PRINTED] = float(value == "printed")

    # --- state ----------------------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget everything: no neurons, sample counter at zero."""
        cap = 16
        self._mu = np.empty((cap, self.n_inputs))
        self._sigma = np.empty(cap)
        self._a = np.empty((cap, self.n_outputs))
        self._p = np.empty((cap, self.z, self.z))
        self._bias = np.zeros(self.n_outputs)
        self._p_bias = self.p0 * np.eye(self.n_outputs)
        self._n = 0
        self._nearest = -1
        self.n_samples = 0
        self.n_grown = 0
        self.n_pruned = 0
        self.events: list[GapEkfEvent] = []
        self.last_error = np.zeros(self.n_outputs)  # a-priori error of the last update
        # squared norms of the last update's a-priori and a-posteriori errors (through the output map)
        self.last_squared_errors = np.zeros(2)
        # True if the last update grew or pruned a neuron or adjusted another neuron than the one before
        self.last_structure_change = False

    @property
    def n_neurons(self) -> int:
        return self._n

    @property
    def centres(self) -> np.ndarray:
        return self._mu[: self._n].copy()

    @property
    def widths(self) -> np.ndarray:
        return self._sigma[: self._n].copy()

    @property
    def weights(self) -> np.ndarray:
        return self._a[: self._n].copy()

    @property
    def bias(self) -> np.ndarray:
        """The output offset (zeros unless ``bias=True``)."""
        return self._bias.copy()

    def step_arrays(self) -> tuple:
        """``(mu, sigma, a, p, bias, p_bias, settings, posterior, squared_errors)``: the arrays the compiled
        sample step works on, for a caller that runs it inside a compiled step of its own. Valid until an
        update that does not merely adjust a neuron: a growth may reallocate them, and a network's first
        sample through an output map replaces the bias's covariance."""
        return (
            self._mu,
            self._sigma,
            self._a,
            self._p,
            self._bias,
            self._p_bias,
            self._settings,
            self._posterior,
            self.last_squared_errors,
        )

    def influences(self) -> np.ndarray:
        """``|a_j| (1.8 sigma_j)^Nx / sum_k (1.8 sigma_k)^Nx`` of every neuron (eq. 16, corrected)."""
        n = self._n
        vol = (1.8 * self._sigma[:n]) ** self.influence_exponent
        return np.linalg.norm(self._a[:n], axis=1) * vol / vol.sum() if n else np.zeros(0)

    # --- prediction -----------------------------------------------------------------------------------
    def predict(self, x) -> np.ndarray:
        """Network output at one input ``x`` of shape ``(n_inputs,)``; zeros before the first sample."""
        return self.predict_unchecked(check_sample(x, "x", self.n_inputs))

    def predict_unchecked(self, x: np.ndarray) -> np.ndarray:
        """:meth:`predict` without input validation, for callers that pass a finite float64 array of shape
        ``(n_inputs,)`` (the controller's hot path: six predictions a control step)."""
        return self._predict(self._mu, self._sigma, self._a, self._bias, self._n, x)

    def predict_batch(self, x) -> np.ndarray:
        """Outputs at many inputs, shape ``(m, n_outputs)`` for ``x`` of shape ``(m, n_inputs)``."""
        x = np.asarray(x, dtype=float)
        if x.ndim != 2 or x.shape[1] != self.n_inputs:
            raise ValueError(f"x must have shape (m, {self.n_inputs}), got {x.shape}")
        n = self._n
        if n == 0:
            return np.repeat(self._bias[None, :], x.shape[0], axis=0)
        diff = x[:, None, :] - self._mu[None, :n, :]
        phi = libm_exp(-sequential_sum(diff * diff, axis=-1) / (self._sigma[:n] * self._sigma[:n]))
        return matmul(phi, self._a[:n]) + self._bias

    # --- learning -------------------------------------------------------------------------------------
    def update(self, x, y, output_map=None) -> np.ndarray:
        """Learn one sample; return the a-posteriori output at ``x`` (the a-priori error is ``last_error``).

        ``output_map`` (an ``m x n_outputs`` matrix ``H``) means the sample is seen through a known linear
        map, ``y = H f(x)`` with ``y`` of length m (for instance a torque that the network's inertia
        entries produce through the measured acceleration). The EKF then updates through ``H``, and a new
        neuron takes the amplitude that one Kalman step from zero gives, ``p0 H^T (p0 H H^T + r I)^-1 e``.
        Without it, ``H = I`` and a new neuron takes ``e`` itself (the paper's rule).
        """
        x = check_sample(x, "x", self.n_inputs)
        if output_map is None:
            post = self.update_unchecked(x, check_sample(y, "y", self.n_outputs))
        else:
            h = np.asarray(output_map, dtype=float)
            if h.ndim != 2 or h.shape[1] != self.n_outputs or not np.all(np.isfinite(h)):
                raise ValueError(f"output_map must be a finite (m, {self.n_outputs}) matrix, got shape {h.shape}")
            post = self.update_unchecked(x, check_sample(y, "y", h.shape[0]), h)
        self.last_error = self.last_error.copy()
        return post.copy()

    def update_unchecked(self, x: np.ndarray, y: np.ndarray, output_map: np.ndarray | None = None) -> np.ndarray:
        """:meth:`update` without input validation, for callers that pass finite float64 arrays of the
        right shapes (the controller's hot path). The returned array and ``last_error`` are the learner's
        own buffers: the next update overwrites them."""
        h = self._identity if output_map is None else output_map
        self.n_samples += 1
        n = self._n
        if n == 0:
            if self.use_bias and self.n_samples > 1:
                return self._bias_only(x, y, h, output_map)
            return self._first_neuron(x, y, h, output_map is None)
        posterior = self._posterior
        error = self._error if output_map is None else np.empty(h.shape[0])
        sq = self.last_squared_errors
        code, r, d = self._step(
            self._mu,
            self._sigma,
            self._a,
            self._p,
            n,
            self._bias,
            self._p_bias,
            x,
            y,
            h,
            self._settings,
            self.n_samples,
            posterior,
            error,
            sq,
        )
        return self.finish_step(code, r, d, x, y, h, output_map is None, error)

    def finish_step(self, code: int, r: int, d: float, x, y, h, identity: bool, error) -> np.ndarray:
        """What follows the compiled step of a network with neurons (``code, r, d`` as it returns them,
        ``error`` the a-priori error it wrote): the decision recorded, and a growth or a pruning carried out.
        :meth:`update_unchecked` calls it; so does a caller that ran the step inside a compiled step of its
        own (:mod:`sarf_gym.agents.rbf_fuzzy_vsc.measured_step`) and counted the sample."""
        posterior = self._posterior
        self.last_error = error
        self.last_structure_change = code != ADJUST or r != self._nearest
        self._nearest = r if code == ADJUST else -1
        if code == GROW:
            amplitude = error if identity else self._amplitude_through(h, error)
            self._add(x, amplitude, max(self.kappa * d, self.sigma_min))
            posterior += amplitude
            left = y - matmul(h, posterior)
            self.last_squared_errors[1] = dot(left, left)
        elif code == PRUNE:
            self._remove(r)
        return posterior

    def _bias_only(self, x, y, h, output_map) -> np.ndarray:
        """A bias and no neuron yet (constant targets such as G3 stay there): the compiled bias-only step."""
        posterior = self._posterior
        error = self._error if output_map is None else np.empty(h.shape[0])
        sq = self.last_squared_errors
        code = self._bias_step(self._bias, self._p_bias, y, h, self._settings, self.n_samples, posterior, error, sq)
        self.last_error = error
        self.last_structure_change = code == GROW
        self._nearest = -1
        if code == GROW:
            amplitude = error if output_map is None else self._amplitude_through(h, error)
            self._add(x, amplitude, self.kappa * self.eps_max)
            posterior += amplitude
            left = y - matmul(h, posterior)
            sq[1] = dot(left, left)
        return posterior

    def _first_neuron(self, x, y, h, identity) -> np.ndarray:
        """No neuron yet. Without a bias: add one with the sample as its amplitude (the paper). With a bias,
        the first sample sets the bias (to the sample, as the paper sets a first neuron; through an output
        map, a Kalman step from zero); later ones go to :meth:`_bias_only`."""
        self.last_structure_change = True
        self._nearest = -1
        error = y - matmul(h, self._bias)
        self.last_error = error
        posterior = self._first_sample(x, y, h, identity, error)
        left = y - matmul(h, posterior)
        self.last_squared_errors[:] = dot(error, error), dot(left, left)
        return posterior

    def _first_sample(self, x, y, h, identity, error) -> np.ndarray:
        if not self.use_bias:
            amplitude = y.copy() if identity else self._amplitude_through(h, y)
            self._add(x, amplitude, self.kappa * self.eps_max)
            return amplitude
        if identity:  # the paper's rule for a first neuron, a = y, applied to the bias
            self._bias[:] = y
            self.last_structure_change = False
            return self._bias.copy()
        pbh = matmul(self._p_bias, h.T)
        innov = matmul(h, pbh)
        innov.flat[:: h.shape[0] + 1] += self.r
        gain = solve_spd(innov, pbh.T).T
        self._bias += matmul(gain, error)
        p_bias = self._p_bias - matmul(gain, pbh.T)
        self._p_bias = 0.5 * (p_bias + p_bias.T)
        self.last_structure_change = False
        return self._bias.copy()

    def _amplitude_through(self, h: np.ndarray, e: np.ndarray) -> np.ndarray:
        """A new neuron's amplitude seen through ``h``: the Kalman update of a zero amplitude with prior
        covariance ``p0 I`` and noise ``r I``, ``p0 H^T (p0 H H^T + r I)^-1 e``. Plain least squares
        would explode when ``h`` is nearly zero (an unexcited acceleration, say)."""
        gram = self.p0 * matmul(h, h.T)
        gram.flat[:: h.shape[0] + 1] += self.r
        return self.p0 * matmul(h.T, solve_spd(gram, e))

    def _add(self, x, a, sigma) -> None:
        n = self._n
        if n == self._sigma.shape[0]:
            grow = 2 * n
            self._mu = np.concatenate([self._mu, np.empty((grow - n, self.n_inputs))])
            self._sigma = np.concatenate([self._sigma, np.empty(grow - n)])
            self._a = np.concatenate([self._a, np.empty((grow - n, self.n_outputs))])
            self._p = np.concatenate([self._p, np.empty((grow - n, self.z, self.z))])
        self._mu[n] = x
        self._sigma[n] = sigma
        self._a[n] = a
        self._p[n] = self.p0 * np.eye(self.z)
        self._n = n + 1
        self.n_grown += 1
        self.events.append(GapEkfEvent(self.n_samples, "grow", self._n))

    def _remove(self, r: int) -> None:
        last = self._n - 1
        if r != last:  # move the last neuron into the hole: O(1), deterministic
            self._mu[r] = self._mu[last]
            self._sigma[r] = self._sigma[last]
            self._a[r] = self._a[last]
            self._p[r] = self._p[last]
        self._n = last
        self.n_pruned += 1
        self.events.append(GapEkfEvent(self.n_samples, "prune", self._n))
