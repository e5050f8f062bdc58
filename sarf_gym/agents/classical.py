"""Classical references, all with the env's nominal model (``env.unwrapped.nominal_plant``: nominal masses,
the known friction coefficients, no disturbance terms).

=====================  ===========================================================================
name                   law
=====================  ===========================================================================
``pd``                 ``Gamma = -k_p e - k_v e' + G^(q)`` (PD with gravity compensation)
``computed-torque``    ``Gamma = M^(q) (q_d'' - k_v e' - k_p e) + C^ q' + G^ + F^(q')``
``smc-sign``           sliding mode, nominal model, constant ``K = k_max``, ``sign(s)``
``smc-sat``            the same with ``sat(s / boundary)`` (a boundary layer)
``fuzzy-vsc-nominal``  sliding mode, nominal model, the paper's fuzzy K (ablation: no RBF networks)
=====================  ===========================================================================
"""

from __future__ import annotations

import math

import numpy as np

from sarf_gym._utils.validation import three_non_negative, three_positive
from sarf_gym.agents.base import Agent, split_observation
from sarf_gym.agents.fuzzy import FuzzyGain
from sarf_gym.agents.sliding import SlidingModeAgent
from sarf_gym.physics.backends import compiled_kernel, resolve_backend

__all__ = ["PDAgent", "ComputedTorqueAgent", "NominalSMCAgent", "FuzzyVSCNominalAgent", "nominal_torque", "NominalTorque"]

# Defaults shared with the paper's controller (sarf_gym.agents.rbf_fuzzy_vsc), chosen by measurement
# (README, "Baseline gains").
DEFAULT_LAMBDA = 40.0
DEFAULT_K_MAX = 20.0
DEFAULT_S_SCALE = 0.3
DEFAULT_DS_SCALE = 1000.0


def nominal_torque(plant, q, qd, qd_r, qdd_r) -> tuple[float, float, float]:
    """``M(q) q''_r + C(q, q') q'_r + G(q) + F(q')`` of a model plant, as three floats."""
    q = np.asarray(q)
    qd = np.asarray(qd)
    tau = (
        plant.mass_matrix(q) @ np.asarray(qdd_r)
        + plant.coriolis_matrix(q, qd) @ np.asarray(qd_r)
        + plant.gravity(q)
        + plant.friction(qd, 0.0)
    )
    return float(tau[0]), float(tau[1]), float(tau[2])


class NominalTorque:
    """:func:`nominal_torque` of one plant, for controllers that call it every step: the same bits at a fifth
    of the cost (a twentieth compiled). The plant's numpy methods build a dozen small arrays a call; here the
    entries are the same float operations on Python floats, written into two matrices kept between calls, and
    the two products go through numpy's matmul as there (its BLAS may round them otherwise than sequential
    float arithmetic does, so they are not rewritten). Its cos and sin are :mod:`math`'s, equal to numpy's on
    float64 here (as :class:`~sarf_gym.agents.model_terms.ModelTerms` and :mod:`sarf_gym.agents.batched`
    assume; numpy's AVX-512 routines may differ by an ulp). On the numba backend the same operations run as
    one compiled call, its products through ``np.dot``, which numba sends to the OpenBLAS ``dgemv`` of scipy's
    copy (0.3.30 here) where numpy's matmul calls its own (0.3.31): they round these products alike here
    (``experiments/scale/blas_dot.py``), with both pinned; another version or CPU could part them, and
    ``tests/agents/test_agents.py``, which holds both backends to :func:`nominal_torque` bit for bit, would say so."""

    def __init__(self, plant, backend: str = "auto"):
        self.a, self.b, self.c, self.m3 = float(plant.a), float(plant.b), float(plant.c), float(plant.m3)
        self.gravity = -float(plant.m3) * float(plant.g)
        self.viscous, self.coulomb = float(plant.viscous), float(plant.coulomb)
        # F at t = 0, as nominal_torque evaluates it: the wobble's term, 0 for a nominal plant
        self.wobble = float(plant.friction_disturbance * np.sin(plant.friction_disturbance_frequency * np.asarray(0.0)))
        self._m = np.zeros((3, 3))
        self._c = np.zeros((3, 3))
        self._constants = np.array((self.a, self.b, self.c, self.m3, self.gravity, self.viscous, self.coulomb, self.wobble))
        self._compiled = _compiled_nominal_torque() if resolve_backend(backend) == "numba" else None

    def __call__(self, q, qd, qd_r, qdd_r) -> tuple[float, float, float]:
        if self._compiled is not None:
            return self._compiled(
                self._constants,
                float(q[1]),
                float(qd[0]),
                float(qd[1]),
                float(qd[2]),
                float(qdd_r[0]),
                float(qdd_r[1]),
                float(qdd_r[2]),
                float(qd_r[0]),
                float(qd_r[1]),
                float(qd_r[2]),
                self._m,
                self._c,
            )
        q2, (v0, v1, v2) = float(q[1]), (float(v) for v in qd)
        b, m, c = self.b, self._m, self._c
        cos2, h = math.cos(q2), b * math.sin(q2)
        m[0, 0] = self.a + 2 * b * cos2
        m[0, 1] = m[1, 0] = -(self.c + b * cos2)
        m[1, 1], m[2, 2] = self.c, self.m3
        c[0, 0], c[0, 1], c[1, 0] = -h * v1, h * (v1 - v0), h * v0
        mv = (m @ np.array(qdd_r, dtype=float)).tolist()
        cv = (c @ np.array(qd_r, dtype=float)).tolist()
        visc, coul, wobble = self.viscous, self.coulomb, self.wobble
        f = [visc * v + coul * ((v > 0.0) - (v < 0.0)) + wobble for v in (v0, v1, v2)]
        return (mv[0] + cv[0] + 0.0 + f[0], mv[1] + cv[1] + 0.0 + f[1], mv[2] + cv[2] + self.gravity + f[2])


