"""The QP subproblem at an iterate: Hessian values, convexification or direct KKT solve,
the QP's bounds and gradient; and the record of the QP solves of one iteration."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from .convexify import eigen_convexify, finsler_convexify, fixed_hessian_values
from .model import Model
from .options import SqpOptions
from .qpresult import QPResult
from .termination import violation

__all__ = ["Subproblem", "SubproblemBuilder", "QPLog"]


@dataclass
class Subproblem:
    """The QP at one iterate: min 1/2 d'P d + q'd, lo_g <= J d <= up_g, lo_x <= d <= up_x.

    ``direct``: the direct KKT solve's answer (then P = H + delta_d I), else None."""

    model: Model
    hnz: np.ndarray  # Hessian values (upper CSC; Gauss-Newton pattern if gn)
    gn: bool
    gf: np.ndarray
    g: np.ndarray
    jnz: np.ndarray
    J: sp.csc_matrix
    Px: np.ndarray
    mu_used: float  # Finsler weight in P (0: none)
    n_mod: int  # convexification count for the log
    dset: np.ndarray  # variables with the diagonal Finsler term
    lo_g: np.ndarray
    up_g: np.ndarray
    lo_x: np.ndarray
    up_x: np.ndarray
    direct: QPResult | None
    delta_d: float
    dinfo: str
    direct_note: tuple | None
    rhs_used: np.ndarray
    q: np.ndarray = field(init=False)
    eps: float = 0.0  # OSQP accuracy
    upd: dict = field(default_factory=dict)  # OSQP settings of this iteration
    viol1: float = 0.0  # ||viol(g)||_1 at the iterate
    viol_g: np.ndarray | None = None
    box_lo: np.ndarray | None = None  # trust-region faces (None: no trust region)
    box_up: np.ndarray | None = None
    pending: Callable | None = None  # computes (Px, mu_used, n_mod) when first needed

    def ensure_p(self) -> None:
        """Compute the convexified P (and the Finsler-shifted q) if it was deferred: only
        OSQP's QPs and the merit function need it, not the direct solves."""
        if self.pending is not None:
            make, self.pending = self.pending, None
            self.Px, self.mu_used, self.n_mod = make()
            self.q = self.q_for(self.rhs_used)

    def use_direct(self, res: QPResult, delta: float) -> None:
        """Take a direct KKT solve's answer found after the build (the composite step's
        relaxed QP): P becomes H + delta I, without augmentation."""
        self.Px = fixed_hessian_values(self.model, self.hnz, self.gn, delta)
        self.mu_used, self.n_mod, self.pending = 0.0, int(delta > 0), None
        self.q = self.gf
        self.direct, self.delta_d = res, delta

    def __post_init__(self):
        # fixed variables: x is clipped onto them, so their rhs is 0 and q is unchanged
        self.q = self.q_for(self.rhs_used)

    def q_for(self, rhs):
        """QP gradient for equality right-hand sides rhs (Finsler shift)."""
        eq_rows = self.model.eq_rows
        if not (self.mu_used and eq_rows.size):
            return self.gf
        bE = np.zeros(self.model.m)
        bE[eq_rows] = rhs[eq_rows]
        return self.gf - self.mu_used * (self.J.T @ bE)


class QPLog:
    """QP solves of one iteration: iterations, seconds, (kind, status, iterations) trace;
    also added to the solve's profile."""

    def __init__(self, prof: dict):
        self.prof = prof
        self.iters = 0
        self.time = 0.0
        self.trace: list[tuple] = []

    def record(self, tag: str, res: QPResult) -> None:
        self.prof["qp"] += res.time
        self.prof["qp_iters"] += res.iters
        self.iters += res.iters
        self.time += res.time
        self.trace.append((tag, res.status, res.iters))

    def run(self, tag: str, qp, *args):
        """``qp.solve(*args)``, recorded under ``tag``."""
        res, v, y = qp.solve(*args)
        self.record(tag, res)
        return res, v, y


