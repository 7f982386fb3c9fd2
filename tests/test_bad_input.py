"""Bad input, generated from tables of fields × bad values (tests/_bad_input_cases.py).

Every case must end before any solve with: exit code 2 (or a PinidError from the library),
exactly one line on stderr naming the field or the file, no traceback, no file created beside
the inputs or at the target, and nothing in $TMPDIR. The CLI runs in-process
(``pinid.cli.main``); a few cases run as subprocesses for real exit codes and hangs.
"""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
import tempfile
from pathlib import Path

import _bad_input_cases as cases
import numpy as np
import pytest

from pinid.anthropometry import Participant
from pinid.cli import main
from pinid.errors import PinidError
from pinid.gains import Gains

SOLVES = [("pinid.synthetic", "periodic_gait"), ("pinid.identification", "identify"),
          ("pinid.slip.pipeline", "run_study"), ("pinid.slip.synth", "synthesize"),
          ("pinid.cli.demo", "run_demo")]
ROOT = os.geteuid() == 0 if hasattr(os, "geteuid") else False


@pytest.fixture(autouse=True)
def guarded(tmp_path, monkeypatch):
    """Work in ``tmp_path/work``, with a private empty $TMPDIR and every solve forbidden."""
    import importlib

    work, tmpdir = tmp_path / "work", tmp_path / "tmpdir"
    work.mkdir()
    tmpdir.mkdir()
    monkeypatch.chdir(work)
    monkeypatch.setenv("TMPDIR", str(tmpdir))
    monkeypatch.setattr(tempfile, "tempdir", str(tmpdir))

    def forbidden(*args, **kwargs):
        raise AssertionError("a bad-input case reached a solve")

    for module, name in SOLVES:
        monkeypatch.setattr(importlib.import_module(module), name, forbidden)
    yield work
    assert not list(tmpdir.iterdir()), "something was written to $TMPDIR"


