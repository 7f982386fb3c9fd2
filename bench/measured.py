"""The default identification on measured walking, window by window, beside the paper's problem.

    python bench/measured.py --table UnpertPost_data.csv --events UnpertPost__event.csv \\
        --windows 5 17 29 41 --starts 3 --configs wide paper

The table is a processed gait table that ``pinid import table`` reads through ``--map``
(default: ``examples/maps/vu_moore2013.toml``, the VU-HMS tables of one Moore 2015
participant; ``tests/data`` holds a 20-s excerpt, windows 5 and 15 of it). Each window is
``--duration`` seconds from its start (the table's own time). Configurations:

- ``default``: ``pinid identify``'s defaults: the paper's gain bounds, then released to the
  wide ones where the solution holds a gain on one of them (``--release``);
- ``release``: the same, explicitly;
- ``no-release``: the defaults held to the paper's gain bounds (``pinid identify
  --no-release``);
- ``wide``: the defaults with PD gains down to 1 (``pinid identify --gain-bounds wide``);
- ``paper``: the gait paper's problem (``Formulation.paper()``: a torque per node, no contact
  constraints, the paper's gain bounds; ``pinid identify --torque-knots 1
  --no-contact-constraints --gain-bounds paper --no-release``).

Printed per window and configuration: R², the lowest per-joint R² and its joint, RMS, every
gain with its standard error or the bound it sits on, iterations and wall time; then per
configuration the gains' mean and standard deviation across the windows. ``--output`` stores
every row as JSON (rows of earlier runs in that file are kept, so windows can run in separate
processes).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.append(str(REPO))  # after an installed pinid (its bridge is built)

from pinid.gains import GAIN_NAMES, WIDE_GAIN_BOUNDS  # noqa: E402
from pinid.identification import Formulation, identify  # noqa: E402
from pinid.io.atomic import write_text_atomic  # noqa: E402
from pinid.io.table import load_table_map, read_table_trial  # noqa: E402

CONFIGS = {"default": Formulation, "paper": Formulation.paper,
           "wide": lambda: Formulation(gain_bounds=dict(WIDE_GAIN_BOUNDS)),
           "release": lambda: Formulation(released_gain_bounds=dict(WIDE_GAIN_BOUNDS)),
           "no-release": lambda: Formulation(released_gain_bounds=None)}
DEFAULT_MAP = REPO / "examples" / "maps" / "vu_moore2013.toml"


def run_window(table: Path, events: Path | None, table_map, start_s: float, duration_s: float,
               config: str, starts: int, workers: int) -> dict:
    trial = read_table_trial(table, table_map, events, start_s, duration_s).trial
    began = time.perf_counter()
    result = identify(trial, starts=starts, workers=workers, seed=1,
                      formulation=CONFIGS[config]())
    best = result.best
    row = {"window_s": start_s, "duration_s": duration_s, "config": config, "starts": starts,
           "wall_time_s": time.perf_counter() - began,
           "statuses": [s.status for s in result.starts]}
    if best is not None:
        row |= {"status": best.status, "r2": best.r2, "rms_deg": best.rms_deg,
                "r2_per_joint": best.r2_per_joint, "gains": best.gains,
                "standard_errors": best.gain_standard_errors,
                "on_bound": best.gains_on_bound, "iterations": best.iterations}
    return row


def gain_text(row: dict, name: str) -> str:
    value = row["gains"][name]
    if name in row["on_bound"]:
        return f"{value:.4g} ({row['on_bound'][name]} bound)"
    error = row["standard_errors"].get(name)
    return f"{value:.4g} ± {error:.2g}" if error is not None else f"{value:.4g} (no SE)"


def print_rows(rows: list[dict]) -> None:
    for row in sorted(rows, key=lambda r: (r["config"], r["window_s"])):
        head = f"{row['config']:8s} {row['window_s']:5g}-{row['window_s'] + row['duration_s']:g} s"
        if "r2" not in row:
            print(f"{head}: no start converged ({row['statuses']})")
            continue
        worst = min(row["r2_per_joint"], key=row["r2_per_joint"].get)
        print(f"{head}: R² {row['r2']:.4f} (lowest {worst} {row['r2_per_joint'][worst]:.4f}), "
              f"RMS {row['rms_deg']:.2f}°, {row['status']}, {row['iterations']} iterations, "
              f"{row['wall_time_s']:.0f} s ({row['starts']} starts)")
        print("    " + "; ".join(f"{n} {gain_text(row, n)}" for n in GAIN_NAMES))
    for config in sorted({r["config"] for r in rows}):
        fitted = [r for r in rows if r["config"] == config and "gains" in r]
        if len(fitted) < 2:
            continue
        spread = "; ".join(
            f"{n} {np.mean([r['gains'][n] for r in fitted]):.4g} ± "
            f"{np.std([r['gains'][n] for r in fitted], ddof=1):.2g}" for n in GAIN_NAMES)
        print(f"{config}: across {len(fitted)} windows (mean ± SD): {spread}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--table", type=Path, help="processed gait table")
    parser.add_argument("--events", type=Path, help="events file (default: from the GRF)")
    parser.add_argument("--map", type=Path, default=DEFAULT_MAP, help="column map (TOML)")
    parser.add_argument("--windows", type=float, nargs="+", default=[5.0],
                        help="window starts (s, the table's time)")
    parser.add_argument("--duration", type=float, default=10.0, help="window length (s)")
    parser.add_argument("--configs", nargs="+", default=["default", "paper"],
                        choices=sorted(CONFIGS))
    parser.add_argument("--starts", type=int, default=3, help="starts per identification")
    parser.add_argument("--workers", type=int, default=1, help="parallel starts")
    parser.add_argument("--output", type=Path, help="JSON file of the rows (appended)")
    parser.add_argument("--report", type=Path, nargs="+", metavar="JSON",
                        help="print the rows of earlier runs' --output files, run nothing")
    args = parser.parse_args()
    if args.report:
        print_rows([row for path in args.report for row in json.loads(path.read_text())])
        return
    if args.table is None:
        parser.error("--table is required (or --report)")
    table_map = load_table_map(args.map)
    rows = []
    if args.output and args.output.exists():
        rows = json.loads(args.output.read_text())
    for start_s in args.windows:
        for config in args.configs:
            print(f"window {start_s:g} s, {config} ...", flush=True)
            row = run_window(args.table, args.events, table_map, start_s, args.duration,
                             config, args.starts, args.workers)
            rows = [r for r in rows if (r["window_s"], r["config"]) != (start_s, config)]
            rows.append(row)
            if args.output:
                write_text_atomic(args.output, json.dumps(rows, indent=1, default=float))
    print_rows(rows)


if __name__ == "__main__":
    main()
