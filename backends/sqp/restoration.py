"""Infeasible (or hard) linearisations: the composite step.

Normal step = least-squares linearised violation (Gauss-Newton, tiny prox):
    min 1/2 rho ||d||^2 + 1/2 ||s||^2,  J d + s in [lbg-g, ubg-g], bounds on d;
then the optimality QP with the bounds relaxed by the residual s (feasible by
construction) or an l2-elastic optimality QP; if neither is possible, a Levenberg-Marquardt
restoration step on 1/2 ||viol(g)||^2.  Local infeasibility is declared when the normal
step cannot reduce the linearised violation.  With the direct KKT solve available, the
relaxed QP (and, for all-equality NLPs, the normal step) is tried there first; OSQP solves
what it does not.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..result import Status
from .options import SqpOptions
from .qp import OsqpQP
from .qpresult import QPResult
from .subproblem import QPLog, Subproblem

__all__ = ["QPOutcome", "CompositeStep"]


@dataclass
class QPOutcome:
    """The QP answer of one iteration.  ``v``, ``y``: OSQP's primal/dual vectors (warm
    starts of a retry or second-order correction); ``relaxed``: from a relaxed or elastic
    QP; ``rhs_used``: the equality right-hand sides it was solved with; ``restoration``:
    (step, predicted decrease of 1/2 ||viol||^2) of a restoration step instead."""

    qres: QPResult | None
    v: np.ndarray | None
    y: np.ndarray | None
    rhs_used: np.ndarray
    relaxed: bool = False
    restoration: tuple | None = None
    dist2: float = 0.0  # ||viol(g)||^2 at the iterate (restoration steps)


class CompositeStep:
    """Composite step of an infeasible linearisation; keeps its elastic OSQP problem."""

    def __init__(self, opts: SqpOptions, model, bounded: np.ndarray, kkt, prof: dict):
        self.opts, self.model, self.bounded = opts, model, bounded
        self.kkt = kkt  # DirectKKT for the normal step and relaxed QP (None: OSQP only)
        self.prof = prof  # the solve's profile (its "direct" seconds)
        self.elastic_qp: OsqpQP | None = None

    def solve(self, sub: Subproblem, qplog: QPLog, out: QPOutcome, qp: OsqpQP, state,
              pr: float, it: int):
        """Fill ``out`` with a relaxed/elastic QP answer or a restoration step; sets
        state.composite_mode.  Returns (status, message) when the SQP must stop."""
        io, model, n = self.opts.infeasibility, self.model, self.model.n
        if self.elastic_qp is None:
            self.elastic_qp = OsqpQP(model, self.bounded, self.opts.qp.osqp_settings,
                                     elastic=True)
        Pr = np.zeros(model.nnz_p)
        Pr[model.layout.P_diag_pos] = io.normal_prox
        eps_n = float(np.clip(1e-3 * pr, self.opts.qp.qp_eps_min * 1e-3, sub.eps))
        upd_n = dict(sub.upd, eps_abs=eps_n, eps_rel=eps_n)
        bounds = (sub.lo_g, sub.up_g, sub.lo_x, sub.up_x)
        qe = self._normal_direct(sub, qplog, state)
        if qe is None:
            qe, _, _ = qplog.run("normal", self.elastic_qp, Pr, sub.jnz, np.zeros(n),
                                 *bounds, 1.0, None, None, upd_n)
        if not qe.ok:
            return (Status.FAILED, f"normal-step QP failed at SQP iteration {it}: OSQP status "
                    f"'{qe.status}' (step rejected; QP trace {qplog.trace})")
        dist2 = float(sub.viol_g @ sub.viol_g)
        sn = qe.slack
        lin_pred = 0.5 * dist2 - 0.5 * float(sn @ sn)
        if lin_pred <= io.restoration_stationary_tol * 0.5 * dist2:
            return (Status.INFEASIBLE, f"converged to a point of local infeasibility: "
                    f"linearised constraints infeasible and the least-squares violation "
                    f"cannot be reduced (max violation {pr:.3e})")
        if lin_pred >= io.composite_min_ratio * 0.5 * dist2:
            self._optimality(sub, qplog, out, qp, state, qe)
        # skip the plain QP next time while the linearisation stays infeasible
        state.composite_mode = (float(np.abs(sn).max())
                                > 1e-2 * self.opts.termination.constr_viol_tol)
        if out.relaxed:
            return None
        # pure restoration: Levenberg-Marquardt step on 1/2 ||viol(g)||^2
        Pr[model.layout.P_diag_pos] = state.rho_lm
        qr, _, _ = qplog.run("restoration", self.elastic_qp, Pr, sub.jnz, np.zeros(n),
                             *bounds, 1.0, None, None, upd_n)
        if not qr.ok:
            return (Status.FAILED, f"restoration QP failed at SQP iteration {it}: OSQP "
                    f"status '{qr.status}' (step rejected; QP trace {qplog.trace})")
        sr = qr.slack
        pred_r = 0.5 * dist2 - 0.5 * float(sr @ sr) - 0.5 * state.rho_lm * float(qr.d @ qr.d)
        out.restoration = (qr.d, max(pred_r, 0.0))
        out.dist2 = dist2
        return None

    def _optimality(self, sub: Subproblem, qplog: QPLog, out: QPOutcome, qp: OsqpQP,
                    state, qe: QPResult) -> None:
        """The optimality QP after a normal step qe that removes enough violation."""
        io = self.opts.infeasibility
        sn = qe.slack
        if io.infeasible_qp == "relaxed":
            margin = 1e-6 * np.abs(sn) + 1e-9
            lo_r = sub.lo_g - np.where(sn > 0, sn + margin, 0.0)
            up_r = sub.up_g - np.where(sn < 0, sn - margin, 0.0)
            e = self.model.eq_rows
            lo_r[e] = up_r[e] = sub.lo_g[e] - sn[e]  # equalities stay equalities
            if self._relaxed_direct(sub, qplog, out, state, qe, lo_r, up_r):
                return
            sub.ensure_p()
            qrel, _, _ = qplog.run("relaxed", qp, sub.Px, sub.jnz, sub.q_for(lo_r), lo_r,
                                   up_r, sub.lo_x, sub.up_x, state.nu, qe.d, state.ws_y,
                                   sub.upd)
            if qrel.ok:
                out.qres, out.relaxed, out.rhs_used = qrel, True, lo_r
        if not out.relaxed and io.infeasible_qp == "elastic":
            # l2-elastic optimality QP (always feasible):
            # min model + w/2 ||s||^2,  J d + s in [lbg-g, ubg-g]
            w_el = io.elastic_weight * max(1.0, state.nu)
            sub.ensure_p()
            qel, _, _ = qplog.run("elastic", self.elastic_qp, sub.Px, sub.jnz, sub.q,
                                  sub.lo_g, sub.up_g, sub.lo_x, sub.up_x, w_el, qe.d, None,
                                  sub.upd)
            if qel.ok:
                out.qres, out.relaxed, out.rhs_used = qel, True, sub.lo_g

    def direct_normal_step(self, state) -> bool:
        """Whether the normal step is solved directly (all rows equalities, no trust
        region, the direct solve available)."""
        return (self.kkt is not None and state.trust_radius is None
                and self.model.eq_rows.size == self.model.m)

    def _normal_direct(self, sub: Subproblem, qplog: QPLog, state) -> QPResult | None:
        """The normal step by the direct solve (NLPs whose rows are all equalities, no trust
        region): a bound-constrained least-squares problem; None if it is not solved."""
        if not self.direct_normal_step(state):
            return None
        td = time.perf_counter()
        qe, info = self.kkt.least_squares_step(
            sub.jnz, sub.lo_g, sub.lo_x, sub.up_x, self.opts.infeasibility.normal_prox,
            np.zeros(self.model.n, dtype=np.int8),
            max_tries=self.opts.qp.direct_relaxed_max_tries)
        self.prof["direct"] += time.perf_counter() - td
        qplog.trace.append(("normal-direct", "solved" if qe is not None else info, 0))
        return qe

    def _relaxed_direct(self, sub: Subproblem, qplog: QPLog, out: QPOutcome, state, qe,
                        lo_r, up_r) -> bool:
        """The relaxed QP (feasible: the normal step satisfies it) by the direct KKT solve,
        its active set guessed from the bounds the normal step touches; on success the
        subproblem's P becomes the direct solve's H + delta I.  True if it was solved."""
        if self.kkt is None or state.trust_radius is not None:
            return False
        td = time.perf_counter()
        dn, tol = qe.d, 1e-9 * np.maximum(1.0, np.abs(qe.d))
        act_x = np.where(dn <= sub.lo_x + tol, -1, np.where(dn >= sub.up_x - tol, 1, 0))
        jd = sub.J @ dn
        tol_g = 1e-9 * np.maximum(1.0, np.abs(jd))
        act_g = np.where(jd <= lo_r + tol_g, -1, np.where(jd >= up_r - tol_g, 1, 0))
        res, delta, info = self.kkt.solve(
            sub.hnz, state.gn_phase, sub.gf, sub.jnz, lo_r, up_r, sub.lo_x, sub.up_x,
            act_x, act_g, max_tries=self.opts.qp.direct_relaxed_max_tries, mult_max=1e4)
        self.prof["direct"] += time.perf_counter() - td
        qplog.trace.append(("relaxed-direct", info if res is None else "solved", 0))
        if res is None:
            return False
        sub.use_direct(res, delta)
        state.delta_used = delta
        out.qres, out.relaxed, out.rhs_used = res, True, lo_r
        return True