def _tree(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*")}


def _cli(argv: list[str], capsys, field: str, work: Path) -> str:
    """Run ``pinid argv`` in-process; assert the bad-input contract; return the error line."""
    before = _tree(work)
    code = main(argv)
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert code == 2, (code, err)
    assert len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith("pinid: error: ") and field in lines[0], (field, err)
    assert _tree(work) == before, "a bad-input case created files"
    return lines[0]


def _library(call, field: str, work: Path) -> str:
    """Call the library; assert one PinidError naming ``field`` and no new files."""
    before = _tree(work)
    with pytest.raises(PinidError) as info:
        call()
    text = str(info.value)
    assert "\n" not in text and field in text, (field, text)
    assert _tree(work) == before
    return text


# --- trial files: library loader, identify and replay --------------------------------------

VALID_TRIAL = cases.valid_trial_data()
TRIAL_CASES = cases.trial_cases()
ENTRIES = ("load_trial", "identify", "replay")


def _write_trial(work: Path, data) -> Path:
    path = work / "trial.json"
    path.write_text(json.dumps(data))
    return path


def _load(entry: str, path: Path, capsys, field: str, work: Path) -> str:
    from pinid.trial import load_trial

    if entry == "load_trial":
        return _library(lambda: load_trial(path), field, work)
    if entry == "identify":
        return _cli(["identify", str(path), "-o", "result.json"], capsys, field, work)
    return _cli(["replay", str(path), "--html", "replay.html"], capsys, field, work)


def test_valid_trial_loads(guarded):
    from pinid.trial import load_trial

    trial = load_trial(_write_trial(guarded, VALID_TRIAL))
    assert trial.sample_rate_hz == pytest.approx(50.0) and trial.truth["gains"]["P1"] == 0.7


@pytest.mark.parametrize("entry", ENTRIES)
@pytest.mark.parametrize("case, change, field", TRIAL_CASES, ids=[c[0] for c in TRIAL_CASES])
def test_bad_trial(guarded, capsys, entry, case, change, field):
    path = _write_trial(guarded, change(VALID_TRIAL))
    _load(entry, path, capsys, field, guarded)


RAW_TEXTS = cases.raw_trial_texts(VALID_TRIAL)


@pytest.mark.parametrize("entry", ENTRIES)
@pytest.mark.parametrize("case, content", RAW_TEXTS, ids=[c[0] for c in RAW_TEXTS])
def test_not_a_trial_file(guarded, capsys, entry, case, content):
    path = guarded / "trial.json"
    path.write_bytes(content)
    _load(entry, path, capsys, "trial.json", guarded)


def _special_input(work: Path, kind: str) -> str:
    if kind == "missing":
        return str(work / "absent.json")
    if kind == "folder":
        (work / "folder.json").mkdir()
        return str(work / "folder.json")
    if kind == "fifo":
        os.mkfifo(work / "pipe.json")
        return str(work / "pipe.json")
    if kind == "parent-is-file":
        (work / "file").write_text("x")
        return str(work / "file" / "trial.json")
    if kind == "device":
        return os.devnull
    return {"empty": "", "control": "tri\x01al.json"}[kind]


INPUT_KINDS = ("missing", "folder", "fifo", "parent-is-file", "device", "empty", "control")


@pytest.mark.parametrize("entry", ENTRIES)
@pytest.mark.parametrize("kind", INPUT_KINDS)
def test_bad_input_path(guarded, capsys, entry, kind):
    path = _special_input(guarded, kind)
    field = {"empty": "", "control": "control"}.get(kind, path)
    message = _load(entry, Path(path) if path else path, capsys, field, guarded)
    if kind in ("empty", "control"):
        assert "trial" in message or "RESULT_OR_TRIAL" in message or "path" in message


# --- output targets of every command -------------------------------------------------------

def _inputs(work: Path) -> dict[str, str]:
    """Valid inputs for the commands that read files."""
    trial = _write_trial(work, VALID_TRIAL)
    slip = work / "slip.npz"
    np.savez(slip, **cases.slip_valid_arrays())
    return {"trial": str(trial), "slip": str(slip)}


FILE_OUTPUTS = {
    "urdf": lambda out, i: ["urdf", "--participant", "F1", "-o", out],
    "synth": lambda out, i: ["synth", "--participant", "F1", "--duration", "2", "-o", out],
    "identify": lambda out, i: ["identify", i["trial"], "-o", out],
    "replay": lambda out, i: ["replay", i["trial"], "--html", out],
    "slip-synth": lambda out, i: ["slip", "synth", "--subjects", "2", "-o", out],
}
FOLDER_OUTPUTS = {
    "urdf-table1": lambda out, i: ["urdf", "--table1", "--out-dir", out],
    "slip-identify": lambda out, i: ["slip", "identify", i["slip"], "-o", out],
    "demo": lambda out, i: ["demo", "--out-dir", out],
}


def _bad_target(work: Path, kind: str, folder: bool) -> str:
    if kind == "existing-folder":
        (work / "taken").mkdir()
        return str(work / "taken")
    if kind == "existing-file":
        (work / "taken").write_text("x")
        return str(work / "taken")
    if kind == "parent-is-file":
        (work / "plain").write_text("x")
        return str(work / "plain" / "sub" / "out")
    if kind == "read-only-folder":
        (work / "locked").mkdir(mode=0o555)
        return str(work / "locked" / "out")
    return {"trailing-slash": str(work / "new") + "/", "device": os.devnull,
            "proc": "/proc/1/pinid-out", "sys": "/sys/pinid-out", "empty": "",
            "control": "out\x01put", "too-long": "x" * 300}[kind]


FILE_TARGETS = ["existing-folder", "parent-is-file", "trailing-slash", "device", "proc", "sys",
                "empty", "control", "too-long", "read-only-folder"]
FOLDER_TARGETS = ["existing-file", "parent-is-file", "device", "proc", "sys", "empty",
                  "control", "too-long", "read-only-folder"]
TARGET_CASES = ([(c, t, False) for c in FILE_OUTPUTS for t in FILE_TARGETS]
                + [(c, t, True) for c in FOLDER_OUTPUTS for t in FOLDER_TARGETS])


@pytest.mark.parametrize("command, kind, folder", TARGET_CASES,
                         ids=[f"{c}-{t}" for c, t, _ in TARGET_CASES])
def test_bad_output_target(guarded, capsys, command, kind, folder):
    if kind in ("proc", "sys") and not Path(f"/{kind}").is_dir():
        pytest.skip(f"no /{kind} here")
    if kind == "read-only-folder" and ROOT:
        pytest.skip("root writes into read-only folders")
    inputs = _inputs(guarded)
    target = _bad_target(guarded, kind, folder)
    build = (FOLDER_OUTPUTS if folder else FILE_OUTPUTS)[command]
    field = {"empty": "", "control": "control", "too-long": "255"}.get(kind, target[:40])
    _cli(build(target, inputs), capsys, field, guarded)
    assert stat.S_ISCHR(os.stat(os.devnull).st_mode)  # the device is still a device


@pytest.mark.parametrize("command", ["identify", "replay"])
def test_output_that_is_the_input(guarded, capsys, command):
    trial = _inputs(guarded)["trial"]
    flag = "-o" if command == "identify" else "--html"
    before = Path(trial).read_bytes()
    _cli([command, trial, flag, trial], capsys, "input", guarded)
    assert Path(trial).read_bytes() == before


def _library_write(writer: str, target: str) -> None:
    from pinid.io.atomic import write_text_atomic
    from pinid.trial import save_trial, trial_from_dict
    from pinid.urdf import write_urdf

    if writer == "save_trial":
        save_trial(trial_from_dict(VALID_TRIAL), target)
    elif writer == "write_urdf":
        write_urdf(Participant(1.8, 75.0), target)
    else:
        write_text_atomic(target, "x")


LIBRARY_WRITERS = ("save_trial", "write_urdf", "write_text_atomic")
LIBRARY_TARGETS = ["existing-folder", "parent-is-file", "trailing-slash", "device", "proc",
                   "sys", "too-long"]


@pytest.mark.parametrize("writer", LIBRARY_WRITERS)
@pytest.mark.parametrize("kind", LIBRARY_TARGETS)
def test_library_writer_refuses_bad_target(guarded, writer, kind):
    if kind in ("proc", "sys") and not Path(f"/{kind}").is_dir():
        pytest.skip(f"no /{kind} here")
    target = _bad_target(guarded, kind, folder=False)
    field = {"too-long": "255"}.get(kind, target[:40])
    _library(lambda: _library_write(writer, target), field, guarded)
    assert stat.S_ISCHR(os.stat(os.devnull).st_mode)


@pytest.mark.parametrize("argv, written", [
    (["urdf", "--name", "../../escape/x", "--height", "1.8", "--mass", "75", "-o", "p.urdf"],
     {"p.urdf"}),
    (["replay", "trial.json", "--html", "out/replay.html"], {"out", "out/replay.html"}),
])
def test_valid_command_writes_only_its_target(guarded, capsys, argv, written):
    """A name is only data, and a command writes its target and nothing else (no $TMPDIR)."""
    _write_trial(guarded, _with_name(VALID_TRIAL, "../../x/évil"))
    before = _tree(guarded)
    assert main(argv) == 0, capsys.readouterr().err
    assert _tree(guarded) - before == written
    assert not list(guarded.parent.glob("escape")) and not (guarded.parent.parent / "x").exists()


def _with_name(data: dict, name: str) -> dict:
    return cases.mutate(cases.mutate(data, ("participant", "name"), name), ("name",), name)


# --- command-line options ------------------------------------------------------------------

PARTICIPANT_OPTIONS = [
    (["--height", "-1e7", "--mass", "70"], "height_m"),
    (["--height", "-1.7", "--mass", "70"], "height_m"),
    (["--height", "0", "--mass", "70"], "height_m"),
    (["--height", "abc", "--mass", "70"], "--height"),
    (["--height", "nan", "--mass", "70"], "height_m"),
    (["--height", "inf", "--mass", "70"], "height_m"),
    (["--height", "-inf", "--mass", "70"], "height_m"),
    (["--height", "1e300", "--mass", "70"], "height_m"),
    (["--height", "1.8", "--mass", "-5"], "mass_kg"),
    (["--height", "1.8", "--mass", "1e9"], "mass_kg"),
    (["--height", "1.8", "--mass", "70", "--thigh-m", "-0.4"], "segment_lengths_m.thigh"),
    (["--height", "1.8", "--mass", "70", "--foot-m", "10"], "segment_lengths_m.foot"),
    (["--height", "1.8", "--mass", "70", "--name", ""], "name"),
    (["--height", "1.8", "--mass", "70", "--name", " "], "name"),
    (["--height", "1.8", "--mass", "70", "--name", "a\x01b"], "name"),
    (["--height", "1.8", "--mass", "70", "--name", "x" * 101], "name"),
    (["--height", "1.8", "--mass", "70", "--sex", "robot"], "--sex"),
    (["--participant", "Q3"], "name"),
    (["--participant", "F1", "--height", "1.8"], "--participant"),
    (["--participant", "F1", "--height", "-1e7"], "--participant"),
    (["--participant", "F1", "--mass", "70"], "--participant"),
    (["--participant", "F1", "--thigh-m", "0.4"], "--participant"),
    (["--participant", "F1", "--name", "x"], "--participant"),
    (["--participant", "F1", "--sex", "male"], "--participant"),
    (["--height", "1.8"], "--mass"),
    (["--mass", "70"], "--height"),
    ([], "--height"),
]
COMMAND_OPTIONS = [
    (["urdf", "--participant", "F1", "--table1", "--out-dir", "d", "-o", "x"], "-o"),
    (["urdf", "--table1", "--out-dir", "d", "-o", "x.urdf"], "-o"),
    (["urdf", "--table1"], "--out-dir"),
    (["urdf", "--table1", "--out-dir", "d", "--height", "1.8"], "--table1"),
    (["urdf", "--out-dir", "d", "--participant", "F1", "-o", "x.urdf"], "--out-dir"),
    (["urdf", "--participant", "F1"], "-o"),
    (["urdf", "--participant", "F1", "-o"], "-o"),
    (["synth", "--participant", "F1", "-o", "t.json", "--seed", "-1"], "--seed"),
    (["synth", "--participant", "F1", "-o", "t.json", "--seed", "1.5"], "--seed"),
    (["synth", "--participant", "F1", "-o", "t.json", "--seed", str(2**40)], "--seed"),
    (["synth", "--participant", "F1", "-o", "t.json", "--speed", "-1.2"], "belt_speed_mps"),
    (["synth", "--participant", "F1", "-o", "t.json", "--speed", "100"], "belt_speed_mps"),
    (["synth", "--participant", "F1", "-o", "t.json", "--speed", "nan"], "belt_speed_mps"),
    (["synth", "--participant", "F1", "-o", "t.json", "--duration", "0"], "duration_s"),
    (["synth", "--participant", "F1", "-o", "t.json", "--duration", "-5"], "duration_s"),
    (["synth", "--participant", "F1", "-o", "t.json", "--duration", "1e6"], "duration_s"),
    (["synth", "--participant", "F1", "-o", "t.json", "--noise-deg", "-1"], "noise_deg"),
    (["synth", "--participant", "F1", "-o", "t.json", "--belt-std", "5"], "belt_std_mps"),
    (["synth", "--participant", "F1", "-o", "t.json", "--backend", "snopt"], "snopt"),
    (["synth", "--participant", "F1"], "--output"),
    (["identify", "trial.json", "-o", "r.json", "--starts", "0"], "--starts"),
    (["identify", "trial.json", "-o", "r.json", "--starts", "-3"], "--starts"),
    (["identify", "trial.json", "-o", "r.json", "--starts", "1e3"], "--starts"),
    (["identify", "trial.json", "-o", "r.json", "--seed", "-1"], "--seed"),
    (["identify", "trial.json", "-o", "r.json", "--workers", "0"], "--workers"),
    (["identify", "trial.json", "-o", "r.json", "--workers", "-2"], "--workers"),
    (["identify", "trial.json", "-o", "r.json", "--torque-knots", "0"], "--torque-knots"),
    (["identify", "trial.json", "-o", "r.json", "--swing-path", "curvy"], "--swing-path"),
    (["identify", "trial.json", "-o", "r.json", "--backend", "snopt"], "snopt"),
    (["identify", "trial.json", "-o", "r.json", "--bogus"], "--bogus"),
    (["identify", "trial.json"], "--output"),
    (["replay", "trial.json", "--speed", "0"], "--speed"),
    (["replay", "trial.json", "--speed", "-1"], "--speed"),
    (["replay", "trial.json", "--speed", "1e9"], "--speed"),
    (["replay", "trial.json", "--speed", "nan"], "--speed"),
    (["replay", "trial.json", "--speed", "fast"], "--speed"),
    (["slip", "synth", "--subjects", "0", "-o", "s.npz"], "subjects"),
    (["slip", "synth", "--subjects", "-1", "-o", "s.npz"], "subjects"),
    (["slip", "synth", "--subjects", "1.5", "-o", "s.npz"], "--subjects"),
    (["slip", "synth", "--steps", "5", "-o", "s.npz"], "steps"),
    (["slip", "synth", "--seed", "-1", "-o", "s.npz"], "--seed"),
    (["slip", "synth", "--workers", "0", "-o", "s.npz"], "--workers"),
    (["slip", "synth", "--workers", "-1", "-o", "s.npz"], "--workers"),
    (["slip", "identify", "slip.npz", "-o", "rep", "--bootstrap", "0"], "--bootstrap"),
    (["slip", "identify", "slip.npz", "-o", "rep", "--bootstrap", "-5"], "--bootstrap"),
    (["slip", "identify", "slip.npz", "-o", "rep", "--bootstrap", "10"], "--bootstrap"),
    (["slip", "identify", "slip.npz", "-o", "rep", "--workers", "0"], "--workers"),
    (["slip", "identify", "slip.npz", "-o", "rep", "--workers", "-4"], "--workers"),
    (["slip"], "slip"),
    (["slip", "walk"], "walk"),
    (["fly"], "fly"),
    ([], "COMMAND"),
]
GAIN_OPTIONS = [([f"--{flag}", value], f"gains.{name}" if value != "stiff" else f"--{flag}")
                for name, flag in (("P1", "p1"), ("P2", "p2"), ("Kp_hip", "kp-hip"),
                                   ("Kd_hip", "kd-hip"), ("Kp_knee", "kp-knee"),
                                   ("Kd_knee", "kd-knee"))
                for value in (("-5", "0", "0.5", "6000", "1e6", "nan", "stiff")
                              if name.startswith("K")
                              else ("-1e7", "-5", "0", "6", "11", "inf", "nan", "stiff"))]
OPTION_CASES = ([(["urdf", *o, "-o", "p.urdf"], f) for o, f in PARTICIPANT_OPTIONS]
                + [(["synth", *o, "-o", "t.json"], f) for o, f in PARTICIPANT_OPTIONS]
                + [(["synth", "--participant", "F1", *o, "-o", "t.json"], f)
                   for o, f in GAIN_OPTIONS]
                + COMMAND_OPTIONS)


@pytest.mark.parametrize("argv, field", OPTION_CASES,
                         ids=[f"{i}-{' '.join(a)[:50]}" for i, (a, _) in enumerate(OPTION_CASES)])
def test_bad_option(guarded, capsys, argv, field):
    _inputs(guarded)
    _cli(argv, capsys, field, guarded)


@pytest.mark.parametrize("flag, value, expected", [
    ("--p1", "0", "0 < P1 <= 5"), ("--p1", "-5", "0 < P1 <= 5"), ("--p2", "0", "0 < P2 <= 5"),
    ("--p2", "-5", "0 < P2 <= 5"), ("--p2", "6", "0 < P2 <= 5"),
    ("--kp-hip", "6000", "1 to 5000 N m/rad"), ("--kd-knee", "0.5", "1 to 1000 N m s/rad"),
])
def test_synth_refuses_gains_the_identification_cannot_reach(guarded, capsys, flag, value,
                                                             expected):
    """True gains outside the identification's widest bounds, or foot-placement gains that
    are not positive, are refused before any solve, naming the gain and the bounds."""
    name = {"--p1": "P1", "--p2": "P2", "--kp-hip": "Kp_hip", "--kd-knee": "Kd_knee"}[flag]
    line = _cli(["synth", "--participant", "F1", flag, value, "-o", "t.json"], capsys,
                f"gains.{name}", guarded)
    assert expected in line and "identification's widest bounds" in line, line


def test_library_synthesis_refuses_the_same_gains(guarded):
    from pinid.synthetic import SyntheticSettings

    for gains in (Gains(P1=0.0), Gains(P2=-5.0), Gains(Kp_knee=0.5)):
        _library(lambda g=gains: SyntheticSettings(gains=g), "gains.", guarded)
    assert SyntheticSettings(gains=Gains(P1=5.0, Kd_hip=1.0)).gains.P1 == 5.0  # on the bounds


# --- result files: replay ------------------------------------------------------------------

def _result_data(trial_file: str) -> dict:
    """A minimal valid result (the identified motion = the trial's) for ``pinid replay``."""
    from pinid.identification.result import RESULT_FORMAT, RESULT_VERSION

    trajectory = {"time_s": VALID_TRIAL["columns"]["time_s"],
                  "q": np.array(VALID_TRIAL["truth"]["q"]).tolist()}
    return {"format": RESULT_FORMAT, "version": RESULT_VERSION, "trial_file": trial_file,
            "participant": VALID_TRIAL["participant"], "best": {"trajectory": trajectory}}


@pytest.mark.parametrize("field, value", [
    ("urdf", "<robot name='walker'><link name='trunk'>"),  # malformed, and never read
    ("urdf_file", "walker.urdf"), ("model", {"mass_kg": -1}),
])
def test_replay_refuses_a_result_with_a_body_it_would_ignore(guarded, capsys, field, value):
    """The replay builds the body from the result's participant: a URDF or model given in the
    result (malformed or not) would be ignored, so the file is refused, naming the field."""
    trial = _inputs(guarded)["trial"]
    (guarded / "walker.urdf").write_text("<robot name='walker'><link")
    good, bad = _result_data(trial), {**_result_data(trial), field: value}
    (guarded / "good.json").write_text(json.dumps(good))
    (guarded / "bad.json").write_text(json.dumps(bad))
    line = _cli(["replay", "bad.json", "--html", "bad.html"], capsys, field, guarded)
    assert "not a field of a pinid identification result" in line
    assert main(["replay", "good.json", "--html", "good.html"]) == 0, capsys.readouterr().err
    assert (guarded / "good.html").stat().st_size > 0


def test_result_fields_cover_what_a_result_writes():
    from pinid.identification import IdentificationResult
    from pinid.identification.result import RESULT_FIELDS
    from pinid.swing_path import default_swing_path

    written = IdentificationResult("ipopt", "t", [], {}, default_swing_path(),
                                   np.zeros(3)).to_dict()
    assert set(written) <= set(RESULT_FIELDS)


# --- SLIP data files: library loader and slip identify -------------------------------------

SLIP_CASES = list(cases.slip_cases())


def test_valid_slip_data_loads(guarded):
    from pinid.slip.synth import SynthData

    data = SynthData.load(_inputs(guarded)["slip"])
    assert data.n_subjects == 2 and data.meta["format"] == "pinid.slip.synth"


@pytest.mark.parametrize("entry", ["load", "slip identify"])
@pytest.mark.parametrize("case, change, field", SLIP_CASES, ids=[c[0] for c in SLIP_CASES])
def test_bad_slip_data(guarded, capsys, entry, case, change, field):
    from pinid.slip.synth import SynthData

    path = guarded / "bad.npz"
    np.savez(path, **change(cases.slip_valid_arrays()))
    if entry == "load":
        _library(lambda: SynthData.load(path), field, guarded)
    else:
        _cli(["slip", "identify", str(path), "-o", "rep"], capsys, field, guarded)


@pytest.mark.parametrize("kind", ["text", "pickled", "fifo", "folder", "missing"])
def test_slip_data_file_that_is_not_npz(guarded, capsys, kind):
    path = guarded / "bad.npz"
    if kind == "text":
        path.write_text("not a zip")
    elif kind == "pickled":
        np.savez(path, subject=np.array([{"a": 1}], dtype=object))
    elif kind == "fifo":
        os.mkfifo(path)
    elif kind == "folder":
        path.mkdir()
    _cli(["slip", "identify", str(path), "-o", "rep"], capsys, "data file", guarded)


# --- library values: Gains, Participant, URDF ----------------------------------------------

GAIN_CASES = list(cases.gains_cases())


@pytest.mark.parametrize("case, name, value", GAIN_CASES, ids=[c[0] for c in GAIN_CASES])
def test_bad_gain(guarded, case, name, value):
    _library(lambda: Gains(**{name: value}), f"gains.{name}", guarded)
    _library(lambda: Gains.from_dict({**Gains().to_dict(), name: value}), f"gains.{name}",
             guarded)


@pytest.mark.parametrize("kwargs, field", [
    ({"height_m": "1.8"}, "height_m"), ({"height_m": True}, "height_m"),
    ({"mass_kg": np.nan}, "mass_kg"), ({"name": "a\x00"}, "name"), ({"name": ""}, "name"),
    ({"name": 3}, "name"), ({"sex": ["male"]}, "sex"),
    ({"segment_lengths_m": [("thigh", 0.4)]}, "segment_lengths_m"),
    ({"segment_lengths_m": {"thigh": "0.4"}}, "segment_lengths_m.thigh"),
    ({"segment_lengths_m": {1: 0.4}}, "segment_lengths_m"),
])
def test_bad_participant(guarded, kwargs, field):
    _library(lambda: Participant(**{"height_m": 1.8, "mass_kg": 75.0, **kwargs}), field,
             guarded)


def _urdf_with(old: str, new: str) -> str:
    from pinid.urdf import urdf_string

    text = urdf_string(Participant(1.8, 75.0, "S1"))
    assert old in text
    return text.replace(old, new, 1)


URDF_CASES = [
    ("nan-mass", ('<mass value="', '<mass value="nan" x="'), "mass"),
    ("negative-mass", ('<mass value="', '<mass value="-5" x="'), "negative"),
    ("inf-mass", ('<mass value="', '<mass value="inf" x="'), "mass"),
    ("text-mass", ('<mass value="', '<mass value="heavy" x="'), "mass"),
    ("negative-inertia", ('ixx="', 'ixx="-1" x="'), "inertia"),
    ("nan-inertia", ('iyy="', 'iyy="nan" x="'), "inertia"),
    ("not-semidefinite", ('ixy="0"', 'ixy="1000"'), "semidefinite"),
    ("nan-origin", ("<inertial>\n      <origin xyz=\"",
                    "<inertial>\n      <origin xyz=\"nan 0 0\" x=\""), "origin"),
    ("no-mass", ('<mass value="', '<massless value="'), "mass"),
    ("not-xml", ("</robot>", ""), "XML"),
]


@pytest.mark.parametrize("case, change, field", URDF_CASES, ids=[c[0] for c in URDF_CASES])
@pytest.mark.parametrize("entry", ["text", "file"])
def test_bad_urdf(guarded, case, change, field, entry):
    from pinid.model import GaitModel

    text = _urdf_with(*change)
    source = text
    if entry == "file":
        source = guarded / "bad.urdf"
        source.write_text(text)
    message = _library(lambda: GaitModel.from_urdf(source), field, guarded)
    assert "urdf" in message


@pytest.mark.parametrize("kind", ["fifo", "folder", "missing"])
def test_urdf_path_that_is_not_a_file(guarded, kind):
    from pinid.bridge import build_functions

    path = guarded / "model.urdf"
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "folder":
        path.mkdir()
    _library(lambda: build_functions(path), str(path), guarded)


# --- exit codes that are not bad input -----------------------------------------------------

def test_identify_exits_1_after_writing_when_no_start_converged(guarded, capsys, monkeypatch):
    import pinid.identification as identification
    from pinid.swing_path import default_swing_path

    def no_convergence(trial, **kwargs):
        start = identification.StartResult(
            1, "failed", float("nan"), {}, Gains().to_dict(), float("nan"), float("nan"), 0,
            0.1, "restoration failed", q=np.zeros((0, 9)), grf=np.zeros((0, 8)))
        return identification.IdentificationResult("ipopt", trial.name, [start], {},
                                                   default_swing_path(), trial.time_s)

    monkeypatch.setattr(identification, "identify", no_convergence)
    trial = _inputs(guarded)["trial"]
    assert main(["identify", trial, "-o", "result.json", "--starts", "1"]) == 1
    err = capsys.readouterr().err
    assert "no start converged" in err and "Traceback" not in err
    assert json.loads((guarded / "result.json").read_text())["best"] is None


# --- a few real processes: exit codes, tracebacks, hangs -----------------------------------

def _process(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "TMPDIR": str(cwd.parent / "tmpdir")}
    return subprocess.run([sys.executable, "-P", "-m", "pinid.cli", *args], capture_output=True,
                          text=True, cwd=cwd, env=env, timeout=120)


@pytest.mark.parametrize("case", ["fifo-trial", "negative-height", "usage", "deep-json"])
def test_real_process(guarded, case):
    if case == "fifo-trial":
        os.mkfifo(guarded / "pipe.json")
        args, field = ["identify", "pipe.json", "-o", "r.json"], "named pipe"
    elif case == "negative-height":
        args, field = ["urdf", "--height", "-1e7", "--mass", "70", "-o", "x.urdf"], "height_m"
    elif case == "usage":
        args, field = ["urdf", "--height", "tall", "-o", "x.urdf"], "--height"
    else:
        (guarded / "deep.json").write_text(cases._nested(100_000))
        args, field = ["replay", "deep.json"], "deep.json"
    before = _tree(guarded)
    out = _process(args, guarded)
    lines = out.stderr.strip().splitlines()
    assert out.returncode == 2 and len(lines) == 1 and field in lines[0], out.stderr
    assert "Traceback" not in out.stderr and _tree(guarded) == before
