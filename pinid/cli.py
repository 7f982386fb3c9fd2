"""The ``pinid`` command line: ``pinid urdf``, ``pinid demo`` and the pipeline's sub-commands."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from .anthropometry import SEGMENTS, TABLE1, Participant, table1_participant
from .errors import PinidError
from .urdf import write_table1_urdfs, write_urdf


def _participant_from_args(args: argparse.Namespace) -> Participant:
    if args.participant:
        return table1_participant(args.participant)
    if args.height is None or args.mass is None:
        raise PinidError("give --participant NAME (Table 1) or both --height and --mass")
    lengths = {s: getattr(args, f"{s}_m") for s in SEGMENTS if getattr(args, f"{s}_m") is not None}
    return Participant(height_m=args.height, mass_kg=args.mass, name=args.name or "participant",
                       sex=args.sex, segment_lengths_m=lengths)


def add_participant_arguments(parser: argparse.ArgumentParser) -> None:
    """Options that describe a participant (used by every command that builds a model)."""
    group = parser.add_argument_group("participant")
    group.add_argument("--participant", metavar="NAME",
                       help=f"a Table-1 participant ({', '.join(TABLE1)})")
    group.add_argument("--height", type=float, metavar="M", help="body height (m, 0.5–2.5)")
    group.add_argument("--mass", type=float, metavar="KG", help="body mass (kg, 20–300)")
    group.add_argument("--name", help="participant name (default 'participant')")
    group.add_argument("--sex", default="unspecified", choices=("female", "male", "unspecified"))
    for segment in SEGMENTS:
        group.add_argument(f"--{segment}-m", type=float, metavar="M",
                           help=f"measured {segment} length (m), overrides the Winter fraction")


def _cmd_urdf(args: argparse.Namespace) -> int:
    if args.table1:
        if not args.out_dir:
            raise PinidError("--table1 needs --out-dir DIR")
        for path in write_table1_urdfs(args.out_dir):
            print(path)
        return 0
    if not args.output:
        raise PinidError("give -o FILE (or --table1 --out-dir DIR)")
    print(write_urdf(_participant_from_args(args), args.output))
    return 0


def _model_for(participant: Participant, out_dir: Path | None = None):
    """Write the participant's URDF (next to the output, or in a temporary folder) and load it."""
    import tempfile

    from .model import GaitModel

    folder = out_dir or Path(tempfile.mkdtemp(prefix="pinid-"))
    return GaitModel.from_urdf(write_urdf(participant, folder / f"{participant.name}.urdf"))


def _cmd_synth(args: argparse.Namespace) -> int:
    from .controller import Gains
    from .synthetic import TRUE_GAINS, make_synthetic_trial
    from .trial import save_trial

    participant = _participant_from_args(args)
    truth = TRUE_GAINS.to_dict()
    for name, flag in (("P1", "p1"), ("P2", "p2"), ("Kp_hip", "kp_hip"), ("Kd_hip", "kd_hip"),
                       ("Kp_knee", "kp_knee"), ("Kd_knee", "kd_knee")):
        if getattr(args, flag) is not None:
            truth[name] = getattr(args, flag)
    output = Path(args.output)
    model = _model_for(participant)
    made = make_synthetic_trial(model, participant, args.speed, args.duration, Gains(**truth),
                                noise_deg=args.noise_deg, belt_std_mps=args.belt_std,
                                seed=args.seed, backend=args.backend, progress=True)
    save_trial(made.trial, output)
    print(f"wrote {output} ({made.trial.duration_s:.1f} s, belt speed "
          f"{made.trial.belt_speed_mps.mean():.2f} ± {made.trial.belt_speed_mps.std():.3f} m/s, "
          f"{made.wall_time_s:.0f} s)")
    if args.noise_deg > 0:
        from .identification import expected_standard_errors

        errors = expected_standard_errors(made.trial, model)
        print(f"standard errors the identification can reach at {args.noise_deg:g}° noise "
              "(linearised at the truth): " + ", ".join(
                  f"{n} {100 * e / abs(truth[n]):.1f} %" for n, e in errors.items()
                  if e is not None))
    return 0


def _cmd_identify(args: argparse.Namespace) -> int:
    from .identification import IdentificationSettings, identify
    from .trial import load_trial

    trial = load_trial(args.trial)
    output = Path(args.output)
    settings = IdentificationSettings(
        torque_knot_interval=args.torque_knots,
        contact_margin_bw=None if args.no_contact_constraints else 0.0)
    result = identify(trial, backend=args.backend, starts=args.starts, seed=args.seed,
                      workers=args.workers, swing_path=args.swing_path, progress=True,
                      settings=settings)
    result.trial_file = str(Path(args.trial).resolve())
    result.save(output)
    print_identification(result)
    print(f"wrote {output}")
    return 0


