"""Recovery outside the identification's model class: one synthetic trial per kind and speed.

    PYTHONPATH=. python bench/out_of_class.py [--kinds body contact free-torques
        correlated-noise] [--speeds 0.8 1.6] [--duration 10] [--starts 3] [--seed 1]

Each trial is the reference body's (:data:`pinid.benchmark.PARTICIPANT`, 1.80 m, 75 kg) made
by ``pinid synth``'s defaults (default true gains, 0.5° noise, ``--seed``) except for one kind
of departure from the identification's model class (:data:`KINDS`):

- ``body``: the walker's segment lengths, masses and inertias each off Winter's table by a
  seeded factor within ±10 % (``body_spread`` 0.1); the trial's participant stays nominal;
- ``contact``: the walker's contact stiffness 7e4 N/m and damping 0.8 s/m (the
  identification's: 1e5 N/m, 1.0 s/m);
- ``free-torques``: the walker's open-loop torques free at every node (no 0.1-s knots);
- ``correlated-noise``: AR(1) angle noise of time constant 0.1 s (same standard deviation);
- ``in-class``: none of these (the reference; not run unless asked for).

Trials are made once and cached as JSON in ``$PINID_BENCH_CACHE`` (default
``/tmp/pinid-bench``). Each is identified by ``pinid.identify(trial, starts=--starts,
seed=--seed)``: pinid's defaults (nominal body and contact, informed starts). Printed per trial:
the best start's status, RMS (deg) and R² of the six leg angles, the truth's own RMS against
the noisy data, P1 and P2 errors (%), each PD gain's error (%) and in standard errors, and
whether the truth is recovered as ``bench/basins.py`` judges it (P1, P2 within 2 %, each PD gain
within 3 standard errors or on a bound: ``b`` marks a gain more than 3 off but on its bound),
with the gains that miss. The standard errors are those expected at the truth for the trial's
noise (:func:`pinid.identification.expected_standard_errors`, linearised with the walker's own
body and contact, pinid's default formulation); they assume white noise. ``--output`` stores
the rows as JSON.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np

sys.path.append(str(Path(__file__).resolve().parents[1]))  # after an installed pinid
sys.path.insert(0, str(Path(__file__).resolve().parent))

from basins import recovered  # noqa: E402

import pinid  # noqa: E402
from pinid.benchmark import PARTICIPANT, cache_dir, reference_model  # noqa: E402
from pinid.gains import GAIN_BOUNDS, GAIN_NAMES, unrecovered_gains  # noqa: E402
from pinid.identification import expected_standard_errors, fit_metrics  # noqa: E402
from pinid.io.atomic import write_text_atomic  # noqa: E402
from pinid.periodic import periodic_gait  # noqa: E402
from pinid.synthetic import make_synthetic_trial, truth_walker  # noqa: E402
from pinid.trial import Trial, load_trial, save_trial  # noqa: E402

KINDS: dict[str, dict] = {
    "body": {"body_spread": 0.10},
    "contact": {"contact_stiffness_npm": 7e4, "contact_damping_spm": 0.8},
    "free-torques": {"torque_knot_interval": None},
    "correlated-noise": {"noise_correlation_s": 0.1},
    "in-class": {},
}
"""Kind: :func:`pinid.synthetic.make_synthetic_trial` options that make it."""
NOISE_DEG = 0.5
_PERIODIC: dict[float, object] = {}


def make_trial(kind: str, speed: float, duration_s: float, seed: int) -> Trial:
    """The (cached) synthetic trial of ``kind`` at ``speed``."""
    options = KINDS[kind]
    path = cache_dir() / (f"out_of_class_{kind}_{speed:.2f}mps_{duration_s:g}s_"
                          f"seed{seed}.json")
    if path.exists():
        return load_trial(path)
    print(f"making {path.name} ...", flush=True)
    start = time.perf_counter()
    model = reference_model()
    periodic = None
    if not any(k in options for k in ("body_spread", "contact_stiffness_npm",
                                      "contact_damping_spm")):  # the nominal walker's gait
        if speed not in _PERIODIC:
            _PERIODIC[speed] = periodic_gait(model, speed)
        periodic = _PERIODIC[speed]
    trial = make_synthetic_trial(model, PARTICIPANT, speed, duration_s, noise_deg=NOISE_DEG,
                                 seed=seed, periodic=periodic, **options).trial
    save_trial(trial, path)
    print(f"  made in {time.perf_counter() - start:.0f} s", flush=True)
    return trial


def judge(kind: str, speed: float, trial: Trial, result) -> dict:
    """One table row's values: the best start against the truth."""
    truth = trial.truth["gains"]
    rows = list(range(3, 9))
    _, truth_rms, _ = fit_metrics(np.asarray(trial.truth["q"])[:, rows], trial.q[:, rows])
    expected = expected_standard_errors(trial, truth_walker(trial, reference_model()))
    best = result.best
    row = {"kind": kind, "speed": speed, "truth_rms": truth_rms, "expected": expected,
           "status": best.status if best else "failed", "rms": best.rms_deg if best else np.nan,
           "r2": best.r2 if best else np.nan, "gains": best.gains if best else {},
           "time": sum(s.wall_time_s for s in result.starts)}
    # basins.recovered reads only the case's trial, expected errors and gain bounds
    case = SimpleNamespace(trial=trial, expected_errors=expected, bounds=dict(GAIN_BOUNDS))
    row["recovered"] = recovered({"gains": row["gains"], "status": row["status"]}, case)
    row["missed"] = unrecovered_gains(row["gains"], expected, truth) if row["gains"] \
        else list(GAIN_NAMES)
    row["errors"] = {n: (row["gains"][n] - truth[n]) if row["gains"] else np.nan
                     for n in GAIN_NAMES}
    row["relative"] = {n: 100 * e / abs(truth[n]) for n, e in row["errors"].items()}
    return row


