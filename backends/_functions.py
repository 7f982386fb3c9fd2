"""Fast repeated evaluation of CasADi Functions into persistent numpy buffers."""

from __future__ import annotations

import casadi as ca
import numpy as np

__all__ = ["BufferedFunction"]


class BufferedFunction:
    """Wrap a CasADi Function; ``__call__`` writes inputs into fixed buffers and returns
    the outputs' nonzeros (CasADi column-major CSC order) as numpy arrays (copies)."""

    def __init__(self, fun: ca.Function):
        self.fun = fun
        self._in = [np.zeros(fun.nnz_in(i)) for i in range(fun.n_in())]
        self._out = [np.zeros(fun.nnz_out(i)) for i in range(fun.n_out())]
        try:
            self._buf, self._trigger = fun.buffer()
            for i, a in enumerate(self._in):
                self._buf.set_arg(i, memoryview(a))
            for i, a in enumerate(self._out):
                self._buf.set_res(i, memoryview(a))
        except Exception:  # noqa: BLE001 - buffer API unavailable: use ordinary calls
            self._buf = None

    def sparsity_out(self, i: int) -> ca.Sparsity:
        return self.fun.sparsity_out(i)

    def __call__(self, *args) -> list[np.ndarray]:
        if self._buf is not None:
            for a, v in zip(self._in, args, strict=True):
                if a.size:
                    a[:] = np.ravel(v)
            self._trigger()
            return [o.copy() for o in self._out]
        res = self.fun(*[np.asarray(v, dtype=float).reshape(-1) for v in args])
        if not isinstance(res, (list, tuple)):
            res = [res]
        return [np.asarray(ca.DM(r).nonzeros(), dtype=float) for r in res]
