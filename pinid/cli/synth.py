"""``pinid synth``: a synthetic perturbed trial with known controller gains."""

from __future__ import annotations

import argparse
import dataclasses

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
    settings = synthetic_settings(args, gains)  # every range checked before any solve
    model = GaitModel.from_participant(participant)
    made = make_synthetic_trial(model, participant, **{
        f.name: getattr(settings, f.name) for f in dataclasses.fields(settings)
        if f.name in MAKE_ARGUMENTS}, backend=args.backend, progress=True)
    save_trial(made.trial, output)
    print(f"wrote {output} ({made.trial.duration_s:.1f} s, belt speed "
          f"{made.trial.belt_speed_mps.mean():.2f} ± {made.trial.belt_speed_mps.std():.3f} m/s, "
          f"{made.wall_time_s:.0f} s)")
    if args.noise_deg > 0:
        from ..identification import expected_standard_errors
        from ..synthetic import truth_walker

        walker = truth_walker(made.trial, model)
        errors = expected_standard_errors(made.trial, walker)
        print(f"standard errors the identification can reach at {args.noise_deg:g}° noise "
              "(linearised at the truth" + (", with the walker's own body and contact"
                                            if walker is not model else "") + "): " + ", ".join(
                  f"{n} {100 * e / abs(truth[n]):.1f} %" for n, e in errors.items()
                  if e is not None))
    return 0


MAKE_ARGUMENTS = ("belt_speed_mps", "duration_s", "gains", "noise_deg", "belt_std_mps", "seed",
                  "torque_knot_interval", "body_spread", "contact_stiffness_npm",
                  "contact_damping_spm", "noise_correlation_s")
"""The :class:`~pinid.synthetic.SyntheticSettings` fields ``pinid synth`` sets."""


def synthetic_settings(args: argparse.Namespace, gains):
    """The command's :class:`~pinid.synthetic.SyntheticSettings` (typed errors out of range)."""
    from ..errors import UsageError
    from ..synthetic import SyntheticSettings

    if args.free_torques and args.torque_knots is not None:
        raise UsageError("--free-torques", "was given with --torque-knots",
                         "one of them: free torques have no knots")
    knots = None if args.free_torques else (
        default(SyntheticSettings, "torque_knot_interval") if args.torque_knots is None
        else args.torque_knots)
    return SyntheticSettings(args.speed, args.duration, gains, args.noise_deg, args.belt_std,
                             seed=args.seed, torque_knot_interval=knots,
                             body_spread=args.body_spread,
                             contact_stiffness_npm=args.contact_stiffness,
                             contact_damping_spm=args.contact_damping,
                             noise_correlation_s=args.noise_correlation_s)


def add_parser(subcommands) -> argparse.ArgumentParser:
    from ..gains import WIDE_GAIN_BOUNDS
    from ..synthetic import SyntheticSettings

    parser = subcommands.add_parser("synth",
                                    help="make a synthetic perturbed trial with known gains")
    add_participant_arguments(parser)
    for flag, name, kind in (("--speed", "belt_speed_mps", float),
                             ("--duration", "duration_s", float), ("--seed", "seed", int),
                             ("--noise-deg", "noise_deg", float),
                             ("--belt-std", "belt_std_mps", float),
                             ("--noise-correlation-s", "noise_correlation_s", float),
                             ("--body-spread", "body_spread", float),
                             ("--contact-stiffness", "contact_stiffness_npm", float),
                             ("--contact-damping", "contact_damping_spm", float)):
        parser.add_argument(flag, type=kind, default=default(SyntheticSettings, name),
                            help=field_help(SyntheticSettings, name))
    parser.add_argument("--torque-knots", type=int, metavar="NODES",
                        help=field_help(SyntheticSettings, "torque_knot_interval"))
    parser.add_argument("--free-torques", action="store_true",
                        help="open-loop torques free at every node (torque_knot_interval "
                             "None): the walker outside the identification's knotted torques")
    for name, flag, unit in GAIN_FLAGS:
        low, high = WIDE_GAIN_BOUNDS[name]
        within = f"above 0, at most {high:g}" if name in ("P1", "P2") else f"{low:g} to {high:g}"
        parser.add_argument(f"--{flag.replace('_', '-')}", type=float,
                            help=f"true gain ({unit}; default "
                                 f"{getattr(default(SyntheticSettings, 'gains'), name)}; "
                                 f"{within}, within the identification's widest bounds)")
    parser.add_argument("--backend", default="ipopt", help="NLP backend (default ipopt)")
    parser.add_argument("-o", "--output", required=True, metavar="FILE", help="trial file")
    parser.set_defaults(func=run)
    return parser
