"""Peak memory of a study worker's tasks against the problem's nodes: the periodic gait, the
closed-loop synthesis of a D-s trial, and one informed identification start on the window
[0, D] s of a synthetic trial, each in a fresh process (the peak resident set,
``getrusage(RUSAGE_SELF).ru_maxrss``, as ``pinid.study.pipeline.peak_memory_mb``).

    python bench/memory.py [--synth-durations 2 4 6 10] [--start-durations 2 4 6 10]
        [--sequence 4 6] [--participant F1 --speed 1.2]

Printed: one row per task (kind, duration, nodes, peak MB, wall s), the process's baseline
(pinid's study pipeline and ``distributed`` imported, nothing solved), then for synthesis and
starts the least-squares line peak ≈ a + b · nodes with each point's relative residual — the
constants of :mod:`pinid.study.memory`. ``--sequence`` also runs starts on those windows one
after the other in one process without freeing the shared solvers between them (as a study
worker does), and prints its peak beside the largest single start's.

The synthesis of D s solves the whole trial (D × 50 + 1 nodes); a start on [0, D] s solves
the cropped window (the same count), so both are measured on the same node axis. The tasks run
one at a time; the trial of the longest start duration is synthesised first and cropped.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.append(str(Path(__file__).resolve().parents[1]))  # after an installed pinid


def _study(participant: str, speed_mps: float, duration_s: float):
    from pinid.study.cohort import table1_study

    return table1_study(participants=[participant], speeds_mps=[speed_mps],
                        duration_s=duration_s, periods=False, starts=1)


def _peak_mb() -> float:
    from pinid.study.pipeline import peak_memory_mb

    return peak_memory_mb()


def _child(args: argparse.Namespace) -> dict:
    """One task in this (fresh) process; its result as a dict."""
    from pinid.study import pipeline

    start = time.perf_counter()
    if args.child == "baseline":
        import distributed  # noqa: F401 - a worker's imports

        import pinid.identification.multistart  # noqa: F401
        import pinid.synthetic  # noqa: F401
        return {"kind": "baseline", "duration_s": 0.0, "nodes": 0, "peak_mb": _peak_mb(),
                "wall_s": time.perf_counter() - start}
    study = _study(args.participant, args.speed, args.duration)
    spec = study.trials[0]
    if args.child == "periodic":
        gait = pipeline.periodic_gait(study.participants[spec.participant], spec.speed_mps,
                                      study.periodic_gait)
        Path(args.periodic).write_text(json.dumps(gait))
        return {"kind": "periodic", "duration_s": 0.0, "nodes": len(gait["time_s"]),
                "peak_mb": _peak_mb(), "wall_s": time.perf_counter() - start}
    if args.child == "synth":
        trial = pipeline.synthesize(study, spec, json.loads(Path(args.periodic).read_text()))
        if args.save:
            pipeline.save_trial(trial, args.save)
        return {"kind": "synthesis", "duration_s": args.duration, "nodes": len(trial.time_s),
                "peak_mb": _peak_mb(), "wall_s": time.perf_counter() - start}
    from pinid.identification import identify, informed_gains, resolve_swing_path, solve_start
    from pinid.model import GaitModel
    from pinid.study.spec import Period

    trial = pipeline.load_trial(args.trial)
    if args.child == "start":
        window = pipeline.crop(trial, Period(0.0, args.duration))
        result = identify(window, starts=1, starts_from="informed")
        first = result.starts[0]
        return {"kind": "start", "duration_s": args.duration, "nodes": len(window.time_s),
                "peak_mb": _peak_mb(), "wall_s": time.perf_counter() - start,
                "status": first.status, "rms_deg": first.rms_deg}
    rows = []  # "sequence": the shared solvers are kept between starts, as on a study worker
    for duration in args.durations:
        window = pipeline.crop(trial, Period(0.0, duration))
        model = GaitModel.from_participant(window.participant)
        path = resolve_swing_path("auto", window, model)
        gains = informed_gains(window, model, path).gains
        solve_start(window, model, path, 1, initial_gains=gains)
        rows.append({"nodes": len(window.time_s), "peak_mb": _peak_mb()})
    return {"kind": "sequence", "duration_s": max(args.durations), "nodes": rows[-1]["nodes"],
            "peak_mb": rows[-1]["peak_mb"], "wall_s": time.perf_counter() - start,
            "steps": rows}


def _run(*arguments: str) -> dict:
    """Run one task in a fresh interpreter (under the caller's niceness); its dict."""
    command = [sys.executable, __file__, *arguments]
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(arguments)} failed:\n{done.stderr[-3000:]}")
    row = json.loads(done.stdout.strip().splitlines()[-1])
    print(json.dumps(row), file=sys.stderr, flush=True)  # each task as it finishes
    return row


