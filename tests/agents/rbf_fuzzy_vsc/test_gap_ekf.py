"""The GAP-EKF learner on cases of its own: it grows, prunes, converges; the corrected pruning rule beats
the printed one; the compiled step equals the numpy reference."""

import numpy as np
import pytest

from sarf_gym.agents.rbf_fuzzy_vsc import GapEkfRBF
from sarf_gym.agents.rbf_fuzzy_vsc.gap_ekf_step import numba_available


def target(x):
    return np.array([np.sin(2 * np.pi * x[0]) * np.cos(np.pi * x[1]), x[0] ** 2 + 0.5 * x[1]])


def train_function(pruning="corrected", backend="auto", n=4000, seed=0):
    rng = np.random.default_rng(seed)
    net = GapEkfRBF(2, 2, gamma=0.997, pruning=pruning, backend=backend)
    for x in rng.uniform(0, 1, (n, 2)):
        net.update(x, target(x))
    xt = rng.uniform(0, 1, (2000, 2))
    mse = float(np.mean((net.predict_batch(xt) - np.array([target(x) for x in xt])) ** 2))
    return net, mse


def test_function_approximation_grows_and_converges():
    net, mse = train_function()
    assert 10 <= net.n_neurons <= 200
    assert net.n_grown >= net.n_neurons
    assert mse < 1e-3
    variance = np.var([target(x) for x in np.random.default_rng(1).uniform(0, 1, (2000, 2))], axis=0).mean()
    assert mse < variance / 100  # far better than predicting the mean


def test_corrected_pruning_beats_the_printed_rule():
    good, mse_good = train_function("corrected")
    bad, mse_bad = train_function("printed")
    assert mse_good < mse_bad / 10
    # the printed rule removes the useful neurons: it adds and deletes continuously
    assert bad.n_pruned > 20 * max(good.n_pruned, 1)
    assert bad.n_grown > 10 * good.n_grown


def test_neurons_that_lose_their_influence_are_pruned():
    net = GapEkfRBF(1, 1, gamma=0.99, e_prune=1e-3)
    rng = np.random.default_rng(2)
    for x in rng.uniform(0, 1, 500):
        net.update([x], [np.sin(6 * x)])
    grown = net.n_neurons
    assert grown >= 3
    peak = grown
    for x in rng.uniform(0, 1, 3000):  # the target vanishes: amplitudes decay, influences fall
        net.update([x], [0.0])
        peak = max(peak, net.n_neurons)
    assert net.n_pruned > 0 and net.n_neurons < peak
    assert [e.kind for e in net.events].count("prune") == net.n_pruned
    assert abs(float(net.predict([0.5])[0])) < 0.05


def test_online_identification_of_a_nonlinear_dynamic_system():
    # the MRAN benchmark plant y(k+1) = y(k) / (1 + y(k)^2) + u(k)^3, identified one sample at a time
    rng = np.random.default_rng(3)
    net = GapEkfRBF(2, 1, gamma=0.995, e_growth=1e-3)
    y = 0.0
    errors, outputs = [], []
    for k in range(5000):
        u = np.sin(2 * np.pi * k / 250) * 0.8 + 0.1 * rng.standard_normal()
        y_next = y / (1 + y * y) + u**3
        x = np.array([(y + 2) / 4, (u + 1.5) / 3])  # normalised to about [0, 1]
        net.update(x, [y_next])
        errors.append(float(net.last_error[0]) ** 2)
        outputs.append(y_next)
        y = y_next
    early, late = np.mean(errors[:500]), np.mean(errors[-500:])
    assert late < early / 10
    assert late < np.var(outputs) / 100  # one-step prediction explains > 99 % of the variance


def test_update_returns_the_posterior_output_and_records_the_prior_error():
    net = GapEkfRBF(2, 2)
    rng = np.random.default_rng(4)
    for x in rng.uniform(0, 1, (300, 2)):
        before = net.predict(x)
        post = net.update(x, target(x))
        np.testing.assert_allclose(net.last_error, target(x) - before, atol=1e-12)
        np.testing.assert_allclose(post, net.predict(x), atol=1e-12)


