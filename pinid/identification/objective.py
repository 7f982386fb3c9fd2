"""The identification's objective as named, weighted residual terms (gait paper 2.4, S4).

Terms: ``"tracking"`` (tracked coordinates against the data; deg, pelvis cm), ``"torque"``
(open-loop torques, N m) and ``"torque_rate"`` (their rates, kN m/s), each weighted by
:class:`~pinid.identification.Formulation`'s weight over its number of entries, so each is a
mean square. :class:`~pinid.collocation.LeastSquares` turns them into the objective, the
Gauss–Newton residuals and the rows the standard errors read the measurement noise into.
"""

from __future__ import annotations

from collections.abc import Callable

import casadi as ca
import numpy as np

from ..closed_loop import masked_torque_rate
from ..collocation import ResidualTerm
from ..errors import InputError
from ..model import NU
from ..trial import Trial
from .formulation import Formulation

TRACKING = "tracking"
"""Name of the residual term that compares the model's coordinates with the measured ones."""
TORQUE = "torque"
TORQUE_RATE = "torque_rate"


def tracking_objective(trial: Trial, formulation: Formulation,
                       active: np.ndarray | None = None
                       ) -> Callable[[dict], tuple[ResidualTerm, ...]]:
    """blocks → the tracking and torque-prior terms of ``trial`` under ``formulation``.

    ``active`` (6 × N, default all) marks the open-loop torques (see
    :func:`~pinid.closed_loop.masked_torque_rate`). Coordinates the trial did not measure
    (:attr:`~pinid.trial.Trial.unmeasured`) are not tracked.
    """
    rows = [row for row in formulation.tracked if row in trial.measured_rows]
    if not rows:
        raise InputError("tracked", f"{formulation.tracked} holds no measured coordinate",
                         "at least one row the trial measured")
    measured = ca.DM(trial.q.T[rows])
    nodes = len(trial.time_s)
    units = ca.repmat(ca.DM([100.0 if r < 2 else 180.0 / np.pi for r in rows]), 1, nodes)
    if active is None:
        active = np.ones((NU, nodes), bool)

    def terms(blocks: dict) -> tuple[ResidualTerm, ...]:
        error = (blocks["q"][rows, :] - measured) * units
        tau = blocks["tau_open"]
        rate = masked_torque_rate(tau, active, trial.sample_rate_hz)
        return (ResidualTerm(TRACKING, formulation.tracking_weight / (len(rows) * nodes), error),
                ResidualTerm(TORQUE, formulation.torque_weight / (NU * nodes), tau),
                ResidualTerm(TORQUE_RATE, formulation.torque_rate_weight / (NU * nodes), rate))

    return terms