def fit_line(nodes: list[int], peak_mb: list[float]) -> tuple[float, float]:
    """(a MB, b MB per node) of the least-squares line peak ≈ a + b · nodes."""
    b, a = np.polyfit(np.asarray(nodes, float), np.asarray(peak_mb, float), 1)
    return float(a), float(b)


def envelope_line(nodes: list[int], peak_mb: list[float]) -> tuple[float, float]:
    """(a MB, b MB per node) of the line with the slope between the fewest and most nodes,
    raised to lie on or above every point (the constants of :mod:`pinid.study.memory`)."""
    x, y = np.asarray(nodes, float), np.asarray(peak_mb, float)
    first, last = int(np.argmin(x)), int(np.argmax(x))
    b = (y[last] - y[first]) / (x[last] - x[first])
    return float(np.max(y - b * x)), float(b)


def _print_fit(kind: str, rows: list[dict]) -> None:
    points = [r for r in rows if r["kind"] == kind]
    if len(points) < 2:
        return
    a, b = fit_line([r["nodes"] for r in points], [r["peak_mb"] for r in points])
    print(f"{kind}: peak ≈ {a:.0f} MB + {b:.3f} MB/node · nodes")
    for r in points:
        model = a + b * r["nodes"]
        print(f"  {r['nodes']:5d} nodes: measured {r['peak_mb']:7.0f} MB, line {model:7.0f} MB "
              f"({(r['peak_mb'] - model) / model:+.1%})")
    a, b = envelope_line([r["nodes"] for r in points], [r["peak_mb"] for r in points])
    print(f"{kind} envelope (on or above every point): {a:.0f} MB + {b:.3f} MB/node · nodes")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--synth-durations", nargs="*", type=float, default=[2, 4, 6, 10],
                        metavar="S", help="synthetic trial durations (s)")
    parser.add_argument("--start-durations", nargs="*", type=float, default=[2, 4, 6, 10],
                        metavar="S", help="identified windows [0, S] s of one synthetic trial")
    parser.add_argument("--sequence", nargs="*", type=float, default=[], metavar="S",
                        help="windows solved one after the other in one process")
    parser.add_argument("--participant", default="F1", help="Table-1 participant")
    parser.add_argument("--speed", type=float, default=1.2, help="mean belt speed (m/s)")
    parser.add_argument("--child", choices=("baseline", "periodic", "synth", "start",
                                            "sequence"), help=argparse.SUPPRESS)
    parser.add_argument("--duration", type=float, default=10.0, help=argparse.SUPPRESS)
    parser.add_argument("--durations", nargs="*", type=float, help=argparse.SUPPRESS)
    parser.add_argument("--periodic", help=argparse.SUPPRESS)
    parser.add_argument("--trial", help=argparse.SUPPRESS)
    parser.add_argument("--save", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        print(json.dumps(_child(args)))
        return

    who = ["--participant", args.participant, "--speed", str(args.speed)]
    longest = max(args.start_durations + args.sequence, default=0.0)
    synth = sorted(set(args.synth_durations) | ({longest} if longest else set()))
    rows = [_run("--child", "baseline")]
    with tempfile.TemporaryDirectory() as folder:
        periodic, trial = Path(folder) / "periodic.json", Path(folder) / "trial.json"
        rows.append(_run("--child", "periodic", "--periodic", str(periodic), *who))
        for duration in synth:
            save = ["--save", str(trial)] if duration == longest else []
            row = _run("--child", "synth", "--duration", str(duration), "--periodic",
                       str(periodic), *save, *who)
            if duration in args.synth_durations:
                rows.append(row)
        for duration in args.start_durations:
            rows.append(_run("--child", "start", "--duration", str(duration), "--trial",
                             str(trial), *who))
        if args.sequence:
            rows.append(_run("--child", "sequence", "--durations",
                             *map(str, args.sequence), "--trial", str(trial), *who))
    print(f"{'task':10s} {'s':>5s} {'nodes':>6s} {'peak MB':>8s} {'wall s':>7s}")
    for r in rows:
        print(f"{r['kind']:10s} {r['duration_s']:5.0f} {r['nodes']:6d} {r['peak_mb']:8.0f} "
              f"{r['wall_s']:7.1f}" + (f"  {r['status']}, RMS {r['rms_deg']:.3f}°"
                                       if "status" in r else ""))
        for step in r.get("steps", []):
            print(f"{'':10s} after the {step['nodes']}-node start: peak {step['peak_mb']:.0f} MB")
    _print_fit("synthesis", rows)
    _print_fit("start", rows)


if __name__ == "__main__":
    main()
