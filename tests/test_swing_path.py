import numpy as np
import pytest

from pinid.errors import InputError
from pinid.swing_path import SwingPath, compare_orders, fit_swing_path

LEG = 0.95


def _swings(path: SwingPath, count=40, noise_m=0.002, seed=0):
    rng = np.random.default_rng(seed)
    swings = []
    for _ in range(count):
        duration = rng.uniform(0.35, 0.45)
        t = np.linspace(0.0, duration, 21)
        start = (rng.uniform(-0.35, -0.25), rng.uniform(-0.90, -0.86))
        end = (rng.uniform(0.25, 0.35), rng.uniform(-0.90, -0.86))
        x, z = path.evaluate(t / duration, start, end, LEG)
        x = x + rng.normal(0, noise_m, t.size)
        z = z + rng.normal(0, noise_m, t.size)
        x[[0, -1]], z[[0, -1]] = (start[0], end[0]), (start[1], end[1])
        swings.append((t, x, z))
    return swings


def test_fit_recovers_known_polynomial_from_noisy_paths():
    truth = SwingPath((0.2, 0.5, 1.8, -2.1, 0.6), (0.4, 0.3, -1.9, 1.6, -0.4))
    assert sum(truth.forward) == pytest.approx(1.0) and sum(truth.lift) == pytest.approx(0.0)
    fit = fit_swing_path(_swings(truth), LEG, order=5)
    tau = np.linspace(0, 1, 101)
    fitted_forward, fitted_lift = fit.path.shape(tau)
    true_forward, true_lift = truth.shape(tau)
    assert np.max(np.abs(fitted_forward - true_forward)) < 0.01
    assert np.max(np.abs(fitted_lift - true_lift)) * LEG < 0.002  # 2 mm
    assert sum(fit.path.forward) == pytest.approx(1.0, abs=1e-9)
    assert sum(fit.path.lift) == pytest.approx(0.0, abs=1e-9)
    assert fit.rms_x_m < 0.0025 and fit.rms_z_m < 0.0025  # at the noise level


def test_rms_decreases_with_order_and_foot_lifts():
    truth = SwingPath((0.2, 0.5, 1.8, -2.1, 0.6), (0.4, 0.3, -1.9, 1.6, -0.4))
    fits = compare_orders(_swings(truth, noise_m=0.0005), LEG)
    rms = [fits[n].rms_x_m + fits[n].rms_z_m for n in range(1, 7)]
    assert all(b <= a + 1e-9 for a, b in zip(rms, rms[1:], strict=False))
    assert rms[0] > 5 * rms[4]
    _, lift = fits[5].path.shape(0.5)
    assert lift * LEG > 0.02  # the vertical path lifts the foot by centimetres at mid-swing


def test_bad_swing_input():
    with pytest.raises(InputError, match="order"):
        fit_swing_path([(np.arange(3.0), np.zeros(3), np.zeros(3))], LEG, order=0)
    with pytest.raises(InputError, match="swings"):
        fit_swing_path([(np.array([0.0, 0.0, 1.0]), np.zeros(3), np.zeros(3))], LEG)
