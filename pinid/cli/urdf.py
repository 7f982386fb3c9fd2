"""``pinid urdf``: write the gait-model URDF of a participant (or of Table 1's nine)."""

from __future__ import annotations

import argparse

from ..errors import PinidError
from .participant import add_participant_arguments, participant_from_args


def run(args: argparse.Namespace) -> int:
    from ..urdf import write_table1_urdfs, write_urdf

    if args.table1:
        if not args.out_dir:
            raise PinidError("--table1 needs --out-dir DIR")
        for path in write_table1_urdfs(args.out_dir):
            print(path)
        return 0
    if not args.output:
        raise PinidError("give -o FILE (or --table1 --out-dir DIR)")
    print(write_urdf(participant_from_args(args), args.output))
    return 0


def add_parser(subcommands) -> argparse.ArgumentParser:
    parser = subcommands.add_parser("urdf", help="write the gait-model URDF of a participant")
    add_participant_arguments(parser)
    parser.add_argument("-o", "--output", metavar="FILE", help="URDF file to write")
    parser.add_argument("--table1", action="store_true", help="write the nine Table-1 URDFs")
    parser.add_argument("--out-dir", metavar="DIR", help="folder for --table1")
    parser.set_defaults(func=run)
    return parser
