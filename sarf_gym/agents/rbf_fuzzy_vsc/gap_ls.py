"""A sequential RBF network that grows like GAP and fits all its amplitudes jointly by least squares.

The paper's GAP-EKF (:mod:`sarf_gym.agents.rbf_fuzzy_vsc.gap_ekf`) adjusts the nearest neuron alone, so on a slowly
moving input it follows its target instead of learning the map (the README, "What the networks learn, and
where the floor is").
This learner keeps GAP's growth test and changes what is learned:

- **Fixed units.** A Gaussian unit is allocated at the input ``x`` with width ``kappa d`` (``d`` the
  distance to the nearest centre; ``kappa eps_max`` for the first) and never moves: ``kappa`` about 3-4
  makes neighbouring units overlap (with width about equal to the spacing the error stalls at 1e-3..1e-4).
- **A bias unit** (``phi_0 = 1``) carries the constant part of each target.
- **Joint recursive least squares** on all amplitudes (bias included), one covariance shared by the
  outputs, no forgetting. Between growths the amplitudes are the exact ridge-regularised least-squares
  fit ``W = A^-1 F^T Y / r``, ``A = F^T F / r + I / p0``, of the current basis to the samples since the
  last growth's refit window began.
- **An exact refit at each growth** on the kept samples (a recursive step after growth would keep the
  old fit's covariance, which knows nothing of the new unit: it scores 100-1000x worse). The sufficient
  statistics ``F^T F`` and ``F^T Y`` of the kept samples are kept up to date each step (a sample enters
  when it arrives and leaves when the buffer overwrites it), so a refit costs one pass over the buffer for
  the new unit's column and an ``(N + 1)``-square Cholesky, not a product of the whole buffer.

One sample ``(x, y)``::

    e = y - W^T phi(x);  eps_n = max(eps_max gamma^n, eps_min);  d = distance to the nearest centre
    grow if d > eps_n and |e| v_new / (sum_k v_k + v_new) > e_growth,  v = (1.8 width)^influence_exponent:
        add (mu = x, sigma = kappa d); refit on the kept samples
    else: one RLS step on W, P

**Which samples are kept.** A ring buffer of the last ``memory`` samples (inputs, targets and their basis
rows; default 5000, 5 s at 1 kHz): memory stays bounded however long the run. The refit at a growth uses
exactly these samples. Between growths the recursive step adds every new sample to the fit, including
those that have since left the buffer; the next refit drops them. There is no pruning.

``update(x, y)``, ``predict(x)``, ``predict_batch(x)``, ``n_neurons`` and ``last_error`` are the interface
this learner shares with :class:`~sarf_gym.agents.rbf_fuzzy_vsc.GapEkfRBF`. It learns from direct samples only
(no ``output_map``).
"""

from __future__ import annotations

import math

import numpy as np

from sarf_gym._utils.reproducible import libm_exp, sequential_sum
from sarf_gym.agents.rbf_fuzzy_vsc.gap_ekf import GapEkfEvent, check_sample
from sarf_gym.agents.rbf_fuzzy_vsc.gap_ls_step import GROW, select_backend
from sarf_gym.physics.backends import compiled_kernel

__all__ = ["GapLsRBF"]


def _check_number(name, value, low, inclusive):
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    ok = ok and (value >= low if inclusive else value > low)
    if not ok:
        raise ValueError(f"{name} must be a finite number {'>=' if inclusive else '>'} {low}, got {value!r}")


