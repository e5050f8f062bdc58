"""Both sequential RBF learners through their one interface (update, predict, predict_batch, n_neurons,
last_error), against a least-squares fit of the same basis on known maps; then what only the jointly
least-squares learner promises (its amplitudes are the ridge fit of its kept samples, bounded memory)."""

import numpy as np
import pytest

from sarf_gym.agents.rbf_fuzzy_vsc import GapEkfRBF, GapLsRBF
from sarf_gym.agents.rbf_fuzzy_vsc.gap_ekf_step import numba_available

LEARNERS = {
    "paper": (GapEkfRBF, dict(gamma=0.997)),
    "joint-ls": (GapLsRBF, dict(e_growth=1e-3)),
}
#: what each learner must reach: test MSE at most `factor` times that of the least-squares fit of its own
#: final basis, and below the absolute bounds (1-D map; 3-D plant as a share of the output's variance)
BOUNDS = {
    "paper": dict(factor=10.0, smooth_1d=1e-3, plant_share=1 / 50),
    "joint-ls": dict(factor=10.0, smooth_1d=1e-6, plant_share=1 / 300),
}


def make(name, n_inputs, n_outputs, **kwargs):
    cls, defaults = LEARNERS[name]
    return cls(n_inputs, n_outputs, **{**defaults, **kwargs})


def basis_of(net, x):
    """The learner's own basis at inputs x: its Gaussian units (and its bias unit, if it has one)."""
    d2 = ((x[:, None, :] - net.centres[None]) ** 2).sum(-1)
    phi = np.exp(-d2 / net.widths**2)
    has_bias = isinstance(net, GapLsRBF) or net.use_bias
    return np.hstack([np.ones((len(x), 1)), phi]) if has_bias else phi


def least_squares_reference(net, xs, ys, xt, yt):
    """Test MSE of numpy's least-squares fit of the learner's final basis to its training samples."""
    weights = np.linalg.lstsq(basis_of(net, xs), ys, rcond=1e-12)[0]
    return float(np.mean((basis_of(net, xt) @ weights - yt) ** 2))


def smooth_map(x):
    return np.column_stack([np.sin(2 * np.pi * x[:, 0]) + 0.5, 0.3 + x[:, 0] ** 2])


def narendra_plant(n, seed):
    """Inputs (y_k, y_k-1, u_k), normalised to about [0, 1], and outputs y_k+1 of the known nonlinear plant
    y_k+1 = y_k y_k-1 (y_k + 2.5) / (1 + y_k^2 + y_k-1^2) + u_k (Narendra & Parthasarathy 1990), u uniform."""
    rng = np.random.default_rng(seed)
    y, u = np.zeros(n + 2), rng.uniform(-1, 1, n + 2)
    for k in range(1, n + 1):
        y[k + 1] = y[k] * y[k - 1] * (y[k] + 2.5) / (1 + y[k] ** 2 + y[k - 1] ** 2) + u[k]
    x = np.column_stack([y[1 : n + 1], y[0:n], u[1 : n + 1]])
    return (x + np.array([2.5, 2.5, 1.0])) / np.array([5.0, 5.0, 2.0]), y[2 : n + 2, None]


@pytest.mark.parametrize("name", LEARNERS)
def test_a_smooth_1d_map_against_least_squares_of_the_same_basis(name):
    rng = np.random.default_rng(0)
    xs = rng.uniform(0, 1, (4000, 1))
    ys = smooth_map(xs)
    net = make(name, 1, 2, **({"e_growth": 1e-4} if name == "joint-ls" else {}))
    for x, y in zip(xs, ys):
        net.update(x, y)
    xt = np.linspace(0, 1, 501)[:, None]
    yt = smooth_map(xt)
    mse = float(np.mean((net.predict_batch(xt) - yt) ** 2))
    reference = least_squares_reference(net, xs, ys, xt, yt)
    assert 3 <= net.n_neurons <= 40
    assert mse <= BOUNDS[name]["factor"] * reference
    assert mse <= BOUNDS[name]["smooth_1d"]


