"""The interior first phase: SQP solves of log-barrier problems before the SQP proper.

    min_x  f(x) - mu sum_i (log(x_i - lbx_i) + log(ubx_i - x_i))   s.t.  lbg <= g(x) <= ubg

over the variables with lbx_i < ubx_i (finite sides only), for the falling weights of
:meth:`~backends.sqp.options.BarrierOptions.schedule`.  The barrier keeps the iterates away
from the bounds while the SQP becomes feasible, as an interior-point method does (Fiacco &
McCormick, *Nonlinear Programming: Sequential Unconstrained Minimization Techniques*,
1968); each QP step keeps a fraction tau of the distance to every bound (IPOPT's
fraction-to-the-boundary rule, Waechter & Biegler, Math. Program. 106, 2006, eq. 15), so no
trial point leaves the interior.  Each phase is an ordinary :class:`~backends.sqp.loop.
SqpLoop` on a :class:`BarrierModel`, whose objective, gradient and Hessian carry the
barrier; the phase ends at a barrier KKT error of ``barrier_tol_factor`` x mu (IPOPT's
kappa_epsilon, 10 there; 1 here, a tighter phase that follows the central path more
closely) or after ``barrier_phase_max_iter`` iterations.  The SQP proper starts from
the last phase's point.

Where an NLP has several local minima, which one a solver ends in depends on its path: from
a start far from feasible, the SQP alone can end in a different (and higher) minimum than
IPOPT, and with the phase it ends in one near IPOPT's.  ``bench/nlp_backends.py`` compares them.
"""

from __future__ import annotations

import numpy as np

from .model import Model

__all__ = ["BarrierModel", "interior_point", "phase_options"]


class BarrierModel:
    """``model`` with mu times the log barrier of the bounds added to f, its gradient and
    its Hessian (diagonal); everything else is the model's.

    ``lbx``, ``ubx``: the NLP's bounds; variables with lbx == ubx get no barrier.  A point
    on or beyond a bound has f = +inf (no line search accepts it).  With
    ``hessian="gn-exact"`` the phase uses the exact Hessian (``fun_gn`` is hidden): the
    Gauss-Newton pattern has no room for the barrier's curvature."""

    fun_gn = None

    def __init__(self, model: Model, lbx: np.ndarray, ubx: np.ndarray, mu: float):
        self.model = model
        self.mu = float(mu)
        free = lbx < ubx
        self.lower = np.flatnonzero(free & np.isfinite(lbx))
        self.upper = np.flatnonzero(free & np.isfinite(ubx))
        self.lo, self.up = lbx[self.lower], ubx[self.upper]

    def __getattr__(self, name):  # the model's functions, patterns and direct solver
        return getattr(self.model, name)

    def _slacks(self, x):
        return x[self.lower] - self.lo, self.up - x[self.upper]

    def _barrier(self, sl, su) -> float:
        if (sl <= 0.0).any() or (su <= 0.0).any():
            return np.inf
        return -self.mu * float(np.log(sl).sum() + np.log(su).sum())

    def barrier(self, x) -> float:
        """mu times the barrier at x (+inf on or beyond a bound)."""
        return self._barrier(*self._slacks(x))

    def fg(self, x):
        f, g = self.model.fg(x)
        return f + self.barrier(x), g

    def all(self, x):
        f, gf, g, jnz = self.model.all(x)
        sl, su = self._slacks(x)
        grad = np.zeros(self.model.n)
        with np.errstate(divide="ignore"):
            grad[self.lower] -= self.mu / sl
            grad[self.upper] += self.mu / su
        return f + self._barrier(sl, su), np.asarray(gf).ravel() + grad, g, jnz

    def hess(self, x, lam_g):
        hnz = np.array(self.model.hess(x, lam_g), dtype=float)
        sl, su = self._slacks(x)
        curvature = np.zeros(self.model.n)
        with np.errstate(divide="ignore"):
            curvature[self.lower] += self.mu / sl ** 2
            curvature[self.upper] += self.mu / su ** 2
        hnz[self.model.h_diagonal] += curvature
        return hnz


def phase_options(opts, mu: float, max_iter: int):
    """The options of the SQP solve of one barrier problem: its stopping test (barrier KKT
    error <= barrier_tol_factor x mu, at most ``max_iter`` iterations)."""
    tol = opts.barrier.barrier_tol_factor * mu
    term = opts.termination
    return opts.replace(tol=max(tol, term.tol), max_iter=max_iter,
                        constr_viol_tol=max(tol, term.constr_viol_tol),
                        dual_inf_tol=max(tol, term.dual_inf_tol),
                        compl_inf_tol=max(tol, term.compl_inf_tol), acceptable_iter=0)


def interior_point(x: np.ndarray, lbx: np.ndarray, ubx: np.ndarray, push: float = 1e-2):
    """x moved inside its bounds by at least min(push max(1, |bound|), push (ubx - lbx))
    on each finite side of the variables with lbx < ubx (IPOPT's bound_push and
    bound_frac, both 1e-2)."""
    x = np.clip(np.asarray(x, dtype=float), lbx, ubx)
    free = lbx < ubx
    with np.errstate(invalid="ignore"):  # (infinite sides are masked out)
        width = np.where(free, ubx - lbx, 0.0)
        lo_gap = np.minimum(push * np.maximum(1.0, np.abs(lbx)), push * width)
        up_gap = np.minimum(push * np.maximum(1.0, np.abs(ubx)), push * width)
        lo = np.where(free & np.isfinite(lbx), lbx + lo_gap, -np.inf)
        up = np.where(free & np.isfinite(ubx), ubx - up_gap, np.inf)
    return np.where(free, np.clip(x, lo, up), x)
