"""Step-to-step identification methods (scikit-learn style estimators).

All three estimators take step pairs: ``fit(X, U, X_next, U_next)`` with X = Q⁻ (n × 3:
xdot, y, ydot at VLO), U = U⁻ (n × 2: k, alpha of the current stance leg), X_next = Q⁺ and
U_next = U⁺ (the next VLO state and the new leg's inputs). If ``X_next``/``U_next`` are omitted,
X and U are one walk (row i + 1 follows row i) and the pairs are formed from consecutive rows.

Deviations are taken about the subject's mean z̄ = mean of all its (training) states and inputs,
as in the paper. Fitted attributes end in ``_``: ``mean_``, ``J_`` (3 × 5: ΔQ⁺ = J Δz⁻ with
Δz = [ΔQ; ΔU]), ``K_`` (2 × 5: ΔU⁺ = K Δz⁻).

* :class:`LinearStepController` — J and K by least squares (Moore–Penrose pseudo-inverse).
* :class:`OptimizedStepController` — periodic SLIP gait closest to the mean, A and B by finite
  differences of one-step simulations, K by weighted least squares so that A + B K matches the
  linear J and K matches the linear K, weights = 1 / bootstrap confidence-interval widths.
* :class:`SindyStepController` — SINDY with control (pysindy): ΔU⁺ = K_S Θ_K(Δz⁻) and
  ΔQ⁺ = J_S Θ_J(Δz⁻, ΔU⁺); ``K_``/``J_`` are its linearisations at Δz = 0, ``coef_K_``/``coef_J_``
  the sparse coefficient matrices over ``feature_names_K_``/``feature_names_J_``.
"""

from __future__ import annotations

import warnings

import numpy as np
from sklearn.base import BaseEstimator

from .errors import IllPosedError, NoGaitError, SlipInputError
from .gait import jacobians, periodic_gait_near

N_STATE = 3
N_INPUT = 2
N_EXT = 5


# ----------------------------------------------------------------------------- input handling
def _arr(a, name, ncol):
    try:
        a = np.asarray(a, dtype=float)
    except (TypeError, ValueError):
        raise SlipInputError(
            name, f"a numeric array with {ncol} columns", type(a).__name__
        ) from None
    if a.ndim == 1 and a.shape[0] == ncol:
        a = a[None, :]
    if a.ndim != 2 or a.shape[1] != ncol:
        raise SlipInputError(name, f"shape (n, {ncol})", a.shape)
    if not np.all(np.isfinite(a)):
        raise SlipInputError(name, "finite values (no NaN/inf)", "non-finite entries")
    return a


def as_pairs(X, U, X_next=None, U_next=None):
    """Validate and return (Z⁻, Z⁺), each n × 5 = [Q, U]."""
    X = _arr(X, "X", N_STATE)
    U = _arr(U, "U", N_INPUT)
    if X.shape[0] != U.shape[0]:
        raise SlipInputError("U", f"{X.shape[0]} rows like X", U.shape[0])
    if (X_next is None) != (U_next is None):
        raise SlipInputError("X_next/U_next", "both given or both omitted", None)
    if X_next is None:
        Z = np.hstack([X, U])
        return Z[:-1], Z[1:]
    Xn = _arr(X_next, "X_next", N_STATE)
    Un = _arr(U_next, "U_next", N_INPUT)
    if Xn.shape[0] != X.shape[0] or Un.shape[0] != X.shape[0]:
        raise SlipInputError("X_next/U_next", f"{X.shape[0]} rows like X", (Xn.shape, Un.shape))
    return np.hstack([X, U]), np.hstack([Xn, Un])


def _r2(y, yhat):
    ss = np.sum((y - y.mean(0)) ** 2, axis=0)
    ss = np.where(ss > 0, ss, 1.0)
    return float(np.mean(1.0 - np.sum((y - yhat) ** 2, axis=0) / ss))


