"""The answer of a QP subproblem (:class:`QPResult`), whichever solver gave it: OSQP
(:mod:`.qp`) or the direct KKT solve (:mod:`.kkt`). A module of its own so that both import it
without importing each other (the model builds the direct solver; the OSQP QP reads the
model)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["QPResult"]


@dataclass
class QPResult:
    """A QP's step and multipliers (CasADi sign convention)."""

    ok: bool
    status: str
    d: np.ndarray
    y_g: np.ndarray
    y_x: np.ndarray  # full-length bound multipliers (zeros on unbounded variables)
    iters: int
    time: float  # seconds
    slack: np.ndarray | None = None  # elastic slacks: J d + s within the bounds
    polish: int = 0  # OSQP status_polish: 1 polished, -1 polishing failed, 0 not tried
    act_x: np.ndarray | None = None  # direct KKT solve: active set found (-1/0/+1)
    act_g: np.ndarray | None = None
