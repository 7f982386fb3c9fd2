"""Backend-neutral nonlinear program description."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

__all__ = ["NLP", "InvalidNLPError"]


class InvalidNLPError(ValueError):
    """Raised when an :class:`NLP` is malformed. ``field`` names the offending field."""

    def __init__(self, field: str, message: str):
        self.field = field
        super().__init__(f"NLP.{field}: {message}")


def _is_sym(v) -> bool:
    return isinstance(v, (ca.SX, ca.MX))


def _vec(name: str, value, size: int, allow_inf: bool) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidNLPError(name, f"cannot convert to a float array ({exc})") from exc
    if arr.ndim == 0 and size == 1:
        arr = arr.reshape(1)
    if arr.ndim == 2 and 1 in arr.shape:
        arr = arr.reshape(-1)
    if arr.ndim != 1 or arr.size != size:
        raise InvalidNLPError(name, f"expected shape ({size},), got {np.shape(value)}")
    if np.isnan(arr).any():
        raise InvalidNLPError(name, "contains NaN")
    if not allow_inf and not np.isfinite(arr).all():
        raise InvalidNLPError(name, "contains non-finite values")
    return arr


@dataclass(frozen=True, eq=False)
class NLP:
    """min f(x, p)  s.t.  lbg <= g(x, p) <= ubg,  lbx <= x <= ubx.

    ``residuals`` (optional) is a vector r with f == sumsqr(r) + terms without curvature
    worth keeping; it enables a Gauss-Newton Hessian.  ``stage_sizes`` (optional) says x is
    ordered stage by stage with these block sizes.

    Instances compare and hash by identity so backends can cache solvers keyed on them.
    """

    x: ca.SX | ca.MX
    f: ca.SX | ca.MX
    g: ca.SX | ca.MX
    lbx: np.ndarray
    ubx: np.ndarray
    x0: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    p: ca.SX | ca.MX | None = None
    p_value: np.ndarray | None = None
    residuals: ca.SX | ca.MX | None = None
    stage_sizes: tuple[int, ...] | None = None
    name: str = "nlp"
    separable: Any = None
    """A :class:`backends.separable.SeparableRows` whose expression is g's first rows: then
    backends may take g's derivatives node by node
    (:func:`backends.separable.derivative_functions`)."""

    def __post_init__(self):
        set_ = object.__setattr__
        if not _is_sym(self.x):
            raise InvalidNLPError("x", f"expected casadi SX or MX, got {type(self.x).__name__}")
        if not self.x.is_column() or not self.x.is_valid_input():
            raise InvalidNLPError("x", "must be a column vector of purely symbolic entries")
        kind = type(self.x)
        n = self.x.numel()
        f = self.f
        if isinstance(f, (int, float)):
            f = kind(f)
            set_(self, "f", f)
        if not _is_sym(f):
            raise InvalidNLPError("f", f"expected casadi SX or MX, got {type(f).__name__}")
        if type(f) is not kind:
            raise InvalidNLPError("f", f"must be {kind.__name__} like x")
        if f.numel() != 1:
            raise InvalidNLPError("f", f"must be scalar, got shape {f.shape}")
        g = self.g
        if g is None or (isinstance(g, (list, tuple)) and len(g) == 0):
            g = kind(0, 1)
            set_(self, "g", g)
        if not _is_sym(g):
            raise InvalidNLPError("g", f"expected casadi SX or MX, got {type(g).__name__}")
        if type(g) is not kind:
            raise InvalidNLPError("g", f"must be {kind.__name__} like x")
        if g.numel() > 0 and not g.is_column():
            raise InvalidNLPError("g", f"must be a column vector, got shape {g.shape}")
        if g.numel() == 0 and g.shape != (0, 1):
            g = kind(0, 1)
            set_(self, "g", g)
        m = g.numel()

        lbx = _vec("lbx", self.lbx, n, allow_inf=True)
        ubx = _vec("ubx", self.ubx, n, allow_inf=True)
        x0 = _vec("x0", self.x0, n, allow_inf=False)
        lbg = _vec("lbg", self.lbg, m, allow_inf=True)
        ubg = _vec("ubg", self.ubg, m, allow_inf=True)
        for name, lo, hi in (("lbx", lbx, ubx), ("lbg", lbg, ubg)):
            bad = np.flatnonzero(lo > hi)
            if bad.size:
                up = "ubx" if name == "lbx" else "ubg"
                raise InvalidNLPError(name, f"{name} > {up} at indices {bad[:10].tolist()}")
            if np.any(lo == np.inf):
                raise InvalidNLPError(name, "lower bound +inf")
        if np.any(ubx == -np.inf):
            raise InvalidNLPError("ubx", "upper bound -inf")
        if np.any(ubg == -np.inf):
            raise InvalidNLPError("ubg", "upper bound -inf")
        for k, v in (("lbx", lbx), ("ubx", ubx), ("x0", x0), ("lbg", lbg), ("ubg", ubg)):
            v.setflags(write=False)
            set_(self, k, v)

        if self.p is None:
            if self.p_value is not None:
                raise InvalidNLPError("p_value", "given without a parameter symbol p")
        else:
            if not _is_sym(self.p) or type(self.p) is not kind:
                raise InvalidNLPError("p", f"must be {kind.__name__} like x")
            if not self.p.is_valid_input():
                raise InvalidNLPError("p", "must be purely symbolic")
            if self.p_value is None:
                raise InvalidNLPError("p_value", "required when p is given")
            pv = _vec("p_value", self.p_value, self.p.numel(), allow_inf=False)
            pv.setflags(write=False)
            set_(self, "p_value", pv)

        if self.residuals is not None:
            r = self.residuals
            if not _is_sym(r) or type(r) is not kind:
                raise InvalidNLPError("residuals", f"must be {kind.__name__} like x")
            if r.numel() > 0 and not r.is_column():
                raise InvalidNLPError("residuals", f"must be a column vector, got {r.shape}")

        if self.stage_sizes is not None:
            try:
                ss = tuple(int(s) for s in self.stage_sizes)
            except (TypeError, ValueError) as exc:
                raise InvalidNLPError("stage_sizes", "must be a sequence of ints") from exc
            if any(s <= 0 for s in ss) or sum(ss) != n:
                raise InvalidNLPError(
                    "stage_sizes", f"must be positive and sum to n={n}, got sum {sum(ss)}"
                )
            set_(self, "stage_sizes", ss)
        if self.separable is not None:
            if kind is not ca.MX:
                raise InvalidNLPError("separable", "needs an MX NLP")
            if not 0 < self.separable.m <= m:
                raise InvalidNLPError("separable", f"declares {self.separable.m} rows, g has {m}")
        if not isinstance(self.name, str):
            raise InvalidNLPError("name", "must be a string")

    @property
    def n(self) -> int:
        return self.x.numel()

    @property
    def m(self) -> int:
        return self.g.numel()

    @property
    def symbolic_type(self) -> type:
        return type(self.x)

    def nlpsol_dict(self) -> dict:
        d = {"x": self.x, "f": self.f, "g": self.g}
        if self.p is not None:
            d["p"] = self.p
        return d

    def p_or_empty(self) -> np.ndarray:
        return np.zeros(0) if self.p_value is None else np.asarray(self.p_value)
