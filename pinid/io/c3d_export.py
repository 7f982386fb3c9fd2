"""Write a pinid trial as a C3D file: markers from the model's forward kinematics, events, body.

The markers are those of :func:`pinid.io.moore_export.marker_offsets` (GTRO, LEK, LM, HEE,
MT5, SHO per side, L/R prefixed; ``examples/maps/pinid_export.toml`` maps them back), in mm in
a lab frame with X forward, Y left, Z up. A treadmill trial is written as if overground: each
marker moves forward by the belt's travel (the integral of the belt speed, m). The ``EVENT``
group holds the heel strikes (Foot Strike) and toe-offs (Foot Off) with a Left/Right context;
``PROCESSING`` holds Bodymass (kg) and Height (mm). Written with ``ezc3d``, atomically.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..trial import Trial
from .atomic import atomic_target
from .moore_export import _frame_positions, marker_offsets

EXPORT_MARKERS: tuple[str, ...] = tuple(p + stem for stem in ("GTRO", "LEK", "LM", "HEE", "MT5",
                                                             "SHO") for p in ("R", "L"))
"""Labels written, right then left of each landmark."""
CONTEXTS: dict[str, str] = {"r": "Right", "l": "Left"}


def belt_travel_m(trial: Trial) -> np.ndarray:
    """Distance (m) the belt has moved since the trial's start, at each sample (trapezoids)."""
    steps = np.diff(trial.time_s) * 0.5 * (trial.belt_speed_mps[1:] + trial.belt_speed_mps[:-1])
    return np.concatenate([[0.0], np.cumsum(steps)])


def trial_markers_m(trial: Trial) -> dict[str, np.ndarray]:
    """Label → n × 3 lab positions (m; X forward, Y left, Z up) of :data:`EXPORT_MARKERS`."""
    frames = _frame_positions(trial.participant, trial.q)
    offsets = marker_offsets(trial.participant)
    travel = belt_travel_m(trial)
    markers = {}
    for name in EXPORT_MARKERS:
        frame, offset = offsets[name]
        origin, rotation = frames[frame]
        xyz = origin + rotation @ np.asarray(offset)
        xyz[:, 0] += travel
        markers[name] = xyz
    return markers


def write_c3d_trial(trial: Trial, path: str | os.PathLike) -> Path:
    """Write ``trial`` to ``path`` as a C3D file (see the module docstring)."""
    import ezc3d

    markers = trial_markers_m(trial)
    c3d = ezc3d.c3d()
    c3d["parameters"]["POINT"]["RATE"]["value"] = [float(trial.sample_rate_hz)]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = list(EXPORT_MARKERS)
    c3d["parameters"]["POINT"]["UNITS"]["value"] = ["mm"]
    n = len(trial.time_s)
    points = np.ones((4, len(EXPORT_MARKERS), n))
    for k, name in enumerate(EXPORT_MARKERS):
        points[:3, k] = 1000.0 * markers[name].T
    c3d["data"]["points"] = points
    c3d.add_parameter("PROCESSING", "Bodymass", [float(trial.participant.mass_kg)])
    c3d.add_parameter("PROCESSING", "Height", [1000.0 * float(trial.participant.height_m)])
    c3d.add_parameter("SUBJECTS", "NAMES", [trial.participant.name])
    start = float(trial.time_s[0])
    for side, events in trial.events.items():
        for label, times in (("Foot Strike", events.heel_strike_s),
                             ("Foot Off", events.toe_off_s)):
            for t in times:
                c3d.add_event([0.0, float(t - start)], context=CONTEXTS[side], label=label)
    with atomic_target(path, suffix=".c3d") as temporary:
        c3d.write(str(temporary))
    return Path(path)