def print_identification(result) -> None:
    """Recovered gains ± their standard error from the noise alone, beside the truth (when the
    trial has one), one line per gain."""
    from .controller import GAIN_NAMES

    best = result.best
    if best is None:
        print("no start converged: " + ", ".join(f"seed {s.seed}: {s.status}"
                                                 for s in result.starts))
        return
    truth = (result.truth or {}).get("gains") or {}
    print(f"best start: seed {best.seed}, R² {best.r2:.4f}, RMS {best.rms_deg:.2f}°, "
          f"{best.iterations} iterations, {best.wall_time_s:.0f} s "
          f"({len(result.similar_best)} similar best of {len(result.starts)})")
    for name in GAIN_NAMES:
        line = f"  {name:8s} {best.gains[name]:10.4g}"
        standard_error = best.gain_standard_errors.get(name)
        line += (f" ± {standard_error:<8.2g}" if standard_error is not None
                 else " ± on bound" if name in best.gain_standard_errors else "")
        if name in truth:
            error = 100 * (best.gains[name] - truth[name]) / abs(truth[name])
            line += f"   truth {truth[name]:10.4g}   error {error:+6.2f} %"
        print(line)


def _cmd_demo(args: argparse.Namespace) -> int:
    from .demo import run_demo

    run_demo(Path(args.out_dir))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="pinid", description="pinid: identify how people control their walking (URDF from "
        "anthropometry, synthetic trials, controller identification, replay, SLIP study).")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    urdf = commands.add_parser("urdf", help="write the gait-model URDF of a participant")
    add_participant_arguments(urdf)
    urdf.add_argument("-o", "--output", metavar="FILE", help="URDF file to write")
    urdf.add_argument("--table1", action="store_true", help="write the nine Table-1 URDFs")
    urdf.add_argument("--out-dir", metavar="DIR", help="folder for --table1")
    urdf.set_defaults(func=_cmd_urdf)

    synth = commands.add_parser("synth", help="make a synthetic perturbed trial with known gains")
    add_participant_arguments(synth)
    synth.add_argument("--speed", type=float, default=1.2, help="mean belt speed (m/s)")
    synth.add_argument("--duration", type=float, default=10.0, help="trial duration (s)")
    synth.add_argument("--seed", type=int, default=1, help="random seed (belt profile, noise)")
    synth.add_argument("--noise-deg", type=float, default=0.5, help="joint-angle noise (deg)")
    synth.add_argument("--belt-std", type=float, default=0.1,
                       help="belt-speed standard deviation (m/s)")
    for flag, unit in (("p1", "-"), ("p2", "-"), ("kp-hip", "N m/rad"), ("kd-hip", "N m s/rad"),
                       ("kp-knee", "N m/rad"), ("kd-knee", "N m s/rad")):
        synth.add_argument(f"--{flag}", type=float, help=f"true gain ({unit})")
    synth.add_argument("--backend", default="ipopt", help="NLP backend (default ipopt)")
    synth.add_argument("-o", "--output", required=True, metavar="FILE", help="trial file")
    synth.set_defaults(func=_cmd_synth)

    ident = commands.add_parser("identify", help="identify controller gains from a trial")
    ident.add_argument("trial", metavar="TRIAL", help="a pinid trial file")
    ident.add_argument("--backend", default="ipopt", help="NLP backend (ipopt, sqp-osqp, …)")
    ident.add_argument("--starts", type=int, default=10, help="random starts (default 10)")
    ident.add_argument("--seed", type=int, default=1, help="seed of the first start")
    ident.add_argument("--workers", type=int, default=1, help="parallel processes")
    ident.add_argument("--swing-path", default="auto", choices=("auto", "stored", "fit"),
                       help="swing-path shape: stored with the trial, fitted to its swings, or "
                            "auto (stored if present)")
    ident.add_argument("--torque-knots", type=int, default=5, metavar="NODES",
                       help="open-loop torques piecewise linear with knots every NODES nodes "
                            "(default 5 = 0.1 s at 50 Hz; 1 = one per node, as the paper)")
    ident.add_argument("--no-contact-constraints", action="store_true",
                       help="let the model touch down where it likes (the paper's problem); "
                            "by default its contact phases follow the trial's gait events")
    ident.add_argument("-o", "--output", required=True, metavar="FILE", help="result JSON")
    ident.set_defaults(func=_cmd_identify)

    from .replay import add_replay_parser
    from .slip.cli import add_slip_parser
    from .study.cli import add_study_parser

    add_replay_parser(commands)
    add_slip_parser(commands)
    add_study_parser(commands)

    demo = commands.add_parser("demo", help="run the whole pipeline on a synthetic participant")
    demo.add_argument("--out-dir", default="pinid-demo", metavar="DIR",
                      help="folder for the demo's files (default ./pinid-demo)")
    demo.set_defaults(func=_cmd_demo)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``pinid`` console command; returns the exit code."""
    from backends import UnknownBackendError, get_backend

    args = build_parser().parse_args(argv)
    try:
        if getattr(args, "backend", None) is not None:
            get_backend(args.backend)  # a misspelt name fails now, not after minutes of work
        return args.func(args)
    except (PinidError, UnknownBackendError) as error:
        print(f"pinid: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("pinid: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
