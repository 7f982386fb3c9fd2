"""Solver-neutral result of an NLP solve."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

import numpy as np

__all__ = ["Status", "Result", "bound_violation"]


class Status(str, Enum):  # noqa: UP042 - fixed interface: (str, Enum)
    CONVERGED = "converged"
    ITERATION_LIMIT = "iteration_limit"
    INFEASIBLE = "infeasible"
    FAILED = "failed"


@dataclass
class Result:
    x: np.ndarray
    lam_g: np.ndarray
    lam_x: np.ndarray
    objective: float
    constraint_violation: float
    iterations: int
    wall_time_s: float
    status: Status
    message: str
    backend: str
    stats: dict = field(default_factory=dict, repr=False)

    @property
    def converged(self) -> bool:
        return self.status is Status.CONVERGED


def bound_violation(v: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> float:
    """Max violation of lo <= v <= hi (0 if empty or satisfied)."""
    if v.size == 0:
        return 0.0
    viol = np.maximum(np.maximum(lo - v, v - hi), 0.0)
    viol = np.nan_to_num(viol, nan=np.inf)
    return float(viol.max())