class SubproblemBuilder:
    """Builds the Subproblem of each iterate (Hessian, convexification, direct solve)."""

    def __init__(self, opts: SqpOptions, nlp, model: Model, kkt, prof: dict, qp_rows: int,
                 bound_fraction: float | None = None):
        self.opts, self.nlp, self.model, self.kkt = opts, nlp, model, kkt
        self.prof = prof
        self.qp_rows = qp_rows
        self.bound_fraction = bound_fraction  # QP steps keep 1 - this of each bound distance

    def build(self, point, state, err: float) -> Subproblem | None:
        """The Subproblem at ``point``; None if the Hessian is not finite."""
        nlp, model, prof, ho = self.nlp, self.model, self.prof, self.opts.hessian
        x = point.x
        if state.gn_phase and err <= ho.gn_switch_kkt:
            state.gn_phase = False
        th = time.perf_counter()
        hnz = model.hess_gn(x) if state.gn_phase else model.hess(x, point.lam_g)
        prof["hess"] += time.perf_counter() - th
        if not np.isfinite(hnz).all():
            return None
        dset = model.fixed
        if ho.finsler_active_bounds:
            # variables on a bound whose multiplier holds them there: their step is 0
            # in the QP solution, so mu d_i^2/2 changes nothing there but convexity
            on = (((x <= nlp.lbx) & (point.lam_x < 0))
                  | ((x >= nlp.ubx) & (point.lam_x > 0)))
            dset = np.union1d(model.fixed, np.flatnonzero(on))
        lo_x, up_x = nlp.lbx - x, nlp.ubx - x
        if self.bound_fraction is not None:  # interior phase: stay off the bounds
            lo_x, up_x = self.bound_fraction * lo_x, self.bound_fraction * up_x
        bounds = (nlp.lbg - point.g, nlp.ubg - point.g, lo_x, up_x)
        direct, delta_d, dinfo, note = self._direct(point, state, hnz, bounds)
        state.direct_wait -= 1

        def hessian_values():
            tc = time.perf_counter()
            out = self._hessian_values(point, state, hnz, direct, delta_d, dset)
            prof["convexify"] += time.perf_counter() - tc
            return out

        # (deferred unless the direct solve answered: only OSQP and the merit need P)
        pending = hessian_values if direct is None else None
        Px, mu_used, n_mod = (None, 0.0, 0) if pending else hessian_values()
        J = sp.csc_matrix((point.jnz, model.J_indices, model.J_indptr),
                          shape=(model.m, model.n))
        sub = Subproblem(model, hnz, state.gn_phase, point.gf, point.g, point.jnz, J, Px,
                         mu_used, n_mod, dset, *bounds, direct, delta_d, dinfo, note,
                         rhs_used=nlp.lbg - point.g, pending=pending)
        self._qp_settings(sub, state, x, err)
        return sub

    def _direct(self, point, state, hnz, bounds):
        """Equality QP on a guessed active set (multipliers above OSQP's noise), solved
        exactly; (QPResult or None, delta, info, trace note of a fallback or None)."""
        if (self.kkt is None or state.trust_radius is not None or state.composite_mode
                or state.direct_wait > 0):
            return None, 0.0, "", None
        td = time.perf_counter()
        lam_x, lam_g = point.lam_x, point.lam_g
        thr_x = 1e-6 * max(1.0, float(np.abs(lam_x).max(initial=0.0)))
        thr_g = 1e-6 * max(1.0, float(np.abs(lam_g).max(initial=0.0)))
        act_x = np.where(lam_x < -thr_x, -1, np.where(lam_x > thr_x, 1, 0))
        act_g = np.where(lam_g < -thr_g, -1, np.where(lam_g > thr_g, 1, 0))
        direct, delta_d, dinfo = self.kkt.solve(
            hnz, state.gn_phase, point.gf, point.jnz, *bounds, act_x, act_g,
            max_tries=self.opts.qp.direct_max_tries)
        self.prof["direct"] += time.perf_counter() - td
        if direct is not None:
            state.direct_fails = 0
            return direct, delta_d, dinfo, None
        # back off: skip 1, 2, 4, ... iterations
        self.prof["direct_fallbacks"] += 1
        state.direct_fails += 1
        state.direct_wait = 2 ** (state.direct_fails - 1)
        return None, delta_d, dinfo, ("direct-fallback", dinfo, 0)

    def _hessian_values(self, point, state, hnz, direct, delta_d, dset):
        """(Px, mu_used, n_mod): P convex by construction (direct solve, Gauss-Newton),
        by the Finsler term or by eigenvalue modification; sets state.delta_used."""
        model, ho = self.model, self.opts.hessian
        if direct is not None:
            Px = fixed_hessian_values(model, hnz, state.gn_phase, delta_d)
            state.delta_used = delta_d
            if state.gn_phase:
                self.prof["gn_iters"] += 1
            return Px, 0.0, int(delta_d > 0)
        if state.gn_phase:  # PSD by construction
            Px = fixed_hessian_values(model, hnz, True, ho.hess_reg if ho.hess_reg else None)
            state.delta_used = 0.0
            self.prof["gn_iters"] += 1
            return Px, 0.0, 0
        if ho.convexify == "finsler" and model.hessian == "exact":
            Px, mu_used, state.delta_used, n_mod = finsler_convexify(
                ho, model, point.x, point.lam_g, hnz, state.fin, dset)
            if Px is None:  # no convex model found: eigenvalue modification
                Px, n_mod = eigen_convexify(model, hnz, "abs", ho.eig_floor, ho.hess_reg)
                mu_used = 0.0
            return Px, mu_used, n_mod
        mode = "none" if model.hessian == "gauss-newton" else ho.convexify
        Px, n_mod = eigen_convexify(model, hnz, mode, ho.eig_floor, ho.hess_reg)
        return Px, 0.0, n_mod

    def _qp_settings(self, sub: Subproblem, state, x, err: float) -> None:
        """OSQP accuracy (with the KKT error), polishing, trust-region box, violation."""
        qo, nlp = self.opts.qp, self.nlp
        eps = float(np.clip(qo.qp_eps_factor * err, qo.qp_eps_min, qo.qp_eps_max))
        sub.eps = eps = max(min(eps, state.eps_cap), qo.qp_eps_min)
        sub.upd = {"eps_abs": eps, "eps_rel": eps,
                   "polishing": bool(err < qo.polish_below and self.qp_rows > 0),
                   "max_iter": qo.qp_max_iter}
        tr = state.trust_radius
        if tr is not None:  # box trust region on the (bounded) variables
            sub.lo_x = np.maximum(sub.lo_x, -tr)
            sub.up_x = np.minimum(sub.up_x, tr)
            sub.lo_x[self.model.fixed] = sub.up_x[self.model.fixed] = 0.0
            sub.box_lo, sub.box_up = sub.lo_x > nlp.lbx - x, sub.up_x < nlp.ubx - x
        sub.viol_g = violation(sub.g, nlp.lbg, nlp.ubg)
        sub.viol1 = float(sub.viol_g.sum())
