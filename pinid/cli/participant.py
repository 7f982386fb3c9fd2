"""Command-line options that describe a participant (every command that builds a model)."""

from __future__ import annotations

import argparse

from ..anthropometry import SEGMENTS, TABLE1, Participant, table1_participant
from ..errors import PinidError


def add_participant_arguments(parser: argparse.ArgumentParser) -> None:
    """``--participant NAME`` (Table 1) or ``--height``/``--mass`` with optional overrides."""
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


def participant_from_args(args: argparse.Namespace) -> Participant:
    """The participant the options describe."""
    if args.participant:
        return table1_participant(args.participant)
    if args.height is None or args.mass is None:
        raise PinidError("give --participant NAME (Table 1) or both --height and --mass")
    lengths = {s: getattr(args, f"{s}_m") for s in SEGMENTS if getattr(args, f"{s}_m") is not None}
    return Participant(height_m=args.height, mass_kg=args.mass, name=args.name or "participant",
                       sex=args.sex, segment_lengths_m=lengths)