@pytest.mark.parametrize("name", LEARNERS)
def test_online_identification_of_a_known_3d_nonlinear_plant(name):
    xs, ys = narendra_plant(6000, seed=1)
    net = make(name, 3, 1)
    errors = []
    for x, y in zip(xs, ys):
        net.update(x, y)
        errors.append(float(net.last_error[0]) ** 2)
    xt, yt = narendra_plant(2000, seed=2)  # a fresh run of the plant: held-out data
    mse = float(np.mean((net.predict_batch(xt) - yt) ** 2))
    assert np.mean(errors[-500:]) < np.mean(errors[:500]) / 10  # the one-step prediction improves online
    assert mse <= BOUNDS[name]["plant_share"] * float(np.var(yt))
    assert mse <= BOUNDS[name]["factor"] * least_squares_reference(net, xs, ys, xt, yt)


@pytest.mark.parametrize("name", LEARNERS)
def test_update_returns_the_posterior_and_records_the_prior_error(name):
    net = make(name, 1, 2)
    rng = np.random.default_rng(4)
    for x in rng.uniform(0, 1, (300, 1)):
        y = smooth_map(x[None])[0]
        before = net.predict(x)
        post = net.update(x, y)
        np.testing.assert_allclose(net.last_error, y - before, atol=1e-12)
        np.testing.assert_allclose(post, net.predict(x), atol=1e-9)
        np.testing.assert_array_equal(net.predict_unchecked(x), net.predict(x))  # the controller's hot path
        prior_sq, posterior_sq = net.last_squared_errors
        assert prior_sq == pytest.approx(float(net.last_error @ net.last_error), abs=1e-15)
        assert posterior_sq == pytest.approx(float((y - post) @ (y - post)), abs=1e-12)


@pytest.mark.parametrize("name", LEARNERS)
def test_same_samples_same_network(name):
    xs, ys = narendra_plant(1500, seed=3)
    a, b = make(name, 3, 1), make(name, 3, 1)
    for x, y in zip(xs, ys):
        np.testing.assert_array_equal(a.update(x, y), b.update(x, y))
    assert a.n_neurons == b.n_neurons and a.events == b.events


@pytest.mark.parametrize("name", LEARNERS)
def test_max_neurons_caps_growth(name):
    xs, ys = narendra_plant(2000, seed=6)
    net = make(name, 3, 1, max_neurons=5)
    for x, y in zip(xs, ys):
        net.update(x, y)
    assert net.n_neurons == 5


@pytest.mark.skipif(not numba_available(), reason="numba not installed")
@pytest.mark.parametrize("name", LEARNERS)
def test_compiled_step_equals_the_numpy_reference(name):
    xs, ys = narendra_plant(2000, seed=5)
    a, b = make(name, 3, 1, backend="numpy"), make(name, 3, 1, backend="numba")
    # the two transcriptions sum in different orders; the joint-ls covariance of a few dozen overlapping
    # units (condition number ~1e8) carries that round-off to ~1e-7 of the output within 2000 steps
    rtol = 1e-10 if name == "paper" else 1e-6
    for x, y in zip(xs, ys):
        np.testing.assert_allclose(a.update(x, y), b.update(x, y), rtol=rtol, atol=rtol)
        np.testing.assert_allclose(a.last_squared_errors, b.last_squared_errors, rtol=0, atol=rtol)
    assert a.events == b.events
    np.testing.assert_allclose(a.predict_batch(xs), b.predict_batch(xs), rtol=rtol, atol=rtol)


@pytest.mark.parametrize("name", LEARNERS)
@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"n_inputs": 0}, "n_inputs must be an integer >= 1, got 0"),
        ({"r": 0.0}, "r must be a finite number > 0, got 0.0"),
        ({"gamma": 1.5}, "gamma must lie in"),
        ({"eps_min": 2.0}, r"eps_min \(2.0\) must not exceed"),
        ({"backend": "cuda"}, r"backend must be one of \['auto', 'numba', 'numpy'\], got 'cuda'"),
        ({"max_neurons": 0}, "max_neurons must be None or an integer >= 1, got 0"),
        ({"influence_exponent": -1.0}, "influence_exponent must be"),
    ],
)
def test_bad_settings_are_errors_that_name_the_value(name, kwargs, match):
    args = {"n_inputs": 2, "n_outputs": 1, **kwargs}
    cls, _ = LEARNERS[name]
    with pytest.raises(ValueError, match=match):
        cls(**args)


