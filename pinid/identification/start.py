"""How a start is prepared: :class:`StartStrategy`, the start's guess and the staged start.

Each start solves stages before the identification itself (the gait paper starts from the
data directly): stage 0, an open-loop fit (smooth per-node torques) to the data low-passed at
``stage0_cutoff_hz``; then the closed loop with the gains fixed at the start's values. Only then
are the gains freed. Starts from the raw data tend to land in minima where the swing foot
touches down early or late.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from backends import Backend

from ..closed_loop import ClosedLoopProblem, vertical_loads_bw
from ..errors import InputError
from ..gains import GAIN_NAMES, Gains
from ..model import GaitModel
from ..phases import PhaseSchedule, phase_schedule
from ..settings import known_fields, setting
from ..swing_path import SwingPath
from ..trial import Trial
from .backend import identification_backend
from .diagnostics import gains_on_bound
from .formulation import Formulation
from .problem import check_trial, closed_loop_problem

TORQUE_CLIP_NM = 1000.0
"""Bound (N m) on the inverse-dynamics torques of the first guess."""


@dataclass(frozen=True)
class StartStrategy:
    """How each start's first guess is made (the NLP solved is :class:`Formulation`'s)."""

    homotopy: bool = setting(True,
        "solve the stages (open-loop fit, fixed-gain closed loop) before freeing the "
        "gains; without, start from the perturbed low-passed data")
    fixed_gain_stage: bool = setting(True,
        "before freeing the gains, solve the closed loop with the gains fixed at the "
        "start's values (a feasible closed-loop motion to start from)")
    stage0_cutoff_hz: float = setting(6.0,
        "low-pass cutoff (Hz) of the data the start follows and stage 0 tracks")
    stage0_tracks_raw: bool = setting(False,
        "stage 0 tracks the raw data instead of the low-passed data (its torques are "
        "smooth, so its motion does not follow the noise; the guess it starts from is "
        "still low-passed)")
    state_perturbation_deg: float = setting(0.5,
        "standard deviation (deg) of the smooth random perturbation of the start's "
        "angles")
    stage0_torque_rate_weight: float = setting(1.0,
        "weight of the torque-rate prior ((kN m/s)²) in stage 0")

    def __post_init__(self) -> None:
        if not 0 < self.stage0_cutoff_hz <= 25:
            raise InputError("stage0_cutoff_hz", f"{self.stage0_cutoff_hz} is out of range",
                             "0 to 25 Hz")
        if not 0 <= self.state_perturbation_deg <= 10:
            raise InputError("state_perturbation_deg",
                             f"{self.state_perturbation_deg} is out of range", "0 to 10 deg")
        if not 0 <= self.stage0_torque_rate_weight <= 1e6:
            raise InputError("stage0_torque_rate_weight",
                             f"{self.stage0_torque_rate_weight} is out of range", "0 to 1e6")

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> StartStrategy:
        """A strategy from :meth:`to_dict`'s fields (other keys are ignored)."""
        return cls(**known_fields(cls, data))


def lowpass(q: np.ndarray, sample_rate_hz: float, cutoff_hz: float) -> np.ndarray:
    """Zero-lag 4th-order Butterworth low-pass of each column of ``q`` (n × m)."""
    from scipy.signal import butter, sosfiltfilt

    cutoff = min(cutoff_hz, 0.4 * sample_rate_hz)
    return sosfiltfilt(butter(4, cutoff, fs=sample_rate_hz, output="sos"), q, axis=0)


def initial_guess(trial: Trial, model: GaitModel, rng: np.random.Generator,
                  perturbation_deg: float):
    """(q, v, τ) start of the solver: the trial's angles plus a smooth random perturbation
    (std ``perturbation_deg``), velocities by backward differences, and the joint torques of
    inverse dynamics (with contact) of that motion."""
    rate = trial.sample_rate_hz
    q = trial.q.copy()
    if perturbation_deg > 0:
        wobble = lowpass(rng.standard_normal(q[:, 2:].shape), rate, 1.0)
        wobble *= np.radians(perturbation_deg) / max(np.std(wobble), 1e-12)
        q[:, 2:] += wobble
    nodes = len(trial.time_s)
    # Backward differences, as the collocation's kinematic rows q_k − q_{k−1} = h v_k require:
    # central differences leave those rows violated and send the first Newton steps astray.
    v = np.vstack([np.zeros((1, 9)), np.diff(q, axis=0)]) / np.gradient(trial.time_s)[:, None]
    v[0] = v[1]
    a = np.vstack([np.zeros((1, 9)), np.diff(v, axis=0)]) / np.gradient(trial.time_s)[:, None]
    residual = model.residual.map(nodes)(q.T, v.T, a.T, np.zeros((6, nodes)),
                                         trial.belt_speed_mps[None, :])
    return q.T, v.T, np.clip(np.array(residual)[3:], -TORQUE_CLIP_NM, TORQUE_CLIP_NM)


