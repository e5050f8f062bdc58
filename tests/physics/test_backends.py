"""One backend rule (:func:`sarf_gym.physics.backends.resolve_backend`), the same answer at every site that has both."""

import sys

import pytest

from sarf_gym.agents.fuzzy import FuzzyGain
from sarf_gym.agents.rbf_fuzzy_vsc import GapEkfRBF, GapLsRBF
from sarf_gym.envs.scara_rrp import ScaraRRPEnv
from sarf_gym.envs.scara_rrp_vector import ScaraRRPVectorEnv
from sarf_gym.physics import backends

SITES = {
    "single env": lambda backend: ScaraRRPEnv(backend=backend).backend,
    "batched env": lambda backend: ScaraRRPVectorEnv(2, backend=backend).backend,
    "GapEkfRBF": lambda backend: GapEkfRBF(2, 1, backend=backend).backend,
    "GapLsRBF": lambda backend: GapLsRBF(2, 1, backend=backend).backend,
    "FuzzyGain": lambda backend: FuzzyGain(1.0, 1.0, 1.0, backend=backend).backend,
}


def without_numba(monkeypatch):
    monkeypatch.setitem(sys.modules, "numba", None)  # `import numba` now raises ImportError
    assert not backends.numba_available()


@pytest.mark.parametrize("backend, expected", [("auto", "numba"), ("numba", "numba"), ("numpy", "numpy")])
def test_the_rule_with_numba(backend, expected):
    assert backends.numba_available()  # a core dependency
    assert backends.resolve_backend(backend) == expected


def test_the_rule_without_numba(monkeypatch):
    without_numba(monkeypatch)
    assert backends.resolve_backend("auto") == "numpy"
    assert backends.resolve_backend("numpy") == "numpy"
    with pytest.raises(ImportError, match="backend='numba' needs numba: pip install numba"):
        backends.resolve_backend("numba")


@pytest.mark.parametrize("bad", ["gpu", "", "NUMBA", None, 1, ["numba"]])
def test_a_bad_backend_is_named(bad):
    with pytest.raises(ValueError) as error:
        backends.resolve_backend(bad)
    assert str(error.value) == f"backend must be one of ['auto', 'numba', 'numpy'], got {bad!r}"


@pytest.mark.parametrize("site", SITES)
@pytest.mark.parametrize("backend", backends.BACKENDS)
def test_every_site_follows_the_rule(site, backend):
    assert SITES[site](backend) == backends.resolve_backend(backend)


@pytest.mark.parametrize("site", SITES)
def test_every_site_follows_the_rule_without_numba(site, monkeypatch):
    without_numba(monkeypatch)
    assert SITES[site]("auto") == "numpy" == SITES[site]("numpy")
    with pytest.raises(ImportError, match="pip install numba"):
        SITES[site]("numba")


@pytest.mark.parametrize("site", SITES)
def test_every_site_refuses_a_bad_backend_alike(site):
    with pytest.raises(ValueError, match=r"backend must be one of \['auto', 'numba', 'numpy'\], got 'cuda'"):
        SITES[site]("cuda")