class _StepModel(BaseEstimator):
    """Shared predict/score of the step-to-step models."""

    def _check_fitted(self):
        if not hasattr(self, "K_"):
            raise SlipInputError(type(self).__name__, "fit() called before predict()", None)

    def _dz(self, X, U):
        Z = np.hstack([_arr(X, "X", N_STATE), _arr(U, "U", N_INPUT)])
        if Z.shape[0] != _arr(U, "U", N_INPUT).shape[0]:
            raise SlipInputError("U", "as many rows as X", None)
        return Z - self.mean_

    def predict_control(self, X, U) -> np.ndarray:
        """U⁺ (n × 2) from Q⁻, U⁻."""
        self._check_fitted()
        return self.mean_[3:] + self._dz(X, U) @ self.K_.T

    def predict(self, X, U) -> np.ndarray:
        """Q⁺ (n × 3) from Q⁻, U⁻ (the controller acts implicitly through J)."""
        self._check_fitted()
        return self.mean_[:3] + self._dz(X, U) @ self.J_.T

    def score(self, X, U, X_next, U_next) -> float:
        """Mean R² of the predicted [Q⁺, U⁺] over the five outputs."""
        _, Zp = as_pairs(X, U, X_next, U_next)
        pred = np.hstack([self.predict(X, U), self.predict_control(X, U)])
        return _r2(Zp, pred)


# ---------------------------------------------------------------------------------- linear
def _check_regressors(D, method, max_condition):
    n = D.shape[0]
    if n < 2 * N_EXT:
        raise IllPosedError(method, f"{n} training steps, need at least {2 * N_EXT}")
    sd = D.std(axis=0)
    names = ("xdot", "y", "ydot", "k", "alpha")
    flat = [names[i] for i in range(N_EXT) if not sd[i] > 1e-12 * (1 + abs(D[:, i]).max())]
    if flat:
        raise IllPosedError(method, f"no variation in {', '.join(flat)}: J, K not identifiable")
    cond = float(np.linalg.cond(D / sd))
    if not cond < max_condition:
        raise IllPosedError(
            method, f"regressors nearly collinear (condition {cond:.2e} >= {max_condition:.0e})"
        )
    return cond


def linear_fit(Zm, Zp, mean=None):
    """Least-squares J (3 × 5), K (2 × 5) about ``mean`` (default: mean of Z⁻ and Z⁺)."""
    mean = np.vstack([Zm, Zp]).mean(axis=0) if mean is None else mean
    D = Zm - mean
    Y = Zp - mean
    W = np.linalg.pinv(D) @ Y  # 5 × 5: [ΔQ⁺, ΔU⁺] = Δz W
    return W[:, :3].T, W[:, 3:].T, mean


class LinearStepController(_StepModel):
    """ΔQ⁺ = J Δz⁻, ΔU⁺ = K Δz⁻ by least squares (pseudo-inverse) about the subject's mean.

    Raises :class:`IllPosedError` when the regressors are rank deficient (a state or input that
    never varies, or a condition number of the standardised regressors ≥ ``max_condition``).
    """

    def __init__(self, max_condition: float = 1e8):
        self.max_condition = max_condition

    def fit(self, X, U, X_next=None, U_next=None):
        Zm, Zp = as_pairs(X, U, X_next, U_next)
        mean = np.vstack([Zm, Zp]).mean(axis=0)
        self.condition_ = _check_regressors(Zm - mean, "linear", self.max_condition)
        self.J_, self.K_, self.mean_ = linear_fit(Zm, Zp, mean)
        res = (Zp - mean) - (Zm - mean) @ np.vstack([self.J_, self.K_]).T
        self.residual_std_ = res.std(axis=0, ddof=N_EXT)
        self.n_train_ = Zm.shape[0]
        return self


def bootstrap_jk(Zm, Zp, mean, n_boot=1000, ci=0.95, random_state=0):
    """Bootstrap (resampling steps with replacement) of the linear J, K.

    Returns (J samples n_boot × 3 × 5, K samples n_boot × 2 × 5, J CI widths, K CI widths)."""
    rng = np.random.default_rng(random_state)
    n = Zm.shape[0]
    D = Zm - mean
    Y = Zp - mean
    idx = rng.integers(0, n, size=(n_boot, n))
    Db = D[idx]  # b × n × 5
    Yb = Y[idx]
    G = np.einsum("bni,bnj->bij", Db, Db)
    R = np.einsum("bni,bnj->bij", Db, Yb)
    try:
        W = np.linalg.solve(G, R)  # b × 5 × 5
    except np.linalg.LinAlgError:
        W = np.einsum("bij,bjk->bik", np.linalg.pinv(G), R)
    Js = np.transpose(W[:, :, :3], (0, 2, 1))
    Ks = np.transpose(W[:, :, 3:], (0, 2, 1))
    lo, hi = (1 - ci) / 2 * 100, (1 + ci) / 2 * 100
    wJ = np.percentile(Js, hi, axis=0) - np.percentile(Js, lo, axis=0)
    wK = np.percentile(Ks, hi, axis=0) - np.percentile(Ks, lo, axis=0)
    return Js, Ks, wJ, wK


