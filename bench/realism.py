"""Realism bench: pinid's periodic gait and a synthetic trial against Winter's normal gait.

    python bench/realism.py [--height 1.80 --mass 75] [--speeds 0.8 1.2 1.6]
        [--duration 10] [--no-synthetic] [--tracking-weights 0 10] [--stance-percent 62]
        [--belt-centred] [--progress]

For each speed: the periodic gait (:func:`pinid.periodic.periodic_gait`) repeated over three
cycles (:func:`pinid.periodic.periodic_trial`), and a synthetic trial from it
(:func:`pinid.synthetic.make_synthetic_trial`, its noise-free motion ``truth["q"]``), each
reduced to the mean right-leg stride from right heel strike (events from the contact forces,
:mod:`pinid.events`), and Winter's normal-cadence averages (1.325 m/s,
:func:`pinid.reference.winter_normal`). Printed: the features of
:func:`pinid.reference.gait_features` (angles in deg, hip flexion, knee flexion and ankle
plantarflexion positive; "@" gives the % of the stride), the solve times, and the trial's mean
belt speed minus the speed asked for. ``--tracking-weights`` solves the periodic gaits with each
weight of the Winter tracking term (:func:`pinid.periodic.solve_periodic_gait`; 0, the default,
is pinid's gait); each column then lists the realism targets (:data:`TARGETS`; a trial also
:data:`BELT_BIAS_TARGET_MPS`) it misses.
``--stance-percent`` holds the periodic gaits' stance duration by contact-phase constraints
(``stance_percent`` of :func:`pinid.periodic.solve_periodic_gait`; off by default);
``--belt-centred`` centres the trials' belt-speed perturbation (``belt_centred`` of
:class:`pinid.synthetic.SyntheticSettings`).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.append(str(Path(__file__).resolve().parents[1]))  # after an installed pinid

from pinid import Participant  # noqa: E402
from pinid.errors import PinidError  # noqa: E402
from pinid.model import GaitModel  # noqa: E402
from pinid.periodic import periodic_gait, periodic_trial  # noqa: E402
from pinid.reference import (  # noqa: E402
    JOINTS,
    gait_features,
    mean_stride,
    stance_percent,
    winter_normal,
)
from pinid.synthetic import make_synthetic_trial  # noqa: E402
from pinid.trial import Trial  # noqa: E402

PERCENT = np.linspace(0.0, 100.0, 201)
ROWS: tuple[tuple[str, str, str | None], ...] = (
    ("hip range", "hip_range_deg", None),
    ("knee swing peak", "knee_swing_peak_deg", "knee_swing_peak_pct"),
    ("knee stance flexion peak", "knee_stance_peak_deg", "knee_stance_peak_pct"),
    ("knee mid-stance minimum", "knee_midstance_min_deg", None),
    ("ankle push-off peak", "ankle_pushoff_deg", "ankle_pushoff_pct"),
    ("swing ankle (most dorsiflexed)", "swing_ankle_deg", None),
    ("ankle at heel strike", "ankle_heel_strike_deg", None),
    ("stance (% of stride)", "stance_pct", None),
    ("hip RMS vs Winter (offset removed)", "hip_rms_deg", None),
    ("knee RMS vs Winter", "knee_rms_deg", None),
    ("ankle RMS vs Winter", "ankle_rms_deg", None),
    ("hip r", "hip_r", None),
    ("knee r", "knee_r", None),
    ("ankle r", "ankle_r", None),
)
"""(label, feature, feature giving its % of the stride)."""


def _push_off_target_deg(speed_mps: float) -> float:
    """At least 12° at 0.8 m/s and 18° at 1.6 m/s, linear between (15° at 1.2 m/s)."""
    return 12.0 + 7.5 * (min(max(speed_mps, 0.8), 1.6) - 0.8)


TARGETS: tuple[tuple[str, object], ...] = (
    *((f"{j} RMS<=6", lambda f, v, j=j: f[f"{j}_rms_deg"] <= 6.0) for j in JOINTS),
    *((f"{j} r>=0.85", lambda f, v, j=j: f[f"{j}_r"] >= 0.85) for j in JOINTS),
    ("push-off", lambda f, v: f["ankle_pushoff_deg"] >= _push_off_target_deg(v)),
    ("swing ankle +-6", lambda f, v: abs(f["swing_ankle_deg"]) <= 6.0),
    ("stance knee 10-25", lambda f, v: 10.0 <= f["knee_stance_peak_deg"] <= 25.0),
    ("stance knee @8-20", lambda f, v: 8.0 <= f["knee_stance_peak_pct"] <= 20.0),
    ("mid-stance knee>0", lambda f, v: f["knee_midstance_min_deg"] > 0.0),
    ("stance 58-66", lambda f, v: 58.0 <= f["stance_pct"] <= 66.0),
)
"""The issue's realism targets: (name, test of features at a speed (m/s))."""
BELT_BIAS_TARGET_MPS = 0.005
"""The issue's bound on a synthetic trial's mean belt speed minus the speed asked for (m/s)."""


