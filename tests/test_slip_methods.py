"""Estimators: linear least squares, optimised weighted fit, SINDY thresholds and collinearity."""

import numpy as np
import pytest

from pinid.slip.errors import IllPosedError, SlipInputError
from pinid.slip.methods import (
    LinearStepController,
    SindyStepController,
    _stlsq_fit,
    _theta,
    bootstrap_jk,
    make_library,
    prune_collinear,
    single_thread_blas,
    stlsq_per_target,
    weighted_k_fit,
)

MEAN = np.array([0.32, 0.975, 0.0, 28.0, 1.245])
SD = np.array([0.015, 0.004, 0.015, 1.0, 0.01])


def linear_walk(n=400, seed=0, noise=1e-3):
    """Synthetic linear step-to-step data with known J, K (not a SLIP: tests the algebra)."""
    rng = np.random.default_rng(seed)
    K = np.array([[10.0, -150.0, -40.0, 0.7, -3.0], [0.15, -3.5, 0.1, 0.004, 0.2]])
    J = np.array([[0.3, 1.0, -0.1, 0.0, 0.5], [0.05, 0.2, 0.05, 0.0, -0.1],
                  [0.2, -2.0, -0.2, 0.01, -0.5]])
    M = np.vstack([J, K])
    rows = []
    dz = np.zeros(5)
    for _ in range(n):
        dzn = M @ dz + SD * rng.standard_normal(5) * np.array([1, 1, 1, noise, noise])
        rows.append((dz.copy(), dzn.copy()))
        dz = dzn
    Zm = MEAN + np.array([r[0] for r in rows])
    Zp = MEAN + np.array([r[1] for r in rows])
    return Zm, Zp, J, K


def test_linear_exact_on_linear_data():
    Zm, Zp, J, K = linear_walk(noise=0.0)
    est = LinearStepController().fit(Zm[:, :3], Zm[:, 3:], Zp[:, :3], Zp[:, 3:])
    # noise only enters the states, so K is recovered up to the centring offset
    assert np.linalg.norm(est.K_ - K) / np.linalg.norm(K) < 1e-2
    assert est.score(Zm[:, :3], Zm[:, 3:], Zp[:, :3], Zp[:, 3:]) > 0.5
    assert est.predict(Zm[:5, :3], Zm[:5, 3:]).shape == (5, 3)
    assert est.predict_control(Zm[:5, :3], Zm[:5, 3:]).shape == (5, 2)


def test_sequence_form_equals_pair_form():
    Zm, Zp, _, _ = linear_walk()
    Z = np.vstack([Zm, Zp[-1:]])
    a = LinearStepController().fit(Z[:, :3], Z[:, 3:])
    b = LinearStepController().fit(Zm[:, :3], Zm[:, 3:], Zp[:, :3], Zp[:, 3:])
    # the means differ by one row, the estimates barely
    assert np.allclose(a.K_, b.K_, rtol=0, atol=1e-2 * np.abs(b.K_).max())


def test_linear_ill_posed_when_an_input_never_varies():
    Zm, Zp, _, _ = linear_walk()
    Zm[:, 4] = 1.245
    Zp[:, 4] = 1.245
    with pytest.raises(IllPosedError, match="alpha"):
        LinearStepController().fit(Zm[:, :3], Zm[:, 3:], Zp[:, :3], Zp[:, 3:])
    with pytest.raises(IllPosedError, match="training steps"):
        LinearStepController().fit(Zm[:4, :3], Zm[:4, 3:], Zp[:4, :3], Zp[:4, 3:])


@pytest.mark.parametrize("bad,field", [((np.zeros((5, 2)),), "X"),
                                       ((np.full((5, 3), np.nan),), "X")])
def test_bad_arrays_raise_typed_errors(bad, field):
    with pytest.raises(SlipInputError) as ei:
        LinearStepController().fit(bad[0], np.zeros((5, 2)))
    assert ei.value.field == field


def test_predict_before_fit():
    with pytest.raises(SlipInputError, match="fit"):
        LinearStepController().predict(np.zeros((1, 3)), np.zeros((1, 2)))