def draw_gains(rng: np.random.Generator, bounds: dict) -> Gains:
    """Start gains uniform within ``bounds`` (the first draws of a start's generator)."""
    return Gains(**{n: float(rng.uniform(*bounds[n])) for n in GAIN_NAMES})


def _stage_result(backend: Backend, problem: ClosedLoopProblem, iterations: int):
    """Solve ``problem``; (its unpacked solution or None, iterations so far)."""
    result = backend.solve(problem.nlp)
    usable = result.status.value in ("converged", "iteration_limit")
    return (problem.unpack(result.x) if usable else None), iterations + result.iterations


def held_gains(problem: ClosedLoopProblem) -> ClosedLoopProblem:
    """``problem`` (free gains) with its gains held at their start by equal bounds.

    IPOPT turns fixed variables into parameters (``fixed_variable_treatment``), so this is the
    closed loop with fixed gains, but its NLP has the identification's structure: the two
    stages share one built solver (``backends.cache``), which saves a build per trial (the
    costliest part of a short solve).
    """
    index, _ = problem.variables.locate("gains")
    lbx, ubx = np.array(problem.nlp.lbx, float), np.array(problem.nlp.ubx, float)
    lbx[index] = ubx[index] = np.asarray(problem.nlp.x0, float)[index]
    return dataclasses.replace(problem, nlp=dataclasses.replace(problem.nlp, lbx=lbx, ubx=ubx))


def released_gains(problem: ClosedLoopProblem, x: np.ndarray,
                   bounds: dict[str, tuple[float, float]]) -> ClosedLoopProblem:
    """``problem`` started at its solution ``x`` with the gains' bounds widened to ``bounds``
    (the same NLP structure, so the same built solver)."""
    index, scale = problem.variables.locate("gains")  # the NLP's unknowns are scaled
    lbx, ubx = np.array(problem.nlp.lbx, float), np.array(problem.nlp.ubx, float)
    lbx[index] = np.array([bounds[name][0] for name in GAIN_NAMES]) / scale
    ubx[index] = np.array([bounds[name][1] for name in GAIN_NAMES]) / scale
    return dataclasses.replace(problem, nlp=dataclasses.replace(
        problem.nlp, lbx=lbx, ubx=ubx, x0=np.asarray(x, float)))


def releasable(gains: dict[str, float], bounds: dict[str, tuple[float, float]],
               released: dict[str, tuple[float, float]] | None) -> list[str]:
    """The gains held on a side of ``bounds`` that ``released`` widens."""
    if released is None:
        return []
    return [name for name, side in gains_on_bound(gains, bounds).items()
            if (released[name][0] < bounds[name][0] if side == "lower"
                else released[name][1] > bounds[name][1])]


