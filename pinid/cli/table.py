"""``pinid import table FILE --map MAP.toml``: a processed gait table → a pinid trial."""

from __future__ import annotations

import argparse


def add_import_format(formats) -> None:
    """Register ``table`` under ``pinid import``."""
    table = formats.add_parser(
        "table", help="a processed gait table (CSV, TSV, OpenSim .mot/.sto) through a map",
        description="Read joint angles, belt speed, pelvis (or centre of mass) and gait "
        "events from a table whose columns a map (TOML) names, with units, signs and "
        "offsets; a coordinate the map marks 'not measured' is neither tracked nor scored. "
        "The map format is documented in pinid/io/table.py.")
    table.add_argument("table", metavar="FILE", help="the table (.csv, .tsv, .txt, .mot, .sto)")
    table.add_argument("--map", required=True, metavar="MAP.toml", dest="map_file",
                       help="the column map")
    table.add_argument("--events", metavar="EVENTS.csv",
                       help="gait events file (default: from the map's GRF columns)")
    table.add_argument("--start", type=float, metavar="S",
                       help="window start in the table's time (s; default its first time)")
    table.add_argument("--duration", type=float, metavar="S",
                       help="window length (s; default: to the table's end)")
    table.add_argument("--rate", type=float, default=50.0, metavar="HZ",
                       help="sample rate of the trial (default 50 Hz, the identification's)")
    table.add_argument("--max-gap", type=float, default=0.1, metavar="S",
                       help="longest gap between the table's samples (default 0.1 s)")
    table.add_argument("--mass", type=float, metavar="KG", help="overrides the map's mass")
    table.add_argument("--height", type=float, metavar="M", help="overrides the map's height")
    table.add_argument("--name", help="trial name (default: the file's stem)")
    table.add_argument("-o", "--output", required=True, metavar="FILE", help="trial file")
    table.set_defaults(func=run_import)


def run_import(args: argparse.Namespace) -> int:
    import dataclasses

    from ..io.paths import check_output_file
    from ..io.table import load_table_map, read_table_trial
    from ..trial import save_trial

    check_output_file(args.output, "output")
    table_map = load_table_map(args.map_file)
    if args.mass is not None or args.height is not None:
        p = table_map.participant
        table_map = dataclasses.replace(table_map, participant=dataclasses.replace(
            p, mass_kg=p.mass_kg if args.mass is None else args.mass,
            height_m=p.height_m if args.height is None else args.height))
    imported = read_table_trial(args.table, table_map, args.events, args.start, args.duration,
                                args.rate, args.max_gap, args.name)
    print(imported.summary())
    print(f"wrote {save_trial(imported.trial, args.output)}")
    return 0