def test_bootstrap_widths_shrink_with_data():
    Zm, Zp, _, _ = linear_walk(n=800, noise=0.5)
    mean = np.vstack([Zm, Zp]).mean(0)
    _, _, wJ1, wK1 = bootstrap_jk(Zm[:200], Zp[:200], mean, 300)
    _, _, wJ2, wK2 = bootstrap_jk(Zm, Zp, mean, 300)
    assert np.all(wK1 > 0) and np.all(wJ1 > 0)
    assert np.median(wK2 / wK1) == pytest.approx(0.5, rel=0.3)  # ~ 1/sqrt(4)


def test_weighted_k_fit_limits():
    rng = np.random.default_rng(1)
    A = rng.normal(size=(3, 5))
    B = rng.normal(size=(3, 2))
    K0 = rng.normal(size=(2, 5))
    J0 = A + B @ K0
    # consistent targets: K0 is the exact minimiser for any weights
    K = weighted_k_fit(A, B, J0, K0, np.ones((3, 5)), np.ones((2, 5)))
    np.testing.assert_allclose(K, K0, atol=1e-10)
    # with negligible J weights K follows K_lin; with negligible K weights it fits J
    Kl = K0 + 0.1
    K1 = weighted_k_fit(A, B, J0, Kl, np.full((3, 5), 1e-9), np.ones((2, 5)))
    np.testing.assert_allclose(K1, Kl, atol=1e-6)
    K2 = weighted_k_fit(A, B, J0, Kl, np.ones((3, 5)), np.full((2, 5), 1e-9))
    np.testing.assert_allclose(A + B @ K2, J0, atol=1e-6)


def test_library_size_and_collinearity_handling():
    with single_thread_blas():
        _library_checks()


def _library_checks():
    lib = make_library(5)
    rng = np.random.default_rng(0)
    D = rng.standard_normal((500, 5)) * SD
    T = _theta(lib, D)
    assert T.shape == (500, 131)  # the paper's count for the controller library
    n = np.linalg.norm(T, axis=0)
    assert np.linalg.cond(T / n) > 1e10  # sin Δα ≈ Δα, cos Δα ≈ 1 - Δα²/2 ...
    keep = prune_collinear(T)
    names = lib.get_feature_names(["a", "b", "c", "d", "e"])
    assert [names[i] for i in keep[:21]] == names[:21]  # all polynomial terms kept
    assert len(keep) < 131
    assert np.linalg.cond(T[:, keep] / n[keep]) < 1e14


def test_per_target_thresholds_equal_separate_fits():
    rng = np.random.default_rng(2)
    T = rng.standard_normal((300, 12))
    C = np.zeros((2, 12))
    C[0, [1, 4, 7]] = [1.0, 0.05, -0.5]
    C[1, [2, 3]] = [0.2, 0.002]
    Y = T @ C.T + 1e-3 * rng.standard_normal((300, 2))
    t = np.array([0.5, 0.01])  # on normalised coefficients (column norm ≈ sqrt(300))
    both = stlsq_per_target(T, Y, t)
    sep0 = _stlsq_fit(T, Y[:, :1], t[0], 1e-6, 20)
    sep1 = _stlsq_fit(T, Y[:, 1:], t[1], 1e-6, 20)
    np.testing.assert_allclose(both[0], sep0[0], rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(both[1], sep1[0], rtol=1e-8, atol=1e-12)
    assert np.count_nonzero(both[0]) < np.count_nonzero(both[1]) + 3


def test_sindy_on_linear_data_recovers_linear_controller():
    Zm, Zp, _, K = linear_walk(n=500, noise=0.05)
    est = SindyStepController().fit(Zm[:, :3], Zm[:, 3:], Zp[:, :3], Zp[:, 3:])
    lin = LinearStepController().fit(Zm[:, :3], Zm[:, 3:], Zp[:, :3], Zp[:, 3:])
    assert np.linalg.norm(est.K_ - lin.K_) / np.linalg.norm(lin.K_) < 0.05
    assert est.thresholds_K_.shape == (2,) and est.thresholds_J_.shape == (3,)
    assert len(est.feature_names_K_) == est.coef_K_.shape[1] == 131
    assert est.condition_["K_after"] < est.condition_["K_before"]
