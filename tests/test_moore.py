"""Moore (2015) trial folders: export a pinid trial, import it back, and reject bad files.

The fast tests use the small walking trial of ``tests/_walking.py`` with 0.5° angle noise.
"""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest
from _walking import SAMPLE_S, walking_trial

from pinid import Participant
from pinid.cli import main
from pinid.conventions import COORDINATES, GRAVITY_MPS2
from pinid.errors import InputError
from pinid.io.moore import read_moore_trial
from pinid.io.moore_export import export_moore_trial
from pinid.io.moore_files import LOWER_MARKER_SET, MooreFileError
from pinid.model import GaitModel
from pinid.trial import Trial, load_trial, save_trial


@pytest.fixture(scope="module")
def clean_walking() -> Trial:
    """The fixture trial without angle noise."""
    return walking_trial()


@pytest.fixture(scope="module")
def walking(clean_walking) -> Trial:
    """The fixture trial with 0.5° white noise on every angle."""
    q = clean_walking.q.copy()
    q[:, 2:] += np.random.default_rng(3).normal(0.0, np.radians(0.5), q[:, 2:].shape)
    return dataclasses.replace(clean_walking, q=q)


def round_trip_errors(original: Trial, imported: Trial) -> dict[str, float]:
    """RMS angle error (deg) per angle, largest pelvis error (mm), belt error (m/s), largest
    event shift (s), on the imported trial's grid."""
    def at(values):
        return np.column_stack([np.interp(imported.time_s, original.time_s, c)
                                for c in np.atleast_2d(values.T)])

    q = at(original.q)
    angles = np.degrees(np.sqrt(np.mean((imported.q[:, 2:] - q[:, 2:]) ** 2, axis=0)))
    errors = {f"{name}_deg": float(e) for name, e in zip(COORDINATES[2:], angles, strict=True)}
    errors["pelvis_mm"] = float(1000 * np.max(np.abs(imported.q[:, :2] - q[:, :2])))
    errors["belt_mps"] = float(np.max(np.abs(imported.belt_speed_mps
                                              - at(original.belt_speed_mps)[:, 0])))
    shifts = []
    for side, events in imported.events.items():
        for kind in ("heel_strike_s", "toe_off_s"):
            got = getattr(events, kind)
            start, end = imported.time_s[0], imported.time_s[-1]
            want = getattr(original.events[side], kind)
            want = want[(want >= start) & (want <= end)]
            assert len(got) == len(want), (side, kind, got, want)
            shifts += list(np.abs(got - want))
    errors["event_s"] = float(max(shifts))
    return errors


def assert_round_trip(errors: dict[str, float], event_tolerance_s: float = SAMPLE_S) -> None:
    print({k: round(v, 4) for k, v in errors.items()})
    assert all(errors[f"{n}_deg"] < 0.5 for n in COORDINATES[2:]), errors
    assert errors["pelvis_mm"] < 5.0 and errors["belt_mps"] < 0.01, errors
    assert errors["event_s"] <= event_tolerance_s, errors


def test_events_come_back_exactly_with_pinids_own_detection(walking, tmp_path):
    """The format carries the forces: detected as pinid's trials are (0.05 body weights, no
    filter) the events are those of the original trial."""
    written = export_moore_trial(walking, tmp_path)
    imported = read_moore_trial(written.folder, event_threshold_n=0.05 * 75.0 * GRAVITY_MPS2,
                                event_lowpass_hz=None)
    assert round_trip_errors(walking, imported.trial)["event_s"] < 0.001


def test_round_trip_through_the_cli(walking, tmp_path, capsys):
    save_trial(walking, tmp_path / "walking.json")
    assert main(["export", "moore", str(tmp_path / "walking.json"), str(tmp_path)]) == 0
    header = (tmp_path / "T020" / "mocap-020.txt").read_text().splitlines()[0].split("\t")
    assert header[:2] == ["TimeStamp", "FrameNumber"] and len(header) == 2 + 47 * 3 + 18 + 12
    assert header.index("FP1.CopX") == 2 + 47 * 3 and header[-1] == "Channel12.Anlg"
    assert main(["import", "moore", str(tmp_path / "T020"), "--event", "D",
                 "-o", str(tmp_path / "back.json")]) == 0
    printed = capsys.readouterr().out
    assert "strides: 1 right, 1 left" in printed and "gaps filled: none" in printed
    imported = load_trial(tmp_path / "back.json")
    assert imported.participant.mass_kg == 75.0 and imported.participant.height_m == 1.80
    assert imported.participant.sex == "male" and imported.sample_rate_hz == pytest.approx(50)
    assert imported.time_s[0] == 0.0 and imported.time_s[-1] == pytest.approx(2.2)
    assert_round_trip(round_trip_errors(walking, imported))


