"""The identification's closed-loop NLP for a given start, and the inputs it is posed on."""

from __future__ import annotations

import numpy as np

from ..closed_loop import ClosedLoopProblem, build_closed_loop_problem
from ..errors import InputError
from ..gains import Gains
from ..model import GaitModel
from ..phases import PhaseSchedule, phase_schedule
from ..swing_path import SwingPath, fit_swing_path, measured_swings
from ..trial import Trial
from .formulation import Formulation
from .objective import tracking_objective


def check_trial(trial: Trial) -> None:
    """The identification needs a uniform time grid."""
    steps = np.diff(trial.time_s)
    if not np.allclose(steps, steps[0], rtol=1e-6, atol=1e-9):
        raise InputError("time_s", "is not uniformly sampled", "a uniform grid (resample first)")


def closed_loop_problem(trial: Trial, model: GaitModel, swing_path: SwingPath,
                        formulation: Formulation, q, v, tau, gains: Gains | None = None,
                        gain_guess: Gains | None = None,
                        schedule: PhaseSchedule | None = None) -> ClosedLoopProblem:
    """The closed-loop NLP of ``formulation`` on ``trial`` from the guess (q, v, τ), each
    rows × nodes; the gains are unknowns (from ``gain_guess``) when ``gains`` is None.
    ``schedule`` defaults to the phases of the trial's gait events."""
    if schedule is None:
        schedule = phase_schedule(trial.time_s, trial.events)
    objective = tracking_objective(trial, formulation, schedule.torque_active())
    return build_closed_loop_problem(
        model, trial.time_s, trial.belt_speed_mps, schedule, swing_path, objective,
        q, v, tau, gains=gains, gain_guess=gain_guess, gain_bounds=formulation.gain_bounds,
        torque_knot_interval=formulation.torque_knot_interval,
        torque_knots_at_phase_changes=formulation.torque_knots_at_phase_changes,
        contact_margin_bw=formulation.contact_margin_bw,
        contact_threshold_bw=formulation.contact_threshold_bw)


def trial_swing_path(trial: Trial, model: GaitModel) -> SwingPath:
    """Swing path fitted (S2) to the trial's own measured swings."""
    lengths = model.segment_lengths_m
    return fit_swing_path(measured_swings(trial, lengths["thigh"], lengths["shank"]),
                          model.leg_length_m).path


def resolve_swing_path(choice: SwingPath | str, trial: Trial, model: GaitModel) -> SwingPath:
    """The swing path for ``choice`` (a path, ``"fit"``, ``"stored"`` or ``"auto"``)."""
    if isinstance(choice, SwingPath):
        return choice
    stored = trial.truth.get("swing_path")
    if choice == "stored" or (choice == "auto" and stored):
        if not stored:
            raise InputError("swing_path", "the trial stores no swing path", "fit")
        return SwingPath.from_dict(stored)
    if choice in ("fit", "auto"):
        return trial_swing_path(trial, model)
    raise InputError("swing_path", f"{choice!r} is unknown", "fit, stored or auto")
