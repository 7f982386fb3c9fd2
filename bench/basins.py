"""Which starts land in the right basin: N identification starts per strategy on synthetic trials.

    PYTHONPATH=. python bench/basins.py --trials 1.80:75:1.2 1.62:54:0.8 --duration 6 \\
        --starts 3 --strategies informed random truth

Each ``--trials`` entry is ``height_m:mass_kg:belt_speed_mps``; its synthetic trial (closed
loop with the default true gains, 0.5° noise, ``--seed``) is made once and cached as JSON in
``$PINID_BENCH_CACHE`` (default ``/tmp/pinid-bench``). Strategies:

- ``informed``: the data-driven estimate of :mod:`pinid.identification.informed`, then
  ``N − 1`` copies perturbed around it (``pinid.identification.perturbed_gains``: P1, P2 kept,
  log-normal 25 % on the PD gains, within the bounds);
- ``random``: uniform within the gain bounds (the paper's protocol; seeds 1, 2, …);
- ``truth``: the trial's true gains (a start in the truth's basin by construction);
- ``wrong``: the slow tests' three starts 30–50 % off the truth.

Every start is one :func:`pinid.identification.solve_start` (the three-stage default), whose
stages the bench records through a wrapping backend. Printed per trial: the truth's own RMS
against the noisy data, each start's RMS, status, gains' errors, iterations per stage and wall
time. Then per strategy: the fraction of starts in the truth's basin (RMS within 5 % of the truth's
own RMS against the noisy data, or below it), the fraction within 5 % of the trial's best RMS (over
every strategy), the fraction of trials whose best start of that strategy recovers the truth (P1,
P2 within 2 %, each PD gain within 3 of the standard errors expected at the truth for the trial's
noise, or on a bound), mean iterations per stage and mean time per start. ``--output`` stores every
start as JSON. ``--no-phase-knots`` synthesizes and identifies without the torque knots at the
phase changes (``torque_knots_at_phase_changes``, on by default), as pinid did before.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

sys.path.append(str(Path(__file__).resolve().parents[1]))  # after an installed pinid

from backends import Backend  # noqa: E402
from pinid import Participant  # noqa: E402
from pinid.benchmark import cache_dir  # noqa: E402
from pinid.gains import (  # noqa: E402
    GAIN_BOUNDS,
    GAIN_NAMES,
    WIDE_GAIN_BOUNDS,
    Gains,
    unrecovered_gains,
)
from pinid.identification import (  # noqa: E402
    Formulation,
    expected_standard_errors,
    fit_metrics,
    identification_backend,
    perturbed_gains,
    solve_start,
)
from pinid.identification.informed import informed_gains  # noqa: E402
from pinid.io.atomic import write_text_atomic  # noqa: E402
from pinid.model import GaitModel  # noqa: E402
from pinid.swing_path import SwingPath  # noqa: E402
from pinid.synthetic import make_synthetic_trial  # noqa: E402
from pinid.trial import load_trial, save_trial  # noqa: E402

STRATEGIES = ("informed", "random", "truth", "wrong")
WRONG_FACTORS = ((1.5, 0.5, 1.5, 0.7, 0.7, 1.4), (0.5, 1.5, 0.7, 1.4, 1.5, 0.7),
                 (1.4, 1.4, 0.6, 0.6, 1.3, 1.3))
"""The slow tests' wrong starts (tests/_identification_cases.py): factors on the truth."""
BEST_TOLERANCE = 0.05


class RecordingBackend(Backend):
    """A backend that forwards to ``inner`` and records each solve (one per stage)."""

    def __init__(self, inner: Backend):
        self.inner = inner
        self.name = inner.name
        self.solves: list[dict] = []

    def solve(self, nlp, x0=None, lam_g0=None, lam_x0=None):
        result = self.inner.solve(nlp, x0, lam_g0, lam_x0)
        self.solves.append({"iterations": result.iterations, "wall_time_s": result.wall_time_s,
                            "status": result.status.value})
        return result


@dataclass
class TrialCase:
    """A synthetic trial, its model and swing path, the truth's RMS and the informed start."""

    label: str
    trial: object
    model: GaitModel
    path: SwingPath
    truth_rms_deg: float
    informed: object
    informed_time_s: float
    expected_errors: dict[str, float | None]
    starts: list[dict] = field(default_factory=list)
    bounds: dict = field(default_factory=lambda: dict(GAIN_BOUNDS))


