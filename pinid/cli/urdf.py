"""``pinid urdf``: write the gait-model URDF of a participant (or of Table 1's nine)."""

from __future__ import annotations

import argparse

from ..errors import UsageError
from .participant import add_participant_arguments, given_participant_options, participant_from_args


def run(args: argparse.Namespace) -> int:
    from ..io.paths import check_output_file, check_output_folder
    from ..urdf import write_table1_urdfs, write_urdf

    if args.table1:
        if args.output is not None:
            raise UsageError("-o", "cannot be combined with --table1",
                             "-o FILE for one participant, or --table1 --out-dir DIR")
        given = given_participant_options(args)
        if given:
            raise UsageError("--table1", f"takes no participant options ({', '.join(given)})",
                             "--table1 --out-dir DIR")
        if args.out_dir is None:
            raise UsageError("--out-dir", "is missing", "--table1 --out-dir DIR")
        check_output_folder(args.out_dir, "--out-dir")
        for path in write_table1_urdfs(args.out_dir):
            print(path)
        return 0
    if args.out_dir is not None:
        raise UsageError("--out-dir", "is only for --table1", "-o FILE for one participant")
    if args.output is None:
        raise UsageError("-o", "is missing", "-o FILE (or --table1 --out-dir DIR)")
    output = check_output_file(args.output, "-o")
    print(write_urdf(participant_from_args(args), output))
    return 0


def add_parser(subcommands) -> argparse.ArgumentParser:
    parser = subcommands.add_parser("urdf", help="write the gait-model URDF of a participant")
    add_participant_arguments(parser)
    parser.add_argument("-o", "--output", metavar="FILE", help="URDF file to write")
    parser.add_argument("--table1", action="store_true", help="write the nine Table-1 URDFs")
    parser.add_argument("--out-dir", metavar="DIR", help="folder for --table1")
    parser.set_defaults(func=run)
    return parser