def test_lower_body_marker_set(walking, tmp_path):
    written = export_moore_trial(walking, tmp_path, trial_id=7, marker_set="lower", seed=2)
    header = written.mocap.read_text().splitlines()[0].split("\t")
    assert [h[:-5] for h in header[2:2 + 3 * len(LOWER_MARKER_SET):3]] == list(LOWER_MARKER_SET)
    assert "LFHD.PosX" not in header and "LELB.PosX" not in header
    imported = read_moore_trial(written.folder)
    assert imported.meta.marker_set == "lower"
    assert_round_trip(round_trip_errors(walking, imported.trial))


@pytest.mark.parametrize("version, repeats", [("3.16.1", True), ("3.16.2", False),
                                              ("3.16.2rc4", False)])
def test_lost_markers_in_either_dflow_convention(walking, tmp_path, version, repeats):
    gaps = [("RLEK", 0.5, 0.05), ("LHEE", 1.2, 0.08)]
    written = export_moore_trial(walking, tmp_path, dflow_version=version, gaps=gaps, seed=4)
    lines = written.mocap.read_text().splitlines()
    column = lines[0].split("\t").index("RLEK.PosY")
    values = [float(line.split("\t")[column]) for line in lines[1:]]
    lost = values[50:55]  # frames 0.50–0.54 s
    if repeats:
        assert lost == [values[49]] * 5 and values[55] != values[49]
    else:
        assert lost == [0.0] * 5 and values[49] != 0.0 and values[55] != 0.0
    imported = read_moore_trial(written.folder)
    found = {(g.marker, round(g.start_s, 2), round(g.duration_s, 2))
             for g in imported.gaps_filled}
    assert found == {("RLEK", 0.5, 0.05), ("LHEE", 1.2, 0.08)}
    assert_round_trip(round_trip_errors(walking, imported.trial))
    # Inside a gap the spline cannot know the trial's angle noise (0.5°) nor the marker noise.
    reference = read_moore_trial(export_moore_trial(walking, tmp_path / "whole", seed=4).folder)
    error = np.degrees(np.abs(imported.trial.q - reference.trial.q)[:, 2:]).max()
    print(f"largest change made by the gaps: {error:.2f}°")
    assert error < 2.0


def test_a_long_gap_names_the_marker_and_the_time(walking, tmp_path):
    written = export_moore_trial(walking, tmp_path, gaps=[("RLM", 0.8, 0.3)])
    with pytest.raises(MooreFileError, match=r"mocap-020.txt: RLM: is lost for 0.30 s from "
                                             r"0.80 s"):
        read_moore_trial(written.folder)
    assert read_moore_trial(written.folder, max_gap_s=0.4).gaps_filled[0].marker == "RLM"


def test_event_and_window_selection(walking, tmp_path):
    events = [("C", "First Normal Walking", 0.0), ("D", "Longitudinal Perturbation", 1.0)]
    written = export_moore_trial(walking, tmp_path, events=events)
    first = read_moore_trial(written.folder, event="c").trial
    assert (first.time_s[0], first.time_s[-1]) == (0.0, pytest.approx(1.0))
    window = read_moore_trial(written.folder, "Longitudinal Perturbation", start_s=0.2,
                              duration_s=0.8)
    assert window.event == "D: Longitudinal Perturbation"
    assert window.trial.time_s[0] == pytest.approx(1.2) and len(window.trial.time_s) == 41
    assert_round_trip(round_trip_errors(walking, window.trial))
    with pytest.raises(InputError, match="duration_s: the window ends at 2.40 s"):
        read_moore_trial(written.folder, "D", start_s=0.2, duration_s=1.2)


def test_time_comes_from_frame_numbers_not_the_dflow_clock(walking, tmp_path):
    """A D-Flow clock running 1 % fast in both files leaves the trial unchanged."""
    written = export_moore_trial(walking, tmp_path, seed=5)
    reference = read_moore_trial(written.folder).trial
    for path, column in ((written.mocap, 0), (written.record, 0)):
        lines = path.read_text().splitlines()
        for k, line in enumerate(lines[1:], start=1):
            if not line.startswith("#"):
                fields = line.split("\t")
                fields[column] = f"{float(fields[column]) * 1.01:1.6f}"
                lines[k] = "\t".join(fields)
        path.write_text("\n".join(lines) + "\n")
    fast = read_moore_trial(written.folder).trial
    assert np.array_equal(fast.time_s, reference.time_s)
    assert np.allclose(fast.q, reference.q) and np.allclose(fast.belt_speed_mps,
                                                            reference.belt_speed_mps, atol=1e-5)


def _drop_columns(path, prefixes):
    rows = [line.split("\t") for line in path.read_text().splitlines()]
    keep = [k for k, name in enumerate(rows[0]) if not name.startswith(prefixes)]
    path.write_text("\n".join("\t".join(r[k] for k in keep) for r in rows) + "\n")