def make_case(spec: str, duration_s: float, seed: int, phase_knots: bool = False,
              bounds: dict | None = None, centred_belt: bool = False) -> TrialCase:
    """The (cached) synthetic trial of ``height:mass:speed`` and its informed start."""
    height, mass, speed = (float(x) for x in spec.split(":"))
    participant = Participant(height, mass, f"B{height:.2f}_{mass:.0f}")
    model = GaitModel.from_participant(participant)
    path = cache_dir() / f"basins_{height:.2f}m_{mass:.1f}kg_{speed:.2f}mps_{duration_s:g}s_" \
                         f"seed{seed}{'_phase_knots' if phase_knots else ''}" \
                         f"{'_centred' if centred_belt else ''}.json"
    if path.exists():
        trial = load_trial(path)
    else:
        print(f"making {path.name} ...", flush=True)
        start = time.perf_counter()
        trial = make_synthetic_trial(model, participant, speed, duration_s, seed=seed,
                                     torque_knots_at_phase_changes=phase_knots,
                                     belt_centred=centred_belt).trial
        save_trial(trial, path)
        print(f"  made in {time.perf_counter() - start:.0f} s", flush=True)
    swing_path = SwingPath.from_dict(trial.truth["swing_path"])
    rows = list(range(3, 9))
    _, truth_rms, _ = fit_metrics(np.asarray(trial.truth["q"])[:, rows], trial.q[:, rows])
    start = time.perf_counter()
    informed = informed_gains(trial, model, swing_path, gain_bounds=bounds)
    informed_time_s = time.perf_counter() - start
    return TrialCase(spec, trial, model, swing_path, truth_rms, informed, informed_time_s,
                     expected_standard_errors(trial, model), bounds=bounds or GAIN_BOUNDS)


def start_gains(case: TrialCase, strategy: str, count: int, seed: int) -> list[Gains | None]:
    """The ``count`` start gains of ``strategy`` (None: solve_start's seeded uniform draw)."""
    if strategy == "random":
        return [None] * count
    truth = Gains.from_dict(case.trial.truth["gains"])
    if strategy == "truth":
        return [truth] * min(count, 1)
    if strategy == "wrong":
        return [Gains.from_array(truth.to_array() * np.array(f)) for f in WRONG_FACTORS[:count]]
    return perturbed_gains(case.informed.gains, count, seed, case.bounds)


def recovered(start: dict, case: TrialCase) -> bool:
    """P1, P2 within 2 %; each PD gain within 3 standard errors of the truth or on a bound: the
    errors expected at the truth for the trial's noise, not the start's own (which scale with
    its RMS and passed a poor minimum at RMS 1.16° on the 1.6-m/s trial)."""
    if not start["gains"] or start["status"] != "converged":
        return False
    return not unrecovered_gains(start["gains"], case.expected_errors, case.trial.truth["gains"],
                                 case.bounds)


def run_start(case: TrialCase, strategy: str, seed: int, gains: Gains | None,
              options: dict, formulation: Formulation | None = None) -> dict:
    backend = RecordingBackend(identification_backend("ipopt", **options))
    result = solve_start(case.trial, case.model, case.path, seed, initial_gains=gains,
                         formulation=formulation, backend=backend)
    return {"trial": case.label, "strategy": strategy, "seed": seed,
            "initial_gains": result.initial_gains, "gains": result.gains,
            "standard_errors": result.gain_standard_errors, "status": result.status,
            "rms_deg": result.rms_deg, "iterations": result.iterations,
            "stages": backend.solves, "wall_time_s": result.wall_time_s}


def _errors(gains: dict, truth: dict) -> str:
    if not gains:
        return "(failed)"
    return " ".join(f"{100 * (gains[n] - truth[n]) / abs(truth[n]):+6.1f}" for n in GAIN_NAMES)


def print_case(case: TrialCase) -> None:
    truth = case.trial.truth["gains"]
    fp = case.informed.foot_placement
    print(f"\n== trial {case.label}, {case.trial.duration_s:g} s, truth RMS "
          f"{case.truth_rms_deg:.3f}°; informed estimate ({case.informed_time_s:.1f} s, "
          f"{fp.steps} steps) errors % {_errors(case.informed.gains.to_dict(), truth)}")
    print("standard errors expected at the truth, % " + " ".join(
        f"{100 * case.expected_errors[n] / abs(truth[n]):6.1f}" for n in GAIN_NAMES))
    print(f"{'strategy':9s} {'seed':>4s} {'status':>15s} {'RMS °':>6s} {'iter/stage':>16s} "
          f"{'time s':>7s}  errors % ({' '.join(GAIN_NAMES)})")
    for s in case.starts:
        stages = "/".join(str(x["iterations"]) for x in s["stages"])
        print(f"{s['strategy']:9s} {s['seed']:4d} {s['status']:>15s} {s['rms_deg']:6.3f} "
              f"{stages:>16s} {s['wall_time_s']:7.0f}  {_errors(s['gains'], truth)}")


