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


def _cmd_demo(args: argparse.Namespace) -> int:
    from .demo import run_demo

    run_demo(Path(args.out_dir))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="pinid", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    urdf = commands.add_parser("urdf", help="write the gait-model URDF of a participant")
    add_participant_arguments(urdf)
    urdf.add_argument("-o", "--output", metavar="FILE", help="URDF file to write")
    urdf.add_argument("--table1", action="store_true", help="write the nine Table-1 URDFs")
    urdf.add_argument("--out-dir", metavar="DIR", help="folder for --table1")
    urdf.set_defaults(func=_cmd_urdf)

    demo = commands.add_parser("demo", help="run the whole pipeline on a synthetic participant")
    demo.add_argument("--out-dir", default="pinid-demo", metavar="DIR",
                      help="folder for the demo's files (default ./pinid-demo)")
    demo.set_defaults(func=_cmd_demo)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``pinid`` console command; returns the exit code."""
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except PinidError as error:
        print(f"pinid: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("pinid: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
