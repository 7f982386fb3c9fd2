"""The sqp-osqp backend: options, per-instance model cache, one SqpLoop per solve."""

from __future__ import annotations

import time

from ..base import Backend
from ..nlp import NLP
from ..result import Result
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
            loop = SqpLoop(self.options, self.name, nlp, model, x0, lam_g0, lam_x0, t0)
            self.last_log = loop.log
            return loop.run()
        except Exception as exc:  # noqa: BLE001 - backends never raise on solver failure
            return failed_result(self.name, x0, lam_g0, lam_x0, t0,
                                 f"SQP crashed: {type(exc).__name__}: {exc}")
