"""The SQP main loop: iterate, state between iterations, log and result."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..result import Result, Status, bound_violation
from .convexify import unaugment
from .globalisation import (
    Filter,
    drop_box,
    merit_line_search,
    merit_penalty,
    restoration_line_search,
    update_regularisation,
    update_trust_radius,
)
from .model import Model
from .options import SqpOptions
from .qp import OsqpQP
from .qpresult import QPResult
from .restoration import CompositeStep, QPOutcome
from .subproblem import QPLog, Subproblem, SubproblemBuilder
from .termination import Termination, kkt_errors, project_multipliers, violation

__all__ = ["SqpLoop", "failed_result"]


def failed_result(backend: str, x, lam_g, lam_x, t0: float, msg: str, it: int = 0,
                  status: Status = Status.FAILED) -> Result:
    """A Result without a solution (objective and violation NaN)."""
    return Result(
        x=x, lam_g=lam_g, lam_x=lam_x, objective=float("nan"),
        constraint_violation=float("nan"), iterations=it,
        wall_time_s=time.perf_counter() - t0, status=status, message=msg, backend=backend,
    )


@dataclass
class Point:
    """The iterate, its multipliers (CasADi convention) and f, grad f, g, J values there."""

    x: np.ndarray
    lam_g: np.ndarray
    lam_x: np.ndarray
    f: float = float("nan")
    gf: np.ndarray | None = None
    g: np.ndarray | None = None
    jnz: np.ndarray | None = None


@dataclass
class FinslerState:
    """Finsler weight mu and regularisation delta carried between iterations."""

    mu: float = 0.0
    delta: float = 0.0


@dataclass
class LoopState:
    """What one SQP iteration hands to the next (besides the Point)."""

    nu: float  # merit penalty
    rho_lm: float  # Levenberg-Marquardt weight of restoration steps
    trust_radius: float | None
    gn_phase: bool  # "gn-exact": Gauss-Newton Hessian until it stalls
    fin: FinslerState = field(default_factory=FinslerState)
    it: int = 0
    ws_x: np.ndarray | None = None  # OSQP warm start
    ws_y: np.ndarray | None = None
    stall: int = 0  # restoration steps without decrease in a row
    composite_mode: bool = False  # linearisation was infeasible: skip the plain QP
    delta_used: float = 0.0  # regularisation in the last P (log)
    eps_cap: float = np.inf  # QP accuracy cap, lowered when an inexact step is rejected
    gn_short: int = 0  # short Gauss-Newton steps in a row
    direct_fails: int = 0  # direct KKT fallbacks in a row
    direct_wait: int = 0  # iterations left before the direct solve is tried again


class SqpLoop:
    """One solve of ``nlp`` from (x, lam_g, lam_x) with the functions of ``model``."""

    def __init__(self, opts: SqpOptions, backend: str, nlp, model: Model, x, lam_g, lam_x,
                 t0: float, bound_fraction: float | None = None,
                 previous: SqpLoop | None = None):
        self.opts, self.backend, self.nlp, self.model, self.t0 = opts, backend, nlp, model, t0
        self.bounded = np.flatnonzero(np.isfinite(nlp.lbx) | np.isfinite(nlp.ubx))
        self.point = Point(np.clip(x, nlp.lbx, nlp.ubx), lam_g, lam_x)
        # (a loop after another of the same solve, ``previous``, keeps its OSQP problems:
        # their patterns are the NLP's)
        self.qp = previous.qp if previous is not None else \
            OsqpQP(model, self.bounded, opts.qp.osqp_settings, elastic=False)
        self.log: list[dict] = []
        self.prof = {"eval": 0.0, "hess": 0.0, "convexify": 0.0, "qp": 0.0, "qp_iters": 0,
                     "line_search": 0.0, "kkt": 0.0, "gn_iters": 0, "direct": 0.0,
                     "direct_steps": 0, "direct_fallbacks": 0, "filter_rejections": 0}
        self.state = LoopState(nu=opts.globalisation.nu0,
                               rho_lm=opts.infeasibility.restoration_prox,
                               trust_radius=opts.globalisation.trust_radius,
                               gn_phase=model.fun_gn is not None,
                               fin=FinslerState(0.0, opts.hessian.delta_init))
        self.termination = Termination(opts.termination)
        self.kkt = None
        if opts.qp.direct_qp and model.m > 0 and (
                opts.qp.direct_inequalities or model.eq_rows.size == model.m):
            # (with inequality rows only if direct_inequalities: their infeasible
            # linearisations still go through OSQP's composite step)
            self.kkt = model.kkt()
            self.kkt.delta_last = 0.0  # each solve starts afresh (repeatable)
            self.kkt.delta_min = opts.qp.direct_delta_min
            self.kkt.damped_restarts = opts.qp.direct_damped_restarts
            self.kkt.update_max_solves = opts.qp.direct_update_max_solves
            self.update0 = self.kkt.n_update
            self.fact0 = self.kkt.n_fact
        self.composite = CompositeStep(opts, model, self.bounded, self.kkt, self.prof)
        if previous is not None:
            self.composite.elastic_qp = previous.composite.elastic_qp
        self.builder = SubproblemBuilder(opts, nlp, model, self.kkt, self.prof, self.qp.nrows,
                                         bound_fraction)
        self.prof["build"] = time.perf_counter() - t0  # CasADi functions, patterns
        self.status: Status | None = None
        self.message = ""

    # ------------------------------------------------------------------ driver
    def run(self) -> Result:
        p, model = self.point, self.model
        self._evaluate()
        if not (np.isfinite(p.f) and np.isfinite(p.gf).all() and np.isfinite(p.g).all()):
            return failed_result(self.backend, p.x, p.lam_g, p.lam_x, self.t0,
                                 "NaN/Inf in f, grad f or g at x0")
        if self.opts.verbose:
            lay = model.layout
            print(f"sqp-osqp: {self.nlp.name}  n={model.n} m={model.m}  "
                  f"hessian={model.hessian}  blocks={lay.n_components} (max {lay.max_block})"
                  f"  nnz(P)={model.nnz_p}")
            print(" iter        objective    inf_pr    inf_du   overall  alpha    nu    "
                  "qp_it   qp_ms  status")
        self.filter = Filter(self.opts.globalisation,
                             float(violation(p.g, self.nlp.lbg, self.nlp.ubg).sum()))
        while self._iteration():
            pass
        return self._result()

    def _evaluate(self) -> None:
        te = time.perf_counter()
        p = self.point
        p.f, p.gf, p.g, p.jnz = self.model.all(p.x)
        self.prof["eval"] += time.perf_counter() - te

    def _stop(self, status: Status, message: str) -> bool:
        self.status, self.message = status, message
        return False

    def _iteration(self) -> bool:
        """One SQP iteration; False once the loop ends (status and message set)."""
        p, nlp, st = self.point, self.nlp, self.state
        p.lam_g = project_multipliers(p.lam_g, nlp.lbg, nlp.ubg)
        p.lam_x = project_multipliers(p.lam_x, nlp.lbx, nlp.ubx)
        tk = time.perf_counter()
        errors = kkt_errors(nlp, self.model, p.x, p.gf, p.g, p.jnz, p.lam_g, p.lam_x)
        self.prof["kkt"] += time.perf_counter() - tk
        stop, acceptable = self.termination.check(errors, st.it,
                                                  time.perf_counter() - self.t0)
        if stop is not None:
            return self._stop(*stop)
        sub = self.builder.build(p, st, errors[0])
        if sub is None:
            return self._stop(Status.FAILED, f"NaN/Inf in the Hessian at iteration {st.it}")
        qplog = QPLog(self.prof)
        out = self._solve_qp(sub, qplog, errors[1])
        if out is None:
            return False
        if out.restoration is not None:
            return self._restoration_step(out, qplog, errors)
        return self._merit_step(sub, qplog, out, errors, acceptable)

    # ------------------------------------------------------------------ QP
    def _solve_qp(self, sub: Subproblem, qplog: QPLog, pr: float) -> QPOutcome | None:
        """The step's QP answer: direct solve, OSQP, or the composite step; None (status
        set) when the SQP must stop."""
        st, m = self.state, self.model.m
        out = QPOutcome(None, None, None, sub.rhs_used)
        if sub.direct_note is not None:
            qplog.trace.append(sub.direct_note)
        if sub.direct is not None:
            out.qres = sub.direct
            self.prof["direct_steps"] += 1
            qplog.trace.append(("direct", sub.dinfo, 0))
        elif not (st.composite_mode or self._composite_first(sub, pr)):
            out.qres, out.v, out.y = self._plain_qp(sub, qplog, "qp", st.ws_x, st.ws_y,
                                                    sub.upd)
        qres = out.qres
        failed_kind = qres is None or (not qres.ok and (
            "infeasible" in qres.status.replace("dual", "")
            or "maximum iter" in qres.status))
        if failed_kind and m > 0 and pr > self.opts.termination.constr_viol_tol:
            stop = self.composite.solve(sub, qplog, out, self.qp, st, pr, st.it)
            if stop is not None:
                self._stop(*stop)
                return None
            if out.restoration is not None:
                return out
        elif qres is None:
            st.composite_mode = False
            out.qres, out.v, out.y = self._plain_qp(sub, qplog, "qp", st.ws_x, st.ws_y,
                                                    sub.upd)
        if not out.relaxed:
            self._retry(sub, qplog, out)
        if not out.qres.ok:
            self._stop(Status.FAILED, f"QP subproblem failed at SQP iteration {st.it}: OSQP "
                       f"status '{out.qres.status}' (step rejected; QP trace {qplog.trace})")
            return None
        return out

    def _composite_first(self, sub: Subproblem, pr: float) -> bool:
        """After a failed direct solve at an infeasible point, the composite step goes
        before OSQP when its normal step is a direct solve (cheaper than OSQP on the QP)."""
        return (sub.direct_note is not None and pr > self.opts.termination.constr_viol_tol
                and self.composite.direct_normal_step(self.state))

    def _plain_qp(self, sub: Subproblem, qplog: QPLog, tag: str, ws_x, ws_y, upd):
        sub.ensure_p()
        return qplog.run(tag, self.qp, sub.Px, sub.jnz, sub.q, sub.lo_g, sub.up_g, sub.lo_x,
                         sub.up_x, self.state.nu, ws_x, ws_y, upd)

    def _retry(self, sub: Subproblem, qplog: QPLog, out: QPOutcome) -> None:
        """A QP stopped by OSQP's iteration limit or inaccurate: once more with 10x the
        iterations; an inaccurate answer is kept if the retry is worse.  The retry of an
        inaccurate answer starts from it; after the iteration limit it starts cold (x = y =
        0, rho reset): ADMM had stalled from where it started, and a warm start can keep it
        stalled for many times the iterations a cold start needs."""
        qres = out.qres
        stalled = "maximum iter" in qres.status
        if qres.ok or not (stalled or qres.status == "solved inaccurate"):
            return
        upd2 = dict(sub.upd, max_iter=10 * self.opts.qp.qp_max_iter)
        prev = qres, out.v, out.y
        if stalled:
            self.qp.reset_rho()
            ws_x, ws_y = np.zeros(self.model.n), np.zeros(self.qp.nrows)
        else:
            ws_x, ws_y = out.v, out.y
        qres, v, y = self._plain_qp(sub, qplog, "retry", ws_x, ws_y, upd2)
        if not qres.ok and prev[0].status == "solved inaccurate" and \
                qres.status not in ("solved inaccurate",):
            qres, v, y = prev
        if not qres.ok and qres.status == "solved inaccurate" and np.isfinite(qres.d).all():
            qres.ok = True  # met OSQP's relaxed tolerances; the line search decides
        out.qres, out.v, out.y = qres, v, y

    # ------------------------------------------------------------------ steps
    def _restoration_step(self, out: QPOutcome, qplog: QPLog, errors) -> bool:
        """Line search on 1/2 ||viol(g)||^2 along the restoration step; take it."""
        p, st, nlp, io = self.point, self.state, self.nlp, self.opts.infeasibility
        err, pr, du, _ = errors
        d_r, pred = out.restoration
        ls = restoration_line_search(self.opts.globalisation, self.model,
                                     (nlp.lbx, nlp.ubx), (nlp.lbg, nlp.ubg), p.x, d_r, pred,
                                     out.dist2)
        if not ls.accepted:
            return self._stop(Status.INFEASIBLE,
                              f"feasibility restoration stalled at SQP iteration {st.it}: no "
                              f"decrease of the violation along the restoration step "
                              f"(local infeasibility, max violation {pr:.3e})")
        alpha = ls.alpha
        st.rho_lm = max(st.rho_lm / 10.0, 1e-10) if alpha >= 1.0 else min(st.rho_lm * 10, 1e6)
        p.x = ls.x
        st.ws_x, st.ws_y = None, None
        self._evaluate()
        st.it += 1
        new_viol = violation(p.g, nlp.lbg, nlp.ubg)
        st.stall = st.stall + 1 if 0.5 * float(new_viol @ new_viol) > \
            (1 - 1e-6) * 0.5 * out.dist2 else 0
        trace = qplog.trace
        self.log.append(dict(iter=st.it, objective=p.f, inf_pr=pr, inf_du=du, kkt=err,
                             alpha=alpha, nu=st.nu, qp_iters=qplog.iters, qp_time=qplog.time,
                             qp_status=trace[-1][1], restoration=True, soc=False,
                             hess_mod=0, trace=trace))
        self._print(errors, alpha, qplog, f"{trace[-1][1]} R")
        if st.stall >= io.infeasible_stall_iters:
            return self._stop(Status.INFEASIBLE,
                              f"feasibility restoration stalled for {st.stall} iterations at "
                              f"max violation {bound_violation(p.g, nlp.lbg, nlp.ubg):.3e} "
                              f"(local infeasibility)")
        return True

    def _merit_step(self, sub: Subproblem, qplog: QPLog, out: QPOutcome, errors,
                    acceptable: bool) -> bool:
        """Penalty update, line search (with second-order correction) along the QP step,
        then accept it or handle the rejection."""
        p, st, nlp, model = self.point, self.state, self.nlp, self.model
        qres = out.qres
        d = qres.d
        jd = sub.J @ d
        y_g, y_x = self._multipliers(sub, qres, jd, out.rhs_used)
        st.nu, dphi, phi0 = merit_penalty(self.opts.globalisation, model, st.nu, p.f, sub,
                                          (nlp.lbg, nlp.ubg), d, jd, y_g)
        tl = time.perf_counter()
        soc = None
        if self.opts.globalisation.soc and model.m > 0 and not out.relaxed:
            def soc(gt):
                return self._second_order(sub, qplog, out, jd, gt, (d, y_g, y_x))
        box, g_bounds = (nlp.lbx, nlp.ubx), (nlp.lbg, nlp.ubg)
        ls = None
        if self.opts.globalisation.line_search == "filter":
            ls, f_type = self.filter.search(model, box, g_bounds, p.x, d, p.f, sub.viol1,
                                            float(sub.gf @ d), soc)
            if ls.accepted and not f_type:
                self.filter.add(sub.viol1, p.f)
            self.prof["filter_rejections"] += not ls.accepted
        if ls is None or not ls.accepted:
            ls = merit_line_search(self.opts.globalisation, model, box, g_bounds, p.x, d,
                                   st.nu, phi0, dphi, soc)
        self.prof["line_search"] += time.perf_counter() - tl
        if ls.soc is not None:
            qs, corr = ls.soc
            d = qs.d
            y_g, y_x = self._multipliers(sub, qs, sub.J @ d, nlp.lbg - corr)
        if not ls.accepted:
            return self._rejected(sub, qplog, out, errors, acceptable, dphi, (y_g, y_x))
        self._after_step(sub, ls)
        return self._accept(sub, qplog, out, errors, ls, d, (y_g, y_x))

    def _multipliers(self, sub: Subproblem, qres: QPResult, jd, rhs):
        """The NLP's multiplier estimates from a QP answer (augmentation and trust-region
        faces removed)."""
        y_g, y_x = unaugment(self.model, qres, jd, rhs, sub.mu_used, sub.dset)
        if sub.box_lo is not None:  # a trust-region face is no bound of the NLP
            y_x = drop_box(y_x, sub.box_lo, sub.box_up)
        return y_g, y_x

    def _second_order(self, sub: Subproblem, qplog: QPLog, out: QPOutcome, jd, gt, step):
        """Second-order correction: J d_c within the bounds - (g(x+d) - J d); the direct
        solve reuses its factorisation (new right-hand side).  Returns (QPResult, corr)."""
        nlp = self.nlp
        corr = gt - jd
        lo_c, up_c = nlp.lbg - corr, nlp.ubg - corr
        if sub.direct is not None:
            td = time.perf_counter()
            qs, _, _ = self.kkt.solve(
                sub.hnz, self.state.gn_phase, sub.gf, sub.jnz, lo_c, up_c, sub.lo_x, sub.up_x,
                sub.direct.act_x, sub.direct.act_g,
                max_tries=self.opts.qp.direct_soc_max_tries, delta0=sub.delta_d)
            self.prof["direct"] += time.perf_counter() - td
            if qs is None:
                qs = QPResult(False, "direct failed", *step, 0, 0.0)
        else:
            sub.ensure_p()
            qs, _, _ = self.qp.solve(sub.Px, sub.jnz, sub.q_for(lo_c), lo_c, up_c, sub.lo_x,
                                     sub.up_x, self.state.nu, out.v, out.y, sub.upd)
        qplog.record("soc", qs)
        return qs, corr

    def _rejected(self, sub: Subproblem, qplog: QPLog, out: QPOutcome, errors,
                  acceptable: bool, dphi: float, multipliers) -> bool:
        """No step length decreases the merit: leave Gauss-Newton, or solve the QP more
        accurately, or stop."""
        p, st, qres = self.point, self.state, out.qres
        err, pr, du, _ = errors
        if st.gn_phase:  # Gauss-Newton direction useless: exact Hessian
            st.gn_phase = False
            st.it += 1
            self.log.append(dict(iter=st.it, objective=p.f, inf_pr=pr, inf_du=du, kkt=err,
                                 alpha=0.0, nu=st.nu, qp_iters=qplog.iters,
                                 qp_time=qplog.time, qp_status=qres.status, relaxed=False,
                                 soc=False, hess_mod=0, mu=0.0, polish=qres.polish,
                                 trace=qplog.trace, delta=0.0, trust_radius=st.trust_radius,
                                 qp_eps=sub.eps))
            return True
        if sub.eps > self.opts.qp.qp_eps_min * (1 + 1e-9) and not out.relaxed:
            # an inexact QP step need not descend: keep x, take the QP's multipliers
            # and solve the next QP 100x more accurately
            y_g, y_x = multipliers
            st.eps_cap = sub.eps * 1e-2
            p.lam_g, p.lam_x = y_g, y_x
            st.ws_x, st.ws_y = None, np.concatenate([y_g, y_x[self.bounded]])
            st.it += 1
            self.log.append(dict(iter=st.it, objective=p.f, inf_pr=pr, inf_du=du, kkt=err,
                                 alpha=0.0, nu=st.nu, qp_iters=qplog.iters,
                                 qp_time=qplog.time, qp_status=qres.status, relaxed=False,
                                 soc=False, hess_mod=sub.n_mod, mu=sub.mu_used,
                                 polish=qres.polish, trace=qplog.trace, delta=st.delta_used,
                                 trust_radius=st.trust_radius, qp_eps=sub.eps))
            self._print(errors, 0.0, qplog, f"{qres.status} (step rejected, QP eps -> "
                        f"{st.eps_cap:.0e})")
            return True
        return self._stop(*self.termination.line_search_failed(err, acceptable, st.it, dphi))

    def _after_step(self, sub: Subproblem, ls) -> None:
        """Trust radius, Gauss-Newton phase and regularisation after an accepted step."""
        st, ho = self.state, self.opts.hessian
        st.trust_radius = update_trust_radius(self.opts.globalisation, st.trust_radius,
                                              self.point.x, ls.x, ls.alpha)
        if st.gn_phase:  # Gauss-Newton ends after gn_switch_iters short steps in a row
            st.gn_short = st.gn_short + 1 if ls.alpha < ho.gn_switch_alpha else 0
            if st.gn_short >= ho.gn_switch_iters:
                st.gn_phase = False
        elif ho.convexify == "finsler" and sub.direct is None:
            update_regularisation(ho, st.fin, sub.hnz, ls.alpha, ls.soc is not None)

    def _accept(self, sub: Subproblem, qplog: QPLog, out: QPOutcome, errors, ls, d,
                multipliers) -> bool:
        """Move to the line search's point; multipliers by the dual step rule."""
        p, st, qres = self.point, self.state, out.qres
        err, pr, du, _ = errors
        y_g, y_x = multipliers
        alpha, soc_used = ls.alpha, ls.soc is not None
        p.x = ls.x
        if self.opts.globalisation.dual_step == "full" or alpha >= 1.0:
            p.lam_g, p.lam_x = y_g, y_x
        else:  # damped like the primal step
            p.lam_g = p.lam_g + alpha * (y_g - p.lam_g)
            p.lam_x = p.lam_x + alpha * (y_x - p.lam_x)
        st.ws_x = (1.0 - alpha) * d if not soc_used else None
        st.ws_y = np.concatenate([y_g, y_x[self.bounded]])
        self._evaluate()
        st.it += 1
        self.log.append(dict(iter=st.it, objective=p.f, inf_pr=pr, inf_du=du, kkt=err,
                             alpha=alpha, nu=st.nu, qp_iters=qplog.iters, qp_time=qplog.time,
                             qp_status=qres.status, relaxed=out.relaxed, soc=soc_used,
                             hess_mod=sub.n_mod, mu=sub.mu_used, polish=qres.polish,
                             trace=qplog.trace, delta=st.delta_used,
                             trust_radius=st.trust_radius))
        flag = ("R" if out.relaxed else "") + ("S" if soc_used else "")
        self._print(errors, alpha, qplog, f"{qres.status} {flag}")
        if not (np.isfinite(p.f) and np.isfinite(p.g).all()):
            return self._stop(Status.FAILED, f"NaN/Inf at iteration {st.it}")
        st.stall = 0
        return True

    # ------------------------------------------------------------------ output
    def _print(self, errors, alpha: float, qplog: QPLog, tail: str) -> None:
        if self.opts.verbose:
            err, pr, du, _ = errors
            st = self.state
            print(f"{st.it:5d} {self.point.f:16.9e} {pr:9.2e} {du:9.2e} {err:9.2e} "
                  f"{alpha:6.1e} {st.nu:7.1e} {qplog.iters:6d} {1e3 * qplog.time:7.1f}  {tail}")

    def _result(self) -> Result:
        p, nlp, prof = self.point, self.nlp, self.prof
        wall = time.perf_counter() - self.t0
        if self.kkt is not None:
            prof["direct_factorisations"] = self.kkt.n_fact - self.fact0
            prof["direct_updates"] = self.kkt.n_update - self.update0
        viol = max(bound_violation(p.g, nlp.lbg, nlp.ubg), bound_violation(p.x, nlp.lbx, nlp.ubx))
        prof["total"] = wall
        if self.opts.verbose:
            print(f"sqp-osqp: {self.status.value}: {self.message}")
            print("  time: " + ", ".join(f"{k} {v:.3f}" for k, v in prof.items()
                                         if k != "qp_iters") + f", qp_iters {prof['qp_iters']}")
        return Result(
            x=p.x, lam_g=p.lam_g, lam_x=p.lam_x, objective=float(p.f),
            constraint_violation=viol, iterations=self.state.it, wall_time_s=wall,
            status=self.status, message=self.message, backend=self.backend,
            stats={"profile": prof, "log": self.log, "nu": self.state.nu},
        )
