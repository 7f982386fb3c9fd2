import json

import numpy as np
import pytest

from pinid import Participant
from pinid.errors import TrialFormatError
from pinid.trial import GaitEvents, Trial, load_trial, save_trial


def _trial() -> Trial:
    t = np.linspace(0.0, 2.0, 101)
    q = np.zeros((101, 9))
    q[:, 1] = 0.95
    q[:, 3] = 0.3 * np.sin(2 * np.pi * t)
    events = {s: GaitEvents(np.array([0.1 + o, 1.1 + o]), np.array([0.7 - o, 1.7 - o]))
              for s, o in (("r", 0.0), ("l", 0.5))}
    return Trial(Participant(1.72, 64.5, "F1", "female"), t, 1.2 + 0.1 * np.sin(t), q, events,
                 truth={"gains": {"P1": 0.7}}, name="demo")


def test_round_trip(tmp_path):
    trial = _trial()
    path = save_trial(trial, tmp_path / "t.json")
    loaded = load_trial(path)
    assert np.array_equal(loaded.q, trial.q) and np.array_equal(loaded.time_s, trial.time_s)
    assert loaded.participant == trial.participant
    assert loaded.truth == {"gains": {"P1": 0.7}}
    assert loaded.column("r_hip") == pytest.approx(trial.q[:, 3])
    raw = json.loads(path.read_text())  # readable without pinid
    assert raw["format"] == "pinid-trial" and "r_knee_rad" in raw["columns"]


def _write(tmp_path, mutate):
    data = _trial().to_dict()
    mutate(data)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    return path


@pytest.mark.parametrize("mutate, field", [
    (lambda d: d["columns"].pop("r_knee_rad"), "columns.r_knee_rad"),
    (lambda d: d["columns"]["l_hip_rad"].__setitem__(5, None), "l_hip_rad"),
    (lambda d: d["columns"]["time_s"].__setitem__(7, 0.0), "time_s"),
    (lambda d: d["events"]["r"]["heel_strike_s"].append(9.0), "events.r.heel_strike_s"),
    (lambda d: d["events"].pop("l"), "events.l"),
    (lambda d: d.__setitem__("format", "other"), "format"),
    (lambda d: d["participant"].__setitem__("height_m", 0), "height_m"),
])
def test_bad_files_get_typed_errors(tmp_path, mutate, field):
    with pytest.raises((TrialFormatError, ValueError)) as info:
        load_trial(_write(tmp_path, mutate))
    assert field in str(info.value)


def test_not_json(tmp_path):
    path = tmp_path / "x.json"
    path.write_text("{not json")
    with pytest.raises(TrialFormatError, match="not a JSON file"):
        load_trial(path)
