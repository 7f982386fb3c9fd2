"""The sqp-osqp backend: options, per-instance model cache, one SqpLoop per solve."""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from ..base import Backend
from ..nlp import NLP
from ..result import Result, Status, bound_violation
from .barrier import BarrierModel, interior_point, phase_options
from .loop import SqpLoop, failed_result
from .model import ModelCache
from .options import SqpOptions

__all__ = ["SqpOsqpBackend"]


class SqpOsqpBackend(Backend):
    """SQP with OSQP subproblems (see :mod:`backends.sqp`).

    ``SqpOsqpBackend(max_iter=100, hessian="gn-exact")`` takes the flat option names of
    :class:`~backends.sqp.options.SqpOptions`' groups; ``SqpOsqpBackend(options)`` a whole
    SqpOptions (flat keywords then override it).  The CasADi functions of each NLP solved
    are built once and kept by this backend (``model_cache``) while the NLP lives.
    """

    name = "sqp-osqp"

    def __init__(self, options: SqpOptions | None = None, **flat):
        if options is None:
            options = SqpOptions()
        elif not isinstance(options, SqpOptions):
            raise TypeError(f"options must be SqpOptions, got {type(options).__name__} "
                            "(pass single options by keyword)")
        self.options = options.replace(**flat) if flat else options
        self.model_cache = ModelCache()
        self.last_log: list[dict] = []

    def _hessian_mode(self, nlp: NLP) -> str:
        hessian = self.options.hessian.hessian
        if hessian == "auto":
            return "gauss-newton" if nlp.residuals is not None else "exact"
        if hessian in ("gauss-newton", "gn-exact") and nlp.residuals is None:
            raise ValueError(f"hessian={hessian!r} needs nlp.residuals")
        return hessian

    def solve(self, nlp, x0=None, lam_g0=None, lam_x0=None) -> Result:
        x0, lam_g0, lam_x0 = self._start(nlp, x0, lam_g0, lam_x0)
        mode = self._hessian_mode(nlp)
        ho = self.options.hessian
        t0 = time.perf_counter()
        try:
            model = self.model_cache.get(nlp, mode, ho.expand, ho.eig_block_max, ho.separable)
        except Exception as exc:  # noqa: BLE001
            return failed_result(self.name, x0, lam_g0, lam_x0, t0, "building CasADi "
                                 f"functions failed: {type(exc).__name__}: {exc}")
        try:
            phases, previous = [], None
            schedule = self.options.barrier.schedule()
            if schedule and self._infeasible_enough(nlp, model, x0):
                x0, lam_g0, lam_x0, phases, previous = self._interior_phase(
                    nlp, model, x0, lam_g0, lam_x0, t0, schedule)
            used = sum(r.iterations for _, r in phases)
            opts = self.options
            if phases:
                opts = opts.replace(max_iter=max(opts.termination.max_iter - used, 1))
            loop = SqpLoop(opts, self.name, nlp, model, x0, lam_g0, lam_x0, t0,
                           previous=previous)
            result = loop.run()
            if phases:
                result = _with_phases(result, phases)
            self.last_log = result.stats.get("log", loop.log)
            return result
        except Exception as exc:  # noqa: BLE001 - backends never raise on solver failure
            return failed_result(self.name, x0, lam_g0, lam_x0, t0,
                                 f"SQP crashed: {type(exc).__name__}: {exc}")

    def _infeasible_enough(self, nlp: NLP, model, x0) -> bool:
        """Whether the interior phase runs from x0 (``barrier_infeasible_start_only``: only
        if x0 violates the constraints by more than constr_viol_tol)."""
        if not self.options.barrier.barrier_infeasible_start_only:
            return True
        _, g = model.fg(np.clip(x0, nlp.lbx, nlp.ubx))
        g = np.asarray(g, dtype=float).ravel()
        return not (bound_violation(g, nlp.lbg, nlp.ubg)
                    <= self.options.termination.constr_viol_tol)

    def _interior_phase(self, nlp: NLP, model, x, lam_g, lam_x, t0: float, schedule):
        """SQP solves of the barrier problems (:mod:`backends.sqp.barrier`) from x pushed
        into the interior; returns the SQP proper's start (x, lam_g, lam_x), the
        [(mu, Result)] of the phases and the last phase's loop.  A phase that fails ends
        the interior phase there."""
        bo = self.options.barrier
        x = interior_point(x, nlp.lbx, nlp.ubx)
        phases, loop = [], None
        budget = self.options.termination.max_iter
        for mu in schedule:
            cap = min(bo.barrier_phase_max_iter, budget - 1)
            if cap < 1:
                break
            barrier_model = BarrierModel(model, nlp.lbx, nlp.ubx, mu)
            if self.options.verbose:
                print(f"sqp-osqp: interior phase, barrier weight mu = {mu:g}")
            loop = SqpLoop(phase_options(self.options, mu, cap), self.name, nlp,
                           barrier_model, x, lam_g, lam_x, t0,
                           bound_fraction=bo.fraction_to_boundary, previous=loop)
            result = loop.run()
            phases.append((mu, result))
            budget -= result.iterations
            if not np.isfinite(result.x).all() or barrier_model.barrier(result.x) == np.inf:
                break  # (keep the last interior point)
            x, lam_g, lam_x = result.x, result.lam_g, result.lam_x
            if result.status in (Status.FAILED, Status.INFEASIBLE):
                break
        return x, lam_g, lam_x, phases, loop


def _with_phases(result: Result, phases) -> Result:
    """``result`` of the SQP proper with the interior phase's iterations, profile and log
    (each log entry of a phase carries its ``barrier_mu``) put before its own."""
    log, profile, offset = [], {}, 0
    for mu, phase in phases + [(0.0, result)]:
        for entry in phase.stats.get("log", []):
            log.append(dict(entry, iter=entry["iter"] + offset, barrier_mu=mu))
        offset += phase.iterations
        for key, value in phase.stats.get("profile", {}).items():
            if isinstance(value, int | float) and key not in ("total", "build"):
                profile[key] = profile.get(key, 0) + value
    # (each loop's "build" is its time from the solve's start: the first one's is the build)
    profile["build"] = phases[0][1].stats.get("profile", {}).get("build", 0.0)
    profile["total"] = result.wall_time_s
    weights = ", ".join(f"{mu:g}" for mu, _ in phases)
    message = (f"{result.message} (after an interior phase of "
               f"{sum(p.iterations for _, p in phases)} iterations, mu = {weights})")
    stats = dict(result.stats, log=log, profile=profile,
                 barrier_phases=[(mu, p.status.value, p.iterations) for mu, p in phases])
    return dataclasses.replace(result, iterations=offset, message=message, stats=stats)
