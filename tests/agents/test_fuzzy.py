"""The fuzzy gain's fast path against eq. (33) evaluated with scikit-fuzzy, and Table 1's shape."""

import numpy as np
import pytest

from sarf_gym.agents.fuzzy import TABLE_1, FuzzyGain


def test_fast_path_matches_the_scikit_fuzzy_reference_inside_and_outside_the_universes():
    gain = FuzzyGain(k_max=(20.0, 15.0, 8.0), s_scale=(0.3, 0.2, 0.5), ds_scale=(1000.0, 50.0, 5.0))
    rng = np.random.default_rng(0)
    for _ in range(3000):
        j = int(rng.integers(3))
        s = rng.uniform(-3, 3) * gain.s_scale[j]  # two thirds of the samples lie outside the universe
        ds = rng.uniform(-3, 3) * gain.ds_scale[j]
        assert gain.gain(j, s, ds) == pytest.approx(gain.reference(j, s, ds), abs=1e-12)
    # the set peaks themselves, where rules switch
    for s_n in (-1, -0.5, 0, 0.5, 1):
        for ds_n in (-1, 0, 1):
            assert gain.gain(0, s_n * 0.3, ds_n * 1000) == pytest.approx(gain.reference(0, s_n * 0.3, ds_n * 1000), abs=1e-12)


#: the paper's Table 1 as printed (rows ds/dt N, Z, P; columns s NB, NS, ZE, PS, PB), copied here so that a
#: typo in the package's TABLE_1 cannot pass by comparing it with itself
PAPER_TABLE_1 = """
KB KB KM KS KB
KB KM KS KM KB
KB KS KM KB KB
"""


def test_the_table_is_the_papers():
    assert TABLE_1 == tuple(tuple(row.split()) for row in PAPER_TABLE_1.strip().splitlines())


def test_the_table_is_reproduced_at_the_set_peaks():
    gain = FuzzyGain(k_max=10.0, s_scale=1.0, ds_scale=1.0)
    values = {"KS": 0.0, "KM": 5.0, "KB": 10.0}
    for row, ds in zip(TABLE_1, (-1.0, 0.0, 1.0)):
        for entry, s in zip(row, (-1.0, -0.5, 0.0, 0.5, 1.0)):
            assert gain.gain(1, s, ds) == values[entry]


def test_k_vanishes_on_the_surface_and_grows_away_from_it():
    gain = FuzzyGain(k_max=20.0, s_scale=0.3, ds_scale=1000.0)
    assert gain.gain(0, 0.0, 0.0) == 0.0
    along = [gain.gain(0, s, 0.0) for s in np.linspace(0, 0.3, 31)]
    assert all(b >= a for a, b in zip(along, along[1:]))
    assert gain.gain(0, 0.15, 0.0) == pytest.approx(10.0)  # k_max |s| / s_scale near the surface
    assert gain.gain(0, 5.0, 0.0) == 20.0  # saturated beyond the universe


def test_scikit_fuzzy_membership_functions_form_strong_partitions():
    u, s_mf, ds_mf = FuzzyGain(1.0, 1.0, 1.0).membership_functions()
    np.testing.assert_allclose(sum(s_mf.values()), 1.0, atol=1e-12)
    np.testing.assert_allclose(sum(ds_mf.values()), 1.0, atol=1e-12)


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"k_max": -1.0}, "k_max"),
        ({"s_scale": 0.0}, "s_scale"),
        ({"ds_scale": (1, 2)}, "ds_scale"),
        ({"table": (("KB",) * 5,) * 2}, "3 rows"),
        ({"table": (("KX",) * 5,) * 3}, "not output sets"),
    ],
)
def test_bad_parameters(kwargs, match):
    args = {"k_max": 1.0, "s_scale": 1.0, "ds_scale": 1.0, **kwargs}
    with pytest.raises(ValueError, match=match):
        FuzzyGain(**args)


def test_the_compiled_gains_are_the_python_floats_bit_for_bit():
    k_max, s_scale, ds_scale = (20.0, 15.0, 8.0), (0.3, 0.2, 0.5), (1000.0, 50.0, 5.0)
    compiled = FuzzyGain(k_max, s_scale, ds_scale, backend="numba")
    reference = FuzzyGain(k_max, s_scale, ds_scale, backend="numpy")
    assert (compiled.backend, reference.backend) == ("numba", "numpy")
    rng = np.random.default_rng(1)
    peaks = [-1.0, -0.75, -0.5, -0.25, 0.0, 0.25, 0.5, 0.75, 1.0]
    normalised = [(a, b) for a in peaks + [-3.0, 3.0] for b in peaks + [-3.0, 3.0]]  # cell edges and beyond
    normalised += [tuple(v) for v in rng.uniform(-1.5, 1.5, (2000, 2))]
    normalised += [(np.nextafter(-1.0, 0.0), np.nextafter(1.0, 0.0)), (5e-324, -5e-324), (-0.0, 0.0)]
    for k in range(0, len(normalised) - 2, 3):
        triple = normalised[k : k + 3]
        s = [x * sc for (x, _), sc in zip(triple, s_scale)]
        ds = [y * sc for (_, y), sc in zip(triple, ds_scale)]
        got = compiled.gains(s, ds)
        assert got == reference.gains(s, ds) == tuple(reference.gain(j, s[j], ds[j]) for j in range(3))
        assert all(type(v) is float for v in got)


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_a_nan_input_gives_a_nan_gain(backend):
    gain = FuzzyGain(1.0, 1.0, 1.0, backend=backend)
    k = gain.gains([float("nan"), 0.1, 0.2], [0.0, float("nan"), 0.3])
    assert np.isnan(k[0]) and np.isnan(k[1]) and k[2] == gain.gain(2, 0.2, 0.3)
