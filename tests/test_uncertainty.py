"""Linearised standard errors of least-squares NLP estimates (pinid.identification.uncertainty)."""

import casadi as ca
import numpy as np
import pytest

from backends import NLP, get_backend
from pinid.errors import InputError, PinidError
from pinid.identification.uncertainty import least_squares_covariance


def _line_fit_nlp(t, y, lower_slope=-np.inf):
    """Fit y ≈ a + b·t with an auxiliary unknown c = a + 2b tied by an equality constraint."""
    x = ca.SX.sym("x", 3)
    a, b, c = x[0], x[1], x[2]
    residuals = a + b * ca.DM(t) - ca.DM(y)
    return NLP(x=x, f=ca.sumsqr(residuals), g=c - a - 2 * b, lbg=[0.0], ubg=[0.0],
               lbx=[-np.inf, lower_slope, -np.inf], ubx=[np.inf] * 3, x0=[0.0, 0.0, 0.0],
               residuals=residuals)


def test_covariance_matches_ordinary_least_squares():
    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 4.0, 40)
    sigma = 0.3
    y = 1.0 + 0.5 * t + rng.normal(0.0, sigma, t.size)
    nlp = _line_fit_nlp(t, y)
    solution = get_backend("ipopt").solve(nlp)
    covariance = least_squares_covariance(nlp, solution.x, [0, 1, 2], sigma)
    design = np.column_stack([np.ones_like(t), t])
    expected_ab = sigma**2 * np.linalg.inv(design.T @ design)
    np.testing.assert_allclose(covariance[:2, :2], expected_ab, rtol=1e-6)
    # c = a + 2b: its variance follows from the constraint.
    weights = np.array([1.0, 2.0])
    np.testing.assert_allclose(covariance[2, 2], weights @ expected_ab @ weights, rtol=1e-6)


def test_covariance_matches_monte_carlo_spread():
    """The formula predicts the scatter of repeated fits to fresh noise (within 15 %)."""
    rng = np.random.default_rng(4)
    t = np.linspace(0.0, 4.0, 30)
    sigma = 0.2
    slopes = []
    for _ in range(200):
        y = 1.0 + 0.5 * t + rng.normal(0.0, sigma, t.size)
        slopes.append(np.polyfit(t, y, 1)[0])
    nlp = _line_fit_nlp(t, 1.0 + 0.5 * t)
    predicted = np.sqrt(least_squares_covariance(nlp, [1.0, 0.5, 2.0], [1], sigma)[0, 0])
    assert predicted == pytest.approx(np.std(slopes), rel=0.15)


def test_a_variable_held_fixed_counts_as_on_its_bound():
    t = np.linspace(0.0, 1.0, 10)
    nlp = _line_fit_nlp(t, 1.0 - t)
    solution = get_backend("ipopt").solve(nlp)
    free = least_squares_covariance(nlp, solution.x, [0, 1], 0.1)
    held = least_squares_covariance(nlp, solution.x, [0, 1], 0.1, fixed=[1])
    assert free[1, 1] > 0 and held[1, 1] == 0.0 and held[0, 1] == 0.0
    assert held[0, 0] == pytest.approx(0.1**2 / t.size, rel=1e-6)  # the mean alone
    with pytest.raises(InputError, match="fixed"):
        least_squares_covariance(nlp, solution.x, [0], 0.1, fixed=[3])


def test_a_variable_on_its_bound_has_zero_variance():
    t = np.linspace(0.0, 1.0, 10)
    nlp = _line_fit_nlp(t, 1.0 - t, lower_slope=0.0)  # the best slope (−1) is cut off at 0
    solution = get_backend("ipopt").solve(nlp)
    covariance = least_squares_covariance(nlp, solution.x, [0, 1], 0.1)
    assert covariance[1, 1] == 0.0
    assert covariance[0, 0] == pytest.approx(0.1**2 / t.size, rel=1e-6)


def test_an_nlp_without_residuals_is_refused():
    x = ca.SX.sym("x")
    nlp = NLP(x=x, f=x**2, g=ca.SX(0, 1), lbx=[-1.0], ubx=[1.0], x0=[0.0], lbg=[], ubg=[])
    with pytest.raises(InputError, match="residuals"):
        least_squares_covariance(nlp, [0.0], [0], 1.0)


def test_dependent_active_constraints_are_a_clear_error():
    x = ca.SX.sym("x", 2)
    residuals = x - ca.DM([1.0, 2.0])
    nlp = NLP(x=x, f=ca.sumsqr(residuals), g=ca.vertcat(x[0] + x[1], 2 * x[0] + 2 * x[1]),
              lbg=[3.0, 6.0], ubg=[3.0, 6.0], lbx=[-10.0, -10.0], ubx=[10.0, 10.0],
              x0=[1.0, 2.0], residuals=residuals)
    with pytest.raises(PinidError, match="singular"):
        least_squares_covariance(nlp, [1.0, 2.0], [0], 0.1)


@pytest.mark.parametrize("phase_knots", [False, True, None])
def test_expected_errors_use_the_trials_own_torque_knots(monkeypatch, phase_knots):
    """The truth lies in the model class only if the standard errors are computed with the
    knots the trial was made with."""
    from types import SimpleNamespace

    import pinid.identification.uncertainty as uncertainty
    from pinid.synthetic import TRUE_GAINS

    seen = {}

    def capture(trial, model, path, formulation, *args, **kwargs):
        seen["formulation"] = formulation
        raise RuntimeError("captured")

    monkeypatch.setattr(uncertainty, "closed_loop_problem", capture)
    truth = {"gains": TRUE_GAINS.to_dict(), "q": np.zeros((3, 9)), "v": np.zeros((3, 9)),
             "tau": np.zeros((3, 6)), "noise_deg": 0.5,
             "swing_path": {"forward": [0.0, 1.0], "lift": [0.0, 0.0]}}
    if phase_knots is not None:
        truth["torque_knots_at_phase_changes"] = phase_knots
    with pytest.raises(RuntimeError, match="captured"):
        uncertainty.expected_standard_errors(SimpleNamespace(truth=truth), model=None)
    assert seen["formulation"].torque_knots_at_phase_changes is bool(phase_knots)
