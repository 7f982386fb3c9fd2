"""Abstract backend interface."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from .nlp import NLP, InvalidNLPError
from .result import Result

__all__ = ["Backend"]


class Backend(ABC):
    """A solver for :class:`~backends.nlp.NLP`. Never raises on solver failure."""

    name: str = "abstract"
    needs_stages: bool = False
    """True for a backend that solves only NLPs posed stage by stage (:mod:`backends.fatrop`)."""

    @abstractmethod
    def solve(
        self,
        nlp: NLP,
        x0: np.ndarray | None = None,
        lam_g0: np.ndarray | None = None,
        lam_x0: np.ndarray | None = None,
    ) -> Result: ...

    @staticmethod
    def _start(nlp: NLP, x0, lam_g0, lam_x0):
        """Validated starting point and multipliers (typed error naming the argument)."""
        if not isinstance(nlp, NLP):
            raise TypeError(f"expected an NLP, got {type(nlp).__name__}")

        def chk(name, v, size, default):
            if v is None:
                return np.array(default, dtype=float, copy=True)
            arr = np.asarray(v, dtype=float).reshape(-1)
            if arr.size != size:
                raise InvalidNLPError(name, f"expected {size} values, got {arr.size}")
            if not np.isfinite(arr).all():
                raise InvalidNLPError(name, "contains non-finite values")
            return arr.copy()

        return (
            chk("x0", x0, nlp.n, nlp.x0),
            chk("lam_g0", lam_g0, nlp.m, np.zeros(nlp.m)),
            chk("lam_x0", lam_x0, nlp.n, np.zeros(nlp.n)),
        )

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r})"
