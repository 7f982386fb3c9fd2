"""``pinid import table``: processed gait tables through a column map.

A pinid trial written as a lab might hand it on (degrees, millimetres, milliseconds, flipped
signs, another ankle zero, the centre of mass instead of the pelvis, uneven sampling) comes
back within 0.05° and 1 mm; bad maps get one-line errors naming the field or column.
"""

from __future__ import annotations

import math
import textwrap

import numpy as np
import pytest
from _walking import walking_trial

from pinid.cli import main
from pinid.conventions import COORDINATES, GRAVITY_MPS2
from pinid.errors import InputError, TrialFormatError
from pinid.io.table import (
    load_table_map,
    read_table_trial,
    table_map_from_dict,
)
from pinid.trial import Trial, load_trial, save_trial

ANKLE_ZERO_DEG = 90.0


@pytest.fixture(scope="module")
def walking() -> Trial:
    return walking_trial()


def _com(trial: Trial) -> np.ndarray:
    import pinocchio as pin

    from pinid.urdf import urdf_string

    model = pin.buildModelFromXML(urdf_string(trial.participant))
    data = model.createData()
    return np.array([pin.centerOfMass(model, data, q)[[0, 2]] for q in trial.q])


def write_lab_table(trial: Trial, path, com: bool = False, jitter: bool = True) -> None:
    """The trial as a lab table: time in ms, angles in degrees with knee extension positive
    and the ankle's zero at 90°, pelvis (or COM) in mm, GRF in N; on the trial's own samples,
    or (``jitter``) linearly interpolated onto an uneven ~100-Hz grid."""
    rng = np.random.default_rng(4)
    t = trial.time_s.copy()
    if jitter:
        t = np.arange(0.0, trial.duration_s + 1e-9, 0.01)
        t[1:-1] += rng.uniform(-0.003, 0.003, len(t) - 2)
    forces = np.asarray(trial.truth["grf"]["forces"])

    def at(values):
        return np.interp(t, trial.time_s, values)

    columns = {"t_ms": 1000 * t}
    position = _com(trial) if com else trial.q[:, :2]
    columns["X_mm"], columns["Y_mm"] = 1000 * at(position[:, 0]), 1000 * at(position[:, 1])
    for side, label in (("r", "R"), ("l", "L")):
        offset = COORDINATES.index(f"{side}_hip")
        columns[f"{label}Hip"] = np.degrees(at(trial.q[:, offset]))
        columns[f"{label}KneeExt"] = -np.degrees(at(trial.q[:, offset + 1]))
        columns[f"{label}Ankle"] = np.degrees(at(trial.q[:, offset + 2])) - ANKLE_ZERO_DEG
        heel, toe = (1, 3) if side == "r" else (5, 7)
        columns[f"{label}Fy"] = at(forces[:, heel] + forces[:, toe])
    columns["Trunk"] = np.degrees(at(trial.q[:, 2]))
    columns["Belt"] = at(trial.belt_speed_mps)
    names = list(columns)
    rows = np.column_stack([columns[n] for n in names])
    np.savetxt(path, rows, delimiter=",", header=",".join(names), comments="", fmt="%.9g")


def lab_map(participant, point: str = "hip", trunk: str | None = None) -> str:
    trunk_entry = '"not measured"' if trunk is None else trunk
    return textwrap.dedent(f"""\
        [participant]
        name = "lab"
        height_m = {participant.height_m}
        mass_kg = {participant.mass_kg}

        [time]
        column = "t_ms"
        unit = "ms"

        [belt_speed]
        column = "Belt"

        [pelvis]
        x = "X_mm"
        z = "Y_mm"
        unit = "mm"
        point = "{point}"

        [angles]
        trunk = {trunk_entry}
        r_hip = {{ column = "RHip", unit = "deg" }}
        r_knee = {{ column = "RKneeExt", unit = "deg", sign = -1 }}
        r_ankle = {{ column = "RAnkle", unit = "deg", offset = {ANKLE_ZERO_DEG} }}
        l_hip = {{ column = "LHip", unit = "deg" }}
        l_knee = {{ column = "LKneeExt", unit = "deg", sign = -1 }}
        l_ankle = {{ column = "LAnkle", unit = "deg", offset = {ANKLE_ZERO_DEG} }}

        [events]
        grf = {{ r = "RFy", l = "LFy", unit = "N" }}
        """)


def _errors(original: Trial, imported: Trial, start_s: float = 0.0, rms: bool = False):
    def at(values):
        return np.interp(imported.time_s + start_s, original.time_s, values)

    def size(error):
        return float(np.sqrt(np.mean(error**2)) if rms else np.max(np.abs(error)))

    angles = {name: math.degrees(size(imported.q[:, i] - at(original.q[:, i])))
              for i, name in enumerate(COORDINATES) if i >= 2 and name not in imported.unmeasured}
    pelvis_mm = 1000 * max(float(np.max(np.abs(imported.q[:, i] - at(original.q[:, i]))))
                           for i in (0, 1))
    return angles, pelvis_mm