@pytest.mark.parametrize("name", LEARNERS)
def test_bad_samples_are_clear_errors(name):
    net = make(name, 2, 1)
    with pytest.raises(ValueError, match=r"x must have shape \(2,\)"):
        net.update([0.1, 0.2, 0.3], [1.0])
    with pytest.raises(ValueError, match="y must be finite"):
        net.update([0.1, 0.2], [np.nan])
    with pytest.raises(ValueError, match="x must be finite"):
        net.predict([np.inf, 0.0])
    assert net.n_samples == 0  # nothing was learned from the bad samples


# --- the jointly least-squares learner ------------------------------------------------------------------
def assert_is_the_ridge_fit(net, xs, ys, rtol):
    """The learner's outputs on ``xs`` equal those of the ridge fit ``W = A^-1 F^T Y / r``,
    ``A = F^T F / r + I / p0``, of its basis (bias first) to ``(xs, ys)``, to ``rtol`` of the outputs' scale.
    Outputs, not amplitudes: the overlapping units make the amplitudes ill-conditioned (they agree to
    about 1e-5 only)."""
    f = net.basis(xs)
    a = f.T @ f / net.r + np.eye(f.shape[1]) / net.p0
    reference = f @ np.linalg.solve(a, f.T @ ys / net.r)
    np.testing.assert_allclose(net.predict_batch(xs), reference, rtol=0, atol=rtol * np.abs(ys).max())


def test_joint_ls_amplitudes_are_the_ridge_fit_of_the_kept_samples():
    xs, ys = narendra_plant(2000, seed=7)
    net = GapLsRBF(3, 1, e_growth=1e-3, memory=5000)  # keeps every sample
    for x, y in zip(xs, ys):
        net.update(x, y)
    kept_x, kept_y = net.kept_samples()
    np.testing.assert_array_equal(kept_x, xs)
    assert net.n_neurons >= 10
    # round-off of the refit and of the recursive steps since, grown by the covariance's condition (~1e8)
    assert_is_the_ridge_fit(net, xs, ys, rtol=1e-6)


def test_joint_ls_refits_at_growth_on_the_bounded_buffer():
    xs, ys = narendra_plant(2500, seed=8)
    net = GapLsRBF(3, 1, e_growth=1e-3, memory=500)
    sizes = []
    for x, y in zip(xs, ys):
        net.update(x, y)
        if net.last_structure_change:  # just refitted: exactly the ridge fit of the last 500 samples
            kept_x, kept_y = net.kept_samples()
            assert len(kept_x) == min(net.n_samples, 500)
            assert_is_the_ridge_fit(net, kept_x, kept_y, rtol=1e-6)
        sizes.append(net._buf_x.shape[0])
    assert net.n_grown > 10 and set(sizes) == {500}  # memory bounded: the buffer never grew
    np.testing.assert_array_equal(net.kept_samples()[0], xs[-500:])
    # the statistics kept up to date through 2000 overwrites are those of the last 500 samples
    f = net.basis(xs[-500:])
    nb = f.shape[1]
    np.testing.assert_allclose(net._stats[:nb, :nb], f.T @ f, rtol=0, atol=1e-9 * 500)
    np.testing.assert_allclose(net._stats[:nb, net._stats.shape[0] :], f.T @ ys[-500:], rtol=0, atol=1e-9 * 500)


def test_joint_ls_covariance_stays_symmetric_positive_definite():
    xs, ys = narendra_plant(6000, seed=9)
    net = GapLsRBF(3, 1, e_growth=1e-3, memory=1000)
    for x, y in zip(xs, ys):
        net.update(x, y)
    p = net.covariance
    np.testing.assert_allclose(p, p.T, rtol=0, atol=1e-12 * np.abs(p).max())
    assert np.linalg.eigvalsh(0.5 * (p + p.T)).min() > 0


def test_joint_ls_learns_from_direct_samples_only():
    with pytest.raises(ValueError, match="output_map must be None"):
        GapLsRBF(2, 1).update([0.1, 0.2], [1.0], output_map=np.ones((1, 1)))
