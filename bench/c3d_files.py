"""C3D files through pinid: the import's gait events against the file's own EVENT group, and
``pinid identify`` on the imported trials.

    python bench/c3d_files.py /work/data/Qualisys.c3d,65,1.6 /work/data/walk.c3d \\
        tests/data/walk_cgm_excerpt.c3d tests/data/walking5_excerpt.c3d,72,1.8
    nice -n 5 python bench/c3d_files.py --identify --gain-bounds paper,wide \\
        tests/data/walking5_excerpt.c3d,72,1.8 /work/data/Qualisys.c3d,65,1.6

Each file is ``PATH[,MASS_KG,HEIGHT_M]`` (mass and height for files whose parameters lack them);
its marker map is the first of ``examples/maps/`` {opensim_walking, qualisys_lower_body,
plug_in_gait_markers} whose labels the file holds (or ``--map``). Printed per file: the import's
summary; where the file has an EVENT group and plates, each group event beside the import's
event of the same leg and kind with ``--events-from plates`` (plate contacts found at 0.05 body
weights and timed at the plates' 10-N floor; steps off the plates from the markers, shifted to
the plates), and the same at the 0.05-BW crossings themselves (the timing before the floor).

``--identify``: the trial is written to ``--workdir`` and identified by ``pinid identify`` (in
this process, one identification at a time) with each ``--gain-bounds`` and ``--starts``;
printed: converged or not, R², per-joint R² and RMS, RMS, wall time, the gains on a bound and
those whose standard error exceeds half their value (not identifiable from these strides).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import math
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.append(str(REPO))  # after an installed pinid (its bridge is built)

from pinid.conventions import SIDES  # noqa: E402
from pinid.io import c3d  # noqa: E402

MAPS = REPO / "examples" / "maps"
MAP_ORDER = ("opensim_walking", "qualisys_lower_body", "plug_in_gait_markers")
KINDS = (("heel_strike_s", "heel strike"), ("toe_off_s", "toe-off"))
HUGE_SE = 0.5
"""A gain whose standard error exceeds this fraction of its value is reported as not
identifiable."""


def parse_file(spec: str) -> tuple[Path, float | None, float | None]:
    parts = spec.split(",")
    if len(parts) not in (1, 3):
        raise SystemExit(f"{spec}: expected PATH or PATH,MASS_KG,HEIGHT_M")
    mass, height = (float(parts[1]), float(parts[2])) if len(parts) == 3 else (None, None)
    return Path(parts[0]), mass, height


def pick_map(path: Path, given: Path | None) -> Path:
    if given is not None:
        return given
    labels = set(c3d.read_c3d(path).markers)
    for name in MAP_ORDER:
        if set(c3d.load_marker_map(MAPS / f"{name}.toml").file_labels) <= labels:
            return MAPS / f"{name}.toml"
    raise SystemExit(f"{path}: no shipped map fits its labels; give --map")


def file_times(imported: c3d.ImportedC3D, side: str, kind: str) -> np.ndarray:
    """An imported trial's events in the file's time (s)."""
    return getattr(imported.trial.events[side], kind) + imported.window_s[0]


def compare_events(path: Path, marker_map, mass: float | None, height: float | None) -> None:
    auto = c3d.read_c3d_trial(path, marker_map, mass_kg=mass, height_m=height)
    print(auto.summary())
    content = c3d.read_c3d(path)
    if content.events is None or not content.plates:
        print("  (no EVENT group and plates to compare)")
        return
    plates = c3d.read_c3d_trial(path, marker_map, mass_kg=mass, height_m=height,
                                events_from="plates")
    floor = c3d.PLATE_FLOOR_N
    try:
        c3d.PLATE_FLOOR_N = math.inf  # the floor capped at the detection threshold
        crossing = c3d.read_c3d_trial(path, marker_map, mass_kg=mass, height_m=height,
                                      events_from="plates")
    finally:
        c3d.PLATE_FLOOR_N = floor
    print(f"  events vs the EVENT group (ms; --events-from plates: floor {floor:g} N | at "
          f"{c3d.CONTACT_THRESHOLD_BW:g} BW)")
    worst = {"floor": 0.0, "crossing": 0.0}
    for side in SIDES:
        for kind, name in KINDS:
            for value in getattr(auto.trial.events[side], kind) + auto.window_s[0]:
                row = [f"    {side} {name:11s} {value:7.3f} s:"]
                for label, imported in (("floor", plates), ("crossing", crossing)):
                    ours = file_times(imported, side, kind)
                    if not ours.size:
                        row.append("   none")
                        continue
                    difference = 1000 * (ours[np.argmin(np.abs(ours - value))] - value)
                    worst[label] = max(worst[label], abs(difference))
                    row.append(f"{difference:+7.1f}")
                print(" ".join(row))
    agreement = auto.plate_agreement
    print(f"  largest |difference|: floor {worst['floor']:.1f} ms, at "
          f"{c3d.CONTACT_THRESHOLD_BW:g} BW {worst['crossing']:.1f} ms; plate events only: "
          + ("none" if agreement is None else
             f"{agreement[0]} within {1000 * agreement[1]:.1f} ms"))


def identify_trial(imported: c3d.ImportedC3D, workdir: Path, bounds: str, starts: int) -> None:
    from pinid.cli import main
    from pinid.identification.result import IdentificationResult
    from pinid.trial import save_trial

    stem = imported.trial.name
    trial_file = save_trial(imported.trial, workdir / f"{stem}.json")
    result_file = workdir / f"{stem}_{bounds}_{starts}.json"
    began = time.perf_counter()
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        code = main(["identify", str(trial_file), "--gain-bounds", bounds, "--starts",
                     str(starts), "-o", str(result_file)])
    wall = time.perf_counter() - began
    head = f"  identify --gain-bounds {bounds} --starts {starts}"
    if code != 0:
        print(f"{head}: exit {code}, {wall:.0f} s")
        print("    " + printed.getvalue().strip().replace("\n", "\n    "))
        return
    result = IdentificationResult.load(result_file)
    best = result.best
    statuses = ", ".join(sorted({s.status for s in result.starts}))
    print(f"{head}: converged ({best.status}; starts: {statuses}), R² {best.r2:.4f}, RMS "
          f"{best.rms_deg:.2f}°, {best.iterations} iterations, wall {wall:.0f} s")
    print("    per joint: " + "; ".join(
        f"{j} R² {r2:.3f}, RMS {best.rms_per_joint_deg.get(j, float('nan')):.2f}°"
        for j, r2 in best.r2_per_joint.items()))
    texts, weak = [], []
    for name, value in best.gains.items():
        error = best.gain_standard_errors.get(name)
        if name in best.gains_on_bound:
            texts.append(f"{name} {value:.4g} ({best.gains_on_bound[name]} bound)")
            weak.append(name)
        elif error is None:
            texts.append(f"{name} {value:.4g} (no SE)")
        else:
            texts.append(f"{name} {value:.4g} ± {error:.2g}")
            if abs(error) > HUGE_SE * abs(value):
                weak.append(name)
    print("    gains: " + "; ".join(texts))
    print(f"    on a bound or SE > {100 * HUGE_SE:.0f} %: " + (", ".join(weak) or "none"))
    print(f"    result: {result_file}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("files", nargs="+", metavar="PATH[,MASS_KG,HEIGHT_M]")
    parser.add_argument("--map", type=Path, help="marker map for every file")
    parser.add_argument("--identify", action="store_true", help="also run pinid identify")
    parser.add_argument("--gain-bounds", default="paper", metavar="paper,wide",
                        help="pinid identify's --gain-bounds, one identification each "
                             "(comma-separated; default paper)")
    parser.add_argument("--starts", type=int, default=10, help="starts (pinid's default 10)")
    parser.add_argument("--workdir", type=Path, default=Path("/tmp/pinid_c3d_bench"))
    args = parser.parse_args()
    if not set(args.gain_bounds.split(",")) <= {"paper", "wide"}:
        parser.error(f"--gain-bounds {args.gain_bounds}: expected paper, wide or paper,wide")
    for spec in args.files:
        path, mass, height = parse_file(spec)
        marker_map = c3d.load_marker_map(pick_map(path, args.map))
        print(f"== {path} ({pick_map(path, args.map).name})")
        compare_events(path, marker_map, mass, height)
        if args.identify:
            args.workdir.mkdir(parents=True, exist_ok=True)
            imported = c3d.read_c3d_trial(path, marker_map, mass_kg=mass, height_m=height)
            for bounds in args.gain_bounds.split(","):
                identify_trial(imported, args.workdir, bounds, args.starts)


if __name__ == "__main__":
    main()
