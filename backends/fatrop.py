"""FATROP (Vanroye et al., IROS 2023) through CasADi ``nlpsol``: an interior-point method
that factorises the KKT system stage by stage with a Riccati recursion.

FATROP needs an optimal-control structure: x ordered stage by stage (x_0, u_0, x_1, u_1, …),
each stage's rows of g first the gap-closing constraints x_{k+1} = F_k(x_k, u_k), explicit in
the next state, then the stage's own constraints, which depend on (x_k, u_k) only; the
objective a sum of stage terms. CasADi detects that structure from the sparsity
(``structure_detection="auto"``). An implicit one-step scheme such as backward Euler has to
carry the next state as a control (y_k, gap x_{k+1} = y_k, defect in y_k) to be accepted:
:func:`backends.problems.cartpole_swingup_stagewise`. Small NLPs without that structure are
solved as one dense stage; larger ones end ``FAILED`` with FATROP's reason.
"""

from __future__ import annotations

import contextlib
import io
import os
import sys
import tempfile
import time
import weakref
from typing import Any

import casadi as ca
import numpy as np

from .base import Backend
from .nlp import NLP
from .result import Result, Status, bound_violation

__all__ = ["FatropBackend", "DENSE_STAGE_LIMIT"]

DENSE_STAGE_LIMIT = 200
"""Unknowns up to which an NLP without stage structure is solved as one dense stage."""


class FatropBackend(Backend):
    """FATROP. Parameters: ``tol``, ``max_iter``, ``constr_viol_tol`` (the largest violation
    a converged result may have; default 1e-6), ``structure`` (``"auto"``: the stages CasADi
    detects, else one dense stage for NLPs of at most :data:`DENSE_STAGE_LIMIT` unknowns;
    ``"stages"``: detected stages only; ``"dense"``: one stage), ``verbose``,
    ``fatrop_options`` (passed to FATROP verbatim) and ``casadi_options`` (to ``nlpsol``).

    FATROP takes no initial multipliers: a warm start uses the given x only.
    """

    name = "fatrop"
    needs_stages = True

    def __init__(self, tol: float = 1e-8, max_iter: int = 3000, constr_viol_tol: float = 1e-6,
                 structure: str = "auto", verbose: bool = False,
                 fatrop_options: dict[str, Any] | None = None,
                 casadi_options: dict[str, Any] | None = None):
        if structure not in ("auto", "stages", "dense"):
            raise ValueError(f"structure must be 'auto', 'stages' or 'dense', got {structure!r}")
        if int(max_iter) < 1:
            raise ValueError(f"max_iter must be at least 1, got {max_iter!r}")
        self.options = {"tol": float(tol), "max_iter": int(max_iter),
                        "print_level": 5 if verbose else 0, **(fatrop_options or {})}
        self.constr_viol_tol = float(constr_viol_tol)
        self.structure = structure
        self.verbose = verbose
        self.casadi_options = dict(casadi_options or {})
        self._cache: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()

    def __getstate__(self) -> dict:
        return {k: v for k, v in self.__dict__.items() if k != "_cache"}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._cache = weakref.WeakKeyDictionary()

    def _solver(self, nlp: NLP) -> ca.Function:
        if nlp not in self._cache:
            try:
                self._cache[nlp] = self._build(nlp)
            except _NotStagewise as exc:  # detected once, not again at every solve
                self._cache[nlp] = exc
        solver = self._cache[nlp]
        if isinstance(solver, _NotStagewise):
            raise solver
        return solver

    def _build(self, nlp: NLP) -> ca.Function:
        problem = nlp.nlpsol_dict()
        common = {"fatrop": dict(self.options), "print_time": bool(self.verbose),
                  "error_on_fail": False, **self.casadi_options}
        dense = {"structure_detection": "manual", "N": 0, "nx": [0], "nu": [nlp.n],
                 "ng": [nlp.m]}
        if self.structure == "dense":
            return ca.nlpsol(f"{nlp.name}_fatrop", "fatrop", problem, {**common, **dense})
        equality = [bool(e) for e in np.asarray(nlp.lbg) == np.asarray(nlp.ubg)]
        try:
            # The detection warns once per offending row on stderr: keep the first for the
            # message instead of thousands of lines.
            with _captured_stderr() as warnings:
                return ca.nlpsol(f"{nlp.name}_fatrop", "fatrop", problem,
                                 {**common, "structure_detection": "auto", "equality": equality})
        except RuntimeError as exc:
            if self.structure == "stages" or nlp.n > DENSE_STAGE_LIMIT:
                first = next((line for line in warnings if "Structure detection" in line), "")
                raise _NotStagewise(_reason(exc), first) from exc
            return ca.nlpsol(f"{nlp.name}_fatrop", "fatrop", problem, {**common, **dense})

    def solve(self, nlp, x0=None, lam_g0=None, lam_x0=None) -> Result:
        x0, lam_g0, lam_x0 = self._start(nlp, x0, lam_g0, lam_x0)
        t0 = time.perf_counter()
        try:
            solver = self._solver(nlp)
            # FATROP does not stop on a NaN at the start (it loops): check f and g there first.
            f0, g0 = solver.oracle()(x0, nlp.p_or_empty())
            if not (np.isfinite(float(f0)) and np.isfinite(np.asarray(g0, float)).all()):
                return self._failed(x0, lam_g0, lam_x0, t0,
                                    "FATROP not started: f or g is not finite at x0")
            args = dict(x0=x0, lbx=nlp.lbx, ubx=nlp.ubx, lbg=nlp.lbg, ubg=nlp.ubg)
            if nlp.p is not None:
                args["p"] = nlp.p_value
            sol = solver(**args)
            stats = solver.stats()
        except Exception as exc:  # noqa: BLE001 - backends never raise on solver failure
            reason = str(exc) if isinstance(exc, _NotStagewise) else (
                f"FATROP crashed: {type(exc).__name__}: {_reason(exc)}")
            return self._failed(x0, lam_g0, lam_x0, t0, reason)
        x = np.asarray(sol["x"]).reshape(-1)
        g = np.asarray(sol["g"]).reshape(-1)
        violation = max(bound_violation(x, nlp.lbx, nlp.ubx), bound_violation(g, nlp.lbg, nlp.ubg))
        iterations = int(stats.get("iter_count") or 0)
        status, message = self._status(stats, iterations, violation)
        return Result(x=x, lam_g=np.asarray(sol["lam_g"]).reshape(-1),
                      lam_x=np.asarray(sol["lam_x"]).reshape(-1), objective=float(sol["f"]),
                      constraint_violation=violation, iterations=iterations,
                      wall_time_s=time.perf_counter() - t0, status=status, message=message,
                      backend=self.name, stats=dict(stats))

    def _failed(self, x0, lam_g0, lam_x0, t0: float, message: str) -> Result:
        return Result(x=x0, lam_g=lam_g0, lam_x=lam_x0, objective=float("nan"),
                      constraint_violation=float("nan"), iterations=0,
                      wall_time_s=time.perf_counter() - t0, status=Status.FAILED,
                      message=message, backend=self.name)

    def _status(self, stats: dict, iterations: int, violation: float) -> tuple[Status, str]:
        code = stats.get("return_status")
        if stats.get("success") and violation <= self.constr_viol_tol:
            return Status.CONVERGED, f"FATROP converged (return status {code})"
        if iterations >= self.options["max_iter"]:
            return Status.ITERATION_LIMIT, f"FATROP stopped at max_iter ({iterations} iterations)"
        if violation > max(self.constr_viol_tol, 1e-3):
            return (Status.INFEASIBLE, f"FATROP stopped at an infeasible point (return status "
                                       f"{code}, constraint violation {violation:.3g})")
        return Status.FAILED, f"FATROP did not converge (return status {code})"