def print_header() -> None:
    pd = " ".join(f"{n + ' % (SE)':>17s}" for n in GAIN_NAMES[2:])
    print(f"{'kind':17s} {'m/s':>4s} {'status':>10s} {'RMS °':>6s} {'truth °':>7s} "
          f"{'R²':>6s} {'P1 %':>6s} {'P2 %':>6s} {pd} {'time s':>6s}  recovered (missed)")


def print_row(row: dict) -> None:
    pd = []
    for name in GAIN_NAMES[2:]:
        se = row["expected"].get(name)
        ratio = f"{row['errors'][name] / se:+.1f}" if se else "-"
        # more than 3 standard errors off and not missed: on (within 1 % of) a bound
        bound = "b" if se and abs(row["errors"][name]) > 3 * se and name not in row["missed"] \
            else " "
        pd.append(f"{row['relative'][name]:+7.1f} ({ratio:>6s}){bound}".rjust(17))
    print(f"{row['kind']:17s} {row['speed']:4.1f} {row['status']:>10s} {row['rms']:6.3f} "
          f"{row['truth_rms']:7.3f} {row['r2']:6.4f} {row['relative']['P1']:+6.1f} "
          f"{row['relative']['P2']:+6.1f} {' '.join(pd)} {row['time']:6.0f}  "
          f"{'yes' if row['recovered'] else 'no'}"
          f"{' (' + ', '.join(row['missed']) + ')' if row['missed'] else ''}", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--kinds", nargs="+", choices=list(KINDS),
                        default=["body", "contact", "free-torques", "correlated-noise"])
    parser.add_argument("--speeds", nargs="+", type=float, default=[0.8, 1.6],
                        help="mean belt speeds (m/s)")
    parser.add_argument("--duration", type=float, default=10.0, help="trial duration (s)")
    parser.add_argument("--starts", type=int, default=3, help="identification starts")
    parser.add_argument("--seed", type=int, default=1,
                        help="synthetic trial seed (and the starts' first seed)")
    parser.add_argument("--output", type=Path, help="JSON file of every row")
    args = parser.parse_args()
    trials = [(kind, speed, make_trial(kind, speed, args.duration, args.seed))
              for kind in args.kinds for speed in args.speeds]
    rows = []
    for kind, speed, trial in trials:
        print(f"identifying {kind} at {speed:g} m/s ({args.starts} starts) ...", flush=True)
        result = pinid.identify(trial, starts=args.starts, seed=args.seed, progress=True)
        rows.append(judge(kind, speed, trial, result))
        if args.output:
            write_text_atomic(args.output, json.dumps(rows, indent=1, default=float))
    print()
    print_header()
    for row in rows:
        print_row(row)


if __name__ == "__main__":
    main()