def weighted_k_fit(A, B, J_lin, K_lin, wJ, wK):
    """K minimising Σ (wK ⊙ (K - K_lin))² + Σ (wJ ⊙ (A + B K - J_lin))² (linear least squares)."""
    # unknown vec(K) in row-major order: K[i, j] -> i * 5 + j
    rows, rhs = [], []
    for i in range(N_INPUT):
        for j in range(N_EXT):
            r = np.zeros(N_INPUT * N_EXT)
            r[i * N_EXT + j] = wK[i, j]
            rows.append(r)
            rhs.append(wK[i, j] * K_lin[i, j])
    for i in range(N_STATE):
        for j in range(N_EXT):
            r = np.zeros(N_INPUT * N_EXT)
            for m in range(N_INPUT):
                r[m * N_EXT + j] = wJ[i, j] * B[i, m]
            rows.append(r)
            rhs.append(wJ[i, j] * (J_lin[i, j] - A[i, j]))
    M = np.array(rows)
    b = np.array(rhs)
    x, *_ = np.linalg.lstsq(M, b, rcond=None)
    return x.reshape(N_INPUT, N_EXT)


class OptimizedStepController(_StepModel):
    """SLIP-informed linear model J = A + B K (Schmitthenner & Martin's "optimized" method).

    1. linear J, K (least squares) about the mean and their bootstrap confidence intervals
       (``n_bootstrap`` resamples of the steps);
    2. the periodic SLIP gait closest to the subject's mean (same inputs on both legs);
    3. A = ∂Q⁺/∂(Q⁻, U⁻), B = ∂Q⁺/∂U⁺ by central finite differences of one-step simulations;
    4. K by weighted least squares: K ≈ K_lin and A + B K ≈ J_lin, each entry weighted by the
       inverse of its CI width (the paper's error vector with λ_err weights; the problem is
       linear in K, so it is solved exactly instead of by fmincon).

    Ill-posed (``IllPosedError``) when the linear regressors are rank deficient or no periodic
    gait exists near the mean.
    """

    def __init__(self, n_bootstrap: int = 1000, ci: float = 0.95, fd_step: float = 1e-5,
                 random_state: int = 0, max_condition: float = 1e8):
        self.n_bootstrap = n_bootstrap
        self.ci = ci
        self.fd_step = fd_step
        self.random_state = random_state
        self.max_condition = max_condition

    def fit(self, X, U, X_next=None, U_next=None):
        Zm, Zp = as_pairs(X, U, X_next, U_next)
        lin = LinearStepController(self.max_condition)
        try:
            lin.fit(Zm[:, :3], Zm[:, 3:], Zp[:, :3], Zp[:, 3:])
        except IllPosedError as e:
            raise IllPosedError("optimized", e.reason) from None
        self.mean_ = lin.mean_
        self.J_linear_, self.K_linear_ = lin.J_, lin.K_
        _, _, wJ, wK = bootstrap_jk(Zm, Zp, self.mean_, self.n_bootstrap, self.ci,
                                    self.random_state)
        tiny = 1e-12
        if np.any(wJ <= tiny) or np.any(wK <= tiny):
            # entries that the data pin exactly (e.g. a structural zero): cap the weight
            wJ = np.maximum(wJ, tiny)
            wK = np.maximum(wK, tiny)
        self.ci_width_J_, self.ci_width_K_ = wJ, wK
        # as in the paper: hip not above the leg length, inputs within the subject's range
        lo = np.minimum(Zm.min(axis=0), Zp.min(axis=0))
        hi = np.maximum(Zm.max(axis=0), Zp.max(axis=0))
        bounds = [(0.5, 0.999), (lo[3], hi[3]), (lo[4], hi[4])]
        try:
            self.gait_ = periodic_gait_near(self.mean_, bounds=bounds)
            self.A_, self.B_ = jacobians(self.gait_.z, h=self.fd_step)
        except NoGaitError as e:
            raise IllPosedError("optimized", f"no periodic SLIP gait near the mean: {e}") from None
        self.K_ = weighted_k_fit(self.A_, self.B_, lin.J_, lin.K_, 1.0 / wJ, 1.0 / wK)
        self.J_ = self.A_ + self.B_ @ self.K_
        self.n_train_ = Zm.shape[0]
        return self