TRUNK = '{ column = "Trunk", unit = "deg" }'


@pytest.mark.parametrize(("point", "trunk"), [("hip", None), ("com", TRUNK)])
def test_a_lab_table_round_trips_within_005_deg_and_1_mm(walking, tmp_path, point, trunk):
    """The COM is moved to the hip by the model's own offset, exact when the trunk is
    measured (unmeasured, it is taken upright: the trunk's lean then moves the hip)."""
    table = tmp_path / "lab.csv"
    write_lab_table(walking, table, com=point == "com", jitter=False)
    (tmp_path / "map.toml").write_text(lab_map(walking.participant, point, trunk))
    imported = read_table_trial(table, load_table_map(tmp_path / "map.toml"))
    trial = imported.trial
    assert trial.unmeasured == (() if trunk else ("trunk",))
    assert trial.sample_rate_hz == pytest.approx(50.0)
    angles, pelvis_mm = _errors(walking, trial)
    assert max(angles.values()) < 0.05, angles
    assert pelvis_mm < 1.0, pelvis_mm
    for side in ("r", "l"):
        for kind in ("heel_strike_s", "toe_off_s"):
            got, want = getattr(trial.events[side], kind), getattr(walking.events[side], kind)
            want = want[want <= trial.time_s[-1]]
            assert len(got) == len(want)
            assert np.max(np.abs(got - want), initial=0.0) < 0.01


def test_an_uneven_100_hz_table_is_resampled(walking, tmp_path):
    table = tmp_path / "lab.csv"
    write_lab_table(walking, table, com=True)
    (tmp_path / "map.toml").write_text(lab_map(walking.participant, "com", TRUNK))
    trial = read_table_trial(table, load_table_map(tmp_path / "map.toml")).trial
    angles, pelvis_mm = _errors(walking, trial, rms=True)
    # Two linear interpolations (the writer's onto the uneven grid, the reader's back).
    assert max(angles.values()) < 0.05, angles
    assert pelvis_mm < 1.0, pelvis_mm


def test_a_measured_trunk_and_a_window_come_through(walking, tmp_path):
    table = tmp_path / "lab.csv"
    write_lab_table(walking, table, jitter=False)
    (tmp_path / "map.toml").write_text(lab_map(walking.participant, trunk=TRUNK))
    trial = read_table_trial(table, load_table_map(tmp_path / "map.toml"), start_s=0.5,
                             duration_s=1.5).trial
    assert trial.unmeasured == ()
    assert trial.duration_s == pytest.approx(1.5)
    angles, pelvis_mm = _errors(walking, trial, start_s=0.5)
    assert max(angles.values()) < 0.05 and pelvis_mm < 1.0


def test_the_unmeasured_trunk_survives_the_trial_file(walking, tmp_path):
    table = tmp_path / "lab.csv"
    write_lab_table(walking, table)
    (tmp_path / "map.toml").write_text(lab_map(walking.participant))
    trial = read_table_trial(table, load_table_map(tmp_path / "map.toml")).trial
    path = save_trial(trial, tmp_path / "trial.json")
    assert "trunk_rad" not in path.read_text()
    again = load_trial(path)
    assert again.unmeasured == ("trunk",)
    assert again.measured_rows == tuple(i for i in range(9) if i != 2)
    np.testing.assert_allclose(again.q, trial.q)


def test_the_identification_does_not_track_an_unmeasured_trunk(walking, tmp_path):
    from pinid.identification import Formulation
    from pinid.identification.objective import tracking_objective

    table = tmp_path / "lab.csv"
    write_lab_table(walking, table)
    (tmp_path / "map.toml").write_text(lab_map(walking.participant))
    trial = read_table_trial(table, load_table_map(tmp_path / "map.toml")).trial
    import casadi as ca

    nodes = len(trial.time_s)
    blocks = {"q": ca.DM(trial.q.T), "tau_open": ca.DM.zeros(6, nodes)}
    every = Formulation(tracked=tuple(range(9)))
    tracking = tracking_objective(trial, every)(blocks)[0]
    assert tracking.expression.shape[0] == 8  # pelvis x, z and the six leg angles, no trunk
    with pytest.raises(InputError, match="tracked"):
        tracking_objective(trial, Formulation(tracked=(2,)))