def print_summary(cases: list[TrialCase], strategies: list[str]) -> None:
    print(f"\n{'strategy':9s} {'starts':>6s} {'truth basin':>11s} {'near best':>9s} "
          f"{'trials recovered':>16s} "
          f"{'iterations per stage (mean)':>28s} {'time/start s':>12s}")
    for strategy in strategies:
        chosen = [(c, s) for c in cases for s in c.starts if s["strategy"] == strategy]
        if not chosen:
            continue
        in_truth_basin = [s["rms_deg"] <= (1 + BEST_TOLERANCE) * c.truth_rms_deg
                          for c, s in chosen]
        near_best = [s["rms_deg"] <= (1 + BEST_TOLERANCE) * min(
            x["rms_deg"] for x in c.starts if np.isfinite(x["rms_deg"])) for c, s in chosen]
        hits = 0
        for case in cases:
            own = [s for s in case.starts if s["strategy"] == strategy
                   and s["status"] == "converged"]
            if own and recovered(min(own, key=lambda s: s["rms_deg"]), case):
                hits += 1
        depth = max(len(s["stages"]) for _, s in chosen)
        stages = [np.mean([s["stages"][i]["iterations"] for _, s in chosen
                           if len(s["stages"]) > i]) for i in range(depth)]
        print(f"{strategy:9s} {len(chosen):6d} {np.mean(in_truth_basin):11.0%} "
              f"{np.mean(near_best):9.0%} "
              f"{f'{hits}/{len(cases)}':>16s} {' / '.join(f'{x:.0f}' for x in stages):>28s} "
              f"{np.mean([s['wall_time_s'] for _, s in chosen]):12.0f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", nargs="+", default=["1.80:75:1.2"],
                        help="height_m:mass_kg:belt_speed_mps of each synthetic trial")
    parser.add_argument("--duration", type=float, default=10.0, help="trial duration (s)")
    parser.add_argument("--seed", type=int, default=1, help="synthetic trial seed")
    parser.add_argument("--starts", type=int, default=3, help="starts per strategy")
    parser.add_argument("--strategies", nargs="+", default=["informed", "random", "truth"],
                        choices=STRATEGIES)
    parser.add_argument("--max-iter", type=int, default=3000, help="IPOPT iterations per stage")
    parser.add_argument("--output", type=Path, help="JSON file of every start")
    parser.add_argument("--full-solve", action="store_true",
                        help="solve every stage to IPOPT's tol in one solve, without the "
                             "default stop at the acceptable level and polish")
    parser.add_argument("--phase-knots", action=argparse.BooleanOptionalAction,
                        default=Formulation().torque_knots_at_phase_changes,
                        help="torque knots also at the phase changes (synthesis and "
                             "identification; default %(default)s)")
    parser.add_argument("--gain-bounds", choices=("paper", "wide"), default="paper",
                        help="the identification's gain bounds: the gait paper's (the "
                             "default; Kp from 500, Kd from 100) or wide (PD gains from 1)")
    parser.add_argument("--centred-belt", action="store_true",
                        help="synthesize with the belt perturbation centred on the speed")
    args = parser.parse_args()
    from tqdm import tqdm

    bounds = dict(WIDE_GAIN_BOUNDS if args.gain_bounds == "wide" else GAIN_BOUNDS)
    cases = [make_case(spec, args.duration, args.seed, args.phase_knots, bounds,
                       args.centred_belt)
             for spec in args.trials]
    formulation = Formulation(torque_knots_at_phase_changes=args.phase_knots,
                              gain_bounds=bounds)
    jobs = [(case, strategy, seed, gains) for case in cases for strategy in args.strategies
            for seed, gains in enumerate(start_gains(case, strategy, args.starts, args.seed),
                                         start=1)]
    options = {"max_iter": args.max_iter, "acceptable_stop": not args.full_solve}
    with tqdm(jobs, desc="starts", unit="start") as bar:
        for case, strategy, seed, gains in bar:
            bar.set_postfix_str(f"{case.label} {strategy} {seed}")
            case.starts.append(run_start(case, strategy, seed, gains, options, formulation))
            if args.output:
                write_text_atomic(args.output, json.dumps(
                    [s for c in cases for s in c.starts], indent=1))
    for case in cases:
        print_case(case)
    print_summary(cases, args.strategies)


if __name__ == "__main__":
    main()
