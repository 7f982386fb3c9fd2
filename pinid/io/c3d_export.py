"""Write a pinid trial as a C3D file: markers from the model's forward kinematics, force plates
from its contact forces, events, body.

The markers are those of :func:`pinid.io.moore_export.marker_offsets` (GTRO, LEK, LM, HEE,
MT5, SHO per side, L/R prefixed; ``examples/maps/pinid_export.toml`` maps them back), in mm in
a lab frame with X forward, Y left, Z up. A treadmill trial is written as if overground: each
marker moves forward by the belt's travel (the integral of the belt speed, m). The ``EVENT``
group holds the heel strikes (Foot Strike) and toe-offs (Foot Off) with a Left/Right context;
``PROCESSING`` holds Bodymass (kg) and Height (mm). Two TYPE-2 force plates, one strip under
each foot (plate 1 right, plate 2 left), carry the model's contact forces (a trial's stored
``truth["grf"]``, else the contact model at its motion) at :data:`ANALOG_PER_FRAME` samples per
frame. Written with ``ezc3d``, atomically.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..trial import Trial
from .atomic import atomic_target
from .moore_export import LEG_LATERAL_M, _contact_forces, _frame_positions, marker_offsets

EXPORT_MARKERS: tuple[str, ...] = tuple(p + stem for stem in ("GTRO", "LEK", "LM", "HEE", "MT5",
                                                             "SHO") for p in ("R", "L"))
"""Labels written, right then left of each landmark."""
CONTEXTS: dict[str, str] = {"r": "Right", "l": "Left"}
ANALOG_PER_FRAME = 10
"""Analog samples per marker frame of the plates."""
PLATE_WIDTH_M = 0.4
PLATE_MARGIN_M = 1.0
"""Each foot's plate is a strip from the body's midline outward, longer than the walk by this
margin (m) at both ends."""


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


def _plates(trial: Trial, analog_time_s: np.ndarray) -> tuple[np.ndarray, dict]:
    """Analog channels (12 × m: Fx Fy Fz N, Mx My Mz N·mm of plate 1 (right), then plate 2
    (left); the ground's force on the foot in each plate's frame, as ezc3d reads the walking
    files of opensim-core: vertical up positive) and the FORCE_PLATFORM parameters."""
    frames = _frame_positions(trial.participant, trial.q)
    forces = _contact_forces(trial, trial.time_s, None)
    travel = belt_travel_m(trial)
    start = float(trial.q[:, 0].min() + travel.min()) - PLATE_MARGIN_M
    end = float((trial.q[:, 0] + travel).max()) + PLATE_MARGIN_M
    channels, corners = [], []
    for side, base, lateral in (("r", 0, -1.0), ("l", 4, 1.0)):
        heel_z, toe_z = forces[:, base + 1], forces[:, base + 3]
        vertical = heel_z + toe_z
        forward = forces[:, base] + forces[:, base + 2]
        heel_x = frames[f"{side}_heel"][0][:, 0] + travel
        toe_x = frames[f"{side}_toe"][0][:, 0] + travel
        loaded = vertical > 1.0
        cop_x = np.where(loaded, (heel_z * heel_x + toe_z * toe_x) / np.where(
            loaded, vertical, 1.0), 0.5 * (start + end))
        centre = np.array([0.5 * (start + end), lateral * 0.5 * PLATE_WIDTH_M])
        # plate frame: x forward, y right, z down, origin at the surface's centre
        px = 1000.0 * (cop_x - centre[0])
        py = -1000.0 * (lateral * LEG_LATERAL_M - centre[1])
        fx, fz = -forward, vertical  # the force on the plate, in its frame
        local = -np.column_stack([fx, np.zeros_like(fx), fz, py * fz, -px * fz, -py * fx])
        channels.append(np.column_stack([np.interp(analog_time_s, trial.time_s, c)
                                         for c in local.T]))
        a, b = 500.0 * (end - start), 500.0 * PLATE_WIDTH_M
        cx, cy = 1000.0 * centre
        corners.append([[cx + a, cy - b, 0.0], [cx - a, cy - b, 0.0], [cx - a, cy + b, 0.0],
                        [cx + a, cy + b, 0.0]])
    parameters = {"USED": [2], "TYPE": [2, 2], "ZERO": [1, 0],
                  "CHANNEL": np.arange(1, 13).reshape(2, 6).T,
                  "CORNERS": np.array(corners).transpose(2, 1, 0), "ORIGIN": np.zeros((3, 2))}
    return np.hstack(channels).T, parameters


def write_c3d_trial(trial: Trial, path: str | os.PathLike, plates: bool = True) -> Path:
    """Write ``trial`` to ``path`` as a C3D file (see the module docstring); ``plates``: two
    force plates (one strip under each foot) from the model's contact forces."""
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
    if plates:
        rate = float(trial.sample_rate_hz)
        analog_time = trial.time_s[0] + np.arange(n * ANALOG_PER_FRAME) / (
            rate * ANALOG_PER_FRAME)
        analogs, parameters = _plates(trial, analog_time)
        c3d["parameters"]["ANALOG"]["RATE"]["value"] = [rate * ANALOG_PER_FRAME]
        c3d["parameters"]["ANALOG"]["LABELS"]["value"] = [
            f"{k}{i}" for i in (1, 2) for k in ("Fx", "Fy", "Fz", "Mx", "My", "Mz")]
        c3d["parameters"]["ANALOG"]["UNITS"]["value"] = ["N"] * 3 + ["Nmm"] * 3 + ["N"] * 3 \
            + ["Nmm"] * 3
        c3d["data"]["analogs"] = analogs[None]
        for name, value in parameters.items():
            c3d.add_parameter("FORCE_PLATFORM", name, np.asarray(value, float))
            if name in ("USED", "TYPE", "ZERO", "CHANNEL"):
                c3d["parameters"]["FORCE_PLATFORM"][name]["type"] = ezc3d.ezc3d.INT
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