# ----------------------------------------------------------------------------------- SINDY
def make_library(n_vars: int):
    """pysindy library: 1, x_i, x_i x_j (degree ≤ 2); sin x_i, cos x_i; and x_i, x_i² times
    sin x_j, cos x_j. For the 5 controller inputs this is 21 + 10 + 100 = 131 functions (the
    paper's Θ_K count); for the 7 model inputs 36 + 14 + 196 = 246."""
    import pysindy as ps

    poly = ps.PolynomialLibrary(degree=2, include_bias=True)
    powers = ps.PolynomialLibrary(degree=2, include_interaction=False, include_bias=False)
    trig = ps.FourierLibrary(n_frequencies=1)
    lib = ps.ConcatLibrary([poly, ps.FourierLibrary(n_frequencies=1),
                            ps.TensoredLibrary([powers, trig])])
    lib.fit(np.zeros((2, n_vars)))
    return lib


def single_thread_blas():
    """Context limiting BLAS to one thread: the small least-squares problems here are much
    slower with a multi-threaded OpenBLAS on a busy machine than single-threaded."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover
        import contextlib

        return contextlib.nullcontext()
    return threadpool_limits(1, user_api="blas")


def _theta(lib, X):
    return np.asarray(lib.transform(X), dtype=float)


def prune_collinear(Theta, tol=1e-7):
    """Indices of library columns kept by in-order Gram–Schmidt on the normalised columns: a
    column is dropped when its part orthogonal to the kept columns has relative norm < ``tol``
    (it is numerically a combination of them, e.g. sin Δα ≈ Δα, cos Δα ≈ 1 - Δα²/2 when
    |Δα| ≤ 0.02). Polynomial terms come first in the library, so they are kept and the
    redundant trigonometric ones dropped. Returns (kept indices, condition number before)."""
    norms = np.linalg.norm(Theta, axis=0)
    keep = []
    Qb = np.zeros((Theta.shape[0], 0))
    for j in range(Theta.shape[1]):
        if norms[j] == 0:
            continue
        v = Theta[:, j] / norms[j]
        for _ in range(2):  # re-orthogonalise
            v = v - Qb @ (Qb.T @ v)
        nv = np.linalg.norm(v)
        if nv > tol:
            keep.append(j)
            Qb = np.hstack([Qb, (v / nv)[:, None]])
    return np.array(keep, dtype=int)


def _stlsq_fit(Theta, Y, threshold, alpha, max_iter):
    import pysindy as ps

    opt = ps.STLSQ(threshold=threshold, alpha=alpha, max_iter=max_iter, normalize_columns=True)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        opt.fit(Theta, Y)
    return np.asarray(opt.coef_, dtype=float).reshape(Y.shape[1], Theta.shape[1])


def stlsq_per_target(Theta, Y, thresholds, alpha=1e-6, max_iter=20):
    """STLSQ with one threshold per target column: target i is scaled by t0/t_i and all are
    fitted once with t0 = 1 (pysindy's STLSQ has one threshold; the scaling is exactly
    equivalent because each target's problem is linear in the target)."""
    t = np.asarray(thresholds, dtype=float)
    scale = 1.0 / t
    C = _stlsq_fit(Theta, Y * scale, 1.0, alpha, max_iter)
    return C / scale[:, None]


DEFAULT_GRID = np.logspace(-4, 15, 39)


def threshold_sweep(Theta_tr, Y_tr, Theta_va, Y_va, grid=DEFAULT_GRID, alpha=1e-6, max_iter=20):
    """Held-out RMSE per target (len(grid) × n_targets) for every threshold of ``grid``."""
    err = np.empty((len(grid), Y_tr.shape[1]))
    zero_err = np.sqrt(np.mean(Y_va**2, axis=0))
    for g, t in enumerate(grid):
        C = _stlsq_fit(Theta_tr, Y_tr, t, alpha, max_iter)
        err[g] = np.sqrt(np.mean((Y_va - Theta_va @ C.T) ** 2, axis=0))
        if not np.any(C):  # everything thresholded away: the rest of the grid is the same
            err[g + 1:] = zero_err
            break
    return err


def knee_threshold(grid, err, tol=0.05):
    """Largest threshold whose held-out error is within ``tol`` of the best (the value just
    before the error rises), per target."""
    out = np.empty(err.shape[1])
    for i in range(err.shape[1]):
        e = err[:, i]
        ok = np.nonzero(e <= (1 + tol) * e.min())[0]
        out[i] = grid[ok.max()]
    return out


class SindyStepController(_StepModel):
    """SINDY with control: ΔU⁺ = K_S Θ_K(Δz⁻), ΔQ⁺ = J_S Θ_J(Δz⁻, ΔU⁺) (pysindy STLSQ with
    ``normalize_columns=True``, one threshold per target).

    ``thresholds_K`` (2,) and ``thresholds_J`` (3,) fix the thresholds (the study uses the
    logarithmic mean over subjects, Table 2); if None they are chosen on this subject at the knee
    of the held-out error of a sweep over ``grid`` (``val_fraction`` of the training steps held
    out). Collinear library columns are removed first (:func:`prune_collinear`); the condition
    number of the normalised library before and after is kept in ``condition_``.
    """

    def __init__(self, thresholds_K=None, thresholds_J=None, alpha: float = 1e-6,
                 max_iter: int = 20, prune_tol: float = 1e-7, grid=None,
                 val_fraction: float = 0.2, knee_tol: float = 0.05, random_state: int = 0,
                 lin_step: float = 1e-4):
        self.thresholds_K = thresholds_K
        self.thresholds_J = thresholds_J
        self.alpha = alpha
        self.max_iter = max_iter
        self.prune_tol = prune_tol
        self.grid = grid
        self.val_fraction = val_fraction
        self.knee_tol = knee_tol
        self.random_state = random_state
        self.lin_step = lin_step

    # the libraries: controller over Δz⁻ (5), model over (Δz⁻, ΔU⁺) (7)
    def _prepare(self, Zm, Zp):
        self.mean_ = np.vstack([Zm, Zp]).mean(axis=0)
        D = Zm - self.mean_
        Dp = Zp - self.mean_
        self.lib_K_ = make_library(5)
        self.lib_J_ = make_library(7)
        TK = _theta(self.lib_K_, D)
        TJ = _theta(self.lib_J_, np.hstack([D, Dp[:, 3:]]))
        return D, Dp, TK, TJ

    def sweep(self, X, U, X_next=None, U_next=None):
        """Threshold sweep on this subject; returns dict with grid, errors and knees."""
        with single_thread_blas():
            return self._sweep(X, U, X_next, U_next)

    def _sweep(self, X, U, X_next=None, U_next=None):
        Zm, Zp = as_pairs(X, U, X_next, U_next)
        _check_regressors(Zm - np.vstack([Zm, Zp]).mean(0), "sindy", 1e12)
        D, Dp, TK, TJ = self._prepare(Zm, Zp)
        grid = DEFAULT_GRID if self.grid is None else np.asarray(self.grid, float)
        rng = np.random.default_rng(self.random_state)
        n = D.shape[0]
        va = np.zeros(n, bool)
        va[rng.choice(n, size=max(5, int(round(self.val_fraction * n))), replace=False)] = True
        kK = prune_collinear(TK[~va], self.prune_tol)
        kJ = prune_collinear(TJ[~va], self.prune_tol)
        eK = threshold_sweep(TK[~va][:, kK], Dp[~va, 3:], TK[va][:, kK], Dp[va, 3:], grid,
                             self.alpha, self.max_iter)
        eJ = threshold_sweep(TJ[~va][:, kJ], Dp[~va, :3], TJ[va][:, kJ], Dp[va, :3], grid,
                             self.alpha, self.max_iter)
        return {
            "grid": grid,
            "err_K": eK,
            "err_J": eJ,
            "knee_K": knee_threshold(grid, eK, self.knee_tol),
            "knee_J": knee_threshold(grid, eJ, self.knee_tol),
        }

    def fit(self, X, U, X_next=None, U_next=None):
        with single_thread_blas():
            return self._fit(X, U, X_next, U_next)

    def _fit(self, X, U, X_next=None, U_next=None):
        Zm, Zp = as_pairs(X, U, X_next, U_next)
        try:
            _check_regressors(Zm - np.vstack([Zm, Zp]).mean(0), "sindy", 1e12)
        except IllPosedError as e:
            raise IllPosedError("sindy", e.reason) from None
        if self.thresholds_K is None or self.thresholds_J is None:
            sw = self._sweep(Zm[:, :3], Zm[:, 3:], Zp[:, :3], Zp[:, 3:])
            self.sweep_ = sw
        tK = np.asarray(self.thresholds_K if self.thresholds_K is not None else sw["knee_K"], float)
        tJ = np.asarray(self.thresholds_J if self.thresholds_J is not None else sw["knee_J"], float)
        if tK.shape != (2,) or tJ.shape != (3,) or np.any(~(tK > 0)) or np.any(~(tJ > 0)):
            raise SlipInputError("thresholds_K/thresholds_J", "2 and 3 positive numbers",
                                 (tK.tolist(), tJ.tolist()))
        self.thresholds_K_, self.thresholds_J_ = tK, tJ
        D, Dp, TK, TJ = self._prepare(Zm, Zp)
        cK = _cond(TK)
        cJ = _cond(TJ)
        self.keep_K_ = prune_collinear(TK, self.prune_tol)
        self.keep_J_ = prune_collinear(TJ, self.prune_tol)
        self.condition_ = {
            "K_before": cK, "K_after": _cond(TK[:, self.keep_K_]),
            "J_before": cJ, "J_after": _cond(TJ[:, self.keep_J_]),
        }
        CK = np.zeros((2, TK.shape[1]))
        CJ = np.zeros((3, TJ.shape[1]))
        CK[:, self.keep_K_] = stlsq_per_target(TK[:, self.keep_K_], Dp[:, 3:], tK, self.alpha,
                                               self.max_iter)
        CJ[:, self.keep_J_] = stlsq_per_target(TJ[:, self.keep_J_], Dp[:, :3], tJ, self.alpha,
                                               self.max_iter)
        self.coef_K_, self.coef_J_ = CK, CJ
        names5 = ["dxdot", "dy", "dydot", "dk", "dalpha"]
        self.feature_names_K_ = list(self.lib_K_.get_feature_names(names5))
        self.feature_names_J_ = list(self.lib_J_.get_feature_names(names5 + ["dk+", "dalpha+"]))
        self.n_train_ = Zm.shape[0]
        # linearisations at Δz = 0 (central differences, step relative to the data spread)
        h = self.lin_step * np.maximum(D.std(axis=0), 1e-12) * 10
        self.K_ = np.zeros((2, 5))
        self.J_ = np.zeros((3, 5))
        for j in range(5):
            d = np.zeros((1, 5))
            d[0, j] = h[j]
            self.K_[:, j] = (self._du(d) - self._du(-d))[0] / (2 * h[j])
            self.J_[:, j] = (self._dq(d) - self._dq(-d))[0] / (2 * h[j])
        return self

    def _du(self, D):
        return _theta(self.lib_K_, D) @ self.coef_K_.T

    def _dq(self, D):
        du = self._du(D)
        return _theta(self.lib_J_, np.hstack([D, du])) @ self.coef_J_.T

    def predict_control(self, X, U):
        self._check_fitted()
        return self.mean_[3:] + self._du(self._dz(X, U))

    def predict(self, X, U):
        """Q⁺ with the SINDY model fed by the SINDY controller's U⁺ (as in the paper)."""
        self._check_fitted()
        return self.mean_[:3] + self._dq(self._dz(X, U))

    @property
    def n_terms_(self):
        return {"K": int(np.count_nonzero(self.coef_K_)), "J": int(np.count_nonzero(self.coef_J_))}


def _cond(T):
    n = np.linalg.norm(T, axis=0)
    n = np.where(n > 0, n, 1.0)
    return float(np.linalg.cond(T / n))