def test_covariance_blocks_stay_symmetric_positive_definite():
    net, _ = train_function(n=1500)
    p = net._p[: net.n_neurons]
    assert p.shape == (net.n_neurons, net.z, net.z)
    np.testing.assert_array_equal(p, np.swapaxes(p, 1, 2))
    assert np.linalg.eigvalsh(p).min() > 0


@pytest.mark.skipif(not numba_available(), reason="numba not installed")
def test_numba_step_equals_the_numpy_reference():
    rng = np.random.default_rng(5)
    a = GapEkfRBF(2, 2, gamma=0.997, backend="numpy")
    b = GapEkfRBF(2, 2, gamma=0.997, backend="numba")
    for pruning in ("corrected", "printed"):
        a.pruning = b.pruning = pruning
        for x in rng.uniform(0, 1, (1500, 2)):
            pa = a.update(x, target(x))
            pb = b.update(x, target(x))
            np.testing.assert_allclose(pa, pb, rtol=1e-10, atol=1e-10)
    assert a.events == b.events
    np.testing.assert_allclose(a.centres, b.centres, rtol=1e-9, atol=1e-10)
    np.testing.assert_allclose(a.widths, b.widths, rtol=1e-9, atol=1e-10)
    np.testing.assert_allclose(a.weights, b.weights, rtol=1e-9, atol=1e-10)


@pytest.mark.skipif(not numba_available(), reason="numba not installed")
@pytest.mark.parametrize("n", [0, 1, 4, 37])
def test_the_compiled_prediction_equals_the_numpy_reference(n):
    from sarf_gym.agents.rbf_fuzzy_vsc.gap_ekf_step import compiled_predict, predict_numpy

    rng = np.random.default_rng(n)
    cap, nx, ny = 40, 6, 3
    mu, sigma, a = rng.uniform(0, 1, (cap, nx)), rng.uniform(0.2, 1.0, cap), rng.normal(0, 2, (cap, ny))
    bias = rng.normal(0, 1, ny)
    for x in rng.uniform(-0.5, 1.5, (50, nx)):
        got = compiled_predict()(mu, sigma, a, bias, n, x)
        np.testing.assert_allclose(got, predict_numpy(mu, sigma, a, bias, n, x), rtol=1e-13, atol=1e-14)
        assert not np.shares_memory(got, bias)  # a new array, as numpy's: callers keep earlier outputs
    # and the networks of either backend predict alike once they have learned
    nets = [GapEkfRBF(2, 2, gamma=0.997, backend=backend) for backend in ("numpy", "numba")]
    assert nets[0]._predict is predict_numpy and nets[1]._predict is compiled_predict()
    for x in rng.uniform(0, 1, (300, 2)):
        for net in nets:
            net.update(x, target(x))
    for x in rng.uniform(0, 1, (20, 2)):
        np.testing.assert_allclose(nets[1].predict(x), nets[0].predict(x), rtol=1e-9, atol=1e-10)


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"n_inputs": 0}, "n_inputs"),
        ({"r": 0.0}, "r must be"),
        ({"gamma": 1.5}, "gamma"),
        ({"eps_min": 2.0}, "eps_min"),
        ({"pruning": "never"}, "pruning"),
        ({"backend": "cuda"}, "backend"),
        ({"max_neurons": 0}, "max_neurons"),
    ],
)
def test_bad_hyperparameters_are_named(kwargs, match):
    args = {"n_inputs": 2, "n_outputs": 1, **kwargs}
    with pytest.raises(ValueError, match=match):
        GapEkfRBF(**args)


def test_bad_samples_are_clear_errors():
    net = GapEkfRBF(2, 1)
    with pytest.raises(ValueError, match=r"x must have shape \(2,\)"):
        net.update([0.1, 0.2, 0.3], [1.0])
    with pytest.raises(ValueError, match="y must be finite"):
        net.update([0.1, 0.2], [np.nan])
    with pytest.raises(ValueError, match="x must be finite"):
        net.predict([np.inf, 0.0])


