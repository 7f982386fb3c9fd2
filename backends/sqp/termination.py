"""KKT errors (IPOPT's scaling) and the stopping tests of the SQP."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ..result import Status, bound_violation
from .options import TerminationOptions

__all__ = ["violation", "project_multipliers", "kkt_errors", "Termination"]


def violation(v, lo, hi):
    """Elementwise violation of lo <= v <= hi (0 inside)."""
    return np.maximum(np.maximum(lo - v, v - hi), 0.0)


def project_multipliers(lam, lo, hi):
    """Multipliers with no force toward an infinite bound."""
    lam = lam.copy()
    lam[(hi == np.inf) & (lam > 0)] = 0.0
    lam[(lo == -np.inf) & (lam < 0)] = 0.0
    return lam


def _complementarity(v, lam, lo, hi) -> float:
    if v.size == 0:
        return 0.0
    lp = np.maximum(lam, 0.0)
    lm = np.maximum(-lam, 0.0)
    with np.errstate(invalid="ignore"):
        cu = np.where(np.isfinite(hi), lp * np.abs(hi - v), 0.0)
        cl = np.where(np.isfinite(lo), lm * np.abs(v - lo), 0.0)
    eq = lo == hi
    cu[eq] = 0.0
    cl[eq] = 0.0
    return float(max(cu.max(), cl.max()))


def kkt_errors(nlp, model, x, gf, g, jnz, lam_g, lam_x):
    """IPOPT-style errors: (overall scaled, primal, dual, compl)."""
    n, m = model.n, model.m
    J = sp.csc_matrix((jnz, model.J_indices, model.J_indptr), shape=(m, n))
    dual = gf + J.T @ lam_g + lam_x
    dual_inf = float(np.abs(dual).max()) if n else 0.0
    primal = max(
        bound_violation(g, nlp.lbg, nlp.ubg), bound_violation(x, nlp.lbx, nlp.ubx)
    )
    c = max(_complementarity(g, lam_g, nlp.lbg, nlp.ubg),
            _complementarity(x, lam_x, nlp.lbx, nlp.ubx))
    s_max = 100.0
    lam1 = float(np.abs(lam_g).sum() + np.abs(lam_x).sum())
    s_d = max(s_max, lam1 / max(n + m, 1)) / s_max
    s_c = max(s_max, float(np.abs(lam_x).sum()) / max(n, 1)) / s_max
    overall = max(dual_inf / s_d, primal, c / s_c)
    return overall, primal, dual_inf, c


class Termination:
    """The stopping tests, with the count of acceptable iterations in a row."""

    def __init__(self, opts: TerminationOptions):
        self.opts = opts
        self.n_acceptable = 0

    def check(self, errors, it: int, elapsed_s: float):
        """(status, message) when the SQP stops at KKT errors (err, pr, du, co) after
        ``it`` iterations and ``elapsed_s`` seconds, else None; also returns whether the
        point is acceptable: ((status, message) | None, acceptable)."""
        o = self.opts
        err, pr, du, co = errors
        if (err <= o.tol and pr <= o.constr_viol_tol and du <= o.dual_inf_tol
                and co <= o.compl_inf_tol):
            return (Status.CONVERGED,
                    f"converged: scaled KKT error {err:.2e} <= tol {o.tol:g} "
                    f"(inf_pr {pr:.1e}, inf_du {du:.1e}, compl {co:.1e})"), False
        acceptable = (err <= o.acceptable_tol and pr <= o.acceptable_constr_viol_tol
                      and du <= o.acceptable_dual_inf_tol)
        self.n_acceptable = self.n_acceptable + 1 if acceptable else 0
        if o.acceptable_iter > 0 and self.n_acceptable >= o.acceptable_iter:
            return (Status.CONVERGED,
                    f"converged to the acceptable level only: scaled KKT error "
                    f"{err:.2e} <= acceptable_tol {o.acceptable_tol:g} for "
                    f"{self.n_acceptable} iterations (tol {o.tol:g} not reached)"), acceptable
        if it >= o.max_iter:
            return (Status.ITERATION_LIMIT,
                    f"maximum SQP iterations ({o.max_iter}) reached, KKT error {err:.2e}"), \
                acceptable
        if elapsed_s > o.max_wall_time:
            return (Status.ITERATION_LIMIT,
                    f"wall time limit {o.max_wall_time:g}s reached, KKT error {err:.2e}"), \
                acceptable
        return None, acceptable

    def line_search_failed(self, err: float, acceptable: bool, it: int, dphi: float):
        """(status, message) when no step length decreases the merit function."""
        o = self.opts
        if acceptable and o.acceptable_iter > 0:  # the caller accepts that level
            return (Status.CONVERGED,
                    f"converged to the acceptable level only: no further merit "
                    f"decrease possible at scaled KKT error {err:.2e} <= "
                    f"acceptable_tol {o.acceptable_tol:g} (tol {o.tol:g} not reached)")
        level = (f", the acceptable level {o.acceptable_tol:g} reached, tol {o.tol:g} not"
                 if acceptable else "")
        return (Status.FAILED,
                f"line search failed at SQP iteration {it} (KKT error {err:.2e}{level}; "
                f"directional derivative {dphi:.2e})")
