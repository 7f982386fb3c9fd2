"""IPOPT through CasADi ``nlpsol``."""

from __future__ import annotations

import threading
import time
import weakref
from typing import Any

import casadi as ca
import numpy as np

from .base import Backend
from .cache import shared_solvers, structure_key
from .nlp import NLP
from .process import reuse_freed_memory, set_blas_threads
from .result import Result, Status, bound_violation
from .separable import derivative_functions

__all__ = ["IpoptBackend"]

_CONVERGED = {
    "Solve_Succeeded": "converged to the requested tolerance",
    "Solved_To_Acceptable_Level": "converged only to the acceptable tolerance",
}
_ITER_LIMIT = {
    "Maximum_Iterations_Exceeded",
    "Maximum_CpuTime_Exceeded",
    "Maximum_WallTime_Exceeded",
}
_INFEASIBLE = {"Infeasible_Problem_Detected"}
_DERIVATIVES = {"grad_f": "nlp_grad_f", "jac_g": "nlp_jac_g", "hess_lag": "nlp_hess_l"}
"""nlpsol's options for user derivative functions, and the names IPOPT's interface gives them."""


class IpoptBackend(Backend):
    """IPOPT with exact Hessian by default.

    Parameters: ``tol``, ``constr_viol_tol``, ``dual_inf_tol``, ``acceptable_tol``,
    ``max_iter``, ``max_cpu_time``, ``linear_solver``, ``hessian_approximation``
    (``"exact"`` or ``"limited-memory"``), ``verbose``, ``expand`` (``None``: expand an MX
    NLP to SX when it can be, else keep it MX; ``True`` insists, ``False`` keeps MX),
    ``separable`` (default True: when the NLP declares node-separable rows,
    :attr:`backends.nlp.NLP.separable`, take their derivatives node by node,
    :func:`backends.separable.derivative_functions`, instead of from the flattened graph; f
    and g are then evaluated on the MX graph unless ``expand=True``),
    ``compile_nodes`` (those node derivatives as compiled C: ``"auto"``, the default, for
    NLPs of :data:`backends.separable.COMPILE_FROM_NODES` nodes or more; True; False),
    ``warm_start`` (use the given multipliers via
    ``warm_start_init_point``; default: whenever multipliers are passed),
    ``reuse_freed_memory`` (default True: MUMPS's factorisations 25–30 % faster on large
    NLPs) and ``blas_threads`` (default None: the library's own, a thread per core; an integer
    limits casadi's OpenBLAS), process-wide settings applied before the solve
    (:mod:`backends.process`), and
    ``ipopt_options`` / any other keyword, passed to IPOPT verbatim.  ``casadi_options``
    are passed to ``nlpsol`` itself.

    A built solver is reused for every NLP of the same structure with the same options
    (:data:`backends.cache.shared_solvers`), so the starts of a multi-start build it once.
    """

    name = "ipopt"

    def __init__(
        self,
        tol: float = 1e-8,
        constr_viol_tol: float | None = None,
        dual_inf_tol: float | None = None,
        acceptable_tol: float | None = None,
        max_iter: int = 3000,
        max_cpu_time: float | None = None,
        linear_solver: str = "mumps",
        hessian_approximation: str = "exact",
        verbose: bool = False,
        expand: bool | None = None,
        separable: bool = True,
        compile_nodes: bool | str = "auto",
        warm_start: bool | None = None,
        reuse_freed_memory: bool = True,
        blas_threads: int | None = None,
        ipopt_options: dict[str, Any] | None = None,
        casadi_options: dict[str, Any] | None = None,
        **extra_ipopt_options: Any,
    ):
        if hessian_approximation not in ("exact", "limited-memory"):
            raise ValueError(
                "hessian_approximation must be 'exact' or 'limited-memory', "
                f"got {hessian_approximation!r}"
            )
        opts: dict[str, Any] = {
            "tol": float(tol),
            "max_iter": int(max_iter),
            "linear_solver": linear_solver,
            "hessian_approximation": hessian_approximation,
            "print_level": 5 if verbose else 0,
            "sb": "yes",
        }
        for k, v in (
            ("constr_viol_tol", constr_viol_tol),
            ("dual_inf_tol", dual_inf_tol),
            ("acceptable_tol", acceptable_tol),
            ("max_cpu_time", max_cpu_time),
        ):
            if v is not None:
                opts[k] = float(v)
        opts.update(ipopt_options or {})
        opts.update(extra_ipopt_options)
        self.ipopt_options = opts
        self.verbose = verbose
        self.expand = expand
        self.separable = bool(separable)
        if compile_nodes not in (True, False, "auto"):
            raise ValueError(f"compile_nodes must be True, False or 'auto', got {compile_nodes!r}")
        self.compile_nodes = compile_nodes
        self.warm_start = warm_start
        if blas_threads is not None and int(blas_threads) < 1:
            raise ValueError(f"blas_threads must be at least 1 or None, got {blas_threads!r}")
        self.reuse_freed_memory = bool(reuse_freed_memory)
        self.blas_threads = None if blas_threads is None else int(blas_threads)
        self.casadi_options = dict(casadi_options or {})
        self._cache: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()

    def __getstate__(self) -> dict:
        # Solvers are not picklable; a copy sent to a worker process rebuilds its own.
        return {k: v for k, v in self.__dict__.items() if k != "_cache"}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update({"reuse_freed_memory": True, "blas_threads": None, **state})
        self._cache = weakref.WeakKeyDictionary()

    # ------------------------------------------------------------------ build
    def _solver(self, nlp: NLP, warm: bool) -> ca.Function:
        per_nlp = self._cache.setdefault(nlp, {})
        if warm not in per_nlp:
            structure = structure_key(nlp)
            if structure is None:
                per_nlp[warm] = self._build(nlp, warm)
            else:
                # A CasADi solver is not safe to call from two threads at once: one per thread.
                thread = threading.get_ident()
                casadi = repr(sorted(self.casadi_options.items(), key=lambda item: item[0]))
                options = repr(sorted(self.ipopt_options.items()))
                derivatives = (self.expand, self._node_derivatives(nlp), self.compile_nodes)
                family = ("ipopt", structure, derivatives, casadi)
                sibling = shared_solvers.find(
                    lambda key: key[:4] == family and key[-1] == thread)
                per_nlp[warm] = shared_solvers.get(
                    (*family, options, warm, thread),
                    lambda: self._build(nlp, warm, sibling))
        return per_nlp[warm]

    def _build(self, nlp: NLP, warm: bool, sibling: ca.Function | None = None) -> ca.Function:
        """``nlpsol`` for ``nlp``. A ``sibling`` (a solver of the same structure built with
        other options) lends its oracle and derivative functions, so only IPOPT's options
        are new: the second solver then skips expanding the graph and generating its Hessian
        again, the bulk of a build."""
        ipopt = dict(self.ipopt_options)
        if warm:
            ipopt.setdefault("warm_start_init_point", "yes")
            ipopt.setdefault("warm_start_bound_push", 1e-9)
            ipopt.setdefault("warm_start_mult_bound_push", 1e-9)
            ipopt.setdefault("mu_init", 1e-6)
        opts = {"ipopt": ipopt, "print_time": bool(self.verbose), "error_on_fail": False}
        opts.update(self.casadi_options)
        if sibling is not None:
            exact = ipopt.get("hessian_approximation", "exact") == "exact"
            for option, function in _DERIVATIVES.items():
                if (option != "hess_lag" or exact) and sibling.has_function(function):
                    opts.setdefault(option, sibling.get_function(function))
            return ca.nlpsol(f"{nlp.name}_ipopt", "ipopt", sibling.oracle(), opts)
        problem = nlp.nlpsol_dict()
        node_derivatives = self._node_derivatives(nlp)
        if node_derivatives:
            exact = ipopt.get("hessian_approximation", "exact") == "exact"
            for option, function in derivative_functions(nlp, exact, self.compile_nodes).items():
                opts.setdefault(option, function)
        # With node derivatives only f and g come from the oracle: expanding it would cost
        # more than it saves, so it is expanded only on request.
        expand = self.expand if node_derivatives else self.expand is not False
        if nlp.symbolic_type is ca.MX and expand:
            try:
                problem = _expanded(nlp)
            except RuntimeError:  # e.g. an external or callback node: keep the MX graph
                if self.expand:
                    raise
        return ca.nlpsol(f"{nlp.name}_ipopt", "ipopt", problem, opts)

    def _node_derivatives(self, nlp: NLP) -> bool:
        return self.separable and nlp.separable is not None

    # ------------------------------------------------------------------ solve
    def solve(self, nlp, x0=None, lam_g0=None, lam_x0=None) -> Result:
        given_mult = lam_g0 is not None or lam_x0 is not None
        x0, lam_g0, lam_x0 = self._start(nlp, x0, lam_g0, lam_x0)
        warm = self.warm_start if self.warm_start is not None else given_mult
        if self.reuse_freed_memory:
            reuse_freed_memory()
        if self.blas_threads is not None:
            set_blas_threads(self.blas_threads)
        t0 = time.perf_counter()
        try:
            solver = self._solver(nlp, bool(warm))
            args = dict(
                x0=x0, lbx=nlp.lbx, ubx=nlp.ubx, lbg=nlp.lbg, ubg=nlp.ubg,
                lam_g0=lam_g0, lam_x0=lam_x0,
            )
            if nlp.p is not None:
                args["p"] = nlp.p_value
            sol = solver(**args)
            stats = solver.stats()
        except Exception as exc:  # noqa: BLE001 - backends never raise on solver failure
            return Result(
                x=x0, lam_g=lam_g0, lam_x=lam_x0, objective=float("nan"),
                constraint_violation=float("nan"), iterations=0,
                wall_time_s=time.perf_counter() - t0, status=Status.FAILED,
                message=f"IPOPT crashed: {type(exc).__name__}: {exc}", backend=self.name,
            )
        wall = time.perf_counter() - t0
        x = np.asarray(sol["x"]).reshape(-1)
        g = np.asarray(sol["g"]).reshape(-1)
        viol = max(bound_violation(x, nlp.lbx, nlp.ubx), bound_violation(g, nlp.lbg, nlp.ubg))
        rs = str(stats.get("return_status", "unknown"))
        status, message = self._map_status(rs, viol)
        iters = stats.get("iter_count", 0)
        return Result(
            x=x,
            lam_g=np.asarray(sol["lam_g"]).reshape(-1),
            lam_x=np.asarray(sol["lam_x"]).reshape(-1),
            objective=float(sol["f"]),
            constraint_violation=viol,
            iterations=int(iters) if iters is not None else 0,
            wall_time_s=wall,
            status=status,
            message=message,
            backend=self.name,
            stats={k: v for k, v in stats.items() if k not in ("iterations",)},
        )

    def _map_status(self, rs: str, viol: float) -> tuple[Status, str]:
        if rs in _CONVERGED:
            return Status.CONVERGED, f"IPOPT {rs}: {_CONVERGED[rs]}"
        if rs in _ITER_LIMIT:
            return Status.ITERATION_LIMIT, f"IPOPT {rs}"
        if rs in _INFEASIBLE:
            return Status.INFEASIBLE, f"IPOPT {rs}: converged to a point of local infeasibility"
        cvt = float(self.ipopt_options.get("constr_viol_tol", 1e-4))
        if rs == "Restoration_Failed" and viol > cvt:
            return (
                Status.INFEASIBLE,
                f"IPOPT {rs}: restoration phase failed at an infeasible point "
                f"(constraint violation {viol:.3g} > {cvt:g})",
            )
        return Status.FAILED, f"IPOPT {rs}"


def _expanded(nlp: NLP) -> dict:
    """``nlp``'s f and g as one SX graph (raises RuntimeError when the MX is not expandable).

    On large NLPs IPOPT's iterations run several times faster on the SX graph than on the MX
    one (its Lagrangian Hessian evaluates faster), for a one-off cost of building it.
    """
    inputs = [nlp.x] + ([nlp.p] if nlp.p is not None else [])
    base = ca.Function(f"{nlp.name}_base", inputs, [nlp.f, nlp.g]).expand()
    symbols = [ca.SX.sym("x", nlp.n)] + ([ca.SX.sym("p", nlp.p.numel())] if nlp.p is not None
                                        else [])
    f, g = base(*symbols)
    problem = {"x": symbols[0], "f": f, "g": g}
    if nlp.p is not None:
        problem["p"] = symbols[1]
    return problem
