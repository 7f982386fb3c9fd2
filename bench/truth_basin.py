"""Is the truth's basin there, and do the staged starts reach it? A diagnostic for starts.

    PYTHONPATH=. python bench/truth_basin.py --trials 1.80:75:1.2 --duration 10
    PYTHONPATH=. python bench/truth_basin.py --trial-files my_synthetic_trial.json

For each synthetic trial, the free-gain identification NLP (pinid's default formulation) is
solved from three points, all with the true gains:

- ``truth motion``: the closed loop's own states and torques (the trial's ``truth`` block), no
  stages: a feasible point of the NLP (its constraint violation is printed);
- ``staged``: :func:`pinid.identification.solve_start` from the true gains (stage 0 on the data
  low-passed at 6 Hz, stage 1 with the gains fixed, then free gains);
- ``staged, raw stage 0``: the same with stage 0 tracking the raw data
  (``StartStrategy(stage0_tracks_raw=True)``).

Printed per row: status, iterations, wall time, the objective (the truth motion's own objective
in the header), the RMS of the joint angles against the data (the truth's own RMS in the
header) and each gain's error from the truth. A staged row whose objective is well above the
truth-motion row's ended in another minimum, although it started at the true gains.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np

sys.path.append(str(Path(__file__).resolve().parents[1]))  # after an installed pinid
sys.path.insert(0, str(Path(__file__).resolve().parent))

from basins import make_case  # noqa: E402

from backends import get_backend  # noqa: E402
from pinid.gains import GAIN_NAMES, Gains  # noqa: E402
from pinid.identification import Formulation, StartStrategy, solve_start  # noqa: E402
from pinid.identification.problem import closed_loop_problem, resolve_swing_path  # noqa: E402
from pinid.identification.result import fit_metrics  # noqa: E402
from pinid.model import GaitModel  # noqa: E402
from pinid.trial import load_trial  # noqa: E402

LEG_ROWS = list(range(3, 9))


def joint_rms_deg(q: np.ndarray, trial) -> float:
    """RMS (deg) of the six leg angles of ``q`` (9 × N) against the trial's data, as the
    identification's ``rms_deg``."""
    return fit_metrics(q[LEG_ROWS].T, trial.q[:, LEG_ROWS])[1]


def errors_text(gains: dict, truth: dict) -> str:
    return " ".join(f"{100 * (gains[n] - truth[n]) / truth[n]:+7.1f}" for n in GAIN_NAMES)


def from_truth_motion(trial, model, path):
    """(row, objective at the truth, max constraint violation there)."""
    truth = Gains.from_dict(trial.truth["gains"])
    q, v, tau = (np.asarray(trial.truth[k], float).T for k in ("q", "v", "tau"))
    problem = closed_loop_problem(trial, model, path, Formulation(), q, v, tau, gain_guess=truth)
    nlp = problem.nlp
    x0 = np.asarray(nlp.x0, float)
    objective = float(ca.Function("f", [nlp.x], [nlp.f])(x0))
    g = np.asarray(ca.Function("g", [nlp.x], [nlp.g])(x0)).ravel()
    violation = float(np.max(np.maximum(np.asarray(nlp.lbg) - g, 0)
                             + np.maximum(g - np.asarray(nlp.ubg), 0), initial=0.0))
    start = time.perf_counter()
    result = get_backend("ipopt").solve(nlp)
    values = problem.unpack(result.x)
    row = (result.status.value, result.iterations, time.perf_counter() - start,
           float(result.objective), joint_rms_deg(values["q"], trial),
           dict(zip(GAIN_NAMES, values["gains"], strict=True)))
    return row, objective, violation


def from_staged_start(trial, model, path, strategy: StartStrategy):
    truth = Gains.from_dict(trial.truth["gains"])
    result = solve_start(trial, model, path, 1, initial_gains=truth, strategy=strategy)
    return (result.status, result.iterations, result.wall_time_s, float(result.objective),
            result.rms_deg, result.gains)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", nargs="*", default=[],
                        help="height_m:mass_kg:belt_speed_mps of synthetic trials "
                             "(made and cached as bench/basins.py does)")
    parser.add_argument("--trial-files", nargs="*", default=[],
                        help="synthetic trial files (pinid synth)")
    parser.add_argument("--duration", type=float, default=10.0, help="trial duration (s)")
    parser.add_argument("--seed", type=int, default=1, help="synthetic trial seed")
    args = parser.parse_args()
    if not args.trials and not args.trial_files:
        args.trials = ["1.80:75:1.2"]
    cases = []
    for spec in args.trials:
        case = make_case(spec, args.duration, args.seed)
        cases.append((case.label, case.trial, case.model, case.path))
    for file in args.trial_files:
        trial = load_trial(file)
        model = GaitModel.from_participant(trial.participant)
        cases.append((file, trial, model, resolve_swing_path("auto", trial, model)))
    from tqdm import tqdm

    header = " ".join(f"{n:>7s}" for n in GAIN_NAMES)
    with tqdm(total=3 * len(cases), desc="solves", unit="solve") as bar:
        for label, trial, model, path in cases:
            if "gains" not in (trial.truth or {}) or "q" not in trial.truth:
                raise SystemExit(f"{label}: not a synthetic trial (no true motion stored)")
            truth = trial.truth["gains"]
            truth_rms = joint_rms_deg(np.asarray(trial.truth["q"], float).T, trial)
            truth_row, objective, violation = from_truth_motion(trial, model, path)
            bar.update()
            tqdm.write(f"\n== {label}, {trial.duration_s:g} s: truth RMS {truth_rms:.3f}°, "
                       f"objective at the truth {objective:.4f} (max violation {violation:.1e})")
            tqdm.write(f"{'from':22s} {'status':>15s} {'it':>5s} {'time':>6s} {'objective':>9s} "
                       f"{'RMS':>7s} | gain error % {header}")
            write_row("truth motion", truth_row, truth)
            for name, strategy in (("staged", StartStrategy()),
                                   ("staged, raw stage 0", StartStrategy(stage0_tracks_raw=True))):
                write_row(name, from_staged_start(trial, model, path, strategy), truth)
                bar.update()


def write_row(name: str, row: tuple, truth: dict) -> None:
    from tqdm import tqdm

    status, iterations, seconds, final, rms, gains = row
    text = errors_text(gains, truth) if gains else "(no gains)"
    tqdm.write(f"{name:22s} {status:>15s} {iterations:5d} {seconds:5.0f}s {final:9.4f} "
               f"{rms:6.3f}° | {text:>20s}")


if __name__ == "__main__":
    main()