def stride_features(trial: Trial, q: np.ndarray, reference) -> tuple[dict[str, float], int]:
    """Features of the mean right stride of ``q`` (n × 9, rad) at ``trial``'s times and
    events, and the number of strides averaged."""
    right = trial.events["r"]
    angles, strides = mean_stride(trial.time_s, np.degrees(q[:, 3:6].T), right.heel_strike_s,
                                  PERCENT)
    stance = stance_percent(right.heel_strike_s, right.toe_off_s)
    return gait_features(PERCENT, angles, stance, reference), strides


def cell(features: dict[str, float] | None, key: str, at: str | None) -> str:
    if features is None or key not in features:
        return "-"
    value = features[key]
    text = f"{value:.2f}" if key.endswith("_r") else f"{value:.1f}"
    return f"{text} @{features[at]:.0f}" if at else text


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--height", type=float, default=1.80, help="body height (m)")
    parser.add_argument("--mass", type=float, default=75.0, help="body mass (kg)")
    parser.add_argument("--speeds", type=float, nargs="+", default=[0.8, 1.2, 1.6],
                        help="belt speeds (m/s)")
    parser.add_argument("--duration", type=float, default=10.0,
                        help="synthetic trial length (s)")
    parser.add_argument("--no-synthetic", action="store_true",
                        help="the periodic gaits only")
    parser.add_argument("--tracking-weights", type=float, nargs="+", default=[0.0],
                        help="weights of the periodic gait's Winter tracking term (per rad²)")
    parser.add_argument("--stance-percent", type=float, default=None,
                        help="the periodic gaits' stance duration (%% of the stride; "
                             "default: free)")
    parser.add_argument("--belt-centred", action="store_true",
                        help="centre the synthetic trials' belt-speed perturbation")
    parser.add_argument("--progress", action="store_true", help="print every solve")
    args = parser.parse_args()
    participant = Participant(args.height, args.mass, "bench")
    model = GaitModel.from_participant(participant)
    reference = winter_normal()
    winter = gait_features(reference.percent, reference.angles_deg, reference.stance_percent,
                           reference)
    columns: list[tuple[str, dict[str, float] | None]] = [
        (f"Winter {reference.speed_mps:.3f}", winter)]
    notes = []
    for weight, speed in ((w, v) for w in args.tracking_weights for v in args.speeds):
        label = f"{speed:.1f}" + (f" w{weight:g}" if weight else "")
        start = time.perf_counter()
        try:
            gait = periodic_gait(model, speed, tracking_weight=weight, progress=args.progress,
                                 stance_percent=args.stance_percent)
        except PinidError as error:
            columns.append((f"periodic {label}", None))
            notes.append(f"periodic {label}: {error}")
            continue
        periodic_s = time.perf_counter() - start
        nominal = periodic_trial(model, gait, participant, cycles=3)
        features, strides = stride_features(nominal, nominal.q, reference)
        columns.append((f"periodic {label}", features))
        missed = [name for name, test in TARGETS if not test(features, speed)]
        notes.append(f"periodic {label} m/s: {gait.info['start']} start won, "
                     f"{gait.iterations} IPOPT iterations in its solve, {periodic_s:.0f} s in "
                     f"all (continuation + direct), objective {gait.info['objective']:.4f} "
                     f"(effort {gait.info['effort']:.4f}), cadence "
                     f"{gait.cadence_steps_per_min:.1f}/min, {strides} strides; misses: "
                     f"{', '.join(missed) or 'none'}")
        if args.no_synthetic:
            continue
        start = time.perf_counter()
        synthetic = make_synthetic_trial(model, participant, speed, args.duration,
                                         periodic=gait, belt_centred=args.belt_centred)
        synthetic_s = time.perf_counter() - start
        trial = synthetic.trial
        features, strides = stride_features(trial, np.asarray(trial.truth["q"]), reference)
        features["belt_bias_mps"] = float(np.mean(trial.belt_speed_mps) - speed)
        columns.append((f"synthetic {label}", features))
        missed = [name for name, test in TARGETS if not test(features, speed)]
        if abs(features["belt_bias_mps"]) > BELT_BIAS_TARGET_MPS:
            missed.append(f"belt within {BELT_BIAS_TARGET_MPS} m/s")
        notes.append(f"synthetic {label} m/s: {args.duration:.0f} s, {synthetic.iterations} "
                     f"IPOPT iterations, {synthetic_s:.0f} s, {strides} strides; misses: "
                     f"{', '.join(missed) or 'none'}")
    rows = [*ROWS, ("mean belt speed - asked (m/s)", "belt_bias_mps", None)]
    width = max(len(label) for label, _, _ in rows) + 2
    column = max(17, *(len(name) + 2 for name, _ in columns))
    header = "".join(f"{name:>{column}}" for name, _ in columns)
    stance = "" if args.stance_percent is None else f", stance held at {args.stance_percent:g} %"
    print(f"{args.height:.2f} m, {args.mass:.0f} kg{stance}")
    print(f"{'feature (deg)':<{width}}{header}")
    for label, key, at in rows:
        cells = []
        for _, features in columns:
            if key == "belt_bias_mps" and features is not None and key in features:
                cells.append(f"{features[key]:+.1e}")
            else:
                cells.append(cell(features, key, at))
        print(f"{label:<{width}}" + "".join(f"{c:>{column}}" for c in cells))
    for note in notes:
        print(note)


if __name__ == "__main__":
    main()
