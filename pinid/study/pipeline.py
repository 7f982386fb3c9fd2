"""The study's only door into pinid's pipeline: models, synthesis, trials, identification.

Every call into pinid's modelling and identification code goes through this module, so a change
of those APIs touches one file. Functions here take and return plain data (dicts, arrays,
:class:`~pinid.trial.Trial`) that Dask can ship between processes.
"""

from __future__ import annotations

import dataclasses
import resource
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from pinid import __version__ as PINID_VERSION  # noqa: N812 - a constant
from pinid.errors import InputError, PinidError

from .spec import ParticipantSpec, Period, Study, TrialSpec

__all__ = ["PINID_VERSION"]


def write_text_atomic(path: str | Path, text: str) -> Path:
    """pinid's atomic write (temporary file in the target's folder, then rename)."""
    from pinid.io.atomic import write_text_atomic as write

    return write(path, text)


def table1_participants() -> dict:
    """Table 1's participants by name (objects with sex, height_m, mass_kg)."""
    from pinid.anthropometry import TABLE1

    return dict(TABLE1)


def default_true_gains() -> dict[str, float]:
    """pinid's default true gains of synthetic trials."""
    from pinid.synthetic import TRUE_GAINS

    return TRUE_GAINS.to_dict()


def default_gain_bounds() -> dict[str, tuple[float, float]]:
    """The identification's default gain bounds (the reference code's)."""
    from pinid.gains import GAIN_BOUNDS

    return dict(GAIN_BOUNDS)


def gains_on_bound(gains: dict[str, float],
                   bounds: dict[str, tuple[float, float]]) -> dict[str, str]:
    """``{gain: "lower" | "upper"}`` for the gains on one of their bounds (pinid's tolerance)."""
    from pinid.identification.diagnostics import gains_on_bound as flags

    return flags(gains, bounds)


def participant(spec: ParticipantSpec):
    """pinid's Participant for a study participant (typed error on bad anthropometry)."""
    from pinid.anthropometry import Participant

    return Participant(height_m=spec.height_m, mass_kg=spec.mass_kg, name=spec.name,
                       sex=spec.sex, segment_lengths_m=dict(spec.segment_lengths_m))


@contextmanager
def gait_model(person) -> Iterator[Any]:
    """The participant's GaitModel, built in memory."""
    from pinid.model import GaitModel

    yield GaitModel.from_participant(person)


def peak_memory_mb() -> float:
    """Peak resident memory of this process so far (MB)."""
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / 2**20 if sys.platform == "darwin" else peak / 1024


# --- periodic gaits and synthetic trials ---------------------------------------------------
def periodic_gait(spec: ParticipantSpec, speed_mps: float, method: str) -> dict[str, Any]:
    """Periodic gait of a participant at a belt speed, as a JSON-able dict.

    ``continuation``: pinid's default (continuation from slow walking plus a direct solve, the
    lower effort kept); ``direct``: one solve from a sinusoidal guess at the target speed.
    """
    from pinid.periodic import periodic_gait as solve
    from pinid.periodic import solve_periodic_gait

    with gait_model(participant(spec)) as model:
        if method == "direct":
            gait = solve_periodic_gait(model, speed_mps)
            if gait.status != "converged":
                raise PinidError(f"periodic gait at {speed_mps} m/s did not converge "
                                 f"({gait.status}: {gait.info.get('message')})")
        else:
            gait = solve(model, speed_mps)
    data = {f.name: getattr(gait, f.name) for f in dataclasses.fields(gait)}
    return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in data.items()}


def _periodic_from_dict(data: dict[str, Any]):
    from pinid.periodic import PeriodicGait

    arrays = ("time_s", "q", "v", "tau", "grf")
    return PeriodicGait(**{k: (np.asarray(v, float) if k in arrays else v)
                           for k, v in data.items()})


def synthesize(study: Study, trial: TrialSpec, periodic: dict[str, Any]):
    """The synthetic trial of ``trial`` (closed loop with its true gains), a pinid Trial."""
    from pinid.gains import Gains
    from pinid.synthetic import closed_loop_backend, make_synthetic_trial

    backend = study.backend
    if backend == "ipopt":
        # Expanded to one SX graph (as pinid synth): the closed loop's iterations cost several
        # times less than on the MX graph.
        backend = closed_loop_backend("ipopt", expand=study.ipopt_expand)
    person = participant(study.participants[trial.participant])
    with gait_model(person) as model:
        made = make_synthetic_trial(
            model, person, trial.speed_mps, study.duration_s, Gains.from_dict(trial.gains),
            noise_deg=study.noise_deg, belt_std_mps=study.belt_std_mps, seed=trial.seed,
            backend=backend, periodic=_periodic_from_dict(periodic))
    return made.trial