class GapLsRBF:
    """Growing RBF network with a bias unit, fixed units and jointly least-squares amplitudes.

    ===================  ========  ===========================================================
    parameter            default   meaning
    ===================  ========  ===========================================================
    eps_max              0.5       initial distance threshold for growth (input units)
    eps_min              0.1       final distance threshold
    gamma                0.997     per-sample decay of the threshold
    kappa                3.5       width of a new unit = kappa * distance to the nearest centre
    p0                   100       prior variance of every amplitude (ridge I / p0)
    r                    1e-4      measurement-noise variance (the fit weighs samples by 1 / r)
    e_growth             1e-5      growth threshold on the new unit's influence
    influence_exponent   1         exponent of (1.8 width) in the influence test (GAP: the input
                                   dimension; 1 suits inputs that move along a curve)
    max_neurons          None      optional cap on the number of Gaussian units
    memory               5000      samples kept for the refit at growth (a ring buffer)
    backend              auto      "numpy" (the reference), "numba" (compiled), or "auto"
    ===================  ========  ===========================================================
    """

    def __init__(
        self,
        n_inputs: int,
        n_outputs: int,
        *,
        eps_max: float = 0.5,
        eps_min: float = 0.1,
        gamma: float = 0.997,
        kappa: float = 3.5,
        p0: float = 100.0,
        r: float = 1e-4,
        e_growth: float = 1e-5,
        influence_exponent: float = 1,
        max_neurons: int | None = None,
        memory: int = 5000,
        backend: str = "auto",
    ):
        for name, value in (("n_inputs", n_inputs), ("n_outputs", n_outputs), ("memory", memory)):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
        for name, value in dict(
            eps_max=eps_max, eps_min=eps_min, kappa=kappa, p0=p0, r=r, influence_exponent=influence_exponent
        ).items():
            _check_number(name, value, 0, inclusive=False)
        _check_number("e_growth", e_growth, 0, inclusive=True)
        if isinstance(gamma, bool) or not isinstance(gamma, (int, float)) or not (0 < gamma <= 1):
            raise ValueError(f"gamma must lie in (0, 1], got {gamma!r}")
        if eps_min > eps_max:
            raise ValueError(f"eps_min ({eps_min!r}) must not exceed eps_max ({eps_max!r})")
        if max_neurons is not None and (isinstance(max_neurons, bool) or not isinstance(max_neurons, int) or max_neurons < 1):
            raise ValueError(f"max_neurons must be None or an integer >= 1, got {max_neurons!r}")
        self.n_inputs, self.n_outputs, self.memory = int(n_inputs), int(n_outputs), int(memory)
        self.eps_max, self.eps_min, self.gamma, self.kappa = float(eps_max), float(eps_min), float(gamma), float(kappa)
        self.p0, self.r, self.e_growth = float(p0), float(r), float(e_growth)
        self.influence_exponent = float(influence_exponent)
        self.max_neurons = max_neurons
        self.backend, self._step = select_backend(backend)
        self._log_eps_decay = math.log(self.gamma)
        self._settings = np.array(
            [
                self.eps_max,
                self._log_eps_decay,
                self.eps_min,
                self.kappa,
                self.r,
                self.e_growth,
                self.influence_exponent,
                math.inf if max_neurons is None else max_neurons,
            ]
        )
        self._posterior = np.empty(self.n_outputs)
        self._error = np.empty(self.n_outputs)
        self.reset()

    # --- state ----------------------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget everything: only the bias unit (amplitude 0, variance p0), an empty buffer."""
        cap = 16
        self._mu = np.empty((cap, self.n_inputs))
        self._sigma = np.empty(cap)
        self._w = np.zeros((cap + 1, self.n_outputs))
        self._p = np.zeros((cap + 1, cap + 1))
        self._p[0, 0] = self.p0
        self._buf_x = np.zeros((self.memory, self.n_inputs))
        self._buf_y = np.zeros((self.memory, self.n_outputs))
        self._buf_phi = np.zeros((self.memory, cap + 1))
        # [F^T F, F^T Y] of the kept samples, kept up to date each step: a refit needs no pass over the buffer
        self._stats = np.zeros((cap + 1, cap + 1 + self.n_outputs))
        self._slot = 0
        self._kept = 0
        self._n = 0
        self.n_samples = 0
        self.n_grown = 0
        self.events: list[GapEkfEvent] = []
        self.last_error = np.zeros(self.n_outputs)  # a-priori error of the last update
        self.last_structure_change = False  # True if the last update grew the network (and refitted)
        self.last_squared_errors = np.zeros(2)  # squared norms of the last a-priori and a-posteriori errors

    @property
    def n_neurons(self) -> int:
        """Number of Gaussian units (the bias unit not counted)."""
        return self._n

    @property
    def centres(self) -> np.ndarray:
        return self._mu[: self._n].copy()

    @property
    def widths(self) -> np.ndarray:
        return self._sigma[: self._n].copy()

    @property
    def weights(self) -> np.ndarray:
        """Amplitudes of the Gaussian units, shape ``(n_neurons, n_outputs)``."""
        return self._w[1 : self._n + 1].copy()

    @property
    def bias(self) -> np.ndarray:
        return self._w[0].copy()

    @property
    def covariance(self) -> np.ndarray:
        """Covariance of the amplitudes (bias first), shape ``(n_neurons + 1, n_neurons + 1)``."""
        return self._p[: self._n + 1, : self._n + 1].copy()

    def kept_samples(self) -> tuple[np.ndarray, np.ndarray]:
        """The samples the next refit would use (the ring buffer), oldest first: ``(x, y)``."""
        order = self._buffer_order()
        return self._buf_x[order].copy(), self._buf_y[order].copy()

    def _buffer_order(self) -> np.ndarray:
        if self._kept < self.memory:
            return np.arange(self._kept)
        return (np.arange(self.memory) + self._slot) % self.memory

    # --- prediction -----------------------------------------------------------------------------------
    def basis(self, x) -> np.ndarray:
        """Basis rows ``[1, phi_1(x), ..., phi_N(x)]`` for inputs of shape ``(m, n_inputs)``."""
        n = self._n
        x = np.asarray(x, dtype=float)
        out = np.empty((x.shape[0], n + 1))
        out[:, 0] = 1.0
        if n:
            diff = x[:, None, :] - self._mu[None, :n, :]
            out[:, 1:] = libm_exp(-sequential_sum(diff * diff, axis=-1) / (self._sigma[:n] * self._sigma[:n]))
        return out

    def predict(self, x) -> np.ndarray:
        """Network output at one input ``x`` of shape ``(n_inputs,)``."""
        return self.predict_unchecked(check_sample(x, "x", self.n_inputs))

    def predict_unchecked(self, x: np.ndarray) -> np.ndarray:
        """:meth:`predict` without input validation (finite float64 ``x`` of shape ``(n_inputs,)``): the output
        the sample step computes a priori, with the same bits on either backend."""
        if self.backend == "numba":
            return compiled_predict()(self._mu, self._sigma, self._w, self._n, x, np.empty(self.n_outputs))
        return sequential_sum(self.basis(x[None, :])[0][:, None] * self._w[: self._n + 1], axis=0)

    def predict_batch(self, x) -> np.ndarray:
        """Outputs at many inputs, shape ``(m, n_outputs)`` for ``x`` of shape ``(m, n_inputs)``."""
        x = np.asarray(x, dtype=float)
        if x.ndim != 2 or x.shape[1] != self.n_inputs:
            raise ValueError(f"x must have shape (m, {self.n_inputs}), got {x.shape}")
        return sequential_sum(self.basis(x)[:, :, None] * self._w[None, : self._n + 1], axis=1)

    # --- learning -------------------------------------------------------------------------------------
    def update(self, x, y, output_map=None) -> np.ndarray:
        """Learn one sample; return the a-posteriori output at ``x`` (the a-priori error is ``last_error``)."""
        if output_map is not None:
            raise ValueError(
                "GapLsRBF learns from direct samples only: output_map must be None, got a "
                f"{np.shape(output_map)} array (GapEkfRBF learns through a map)"
            )
        post = self.update_unchecked(check_sample(x, "x", self.n_inputs), check_sample(y, "y", self.n_outputs))
        self.last_error = self.last_error.copy()
        return post.copy()

    def update_unchecked(self, x: np.ndarray, y: np.ndarray, output_map=None) -> np.ndarray:
        """:meth:`update` without input validation (finite float64 arrays of the right shapes). The returned
        array and ``last_error`` are the learner's own buffers: the next update overwrites them."""
        self.n_samples += 1
        posterior, error = self._posterior, self._error
        slot = self._slot
        sq = self.last_squared_errors
        code, d = self._step(
            self._mu,
            self._sigma,
            self._w,
            self._p,
            self._n,
            x,
            y,
            self._buf_x,
            self._buf_y,
            self._buf_phi,
            slot,
            self._kept == self.memory,
            self._stats,
            self._settings,
            self.n_samples,
            posterior,
            error,
            sq,
        )
        self._slot = (slot + 1) % self.memory
        self._kept = min(self._kept + 1, self.memory)
        self.last_error = error
        self.last_structure_change = code == GROW
        if code == GROW:
            self._add(x, self.kappa * (d if math.isfinite(d) else self.eps_max))
            self.refit()
            posterior[:] = sequential_sum(self._buf_phi[slot, : self._n + 1, None] * self._w[: self._n + 1], axis=0)
            left = y - posterior
            sq[1] = sequential_sum(left * left)
        return posterior

    def refit(self) -> None:
        """Exact ridge least squares of the current basis on the kept samples:
        ``A = F^T F / r + I / p0``, ``W = A^-1 F^T Y / r``, ``P = A^-1``, by a Cholesky factor written out as
        loops (:func:`refit_loops`, compiled on the numba backend): LAPACK's would round by the CPU's kernel."""
        refit = compiled_refit() if self.backend == "numba" else refit_loops
        refit(self._stats, self._n + 1, self.r, self.p0, self._p, self._w)

    def _add(self, x, sigma) -> None:
        n = self._n
        if n == self._sigma.shape[0]:
            cap = 2 * n
            self._mu = np.concatenate([self._mu, np.empty((cap - n, self.n_inputs))])
            self._sigma = np.concatenate([self._sigma, np.empty(cap - n)])
            self._w = np.concatenate([self._w, np.zeros((cap - n, self.n_outputs))])
            p = np.zeros((cap + 1, cap + 1))
            p[: n + 1, : n + 1] = self._p[: n + 1, : n + 1]
            self._p = p
            phi = np.zeros((self.memory, cap + 1))
            phi[:, : n + 1] = self._buf_phi[:, : n + 1]
            self._buf_phi = phi
            old, ny = self._stats, self.n_outputs
            stats = np.zeros((cap + 1, cap + 1 + ny))
            stats[: n + 1, : n + 1] = old[: n + 1, : n + 1]
            stats[: n + 1, cap + 1 :] = old[: n + 1, old.shape[0] :]
            self._stats = stats
        self._mu[n] = x
        self._sigma[n] = sigma
        kept = self._buf_x[: self._kept]
        diff = kept - x
        column = libm_exp(-sequential_sum(diff * diff, axis=1) / (sigma * sigma))
        self._buf_phi[: self._kept, n + 1] = column
        # the new unit's row and column of the statistics (einsum: plain loops, no threaded BLAS, whose
        # spin-waits cost 30-45 ms a call on a busy 2-core machine against 1 ms idle)
        cap1 = self._stats.shape[0]
        products = np.einsum("ij,i->j", self._buf_phi[: self._kept, : n + 2], column)
        self._stats[: n + 2, n + 1] = products
        self._stats[n + 1, : n + 2] = products
        self._stats[n + 1, cap1:] = np.einsum("i,ij->j", column, self._buf_y[: self._kept])
        self._n = n + 1
        self.n_grown += 1
        self.events.append(GapEkfEvent(self.n_samples, "grow", self._n))