def test_the_cli_imports_with_an_events_file(walking, tmp_path, capsys):
    table = tmp_path / "lab.csv"
    write_lab_table(walking, table)
    text = lab_map(walking.participant).replace(
        '[events]\ngrf = { r = "RFy", l = "LFy", unit = "N" }',
        '[events]\nfile_columns = { r_heel_strike = "rhs", r_toe_off = "rto", '
        'l_heel_strike = "lhs", l_toe_off = "lto" }')
    (tmp_path / "map.toml").write_text(text)
    events = {f"{s}{k}": getattr(walking.events[s], kind)
              for s in ("r", "l") for k, kind in (("hs", "heel_strike_s"), ("to", "toe_off_s"))}
    longest = max(len(v) for v in events.values())
    with (tmp_path / "events.csv").open("w") as handle:
        handle.write(",".join(events) + "\n")
        for i in range(longest):
            handle.write(",".join(f"{v[i]:.6f}" if i < len(v) else "NaN"
                                  for v in events.values()) + "\n")
    out = tmp_path / "trial.json"
    assert main(["import", "table", str(table), "--map", str(tmp_path / "map.toml"),
                 "--events", str(tmp_path / "events.csv"), "-o", str(out)]) == 0
    assert "not measured: trunk" in capsys.readouterr().out
    trial = load_trial(out)
    for side in ("r", "l"):
        np.testing.assert_allclose(trial.events[side].heel_strike_s,
                                   walking.events[side].heel_strike_s, atol=1e-6)


def test_opensim_storage_files_are_read(walking, tmp_path):
    csv = tmp_path / "lab.csv"
    write_lab_table(walking, csv)
    lines = csv.read_text().splitlines()
    mot = tmp_path / "lab.mot"
    header = (f"lab\nversion=1\nnRows={len(lines) - 1}\nnColumns={len(lines[0].split(','))}\n"
              "inDegrees=yes\nendheader\n")
    mot.write_text(header + "\n".join(line.replace(",", "\t") for line in lines) + "\n")
    (tmp_path / "map.toml").write_text(lab_map(walking.participant))
    from_csv = read_table_trial(csv, load_table_map(tmp_path / "map.toml")).trial
    from_mot = read_table_trial(mot, load_table_map(tmp_path / "map.toml")).trial
    np.testing.assert_allclose(from_mot.q, from_csv.q)


def test_a_map_naming_a_missing_column_is_refused_with_its_name(walking, tmp_path, capsys):
    table = tmp_path / "lab.csv"
    write_lab_table(walking, table)
    (tmp_path / "map.toml").write_text(
        lab_map(walking.participant).replace('"LKneeExt"', '"LKneeFlex"'))
    with pytest.raises(InputError, match="LKneeFlex"):
        read_table_trial(table, load_table_map(tmp_path / "map.toml"))
    assert main(["import", "table", str(table), "--map", str(tmp_path / "map.toml"),
                 "-o", str(tmp_path / "t.json")]) == 2
    message = capsys.readouterr().err.strip()
    assert "angles.l_knee" in message and "'LKneeFlex'" in message and "\n" not in message
    assert not (tmp_path / "t.json").exists()


@pytest.mark.parametrize(("change", "field"), [
    (lambda m: m.update(angles={**m["angles"], "r_knee": "not measured"}), "angles.r_knee"),
    (lambda m: m["angles"].pop("l_ankle"), "angles.l_ankle"),
    (lambda m: m["angles"].update(r_hip={"column": "RHip", "unit": "grad"}),
     "angles.r_hip.unit"),
    (lambda m: m["angles"].update(r_hip={"column": "RHip", "sign": 2}), "angles.r_hip.sign"),
    (lambda m: m["pelvis"].update(point="head"), "pelvis.point"),
    (lambda m: m.update(extra={}), "extra"),
    (lambda m: m["participant"].update(mass_kg=-3), "participant.mass_kg"),
])
def test_bad_maps_name_the_field(walking, change, field):
    import tomllib

    data = tomllib.loads(lab_map(walking.participant))
    change(data)
    with pytest.raises(InputError) as error:
        table_map_from_dict(data)
    assert error.value.field == field


def test_a_long_gap_in_the_table_is_refused_with_its_time(walking, tmp_path):
    table = tmp_path / "lab.csv"
    write_lab_table(walking, table, jitter=False)
    lines = table.read_text().splitlines()
    del lines[51:70]  # 1.00 s to 1.36 s of the 50-Hz table
    table.write_text("\n".join(lines) + "\n")
    (tmp_path / "map.toml").write_text(lab_map(walking.participant))
    with pytest.raises(TrialFormatError, match=r"gap of 0\.400 s at 0\.980 s"):
        read_table_trial(table, load_table_map(tmp_path / "map.toml"))


def test_grf_in_body_weights(walking, tmp_path):
    table = tmp_path / "lab.csv"
    write_lab_table(walking, table)
    text = table.read_text().splitlines()
    names = text[0].split(",")
    weight = walking.participant.mass_kg * GRAVITY_MPS2
    rows = np.array([[float(x) for x in line.split(",")] for line in text[1:]])
    for label in ("RFy", "LFy"):
        rows[:, names.index(label)] /= weight
    np.savetxt(table, rows, delimiter=",", header=",".join(names), comments="", fmt="%.9g")
    (tmp_path / "map.toml").write_text(lab_map(walking.participant).replace('unit = "N"',
                                                                            'unit = "BW"'))
    trial = read_table_trial(table, load_table_map(tmp_path / "map.toml")).trial
    np.testing.assert_allclose(trial.events["r"].heel_strike_s,
                               walking.events["r"].heel_strike_s, atol=0.01)
