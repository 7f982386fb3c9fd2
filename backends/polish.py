"""A loose solve, then a tight one warm-started from its primal–dual point.

Interior-point solves of degenerate problems (a variable creeping onto a bound while the
barrier parameter sits at its floor) can spend thousands of iterations where a warm-started
solve from a nearby point, with small initial barrier and bound pushes, takes a few dozen
(IPOPT's ``warm_start_init_point``; Wächter & Biegler, Math. Program. 106, 2006, sec. 3.6 on
the perturbation of the start). :class:`PolishedBackend` stops the first solve at IPOPT's
acceptable level and polishes from there.
"""

from __future__ import annotations

import dataclasses

from .base import Backend
from .nlp import NLP
from .result import Result

__all__ = ["PolishedBackend"]

ACCEPTABLE = "Solved_To_Acceptable_Level"


class PolishedBackend(Backend):
    """Solve with ``early``; if it ends at IPOPT's acceptable level, solve again with
    ``polish`` from its x and multipliers. The polish's answer is returned when it converges,
    else the early one with the polish's ending in its message. Iterations and wall time are
    the sums of both solves."""

    def __init__(self, early: Backend, polish: Backend):
        self.early, self.polish = early, polish
        self.name = early.name

    def solve(self, nlp: NLP, x0=None, lam_g0=None, lam_x0=None) -> Result:
        first = self.early.solve(nlp, x0, lam_g0, lam_x0)
        if first.stats.get("return_status") != ACCEPTABLE:
            return first
        second = self.polish.solve(nlp, first.x, first.lam_g, first.lam_x)
        total = {"iterations": first.iterations + second.iterations,
                 "wall_time_s": first.wall_time_s + second.wall_time_s}
        if second.converged:
            return dataclasses.replace(
                second, **total, message=f"{second.message} (polished in {second.iterations} "
                f"iterations from the acceptable level reached in {first.iterations})")
        return dataclasses.replace(
            first, **total, message=f"{first.message}; the polish from there ended "
            f"{second.status.value} after {second.iterations} iterations ({second.message})")