def synthetic_nodes_per_second() -> int:
    """Nodes per second of pinid's synthetic trials (their sample rate, Hz)."""
    from pinid.synthetic import SyntheticSettings

    return SyntheticSettings().nodes_per_second


def load_trial(path: str | Path):
    from pinid.trial import load_trial as load

    return load(path)


def save_trial(trial, path: str | Path) -> Path:
    from pinid.trial import save_trial as save

    return save(trial, path)


def trial_to_dict(trial) -> dict[str, Any]:
    return trial.to_dict()


def crop(trial, period: Period):
    """The part of ``trial`` inside ``period`` (s after its first sample), times unchanged."""
    from pinid.trial import GaitEvents

    start, end = (trial.time_s[0] + t for t in (period.start_s, period.end_s))
    if end > trial.time_s[-1] + 1e-9:
        raise InputError("periods", f"[{period.start_s:g}, {period.end_s:g}] s ends past the "
                         f"trial ({trial.duration_s:g} s)", "windows inside every trial")
    inside = (trial.time_s >= start - 1e-9) & (trial.time_s <= end + 1e-9)
    events = {side: GaitEvents(*(e[(e >= start) & (e <= end)] for e in (ev.heel_strike_s,
                                                                        ev.toe_off_s)))
              for side, ev in trial.events.items()}
    truth = dict(trial.truth)
    for key in ("q", "v", "tau"):
        if key in truth:
            truth[key] = np.asarray(truth[key], float)[inside]
    if "grf" in truth:
        truth["grf"] = {"time_s": trial.time_s[inside],
                        "forces": np.asarray(truth["grf"]["forces"], float)[inside]}
    return dataclasses.replace(trial, time_s=trial.time_s[inside],
                               belt_speed_mps=trial.belt_speed_mps[inside], q=trial.q[inside],
                               events=events, truth=truth)


# --- identification ------------------------------------------------------------------------
def identification_settings(values: dict[str, Any], gain_bounds: dict | None = None):
    """pinid's (Formulation, StartStrategy) from a study's [identification] keys (typed
    errors); ``contact_constraints = false`` is the paper's problem (no contact-phase rows)."""
    from pinid.identification import Formulation, StartStrategy

    values = dict(values)
    if not values.pop("contact_constraints", True):
        values["contact_margin_bw"] = None
    strategy_keys = {f.name for f in dataclasses.fields(StartStrategy)}
    strategy = StartStrategy(**{k: v for k, v in values.items() if k in strategy_keys})
    formulation = Formulation(gain_bounds=dict(gain_bounds or {}),
                              **{k: v for k, v in values.items() if k not in strategy_keys})
    return formulation, strategy


def solver(study: Study):
    """The study's NLP backend object (typed error on an unknown name)."""
    from backends import UnknownBackendError
    from pinid.identification import identification_backend

    try:
        return identification_backend(study.backend, **study.backend_options)
    except UnknownBackendError as error:
        raise InputError("solver.backend", str(error)) from None
    except TypeError as error:
        raise InputError("solver.options", str(error), "options the backend knows") from None


def solve_start(study: Study, trial, period: Period, seed: int) -> dict[str, Any]:
    """One identification start on ``period`` of ``trial``, as a JSON-able dict.

    pinid's solve_start records a solver failure as a start of status ``failed``; anything
    else that goes wrong (bad period, bad settings) raises.
    """
    from pinid.identification import resolve_swing_path
    from pinid.identification import solve_start as solve

    cpu_start = time.process_time()
    window = crop(trial, period)
    bounds = {**default_gain_bounds(), **study.gain_bounds}
    formulation, strategy = identification_settings(study.identification, bounds)
    with gait_model(window.participant) as model:
        path = resolve_swing_path(study.swing_path, window, model)
        result = solve(window, model, path, seed, formulation=formulation, strategy=strategy,
                       backend=solver(study))
    data = result.summary()
    data |= {"time_s": window.time_s.tolist(),
             "q": None if result.q is None else np.asarray(result.q).tolist(),
             "swing_path": path.to_dict(), "peak_memory_mb": peak_memory_mb(),
             "cpu_time_s": time.process_time() - cpu_start}
    return data