def predict_loops(mu, sigma, w, n, x, out):
    """The network's output at ``x`` into ``out``: the a-priori output of the sample step, loop for loop."""
    nx, ny = x.shape[0], w.shape[1]
    for j in range(ny):
        out[j] = 0.0 + w[0, j]  # the bias unit, phi_0 = 1, first: the step's order
    for k in range(n):
        d2 = 0.0
        for i in range(nx):
            t = x[i] - mu[k, i]
            d2 += t * t
        phi = math.exp(-d2 / (sigma[k] * sigma[k]))
        for j in range(ny):
            out[j] += phi * w[k + 1, j]
    return out


def refit_loops(stats, nb, r, p0, p, w):
    """``P = A^-1`` and ``W = P F^T Y / r`` for ``A = F^T F / r + I / p0`` (``stats = [F^T F, F^T Y]``), into
    ``p[:nb, :nb]`` and ``w[:nb]``: the Cholesky factor L of A, its inverse by forward substitution, then
    ``P = L^-T L^-1``, every sum in order."""
    cap1, ny = stats.shape[0], w.shape[1]
    low = np.zeros((nb, nb))
    for j in range(nb):
        for i in range(j, nb):
            acc = stats[i, j] / r + (1.0 / p0 if i == j else 0.0)
            for k in range(j):
                acc -= low[i, k] * low[j, k]
            low[i, j] = math.sqrt(acc) if i == j else acc / low[j, j]
    inv = np.zeros((nb, nb))
    for c in range(nb):
        for i in range(c, nb):
            acc = 1.0 if i == c else 0.0
            for k in range(c, i):
                acc -= low[i, k] * inv[k, c]
            inv[i, c] = acc / low[i, i]
    for i in range(nb):
        for j in range(i, nb):
            acc = 0.0
            for k in range(j, nb):
                acc += inv[k, i] * inv[k, j]
            p[i, j] = acc
            p[j, i] = acc
    for i in range(nb):
        for j in range(ny):
            acc = 0.0
            for k in range(nb):
                acc += p[i, k] * stats[k, cap1 + j]
            w[i, j] = acc / r


_compiled_predict = _compiled_refit = None


def compiled_predict():
    """:func:`predict_loops` compiled by numba (on first use; cached on disk)."""
    global _compiled_predict
    if _compiled_predict is None:
        _compiled_predict = compiled_kernel(predict_loops, error_model="numpy")
    return _compiled_predict


def compiled_refit():
    """:func:`refit_loops` compiled by numba (on first use; cached on disk)."""
    global _compiled_refit
    if _compiled_refit is None:
        _compiled_refit = compiled_kernel(refit_loops, error_model="numpy")
    return _compiled_refit