class _NotStagewise(RuntimeError):
    def __init__(self, reason: str, first_warning: str = ""):
        detail = first_warning.split('WARNING("')[-1].split('")')[0] if first_warning else ""
        super().__init__("FATROP cannot use this NLP: it is not stage-wise (x ordered stage by "
                         "stage, each stage's gap-closing rows x_{k+1} = F(x_k, u_k) first). "
                         f"FATROP's structure detection: {detail or reason}")


@contextlib.contextmanager
def _captured_stderr():
    """Lines written to stderr inside the block: to ``sys.stderr`` (where CasADi's Python
    interface sends its messages) and to file descriptor 2 (C and C++ code)."""
    lines: list[str] = []
    sys.stderr.flush()
    saved_fd, saved_stream = os.dup(2), sys.stderr
    stream = io.StringIO()
    with tempfile.TemporaryFile(mode="w+b") as sink:
        os.dup2(sink.fileno(), 2)
        sys.stderr = stream
        try:
            yield lines
        finally:
            sys.stderr = saved_stream
            os.dup2(saved_fd, 2)
            os.close(saved_fd)
            sink.seek(0)
            lines.extend(stream.getvalue().splitlines())
            lines.extend(sink.read().decode(errors="replace").splitlines())


def _reason(exc: BaseException) -> str:
    """The last line of a CasADi error, without its source location."""
    lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
    return lines[-1] if lines else type(exc).__name__
