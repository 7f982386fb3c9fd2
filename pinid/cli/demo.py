"""``pinid demo``: the whole pipeline, end to end, on a synthetic participant."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from ..anthropometry import Participant
from ..conventions import GRAVITY_MPS2
from ..urdf import write_urdf

DEMO_SPEED_MPS = 1.2
DEMO_DURATION_S = 6.0
DEMO_MAX_ITERATIONS = 500
DEMO_STARTS = 2
DEMO_PARTICIPANT = Participant(height_m=1.80, mass_kg=75.0, name="S1", sex="male")
"""A generic 1.80 m, 75 kg man (the body of the benchmark and of the identification tests)."""


def _segment_table(participant) -> None:
    print(f"Participant {participant.name}: {participant.height_m:.2f} m, "
          f"{participant.mass_kg:.1f} kg, leg length {participant.leg_length_m:.3f} m")
    print(f"  {'segment':8s} {'mass kg':>8s} {'length m':>9s} {'COM x,z m':>16s} "
          f"{'I_pitch kg m2':>14s}")
    for segment in participant.segments().values():
        com = f"{segment.com_m[0]:+.3f},{segment.com_m[1]:+.3f}"
        print(f"  {segment.name:8s} {segment.mass_kg:8.3f} {segment.length_m:9.3f} {com:>16s} "
              f"{segment.pitch_inertia_kgm2:14.4f}")


def run_demo(out_dir: Path) -> dict:
    """Run the demo into ``out_dir`` and print what it does; returns the written paths."""
    from ..identification import format_identification, identification_backend, identify
    from ..model import GaitModel
    from ..periodic import periodic_gait
    from ..replay import run_demo_replay
    from ..slip.demo import run_demo as run_slip_demo
    from ..synthetic import TRUE_GAINS, make_synthetic_trial
    from ..trial import save_trial

    start = time.perf_counter()
    out_dir.mkdir(parents=True, exist_ok=True)
    participant = DEMO_PARTICIPANT
    _segment_table(participant)
    model = GaitModel.from_participant(participant)
    urdf_path = write_urdf(participant, out_dir / f"{participant.name}.urdf")
    print(f"URDF: {urdf_path} (dynamics built through the Pinocchio–CasADi bridge)")

    print(f"\n1. Periodic gait at {DEMO_SPEED_MPS} m/s by predictive simulation")
    gait = periodic_gait(model, DEMO_SPEED_MPS, progress=True)
    weight = model.mass_kg * GRAVITY_MPS2
    print(f"   step length {gait.step_length_m:.3f} m, cadence {gait.cadence_steps_per_min:.0f} "
          f"steps/min, peak vertical GRF {gait.peak_vertical_grf_bw(weight):.2f} body weights")

    print(f"\n2. Synthetic perturbed trial, {DEMO_DURATION_S:.0f} s, true gains "
          + ", ".join(f"{k}={v:g}" for k, v in TRUE_GAINS.to_dict().items()))
    made = make_synthetic_trial(model, participant, DEMO_SPEED_MPS, DEMO_DURATION_S,
                                periodic=gait, progress=True)
    trial_path = save_trial(made.trial, out_dir / "trial.json")
    print(f"   trial: {trial_path}")

    print(f"\n3. Identification, {DEMO_STARTS} starts (IPOPT): the gains estimated from the "
          "data by least squares, and a copy perturbed around them")
    # capped so the demo stays within minutes; a capped start is reported as such
    backend = identification_backend("ipopt", max_iter=DEMO_MAX_ITERATIONS)
    result = identify(made.trial, backend=backend, starts=DEMO_STARTS, seed=1, model=model,
                      progress=True, workers=2)
    result.trial_file = str(trial_path.resolve())
    result_path = result.save(out_dir / "result.json")
    print(format_identification(result))
    print(f"   result: {result_path}")
    missed = _recovery(result, made.trial, model)

    print("\n4. Replay")
    # the identified motion with the measured one as a ghost; the trial alone if no start
    # converged (a result without a best start has no identified motion to show)
    source = result_path if result.best is not None else trial_path
    html = run_demo_replay(source, out_dir / "replay.html")

    print("\n5. SLIP step-to-step identification (small version)")
    slip = run_slip_demo(out_dir / "slip")
    for key, value in slip.items():
        print(f"   {key}: {value}")
    print(f"\nDemo finished in {time.perf_counter() - start:.0f} s; files in {out_dir}")
    return {"urdf": str(urdf_path), "trial": str(trial_path), "result": str(result_path),
            "replay": str(html), "converged": result.best is not None,
            "recovered": missed is not None and not missed}


def _recovery(result, trial, model) -> list[str] | None:
    """Print whether the best start recovered the true gains and return the gains it missed
    (None: no start converged). Recovered: P1, P2 within 2 %, each PD gain within three of the
    standard errors expected at the truth for the trial's noise, or on a bound."""
    from ..gains import unrecovered_gains
    from ..identification import expected_standard_errors

    if result.best is None:
        print("   truth NOT recovered: no start converged")
        return None
    expected = expected_standard_errors(trial, model)
    missed = unrecovered_gains(result.best.gains, expected, trial.truth["gains"])
    if missed:
        print(f"   truth NOT recovered: {', '.join(missed)} off the truth (P1, P2 by more than "
              "2 %, a PD gain by more than 3 expected standard errors)")
    else:
        print("   truth recovered: P1, P2 within 2 %, each PD gain within 3 standard errors "
              f"(expected at the truth for {trial.truth['noise_deg']:g}° noise) or on a bound")
    return missed


def run(args: argparse.Namespace) -> int:
    from ..io.paths import check_output_folder

    outcome = run_demo(check_output_folder(args.out_dir, "--out-dir"))
    return 0 if outcome["recovered"] else 1


def add_parser(subcommands) -> argparse.ArgumentParser:
    parser = subcommands.add_parser("demo",
                                    help="run the whole pipeline on a synthetic participant")
    parser.add_argument("--out-dir", default="pinid-demo", metavar="DIR",
                        help="folder for the demo's files (default ./pinid-demo)")
    parser.set_defaults(func=run)
    return parser
