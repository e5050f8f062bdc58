"""The fuzzy switching gain K(s, ds/dt) of the paper's Section IV-B (Table 1, eq. 33).

Per joint, the inputs are the sliding variable s and its rate ds/dt, each divided by a scale and saturated
to [-1, 1]. s has five triangular sets NB NS ZE PS PB (peaks at -1, -0.5, 0, 0.5, 1), ds/dt three, N Z P
(peaks at -1, 0, 1); both are strong partitions (memberships sum to 1). The output sets are singletons
KS = 0, KM = 0.5, KB = 1 (times ``k_max``), so "K decreases to zero near the surface". Eq. (33) (product
inference, centre-average defuzzification) then reduces, exactly, to a piecewise-bilinear interpolation
of Table 1 on the grid of set peaks: that is the fast path, :func:`table_gain`, which
:meth:`FuzzyGain.gains` runs for the three joints in one numba-compiled call (``backend="auto"``, the rule
of :mod:`sarf_gym.physics.backends`; ``"numpy"`` runs it on Python floats, the reference that
``tests/agents/test_fuzzy.py`` holds the compiled one to, bit for bit).

:meth:`FuzzyGain.reference` evaluates eq. (33) literally from membership functions built with
scikit-fuzzy (``skfuzzy.trimf`` on a universe, ``skfuzzy.interp_membership``) and is what the fast path
is tested against. ``skfuzzy.control.ControlSystemSimulation`` is deliberately not used in the loop:
it costs 5-10 ms a call, is Mamdani with a centroid (a different surface; K never reaches 0) and clamps
inputs outside the universe silently.

Near the surface (ds/dt small) K is about ``k_max |s| / s_scale``, so ``K sign(s)`` acts like a linear
term of gain ``k_max / s_scale``: the ratio, not the table, decides whether a 1 ms loop chatters.
"""

from __future__ import annotations

import math

import numpy as np

from sarf_gym._utils.validation import three_positive
from sarf_gym.physics.backends import compiled_kernel, resolve_backend

__all__ = ["FuzzyGain", "TABLE_1", "S_SETS", "DS_SETS", "K_SINGLETONS", "table_gain"]

S_SETS = ("NB", "NS", "ZE", "PS", "PB")
DS_SETS = ("N", "Z", "P")
K_SINGLETONS = {"KS": 0.0, "KM": 0.5, "KB": 1.0}

#: Table 1 of the paper: rows ds/dt (N, Z, P), columns s (NB, NS, ZE, PS, PB).
TABLE_1 = (
    ("KB", "KB", "KM", "KS", "KB"),
    ("KB", "KM", "KS", "KM", "KB"),
    ("KB", "KS", "KM", "KB", "KB"),
)

_S_PEAKS = (-1.0, -0.5, 0.0, 0.5, 1.0)
_DS_PEAKS = (-1.0, 0.0, 1.0)


def table_gain(values, k_max, inv_s, inv_ds, s, ds):
    """K of one joint: piecewise-bilinear interpolation of the table ``values`` (3 rows of 5 singleton values,
    as Table 1) at ``s * inv_s`` and ``ds * inv_ds``, each saturated to [-1, 1] (eq. 33 with strong
    partitions), times ``k_max``; NaN for a NaN input."""
    x = s * inv_s
    y = ds * inv_ds
    if x != x or y != y:
        return math.nan
    x = -1.0 if x < -1.0 else (1.0 if x > 1.0 else x)
    y = -1.0 if y < -1.0 else (1.0 if y > 1.0 else y)
    u = (x + 1.0) * 2.0
    i = int(u)
    if i > 3:
        i = 3
    fx = u - i
    v = y + 1.0
    j = int(v)
    if j > 1:
        j = 1
    fy = v - j
    row0 = values[j]
    row1 = values[j + 1]
    k = (1.0 - fy) * ((1.0 - fx) * row0[i] + fx * row0[i + 1]) + fy * ((1.0 - fx) * row1[i] + fx * row1[i + 1])
    return k_max * k


def _three_gains(values, k_max, inv_s, inv_ds, s0, s1, s2, ds0, ds1, ds2):
    return (
        table_gain(values, k_max[0], inv_s[0], inv_ds[0], s0, ds0),
        table_gain(values, k_max[1], inv_s[1], inv_ds[1], s1, ds1),
        table_gain(values, k_max[2], inv_s[2], inv_ds[2], s2, ds2),
    )


_compiled_gains = None


def compiled_gains():
    """:func:`_three_gains` compiled by numba (on first use; cached on disk)."""
    global _compiled_gains
    if _compiled_gains is None:
        import types

        from numba.extending import register_jitable

        names = {**globals(), "table_gain": register_jitable(table_gain)}
        body = types.FunctionType(_three_gains.__code__, names, _three_gains.__name__)
        _compiled_gains = compiled_kernel(body)
    return _compiled_gains


