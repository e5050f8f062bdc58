"""Each metric against a case computed by hand."""

import numpy as np
import pytest

from sarf_gym.evaluation import metrics as m

DT = 0.5
T = np.arange(6) * DT  # 0, 0.5, ..., 2.5


def col(values):
    """The same signal on all three joints."""
    return np.repeat(np.asarray(values, float)[:, None], 3, axis=1)


def test_rms_and_windows():
    x = col([3, 4, 0, 0, 1, -1])
    np.testing.assert_allclose(m.rms(x), np.sqrt((9 + 16 + 1 + 1) / 6))
    np.testing.assert_allclose(m.rms_after(T, x, 1.0), np.sqrt(2 / 4))  # samples at t = 1, 1.5, 2, 2.5
    np.testing.assert_allclose(m.max_abs_after(T, x, 1.0), 1.0)
    with pytest.raises(ValueError, match="no samples"):
        m.rms_after(T, x, 10.0)


def test_iae_and_ise():
    x = col([1, -2, 0, 0, 0, 0])
    np.testing.assert_allclose(m.iae(x, DT), 1.5)
    np.testing.assert_allclose(m.ise(x, DT), 2.5)


def test_settling_time():
    x = np.array([[1.0, 0.0, 1.0], [0.5, 0.0, 1.0], [0.001, 0.0, 1.0], [0.02, 0.0, 1.0], [0.001, 0.0, 1.0], [0.0, 0.0, 1.0]])
    np.testing.assert_allclose(m.settling_time(T, x, 0.01), [2.0, 0.0, np.inf])


def test_torque_energy_and_saturation():
    tau = col([1, -1, 2, -2, 0, 0])
    np.testing.assert_allclose(m.rms_torque(tau), np.sqrt(10 / 6))
    np.testing.assert_allclose(m.control_energy(tau, DT), 5.0)
    np.testing.assert_allclose(m.saturation_share(tau, (2.0, 2.0, 1.0)), [2 / 6, 2 / 6, 4 / 6])


def test_total_variation_rate():
    tau = col([0, 0, 1, 3, 2, 2])  # after t = 1: 1, 3, 2, 2 -> |2| + |1| + 0 over 1.5 s
    np.testing.assert_allclose(m.torque_total_variation_rate(T, tau, 1.0), 3 / 1.5)


def test_increment_reversal_rate():
    tau = col([0, 1, 0, 1, 1, 0])  # increments +1 -1 +1 0 -1 (0 dropped): signs + - + - -> 3 reversals
    np.testing.assert_allclose(m.increment_reversal_rate(T, tau, 0.0), 3 / 2.5)
    smooth = col([0, 1, 2, 3, 2, 1])
    np.testing.assert_allclose(m.increment_reversal_rate(T, smooth, 0.0), 1 / 2.5)


def test_high_frequency_share():
    t = np.arange(0, 4, 1e-3)
    low = np.sin(2 * np.pi * 1.0 * t)
    high = 0.5 * np.sin(2 * np.pi * 50.0 * t)
    share = m.high_frequency_share(t, np.stack([low, low + high, np.ones_like(t)], 1), cutoff=5.0, t0=0.0)
    np.testing.assert_allclose(share, [0.0, 0.25 / 1.25, 0.0], atol=1e-9)


def test_largest_torque_step():
    tau = np.array([[0.0, 0.0, 0.0], [9.0, 1.0, 0.0], [9.5, 0.0, 0.0], [9.0, 0.0, 0.0], [12.0, 0.0, 0.0], [12.0, 0.0, 0.0]])
    # increments from t >= 0.5: 0.5, -0.5, 3, 0 on joint 1; -1, 0, 0, 0 on joint 2; the 9 at t = 0 is left out
    np.testing.assert_allclose(m.largest_torque_step(T, tau, 0.5), [3.0, 1.0, 0.0])
    np.testing.assert_allclose(m.largest_torque_step(T, tau, 0.0), [9.0, 1.0, 0.0])
    with pytest.raises(ValueError, match="no torque increment"):
        m.largest_torque_step(T, tau, 2.5)


def _synthetic_torques():
    """Three torques of the same slow motion (2 N m at 0.5 Hz, 1 kHz samples over 5 s; TV 4 N m/s, as on the
    slow references): smooth, smooth plus wiggles of at most 0.5 mN m, and a sign law (K sign(s) on a surface
    that crosses zero with noise: real chattering)."""
    t = np.arange(5001) * 1e-3
    smooth = 2.0 * np.sin(np.pi * t)
    rng = np.random.default_rng(0)
    wiggled = smooth + rng.uniform(-5e-4, 5e-4, t.shape)
    surface = 1e-3 * np.sin(2 * np.pi * t) + rng.normal(0.0, 1e-3, t.shape)
    sign_law = smooth + 15.0 * np.sign(surface)
    return t, {
        name: np.repeat(x[:, None], 3, axis=1) for name, x in (("smooth", smooth), ("wiggled", wiggled), ("sign law", sign_law))
    }


def test_significant_reversals_separate_wiggles_from_chattering():
    t, torques = _synthetic_torques()
    old = {name: m.increment_reversal_rate(t, x)[0] for name, x in torques.items()}
    new = {name: m.significant_reversal_rate(t, x)[0] for name, x in torques.items()}
    # the 1e-6 N m tolerance counts sub-millinewton-metre wiggles as chattering ...
    assert old["smooth"] == pytest.approx(1.0, abs=0.3) and old["wiggled"] > 20
    # ... the scale-aware count sees the smooth motion in both, and the sign law's swings
    assert new["smooth"] == pytest.approx(1.0, abs=0.3) and new["wiggled"] == pytest.approx(1.0, abs=0.3)
    assert new["sign law"] > 100 * new["wiggled"]
    # the total variation tells the sizes apart: the wiggles add under 0.1 % to it, the sign law orders more
    tv = {name: m.torque_total_variation_rate(t, x)[0] for name, x in torques.items()}
    assert tv["wiggled"] < 1.5 * tv["smooth"] and tv["sign law"] > 100 * tv["smooth"]


def test_significant_reversals_is_an_episode_metric():
    assert "torque_significant_reversals_per_s" in m.METRIC_UNITS
