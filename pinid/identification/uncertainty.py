"""Standard errors of a least-squares NLP estimate (linearised, Gauss–Newton).

At a solution x̂ of  min Σ r(x)²  s.t.  equality and active inequality constraints, measurement
noise ε on the residuals moves the estimate, to first order, by
δx = −M Jᵀ ε  with  M = Z (Zᵀ JᵀJ Z)⁻¹ Zᵀ  (Z spans the null space of the active constraints'
Jacobian A). So  Cov(x̂) = M Jᵀ Σ J M,  Σ the noise covariance of the residuals. The needed
columns of M are the top-left block of the inverse KKT matrix [[JᵀJ, Aᵀ], [A, 0]], found by one
sparse LU factorisation; variables on a bound count as fixed (zero variance). This is the
Cramér–Rao bound of the linearised problem when the noise is Gaussian and the model exact.

:func:`gain_standard_errors` applies it to an identification solution, with white angle noise
on the objective's ``"tracking"`` residual term; :func:`expected_standard_errors` at the truth
of a synthetic trial.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from scipy import sparse
from scipy.sparse.linalg import splu

from backends import NLP

from ..closed_loop import ClosedLoopProblem
from ..errors import InputError, PinidError
from ..gains import GAIN_NAMES, Gains
from ..model import GaitModel
from ..swing_path import SwingPath
from ..trial import Trial
from .formulation import Formulation
from .objective import TRACKING
from .problem import closed_loop_problem

ACTIVE_TOLERANCE = 1e-6
"""A constraint or bound within this (relative to max(1, |bound|)) of its limit is active."""


def _evaluate(expression, nlp: NLP, x: np.ndarray):
    """``expression`` (of the NLP's x and p) at x and the NLP's parameter values."""
    inputs = [nlp.x] + ([nlp.p] if nlp.p is not None else [])
    values = [x] + ([nlp.p_value] if nlp.p is not None else [])
    return ca.Function("evaluate", inputs, [expression])(*values)


def _jacobian(expression, nlp: NLP, x: np.ndarray) -> sparse.csc_matrix:
    return sparse.csc_matrix(_evaluate(ca.jacobian(expression, nlp.x), nlp, x).sparse())


def _active(values: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    def near(bound):
        finite = np.isfinite(bound)
        close = np.zeros(values.shape, bool)
        close[finite] = np.abs(values[finite] - bound[finite]) <= ACTIVE_TOLERANCE * np.maximum(
            1.0, np.abs(bound[finite]))
        return close

    return (lower == upper) | near(lower) | near(upper)


def least_squares_covariance(nlp: NLP, x: np.ndarray, selected, residual_noise_std,
                             fixed=()) -> np.ndarray:
    """Covariance (raw units of x) of the ``selected`` entries of the estimate ``x``.

    ``nlp.residuals`` must hold r with f = Σ r² (+ terms without curvature);
    ``residual_noise_std`` is the standard deviation of the noise on each residual (scalar or
    one per residual; 0 for rows that are priors rather than measurements). Entries on a bound,
    and the entries ``fixed`` (indices into x) counted as on one, get zero variance.
    """
    if nlp.residuals is None:
        raise InputError("nlp.residuals", "the NLP carries no residuals",
                         "an NLP whose objective is a sum of squared residuals")
    x = np.asarray(x, float).ravel()
    selected = np.asarray(selected, int).ravel()
    n = x.size
    jacobian = _jacobian(nlp.residuals, nlp, x)
    noise = np.broadcast_to(np.asarray(residual_noise_std, float), (jacobian.shape[0],))
    constraint_rows = []
    if nlp.g.numel() > 0:
        g = np.array(_evaluate(nlp.g, nlp, x)).ravel()
        rows = np.flatnonzero(_active(g, nlp.lbg, nlp.ubg))
        constraint_rows.append(_jacobian(nlp.g, nlp, x)[rows, :])
    fixed = np.asarray(fixed, int).ravel()
    if fixed.size and (fixed.min() < 0 or fixed.max() >= n):
        raise InputError("fixed", "holds indices outside x", f"0 to {n - 1}")
    on_bound = np.union1d(np.flatnonzero(_active(x, nlp.lbx, nlp.ubx)), fixed)
    constraint_rows.append(sparse.csc_matrix(
        (np.ones(on_bound.size), (np.arange(on_bound.size), on_bound)), shape=(on_bound.size, n)))
    constraints = sparse.vstack(constraint_rows).tocsc()
    hessian = (jacobian.T @ jacobian).tocsc()
    # Directions neither the residuals nor the constraints see (e.g. a horizontal shift of a
    # walker on a treadmill) make the KKT matrix singular; a tiny ridge fixes them without
    # touching the directions that are determined.
    diagonal = hessian.diagonal()
    ridge = 1e-10 * (diagonal[diagonal > 0].mean() if np.any(diagonal > 0) else 1.0)
    m = constraints.shape[0]
    kkt = sparse.bmat([[hessian + ridge * sparse.identity(n), constraints.T],
                       [constraints, None]], format="csc")
    right = np.zeros((n + m, selected.size))
    right[selected, np.arange(selected.size)] = 1.0
    try:
        columns = splu(kkt).solve(right)[:n]
    except RuntimeError as error:  # scipy: "Factor is exactly singular"
        raise PinidError("least_squares_covariance: the KKT matrix at this point is singular "
                         "(dependent active constraints?); no standard errors") from error
    weighted = (jacobian @ columns) * noise[:, None]
    covariance = weighted.T @ weighted
    fixed = np.isin(selected, on_bound)
    covariance[fixed, :] = 0.0
    covariance[:, fixed] = 0.0
    return covariance


def gain_standard_errors(problem: ClosedLoopProblem, x_raw, noise_deg: float,
                         measured: tuple[str, ...] = (TRACKING,),
                         on_bound: tuple[str, ...] = ()) -> dict[str, float | None]:
    """Standard error of each identified gain (its own units) at the solution ``x_raw``.

    Linearised least squares (:func:`least_squares_covariance`): white noise of ``noise_deg``
    on every entry of the ``measured`` residual terms (by name; the others are priors), the
    states, torques and gains all free under the dynamics. It says how far the noise alone
    can move each gain; a gain on its bound, or named in ``on_bound`` (held there), gets None.
    """
    if problem.least_squares is None:
        raise InputError("problem", "its objective has no residual terms",
                         "an identification problem")
    unknown = sorted(set(on_bound) - set(GAIN_NAMES))
    if unknown:
        raise InputError("on_bound", f"names unknown gains {', '.join(unknown)}",
                         ", ".join(GAIN_NAMES))
    index, scale = problem.variables.locate("gains")
    noise = problem.least_squares.noise({name: noise_deg for name in measured})
    covariance = least_squares_covariance(
        problem.nlp, x_raw, index, noise,
        fixed=[index[GAIN_NAMES.index(name)] for name in on_bound])
    errors = np.sqrt(np.clip(np.diag(covariance), 0.0, None)) * np.abs(scale)
    return {n: (float(e) if covariance[i, i] > 0 else None)
            for i, (n, e) in enumerate(zip(GAIN_NAMES, errors, strict=True))}


def expected_standard_errors(trial: Trial, model: GaitModel, noise_deg: float | None = None,
                             formulation: Formulation | None = None
                             ) -> dict[str, float | None]:
    """Standard error of each gain (its units) that the identification can reach on a
    synthetic ``trial``, from its true motion and gains: how far angle noise of ``noise_deg``
    (default: the trial's own) moves the least-squares estimate, to first order. A design
    tool — e.g. whether a trial's duration and noise can pin the gains to 10 %.
    ``formulation`` defaults to pinid's, with the trial's own torque knots at the phase changes
    (``truth["torque_knots_at_phase_changes"]``), so that the truth lies in its model class.
    """
    truth = trial.truth or {}
    missing = [k for k in ("gains", "q", "v", "tau", "swing_path") if k not in truth]
    if missing:
        raise InputError("trial.truth", f"lacks {', '.join(missing)}",
                         "a synthetic trial (pinid synth) that stores its true motion")
    noise = truth.get("noise_deg") if noise_deg is None else noise_deg
    if noise is None or not 0 < float(noise) <= 10:
        raise InputError("noise_deg", f"{noise} is out of range", "0 to 10 deg")
    gains = Gains.from_dict(truth["gains"])
    q, v, tau = (np.asarray(truth[k], float).T for k in ("q", "v", "tau"))
    # At the truth the open-loop torques are the true total torques outside the PD rows; the
    # builder's guess drops the PD rows and fits the knots, so x0 is the true solution.
    problem = closed_loop_problem(trial, model, SwingPath.from_dict(truth["swing_path"]),
                                  formulation or Formulation(torque_knots_at_phase_changes=bool(
                                      truth.get("torque_knots_at_phase_changes", False))),
                                  q, v, tau, gain_guess=gains)
    return gain_standard_errors(problem, problem.nlp.x0, float(noise))