class FuzzyGain:
    """K_i(s_i, ds_i) for the three joints.

    ==========  =======================================================  =====================
    parameter   meaning                                                  unit
    ==========  =======================================================  =====================
    k_max       gain of the KB singleton (KM = k_max / 2, KS = 0)        N m (N on joint 3)
    s_scale     ``|s|`` mapped to 1 (the edge of the universe of s)      rad/s (m/s)
    ds_scale    ``|ds/dt|`` mapped to 1                                  rad/s^2 (m/s^2)
    backend     "auto": :meth:`gains` compiled by numba when it          (a backend name)
                imports; "numpy": on Python floats (the reference)
    ==========  =======================================================  =====================
    """

    def __init__(self, k_max, s_scale, ds_scale, table=TABLE_1, singletons=K_SINGLETONS, backend: str = "auto"):
        self.k_max = three_positive("k_max", k_max)
        self.s_scale = three_positive("s_scale", s_scale)
        self.ds_scale = three_positive("ds_scale", ds_scale)
        if len(table) != 3 or any(len(row) != 5 for row in table):
            raise ValueError("table must have 3 rows (ds: N, Z, P) of 5 entries (s: NB, NS, ZE, PS, PB)")
        unknown = {v for row in table for v in row} - set(singletons)
        if unknown:
            raise ValueError(f"table entries {sorted(unknown)} are not output sets {sorted(singletons)}")
        self.table = tuple(tuple(row) for row in table)
        self.singletons = dict(singletons)
        self._values = tuple(tuple(self.singletons[v] for v in row) for row in self.table)
        self._inv_s = tuple(1.0 / v for v in self.s_scale)
        self._inv_ds = tuple(1.0 / v for v in self.ds_scale)
        self.backend = resolve_backend(backend)
        self._arrays = tuple(np.array(v, dtype=float) for v in (self._values, self.k_max, self._inv_s, self._inv_ds))
        self._compiled = compiled_gains() if self.backend == "numba" else None

    # --- the fast path -----------------------------------------------------------------------------
    def gain(self, joint: int, s: float, ds: float) -> float:
        """K of one joint (:func:`table_gain`, on Python floats)."""
        return table_gain(self._values, self.k_max[joint], self._inv_s[joint], self._inv_ds[joint], s, ds)

    def gains(self, s, ds) -> tuple[float, float, float]:
        """K of the three joints for sequences ``s`` and ``ds`` of 3 floats (one compiled call by default)."""
        if self._compiled is not None:
            return self._compiled(*self._arrays, s[0], s[1], s[2], ds[0], ds[1], ds[2])
        return _three_gains(self._values, self.k_max, self._inv_s, self._inv_ds, s[0], s[1], s[2], ds[0], ds[1], ds[2])

    # --- the scikit-fuzzy reference ----------------------------------------------------------------
    def membership_functions(self, points: int = 401):
        """Universes and membership functions of the normalised inputs, built with scikit-fuzzy."""
        import skfuzzy as fuzz

        u = np.linspace(-1.0, 1.0, points)
        s_mf = {
            "NB": fuzz.trimf(u, [-1.0, -1.0, -0.5]),
            "NS": fuzz.trimf(u, [-1.0, -0.5, 0.0]),
            "ZE": fuzz.trimf(u, [-0.5, 0.0, 0.5]),
            "PS": fuzz.trimf(u, [0.0, 0.5, 1.0]),
            "PB": fuzz.trimf(u, [0.5, 1.0, 1.0]),
        }
        ds_mf = {
            "N": fuzz.trimf(u, [-1.0, -1.0, 0.0]),
            "Z": fuzz.trimf(u, [-1.0, 0.0, 1.0]),
            "P": fuzz.trimf(u, [0.0, 1.0, 1.0]),
        }
        return u, s_mf, ds_mf

    def reference(self, joint: int, s: float, ds: float) -> float:
        """Eq. (33) evaluated literally: memberships from scikit-fuzzy, product inference over the 15 rules,
        centre-average of the singletons. Inputs are saturated to the universe first (as the fast path)."""
        import skfuzzy as fuzz

        if not hasattr(self, "_mf_cache"):
            self._mf_cache = self.membership_functions()
        u, s_mf, ds_mf = self._mf_cache
        x = float(np.clip(s / self.s_scale[joint], -1.0, 1.0))
        y = float(np.clip(ds / self.ds_scale[joint], -1.0, 1.0))
        mu_s = {name: float(fuzz.interp_membership(u, mf, x)) for name, mf in s_mf.items()}
        mu_ds = {name: float(fuzz.interp_membership(u, mf, y)) for name, mf in ds_mf.items()}
        num = den = 0.0
        for row, ds_name in zip(self.table, DS_SETS):
            for out, s_name in zip(row, S_SETS):
                w = mu_s[s_name] * mu_ds[ds_name]
                num += self.singletons[out] * w
                den += w
        return self.k_max[joint] * num / den
