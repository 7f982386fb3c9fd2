"""``pinid synth``: a synthetic perturbed trial with known controller gains."""

from __future__ import annotations

import argparse

from ..settings import default, field_help
from .participant import add_participant_arguments, participant_from_args

GAIN_FLAGS = (("P1", "p1", "-"), ("P2", "p2", "-"), ("Kp_hip", "kp_hip", "N m/rad"),
              ("Kd_hip", "kd_hip", "N m s/rad"), ("Kp_knee", "kp_knee", "N m/rad"),
              ("Kd_knee", "kd_knee", "N m s/rad"))


def run(args: argparse.Namespace) -> int:
    from ..gains import Gains
    from ..io.paths import check_output_file
    from ..model import GaitModel
    from ..synthetic import TRUE_GAINS, make_synthetic_trial
    from ..trial import save_trial
    from .checks import check_seed

    output = check_output_file(args.output, "-o")  # before minutes of solving
    check_seed(args.seed)
    participant = participant_from_args(args)
    truth = TRUE_GAINS.to_dict()
    for name, flag, _ in GAIN_FLAGS:
        if getattr(args, flag) is not None:
            truth[name] = getattr(args, flag)
    gains = Gains(**truth)
    model = GaitModel.from_participant(participant)
    made = make_synthetic_trial(model, participant, args.speed, args.duration, gains,
                                noise_deg=args.noise_deg, belt_std_mps=args.belt_std,
                                seed=args.seed, backend=args.backend, progress=True)
    save_trial(made.trial, output)
    print(f"wrote {output} ({made.trial.duration_s:.1f} s, belt speed "
          f"{made.trial.belt_speed_mps.mean():.2f} ± {made.trial.belt_speed_mps.std():.3f} m/s, "
          f"{made.wall_time_s:.0f} s)")
    if args.noise_deg > 0:
        from ..identification import expected_standard_errors

        errors = expected_standard_errors(made.trial, model)
        print(f"standard errors the identification can reach at {args.noise_deg:g}° noise "
              "(linearised at the truth): " + ", ".join(
                  f"{n} {100 * e / abs(truth[n]):.1f} %" for n, e in errors.items()
                  if e is not None))
    return 0


def add_parser(subcommands) -> argparse.ArgumentParser:
    from ..synthetic import SyntheticSettings

    parser = subcommands.add_parser("synth",
                                    help="make a synthetic perturbed trial with known gains")
    add_participant_arguments(parser)
    for flag, name, kind in (("--speed", "belt_speed_mps", float),
                             ("--duration", "duration_s", float), ("--seed", "seed", int),
                             ("--noise-deg", "noise_deg", float),
                             ("--belt-std", "belt_std_mps", float)):
        parser.add_argument(flag, type=kind, default=default(SyntheticSettings, name),
                            help=field_help(SyntheticSettings, name))
    for _, flag, unit in GAIN_FLAGS:
        parser.add_argument(f"--{flag.replace('_', '-')}", type=float,
                            help=f"true gain ({unit}; default "
                                 f"{getattr(default(SyntheticSettings, 'gains'), _gain(flag))})")
    parser.add_argument("--backend", default="ipopt", help="NLP backend (default ipopt)")
    parser.add_argument("-o", "--output", required=True, metavar="FILE", help="trial file")
    parser.set_defaults(func=run)
    return parser


def _gain(flag: str) -> str:
    return next(name for name, f, _ in GAIN_FLAGS if f == flag)
