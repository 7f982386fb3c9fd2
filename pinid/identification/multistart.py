"""The multi-start identification: one seeded start (:func:`solve_start`) and many
(:func:`identify`), in parallel local processes on request, with a progress bar."""

from __future__ import annotations

import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from backends import Backend, get_backend

from ..errors import InputError
from ..gains import GAIN_NAMES, Gains
from ..model import GaitModel
from ..swing_path import SwingPath
from ..trial import Trial
from .formulation import LEG_ROWS, Formulation
from .problem import check_trial, resolve_swing_path
from .result import IdentificationResult, StartResult, fit_metrics
from .start import StartStrategy, draw_gains, identification_problem
from .uncertainty import gain_standard_errors


def _contact_forces(model: GaitModel, q: np.ndarray, v: np.ndarray, belt_speed_mps) -> np.ndarray:
    """Contact forces (8 × N, N) along a solution (q, v: 9 × N)."""
    return np.column_stack([np.array(model.contact_forces(q[:, k], v[:, k], belt_speed_mps[k])
                                     ).ravel(order="F") for k in range(q.shape[1])])


def solve_start(trial: Trial, model: GaitModel, swing_path: SwingPath, seed: int,
                initial_gains: Gains | None = None, formulation: Formulation | None = None,
                strategy: StartStrategy | None = None,
                backend: str | Backend = "ipopt") -> StartResult:
    """One identification solve from a seeded start (:func:`identification_problem`, same
    arguments), its stages and the identification on ``backend``; never raises on solver
    failure."""
    check_trial(trial)
    formulation = formulation or Formulation()
    solver = get_backend(backend)
    given = initial_gains
    if initial_gains is None:  # the draw identification_problem makes from the same seed
        initial_gains = draw_gains(np.random.default_rng(seed), formulation.gain_bounds)
    start = time.perf_counter()
    try:
        problem, initial_gains, iterations = identification_problem(
            trial, model, swing_path, seed, given, formulation, strategy, solver)
        result = solver.solve(problem.nlp)
    except Exception as error:  # noqa: BLE001 - a failed start is recorded, never fatal
        return StartResult(seed, "failed", float("nan"), {}, initial_gains.to_dict(),
                           float("nan"), float("nan"), 0, time.perf_counter() - start,
                           f"{type(error).__name__}: {error}")
    values = problem.unpack(result.x)
    q = values["q"]
    r2, rms, per_joint = fit_metrics(q[list(LEG_ROWS)].T, trial.q[:, list(LEG_ROWS)])
    grf = _contact_forces(model, q, values["v"], trial.belt_speed_mps)
    gains = Gains.from_array(values["gains"]).to_dict()
    standard_errors: dict[str, float | None] = {}
    if result.converged:
        try:
            standard_errors = gain_standard_errors(problem, result.x, rms)
        except Exception:  # noqa: BLE001 - e.g. a singular KKT matrix: only the error bars
            standard_errors = {n: None for n in GAIN_NAMES}  # are lost, never the start
    return StartResult(seed, result.status.value, float(result.objective), gains,
                       initial_gains.to_dict(), rms, r2, iterations + result.iterations,
                       time.perf_counter() - start,
                       result.message, per_joint, q.T, grf.T,
                       gain_standard_errors=standard_errors)


def _worker(args):
    return solve_start(*args)


def identify(
    trial: Trial,
    backend: str | Backend = "ipopt",
    starts: int = 10,
    seed: int = 0,
    workers: int = 1,
    model: GaitModel | None = None,
    swing_path: SwingPath | str = "auto",
    initial_gains: list[Gains] | None = None,
    progress: bool = False,
    formulation: Formulation | None = None,
    strategy: StartStrategy | None = None,
) -> IdentificationResult:
    """Identify the controller gains of ``trial`` from ``starts`` seeded random starts.

    Starts use seeds ``seed, seed + 1, …``: gains uniform within the bounds (or
    ``initial_gains[i]`` when given), states from the low-passed data with a smooth random
    perturbation, prepared by ``strategy`` (:class:`StartStrategy`) and solved as
    ``formulation`` (:class:`Formulation`) says. With ``workers > 1`` they run in parallel
    local processes.

    ``swing_path``: a :class:`SwingPath`; ``"fit"`` — the S2 fit of the trial's own swings;
    ``"stored"`` — the path stored with the trial (synthetic trials store the one their
    generator used, fitted on the participant's unperturbed gait at that speed); ``"auto"``
    (default) — stored if the trial has one, else fit.
    """
    if initial_gains is not None and len(initial_gains) != starts:
        raise InputError("initial_gains", f"has {len(initial_gains)} entries",
                         f"one per start ({starts})")
    if not 1 <= starts <= 1000:
        raise InputError("starts", f"{starts} is out of range", "1 to 1000")
    if not 1 <= workers <= 64:
        raise InputError("workers", f"{workers} is out of range", "1 to 64")
    formulation = formulation or Formulation()
    strategy = strategy or StartStrategy()
    solver = get_backend(backend)
    if model is None:
        model = GaitModel.from_participant(trial.participant)
    path = resolve_swing_path(swing_path, trial, model)
    jobs = [(trial, model, path, seed + i, gains, formulation, strategy, solver)
            for i, gains in enumerate(initial_gains or [None] * starts)]
    results: list[StartResult] = []
    bar = _progress(starts, progress)
    if workers == 1:
        for job in jobs:
            results.append(solve_start(*job))
            bar(results[-1])
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            for result in pool.map(_worker, jobs):
                results.append(result)
                bar(result)
    return IdentificationResult(solver.name, trial.name, results, dict(trial.truth), path,
                                trial.time_s, participant=trial.participant,
                                formulation=formulation, strategy=strategy)


def _progress(total: int, enabled: bool):
    if not enabled:
        return lambda result: None
    from tqdm import tqdm

    bar = tqdm(total=total, desc="identification starts", unit="start")

    def update(result: StartResult) -> None:
        bar.set_postfix_str(f"seed {result.seed}: {result.status}, RMS {result.rms_deg:.2f}°")
        bar.update()
        if bar.n == total:
            bar.close()

    return update