def test_max_neurons_caps_growth():
    rng = np.random.default_rng(6)
    net = GapEkfRBF(2, 2, gamma=0.99, max_neurons=5)
    for x in rng.uniform(0, 1, (2000, 2)):
        net.update(x, target(x))
    assert net.n_neurons <= 5


def projected_samples(n, seed):
    """Samples of f seen only through a random known map each time: y = h f(x), h of shape (1, 2)."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        x = rng.uniform(0, 1, 2)
        h = rng.normal(size=(1, 2))
        yield x, h, h @ target(x)


def test_learning_through_an_output_map_recovers_the_function():
    net = GapEkfRBF(2, 2, gamma=0.997)
    for x, h, y in projected_samples(6000, 7):
        net.update(x, y, output_map=h)
    xt = np.random.default_rng(8).uniform(0, 1, (1000, 2))
    mse = np.mean((net.predict_batch(xt) - np.array([target(x) for x in xt])) ** 2)
    assert mse < 5e-3  # both outputs, though each sample showed only one random combination of them
    with pytest.raises(ValueError, match="output_map"):
        net.update([0.1, 0.2], [1.0], output_map=np.ones((1, 3)))


def test_an_unexcited_output_map_does_not_blow_up_a_new_neuron():
    net = GapEkfRBF(1, 2)
    post = net.update([0.5], [3.0], output_map=np.array([[1e-9, 0.0]]))
    assert np.all(np.abs(post) < 1e-6)  # least squares would have set 3e9


@pytest.mark.skipif(not numba_available(), reason="numba not installed")
def test_numba_step_equals_the_numpy_reference_through_an_output_map():
    a = GapEkfRBF(2, 2, gamma=0.997, backend="numpy")
    b = GapEkfRBF(2, 2, gamma=0.997, backend="numba")
    for x, h, y in projected_samples(1500, 9):
        np.testing.assert_allclose(a.update(x, y, output_map=h), b.update(x, y, output_map=h), rtol=1e-10, atol=1e-10)
    assert a.events == b.events


def test_the_bias_unit_carries_a_constant_target():
    # constant targets (like M22 = c, M33 = m3, G3): the bias learns them from the first sample, everywhere;
    # without it the paper's first neuron carries them, and its bump falls to zero away from the data
    rng = np.random.default_rng(10)
    y = np.array([0.49, -0.3])
    with_bias, without = GapEkfRBF(1, 2, gamma=0.997, bias=True), GapEkfRBF(1, 2, gamma=0.997)
    for x in rng.uniform(0.2, 0.8, (500, 1)):
        with_bias.update(x, y)
        without.update(x, y)
    assert with_bias.n_neurons == 0 and without.n_neurons >= 1
    np.testing.assert_allclose(with_bias.bias, y, rtol=1e-6)
    np.testing.assert_allclose(with_bias.predict([10.0]), y, rtol=1e-6)
    np.testing.assert_allclose(without.predict([10.0]), 0.0, atol=1e-9)


def test_the_influence_exponent_decides_whether_a_neuron_grows_next_to_a_wide_one():
    # the closed loop's starvation: a wide first neuron (kappa eps_max = 0.87) and a sample 0.12 away in a
    # 3-D input space with an error of 0.05. With the paper's exponent Nx = 3 the new neuron's share is
    # (1.8 * 0.87 * 0.12)^3 / ((1.8 * 0.87)^3 + ...) = 0.0017, its influence 8.6e-5 < e_growth = 1e-3;
    # with exponent 1 the share is 0.107 and the neuron is born.
    x0 = np.array([0.5, 0.5, 0.5])
    grown = {}
    for exponent in (None, 1):
        net = GapEkfRBF(3, 1, eps_max=1.0, eps_min=0.05, gamma=0.9, influence_exponent=exponent)
        for _ in range(40):  # the threshold falls to eps_min; at its centre the neuron keeps its width
            net.update(x0, [0.2])
        np.testing.assert_allclose(net.widths, [0.87])
        x1 = x0 + np.array([0.12, 0.0, 0.0])
        net.update(x1, net.predict(x1) + 0.05)
        grown[exponent] = net.n_neurons
    assert grown == {None: 1, 1: 2}


@pytest.mark.skipif(not numba_available(), reason="numba not installed")
def test_numba_step_equals_the_numpy_reference_with_the_departures():
    rng = np.random.default_rng(11)
    kwargs = dict(gamma=0.997, eps_max=0.3, bias=True, influence_exponent=1)
    a, b = GapEkfRBF(2, 2, backend="numpy", **kwargs), GapEkfRBF(2, 2, backend="numba", **kwargs)
    for x in rng.uniform(0, 1, (100, 2)):  # a constant target first: the bias alone, no neuron
        np.testing.assert_allclose(a.update(x, [0.3, -0.2]), b.update(x, [0.3, -0.2]), rtol=1e-12, atol=1e-12)
    assert a.n_neurons == b.n_neurons == 0
    for x in rng.uniform(0, 1, (1500, 2)):
        np.testing.assert_allclose(a.update(x, target(x)), b.update(x, target(x)), rtol=1e-10, atol=1e-10)
    assert a.events == b.events
    np.testing.assert_allclose(a.bias, b.bias, rtol=1e-9, atol=1e-10)
    for x, h, y in projected_samples(500, 12):
        np.testing.assert_allclose(a.update(x, y, output_map=h), b.update(x, y, output_map=h), rtol=1e-9, atol=1e-9)


def ekf_step_by_hand(a, mu, sigma, p, x, y, r_noise, q0):
    """One adjust step of a single neuron written out from eqs. (22)-(25) (corrected), with numpy's linear
    algebra: w = [a, mu, sigma], B^T = d yhat / d w, K = P B (R I + B^T P B)^-1, w += K e,
    P = (I - K B^T) P + q0 I, then symmetrised."""
    diff = x - mu
    d2 = float(diff @ diff)
    phi = np.exp(-d2 / sigma**2)
    e = y - a * phi
    bt = np.hstack([phi * np.eye(len(a)), np.outer(a, 2 * phi * diff / sigma**2), (a * 2 * phi * d2 / sigma**3)[:, None]])
    k = p @ bt.T @ np.linalg.inv(r_noise * np.eye(len(a)) + bt @ p @ bt.T)
    w = np.concatenate([a, mu, [sigma]]) + k @ e
    p_new = (np.eye(len(w)) - k @ bt) @ p + q0 * np.eye(len(w))
    return w, 0.5 * (p_new + p_new.T)


@pytest.mark.parametrize(
    "backend", ["numpy", pytest.param("numba", marks=pytest.mark.skipif(not numba_available(), reason="numba not installed"))]
)
def test_one_adjust_step_is_the_ekf_update_written_out(backend):
    """The EKF arithmetic itself, not one transcription against the other: a half Kalman correction or a
    missing covariance shrink passes the convergence tests but not this."""
    net = GapEkfRBF(2, 2, eps_max=1.0, gamma=0.999, kappa=0.87, r=0.05, q0=1e-3, backend=backend)
    x0, y0 = np.array([0.4, 0.6]), np.array([0.7, -0.3])
    net.update(x0, y0)  # the first neuron: a = y0, mu = x0, sigma = kappa eps_max, P = p0 I
    x1, y1 = np.array([0.55, 0.5]), np.array([0.2, 0.4])  # 0.18 away, inside eps_n: the nearest neuron adjusts
    w, p = ekf_step_by_hand(y0, x0, 0.87, np.eye(5), x1, y1, 0.05, 1e-3)  # z = 2 + 2 + 1
    net.update(x1, y1)
    assert [event.kind for event in net.events] == ["grow"]  # the first neuron's, no other
    np.testing.assert_allclose(net.weights[0], w[:2], rtol=0, atol=1e-12)
    np.testing.assert_allclose(net.centres[0], w[2:4], rtol=0, atol=1e-12)
    np.testing.assert_allclose(net.widths[0], w[4], rtol=0, atol=1e-12)
    np.testing.assert_allclose(net._p[0], p, rtol=0, atol=1e-12)
    assert np.abs(w[:2] - y0).max() > 0.05  # the step is not a small one that a wrong gain would also pass


@pytest.mark.parametrize(
    "backend", ["numpy", pytest.param("numba", marks=pytest.mark.skipif(not numba_available(), reason="numba not installed"))]
)
def test_the_growth_criterion_counts_the_new_neurons_volume_in_the_sum(backend):
    """Eq. (18): |e| V_new / (sum_k V_k + V_new) > e_growth. A sample at d = eps_max from one neuron of
    width kappa eps_max gives V_new = V_1 (exponent 1), so the share is |e| / 2 = 0.5 with |e| = 1 (without
    V_new in the sum it would be 1): the neuron is born for e_growth 0.4, not for 0.75."""
    grown = {}
    for e_growth in (0.4, 0.75):
        net = GapEkfRBF(
            1, 1, eps_max=0.5, eps_min=0.1, gamma=0.999, kappa=0.8, e_growth=e_growth, influence_exponent=1, backend=backend
        )
        net.update([0.0], [0.0])
        net.update([0.5], [1.0])  # d = 0.5 = eps_max > eps_n, error 1
        grown[e_growth] = net.n_neurons
    assert grown == {0.4: 2, 0.75: 1}


@pytest.mark.parametrize(
    "backend", ["numpy", pytest.param("numba", marks=pytest.mark.skipif(not numba_available(), reason="numba not installed"))]
)
def test_with_the_shape_fixed_a_step_is_the_kalman_filter_of_the_amplitude(backend):
    """adapt_shape=False (the measured loop's): the step sees only d yhat / d a = phi, so it is the linear
    Kalman filter of the amplitude; the centre and width keep the values growth gave them, to the bit."""
    net = GapEkfRBF(2, 2, eps_max=1.0, gamma=0.999, kappa=0.87, r=0.05, q0=1e-3, adapt_shape=False, backend=backend)
    x0, y0 = np.array([0.4, 0.6]), np.array([0.7, -0.3])
    net.update(x0, y0)
    x1, y1 = np.array([0.55, 0.5]), np.array([0.2, 0.4])
    phi = np.exp(-float((x1 - x0) @ (x1 - x0)) / 0.87**2)
    gain = phi / (0.05 + phi * phi)  # P = I: K = P phi (R + phi^2 P)^-1, per output
    net.update(x1, y1)
    np.testing.assert_allclose(net.weights[0], y0 + gain * (y1 - phi * y0), rtol=0, atol=1e-12)
    assert net.centres[0].tolist() == x0.tolist() and net.widths[0] == 0.87
    np.testing.assert_allclose(net._p[0][:2, :2], (1 - gain * phi + 1e-3) * np.eye(2), rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="adapt_shape must be True or False, got 0"):
        GapEkfRBF(2, 2, adapt_shape=0)


@pytest.mark.skipif(not numba_available(), reason="numba not installed")
def test_numba_step_equals_the_numpy_reference_with_the_shape_fixed():
    a = GapEkfRBF(2, 2, gamma=0.997, adapt_shape=False, backend="numpy")
    b = GapEkfRBF(2, 2, gamma=0.997, adapt_shape=False, backend="numba")
    xs = []
    for x, h, y in projected_samples(1500, 13):
        xs.append(tuple(x))
        np.testing.assert_allclose(a.update(x, y, output_map=h), b.update(x, y, output_map=h), rtol=1e-10, atol=1e-10)
    assert a.events == b.events and a.n_neurons > 3
    np.testing.assert_array_equal(a.centres, b.centres)
    np.testing.assert_array_equal(a.widths, b.widths)
    # every neuron kept the centre it was grown with: the sample that grew it, to the bit
    grown_at = {xs[event.sample - 1] for event in a.events if event.kind == "grow"}
    assert {tuple(c) for c in a.centres} <= grown_at