# --- what the report needs -----------------------------------------------------------------
def leg_joint_names() -> tuple[str, ...]:
    from pinid.conventions import LEG_JOINTS

    return tuple(LEG_JOINTS)


def coordinate_names() -> tuple[str, ...]:
    from pinid.conventions import COORDINATES

    return tuple(COORDINATES)


def swing_path_orders(trial, orders=range(1, 7)) -> dict[int, tuple[float, float]]:
    """RMS (m) of the swing-path fit in x and z for each polynomial order (S2)."""
    from pinid.swing_path import compare_orders, measured_swings

    person = trial.participant
    thigh, shank = person.segment_length_m("thigh"), person.segment_length_m("shank")
    swings = measured_swings(trial, thigh, shank)
    fits = compare_orders(swings, person.leg_length_m, orders)
    return {order: (fit.rms_x_m, fit.rms_z_m) for order, fit in fits.items()}


def stick_figure(person, q: np.ndarray) -> dict[str, np.ndarray]:
    """Joint points (m, treadmill frame) of configurations ``q`` (n × 9): 'hip', 'head' and
    each side's 'knee', 'ankle', 'heel', 'toe' (n × 2 each), from the model's kinematics."""
    from pinid.kinematics import ankle_relative_to_pelvis

    thigh_m, shank_m = person.segment_length_m("thigh"), person.segment_length_m("shank")
    trunk_m = person.segment_length_m("trunk")
    foot = person.foot_geometry()
    names = coordinate_names()
    hip = q[:, 0:2]
    trunk = q[:, names.index("trunk")]
    points = {"hip": hip, "head": hip + trunk_m * np.column_stack([np.sin(trunk),
                                                                    np.cos(trunk)])}
    for side in ("r", "l"):
        thigh = q[:, names.index(f"{side}_hip")] - trunk
        points[f"{side}_knee"] = hip + thigh_m * np.column_stack([np.sin(thigh),
                                                                   -np.cos(thigh)])
        x, z = ankle_relative_to_pelvis(q.T, side, thigh_m, shank_m)
        ankle = hip + np.column_stack([np.asarray(x, float).ravel(),
                                       np.asarray(z, float).ravel()])
        points[f"{side}_ankle"] = ankle
        # Rotation of the foot about +y (pinid.conventions): plantarflexion minus the shank's
        # forward angle; a rotation by θ maps (x, z) to (x cos θ + z sin θ, −x sin θ + z cos θ).
        foot_angle = (q[:, names.index(f"{side}_ankle")]
                      - (thigh - q[:, names.index(f"{side}_knee")]))
        c, s = np.cos(foot_angle), np.sin(foot_angle)
        for name, (fx, fz) in (("heel", foot.heel), ("toe", foot.toe)):
            points[f"{side}_{name}"] = ankle + np.column_stack([fx * c + fz * s,
                                                                 -fx * s + fz * c])
    return points


def swing_reference(person, q: np.ndarray, v: np.ndarray, swing_side: str,
                    start_node: int, end_node: int, time_s: np.ndarray, gains: dict,
                    path: dict) -> np.ndarray:
    """Swing-path points (m, treadmill frame) the identified controller aims the swing
    ankle at, node by node through one swing (n × 2): the path from the toe-off ankle position
    to the foot placement it predicts at that node (gait paper Eq. 3–5)."""
    from pinid.controller import SwingController, ankle_relative_to_pelvis
    from pinid.swing_path import SwingPath

    thigh_m, shank_m = person.segment_length_m("thigh"), person.segment_length_m("shank")
    controller = SwingController(thigh_m, shank_m, person.leg_length_m,
                                 SwingPath.from_dict(path))
    names = coordinate_names()
    duration = time_s[end_node] - time_s[start_node]
    points = []
    for k in range(start_node, end_node + 1):
        tau = (time_s[k] - time_s[start_node]) / duration
        hip, knee = controller.reference(q[k], v[k], q[start_node], swing_side, tau,
                                         time_s[end_node] - time_s[k], gains["P1"],
                                         gains["P2"])
        aimed = q[k].copy()
        aimed[names.index(f"{swing_side}_hip")] = float(hip)
        aimed[names.index(f"{swing_side}_knee")] = float(knee)
        x, z = ankle_relative_to_pelvis(aimed, swing_side, thigh_m, shank_m)
        points.append((q[k, 0] + float(x), q[k, 1] + float(z)))
    return np.array(points)