def _nominal_torque_loops(constants, q2, v0, v1, v2, x0, x1, x2, y0, y1, y2, m, c):
    """:meth:`NominalTorque.__call__`'s operations on its packed constants, for numba (``m``, ``c`` its matrices)."""
    a, b, c_entry, m3, gravity = constants[0], constants[1], constants[2], constants[3], constants[4]
    visc, coul, wobble = constants[5], constants[6], constants[7]
    cos2, h = math.cos(q2), b * math.sin(q2)
    m[0, 0] = a + 2 * b * cos2
    m[0, 1] = -(c_entry + b * cos2)
    m[1, 0] = m[0, 1]
    m[1, 1], m[2, 2] = c_entry, m3
    c[0, 0], c[0, 1], c[1, 0] = -h * v1, h * (v1 - v0), h * v0
    mv = np.dot(m, np.array((x0, x1, x2)))
    cv = np.dot(c, np.array((y0, y1, y2)))
    f0 = visc * v0 + coul * (1.0 if v0 > 0.0 else (-1.0 if v0 < 0.0 else 0.0)) + wobble
    f1 = visc * v1 + coul * (1.0 if v1 > 0.0 else (-1.0 if v1 < 0.0 else 0.0)) + wobble
    f2 = visc * v2 + coul * (1.0 if v2 > 0.0 else (-1.0 if v2 < 0.0 else 0.0)) + wobble
    return mv[0] + cv[0] + 0.0 + f0, mv[1] + cv[1] + 0.0 + f1, mv[2] + cv[2] + gravity + f2


_compiled = None


def _compiled_nominal_torque():
    global _compiled
    if _compiled is None:
        _compiled = compiled_kernel(_nominal_torque_loops, error_model="numpy")
    return _compiled


class _PositionGainsAgent(Agent):
    """Agents with per-joint position and velocity gains on the nominal model."""

    def __init__(self, env, k_p=400.0, k_v=40.0):
        super().__init__(env)
        self.k_p = three_positive("k_p", k_p)
        self.k_v = three_non_negative("k_v", k_v)
        self.plant = env.unwrapped.nominal_plant
        self._nominal = NominalTorque(self.plant)


class PDAgent(_PositionGainsAgent):
    """PD with gravity compensation; ``k_p`` (N m/rad), ``k_v`` (N m s/rad) per joint."""

    name = "pd"

    def act(self, obs, info) -> np.ndarray:
        o = split_observation(obs)
        g = self.plant.gravity(np.asarray(o[0:3]))
        tau = [-self.k_p[j] * (o[j] - o[6 + j]) - self.k_v[j] * (o[3 + j] - o[9 + j]) + g[j] for j in range(3)]
        self.telemetry = {}
        return self.torque_to_action(*tau)


class ComputedTorqueAgent(_PositionGainsAgent):
    """Feedback linearisation with the nominal model; ``k_p`` (1/s^2), ``k_v`` (1/s) per joint.

    Defaults: natural frequency 20 rad/s, critically damped (k_p = 400, k_v = 40).
    """

    name = "computed-torque"

    def act(self, obs, info) -> np.ndarray:
        o = split_observation(obs)
        q, qd = o[0:3], o[3:6]
        v = [o[12 + j] - self.k_v[j] * (o[3 + j] - o[9 + j]) - self.k_p[j] * (o[j] - o[6 + j]) for j in range(3)]
        tau = self._nominal(q, qd, qd, v)
        self.telemetry = {}
        return self.torque_to_action(*tau)


class NominalSMCAgent(SlidingModeAgent):
    """Sliding mode with the nominal model and a constant gain ``k_max`` (N m; N on joint 3)."""

    name = "smc-sign"

    def __init__(self, env, lam=DEFAULT_LAMBDA, k_max=DEFAULT_K_MAX, k_d=0.0, switching="sign", boundary=0.05):
        super().__init__(env, lam=lam, k_d=k_d, switching=switching, boundary=boundary)
        self.k_max = three_non_negative("k_max", k_max)
        self.plant = env.unwrapped.nominal_plant
        self._nominal = NominalTorque(self.plant)

    def equivalent_torque(self, q, qd, qd_r, qdd_r, obs, info):
        return self._nominal(q, qd, qd_r, qdd_r)

    def switching_gains(self, s, ds):
        return self.k_max


class FuzzyVSCNominalAgent(SlidingModeAgent):
    """The paper's fuzzy gain on the nominal model: the ablation without RBF networks."""

    name = "fuzzy-vsc-nominal"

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
    ):
        super().__init__(env, lam=lam, k_d=k_d, switching=switching, boundary=boundary)
        self.fuzzy = FuzzyGain(k_max, s_scale, ds_scale)
        self.plant = env.unwrapped.nominal_plant
        self._nominal = NominalTorque(self.plant)

    def equivalent_torque(self, q, qd, qd_r, qdd_r, obs, info):
        return self._nominal(q, qd, qd_r, qdd_r)

    def switching_gains(self, s, ds):
        return self.fuzzy.gains(s, ds)