def staged_start(trial: Trial, smooth: Trial, model: GaitModel, swing_path: SwingPath,
                 initial_gains: Gains, guess, formulation: Formulation, strategy: StartStrategy,
                 backend: str | Backend):
    """(q, v, τ, stage iterations, schedule): ``guess`` (q, v, τ) after stage 0 and (with
    ``strategy.fixed_gain_stage``) the closed loop with the gains fixed at ``initial_gains``.

    Stage 0: every joint open-loop with smooth per-node torques, tracking every measured
    coordinate of ``smooth`` (the low-passed data, or the raw data with ``stage0_tracks_raw``) — a
    smooth, dynamically consistent motion close to the data (a guess that follows the raw
    data sends the first Newton steps into poor local minima). It has no
    contact constraints: they make this stage's touchdowns worse, not better. A stage that
    fails leaves the guess as it was. With ``formulation.contact_rows == "agreeing"`` the
    later stages hold the contact constraints only at the nodes where stage 0's load already
    has the trial's phase (:func:`agreeing_schedule`); the schedule they use is returned
    last.
    """
    backend = identification_backend(backend)
    q, v, tau = guess
    schedule = phase_schedule(trial.time_s, trial.events)
    open_loop = dataclasses.replace(
        schedule, swings=(),
        swinging={side: np.zeros_like(f) for side, f in schedule.swinging.items()})
    stage0 = dataclasses.replace(
        formulation, torque_knot_interval=None, contact_margin_bw=None,
        tracked=trial.measured_rows,
        torque_rate_weight=strategy.stage0_torque_rate_weight)
    staged, iterations = _stage_result(backend, closed_loop_problem(
        smooth, model, swing_path, stage0, q, v, tau, gains=initial_gains, schedule=open_loop), 0)
    if staged is not None:
        q, v, tau = staged["q"], staged["v"], staged["tau_total"]
    if formulation.contact_rows == "agreeing" and formulation.contact_margin_bw is not None:
        schedule = agreeing_schedule(schedule, model, q, v, trial.belt_speed_mps,
                                     formulation.contact_threshold_bw)
    if strategy.fixed_gain_stage:
        staged, iterations = _stage_result(backend, held_gains(closed_loop_problem(
            trial, model, swing_path, formulation, q, v, tau, gain_guess=initial_gains,
            schedule=schedule)), iterations)
        if staged is not None:
            q, v, tau = staged["q"], staged["v"], staged["tau_total"]
    return q, v, tau, iterations, schedule


def agreeing_schedule(schedule: PhaseSchedule, model: GaitModel, q: np.ndarray, v: np.ndarray,
                      belt_speed_mps: np.ndarray, threshold_bw: float) -> PhaseSchedule:
    """``schedule`` with its contact constraints only at the nodes where the motion (q, v:
    9 × N) already has the schedule's phase (load above ``threshold_bw`` in contact, below
    it in swing)."""
    loads = vertical_loads_bw(model, q, v, belt_speed_mps)
    constrained = {side: (loads[i] > threshold_bw) == schedule.contact[side]
                   for i, side in enumerate(("r", "l"))}
    return dataclasses.replace(schedule, constrained=constrained)


def identification_problem(trial: Trial, model: GaitModel, swing_path: SwingPath,
                           seed: int = 1, initial_gains: Gains | None = None,
                           formulation: Formulation | None = None,
                           strategy: StartStrategy | None = None,
                           backend: str | Backend = "ipopt"):
    """The closed-loop identification problem (free gains) of one seeded start, as
    :func:`~pinid.identification.solve_start` solves it: ``(problem, initial_gains,
    iterations of the stages)``.

    ``problem.nlp.x0`` is where the identification solve begins: with ``strategy.homotopy``
    the result of :func:`staged_start` (its stages solved with ``backend``), else the
    perturbed low-passed data. Gains start at ``initial_gains`` (uniform within the bounds
    from ``seed`` if None). Reproducible for a trial and seed, so backends can be compared on
    the same NLP from the same x0.
    """
    check_trial(trial)
    formulation = formulation or Formulation()
    strategy = strategy or StartStrategy()
    rng = np.random.default_rng(seed)
    if initial_gains is None:
        initial_gains = draw_gains(rng, formulation.gain_bounds)
    # The start follows the low-passed data: the swing reference depends on the stance leg's
    # velocity, so a start that follows the noise gives garbage references.
    smooth = dataclasses.replace(trial, q=lowpass(trial.q, trial.sample_rate_hz,
                                                  strategy.stage0_cutoff_hz))
    guess = initial_guess(smooth, model, rng, strategy.state_perturbation_deg)
    iterations, schedule = 0, None
    if strategy.homotopy:
        tracked = trial if strategy.stage0_tracks_raw else smooth
        *guess, iterations, schedule = staged_start(trial, tracked, model, swing_path,
                                                    initial_gains, guess, formulation, strategy,
                                                    backend)
    problem = closed_loop_problem(trial, model, swing_path, formulation, *guess,
                                  gain_guess=initial_gains, schedule=schedule)
    return problem, initial_gains, iterations