def _set_value(path, column_name, row, text):
    lines = path.read_text().splitlines()
    column = lines[0].split("\t").index(column_name)
    fields = lines[row].split("\t")
    fields[column] = text
    lines[row] = "\t".join(fields)
    path.write_text("\n".join(lines) + "\n")


def _truncate(path):
    lines = path.read_text().splitlines()
    lines[-1] = lines[-1][: len(lines[-1]) // 2]
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize("damage, message", [
    (lambda w: _truncate(w.mocap),
     r"mocap-020.txt: line 222: has \d+ of 173 fields \(truncated row\)"),
    (lambda w: _drop_columns(w.mocap, ("RLEK.PosY",)), "mocap-020.txt: RLEK.PosY: is missing"),
    (lambda w: _set_value(w.mocap, "LLM.PosZ", 40, "nan"), "mocap-020.txt: LLM.PosZ: nan at "
                                                           "line 41"),
    (lambda w: _set_value(w.record, "RightBeltSpeed", 9, "NaN"), "record-020.txt: "
                                                                 "RightBeltSpeed: NaN at line"),
    (lambda w: w.meta.write_text(w.meta.read_text().replace("mass-units: kg", "mass-units: lb")),
     r"meta-020.yml: subject.mass-units: 'lb' is not supported \(expected kg\)"),
    (lambda w: w.meta.write_text(w.meta.read_text().replace("height: 1.8", "height: 180")),
     "meta-020.yml: subject.height: 180 is out of range"),
    (lambda w: _drop_columns(w.mocap, ("FP1.", "FP2.")), "mocap-020.txt: FP1.ForY: no "
                                                         "force-plate columns"),
])
def test_bad_files_get_one_line_errors_naming_file_and_field(walking, tmp_path, damage,
                                                              message):
    written = export_moore_trial(walking, tmp_path)
    damage(written)
    with pytest.raises(MooreFileError) as error:
        read_moore_trial(written.folder)
    assert re.search(message, str(error.value)) and "\n" not in str(error.value), error.value


def test_an_event_not_in_the_file_is_a_one_line_cli_error(walking, tmp_path, capsys):
    written = export_moore_trial(walking, tmp_path)
    code = main(["import", "moore", str(written.folder), "--event", "Lateral Perturbation",
                 "-o", str(tmp_path / "t.json")])
    error = capsys.readouterr().err.strip()
    assert code == 2 and len(error.splitlines()) == 1, error
    assert error == ("pinid: error: record-020.txt: event: 'Lateral Perturbation' is not in the "
                     "file (expected one of D (Longitudinal Perturbation))")
    assert not (tmp_path / "t.json").exists()


@pytest.mark.slow
def test_identification_on_the_imported_trial_gives_the_same_gains(tmp_path):
    """A 4-s synthetic trial (S1, 1.2 m/s, 0.5° noise) and its export → import identify to the
    same gains within the original's standard errors: one start each from gains 7.5–12.5 %
    off the truth, the same swing path. The import adds 0.5-mm marker noise; its events are
    detected as pinid's own trials' (0.05 body weights, unfiltered). With the reference
    practice (10 Hz, 27 N) the swings come out 1–2 nodes shorter and this start lands far
    from the original's gains (P1 0.768 against 0.692, Kp_knee 853 against 500): the
    identification's contact constraints assume pinid's threshold."""
    from pinid.benchmark import NEAR_START_GAINS
    from pinid.gains import GAIN_BOUNDS, GAIN_NAMES
    from pinid.identification import identify
    from pinid.swing_path import SwingPath
    from pinid.synthetic import make_synthetic_trial

    participant = Participant(1.80, 75.0, "S1", "male")
    model = GaitModel.from_participant(participant)
    original = make_synthetic_trial(model, participant, 1.2, 4.0, seed=1).trial
    written = export_moore_trial(original, tmp_path, seed=1)
    imported = read_moore_trial(written.folder, event_lowpass_hz=None,
                                event_threshold_n=0.05 * model.mass_kg * GRAVITY_MPS2).trial
    assert_round_trip(round_trip_errors(original, imported), event_tolerance_s=0.001)
    path = SwingPath.from_dict(original.truth["swing_path"])
    results = [identify(trial, starts=1, seed=1, model=model, swing_path=path,
                        initial_gains=[NEAR_START_GAINS]).best for trial in (original, imported)]
    assert all(r is not None for r in results)
    before, after = results
    print("original", before.gains, before.gain_standard_errors, "\nimported", after.gains)
    for name in GAIN_NAMES:
        low, high = GAIN_BOUNDS[name]
        error = before.gain_standard_errors.get(name)
        if error is None or min(before.gains[name] - low, high - before.gains[name]) < 0.01 * (
                high - low):
            continue  # on (or within 1 % of) a bound: cut off there, no standard error
        assert abs(after.gains[name] - before.gains[name]) <= error, (name, before.gains[name],
                                                                      after.gains[name], error)
