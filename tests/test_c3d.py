"""``pinid import c3d`` / ``export c3d``: an excerpt of OpenSim's walking5.c3d reads as a
plausible overground walking trial; a synthetic trial round-trips through a C3D file; bad files
and maps get one-line errors naming the field or label."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from _walking import walking_trial

from pinid.cli import main
from pinid.errors import InputError
from pinid.io.c3d import load_marker_map, marker_map_from_dict, read_c3d_trial
from pinid.io.c3d_export import belt_travel_m, write_c3d_trial
from pinid.trial import Trial, load_trial

REPO = Path(__file__).resolve().parent.parent
WALKING5 = REPO / "tests" / "data" / "walking5_excerpt.c3d"
MAPS = REPO / "examples" / "maps"


@pytest.fixture(scope="module")
def walking5():
    return read_c3d_trial(WALKING5, load_marker_map(MAPS / "opensim_walking.toml"),
                          mass_kg=72.0, height_m=1.8)


@pytest.fixture(scope="module")
def walking() -> Trial:
    return walking_trial()


def test_walking5_excerpt_is_a_walking_trial(walking5):
    trial = walking5.trial
    deg = np.degrees(trial.q[:, 2:])
    hip, knee, ankle = deg[:, [1, 4]], deg[:, [2, 5]], deg[:, [3, 6]]
    assert np.all(np.abs(deg[:, 0]) < 10)                      # trunk near upright
    assert -25 < hip.min() < -5 and 20 < hip.max() < 40         # extension to flexion
    assert -5 < knee.min() < 10 and 60 < knee.max() < 80         # swing knee flexion
    assert -30 < ankle.min() < 0 and 10 < ankle.max() < 35       # push-off plantarflexion
    assert trial.q[-1, 0] - trial.q[0, 0] > 2.5                  # overground, forward
    assert np.ptp(trial.q[:, 1]) < 0.1 and 0.8 < trial.q[:, 1].mean() < 1.1
    assert np.all(trial.belt_speed_mps == 0) and trial.unmeasured == ()
    assert walking5.plates_hit == 2 and "plates" in walking5.event_source
    for side in "rl":
        events = trial.events[side]
        assert len(events.heel_strike_s) == 2 and len(events.toe_off_s) == 2
    # the legs alternate: each heel strike of one leg falls between two of the other's
    strikes = sorted([(t, s) for s in "rl" for t in trial.events[s].heel_strike_s])
    assert [s for _, s in strikes] == ["l", "r", "l", "r"]
    assert 1.7 < walking5.window_s[1] - walking5.window_s[0] < 1.9


def test_bad_maps_name_the_field():
    legs = {s: {"hip": "A", "knee": "B", "ankle": "C", "heel": "D", "toe": "E"}
            for s in ("right", "left")}
    with pytest.raises(InputError, match="left.toe"):
        marker_map_from_dict({**legs, "left": {k: v for k, v in legs["left"].items()
                                                if k != "toe"}})
    with pytest.raises(InputError, match="right.elbow"):
        marker_map_from_dict({**legs, "right": {**legs["right"], "elbow": "X"}})
    unmeasured = marker_map_from_dict(legs)
    assert not unmeasured.trunk_measured


def _no_plates(c3d) -> None:
    c3d["parameters"]["FORCE_PLATFORM"]["USED"]["value"] = [0]


def _plate_2_origin_moved(c3d) -> None:  # its sensor 0.4 m off along x: the COP leaves it
    c3d["parameters"]["FORCE_PLATFORM"]["ORIGIN"]["value"][0, 1] += 400.0


def _bad_input(case: str, tmp_path: Path) -> tuple[Path, Path]:
    """A bad C3D file (or map) made from the walking5 excerpt: (file, marker map)."""
    markers = MAPS / "opensim_walking.toml"
    data = WALKING5.read_bytes()
    path = tmp_path / f"{case}.c3d"
    if case == "header only":
        path.write_bytes(data[:300])
    elif case == "truncated data":
        path.write_bytes(data[:-3000])
    elif case == "text":
        path.write_text("frame,RHJC_x,RHJC_y\n1,0.1,0.2\n")
    elif case == "binary":  # a C3D-like first word, then noise
        noise = np.random.default_rng(0).integers(0, 256, 20000, dtype=np.uint8)
        path.write_bytes(b"\x02\x50" + noise.tobytes())
    elif case == "missing label":
        path = WALKING5
        markers = tmp_path / "map.toml"
        markers.write_text((MAPS / "opensim_walking.toml").read_text().replace(
            '"RKJC"', '"RKNEE_X"'))
    elif case == "no plates, no EVENT group":
        _edit(WALKING5, path, _no_plates)
    elif case == "centre of pressure outside":
        _edit(WALKING5, path, _plate_2_origin_moved)
    return path, markers


BAD_INPUT = {  # case: what the one-line error must say
    "header only": ["file:", "truncated (300 bytes)"],
    "truncated data": ["file:", "truncated (208968 bytes", "501 frames need 211488"],
    "text": ["file:", "not a C3D file"],
    "binary": ["file:", "cannot be read as C3D"],
    "missing label": ["right.knee:", "'RKNEE_X'", "walking5_excerpt.c3d lacks", "RKJC"],
    "no plates, no EVENT group": ["events:", "no EVENT group and no force plates",
                                  "cannot be found", "--events-from markers"],
    "centre of pressure outside": ["plate 2:", "centre of pressure (-0.092, 0.543) m",
                                   "outside the plate", "from 2.384 to 2.964 s"],
}


@pytest.mark.parametrize("case", list(BAD_INPUT))
def test_bad_c3d_input_gets_a_one_line_error(case, tmp_path, capsys):
    path, markers = _bad_input(case, tmp_path)
    out = tmp_path / "trial.json"
    code = main(["import", "c3d", str(path), "--markers", str(markers), "--mass", "72",
                 "--height", "1.8", "-o", str(out)])
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and not out.exists()
    assert err.startswith("pinid: error: ") and "Traceback" not in err
    for expected in BAD_INPUT[case]:
        assert expected in err, (expected, err)


def test_no_plates_no_event_group_reads_with_marker_events(walking5, tmp_path):
    """--events-from markers: the heel and toe markers alone give the events the plates gave,
    within 40 ms (the plates' median shift of the marker events is about 30 ms here); a heel
    strike at the window's first samples may be lost (no peak at an edge)."""
    path = _edit(WALKING5, tmp_path / "no_plates.c3d", _no_plates)
    imported = read_c3d_trial(path, load_marker_map(MAPS / "opensim_walking.toml"),
                              mass_kg=72.0, height_m=1.8, events_from="markers")
    assert imported.plates == 0 and imported.event_source.startswith("the markers")
    found = 0
    for side in "rl":
        for kind in ("heel_strike_s", "toe_off_s"):
            ours = getattr(imported.trial.events[side], kind)
            plates = getattr(walking5.trial.events[side], kind)
            nearest = np.array([np.min(np.abs(plates - t)) for t in ours])
            assert np.all(nearest < 0.04), (side, kind, nearest)
            found += ours.size
    assert found >= 7


def test_missing_body_and_long_gap(tmp_path, capsys):
    markers = str(MAPS / "opensim_walking.toml")
    out = str(tmp_path / "t.json")
    code = main(["import", "c3d", str(WALKING5), "--markers", markers, "--height", "1.8",
                 "-o", out])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "mass_kg" in err and "--mass KG" in err and len(err.splitlines()) == 1
    code = main(["import", "c3d", str(WALKING5), "--markers", markers, "--mass", "72",
                 "--height", "1.8", "--start", "1.72", "--duration", "1.5", "-o", out])
    err = capsys.readouterr().err
    assert code == 2 and "RHJC" in err and "unseen" in err


def test_cli_import_writes_a_trial(tmp_path, capsys):
    out = tmp_path / "walking5.json"
    code = main(["import", "c3d", str(WALKING5), "--markers", str(MAPS / "opensim_walking.toml"),
                 "--mass", "72", "--height", "1.8", "-o", str(out)])
    assert code == 0
    printed = capsys.readouterr().out
    assert "plates hit: 2 of 2" in printed and "labels used: RHJC" in printed
    trial = load_trial(out)
    assert trial.participant.mass_kg == 72.0 and len(trial.time_s) == 90
    assert trial.name == "walking5_excerpt"
    code = main(["import", "c3d", str(WALKING5), "--markers", str(MAPS / "opensim_walking.toml"),
                 "--mass", "72", "--height", "1.8", "--name", "overground", "-o", str(out)])
    assert code == 0 and load_trial(out).name == "overground"


def test_synthetic_round_trip(walking, tmp_path):
    path = write_c3d_trial(walking, tmp_path / "synthetic.c3d")
    back = read_c3d_trial(path, load_marker_map(MAPS / "pinid_export.toml"),
                          rate_hz=walking.sample_rate_hz).trial
    assert back.q.shape == walking.q.shape
    angles = np.degrees(back.q[:, 2:] - walking.q[:, 2:])
    assert np.sqrt(np.mean(angles ** 2, axis=0)).max() < 0.3 and np.abs(angles).max() < 0.5
    assert np.abs(back.q[:, 1] - walking.q[:, 1]).max() < 0.003
    assert np.abs(back.q[:, 0] - walking.q[:, 0] - belt_travel_m(walking)).max() < 0.003
    step = 1.0 / walking.sample_rate_hz
    for side in "rl":
        for kind in ("heel_strike_s", "toe_off_s"):
            ours, theirs = getattr(back.events[side], kind), getattr(walking.events[side], kind)
            assert len(ours) == len(theirs) and np.abs(ours - theirs).max() < step
    assert back.participant.mass_kg == pytest.approx(walking.participant.mass_kg)
    assert back.participant.height_m == pytest.approx(walking.participant.height_m)


def test_cli_export_c3d(walking, tmp_path, capsys):
    from pinid.trial import save_trial

    trial_file = save_trial(walking, tmp_path / "walking.json")
    out = tmp_path / "walking.c3d"
    assert main(["export", "c3d", str(trial_file), str(out)]) == 0
    assert "wrote" in capsys.readouterr().out and out.stat().st_size > 1000


def _edit(path: Path, out: Path, edit) -> Path:
    """``path`` read with ezc3d, changed by ``edit(c3d)``, written to ``out``."""
    import ezc3d

    c3d = ezc3d.c3d(str(path))
    edit(c3d)
    c3d.write(str(out))
    return out


def test_plates_round_trip(walking, tmp_path):
    from pinid.conventions import GRAVITY_MPS2
    from pinid.events import CONTACT_THRESHOLD_BW, gait_events
    from pinid.io.c3d import PLATE_FLOOR_N, _plate_floor_n, read_c3d
    from pinid.io.moore_export import _contact_forces

    path = write_c3d_trial(walking, tmp_path / "plates.c3d")
    content = read_c3d(path)
    forces = _contact_forces(walking, walking.time_s, None)
    for plate, base in zip(content.plates, (0, 4), strict=True):
        vertical = np.interp(walking.time_s, content.analog_time_s, plate["force_n"][:, 2])
        assert np.abs(vertical - forces[:, base + 1] - forces[:, base + 3]).max() < 0.01
    imported = read_c3d_trial(path, load_marker_map(MAPS / "pinid_export.toml"),
                              rate_hz=walking.sample_rate_hz, events_from="plates")
    assert imported.plates_hit == 2
    # the plates' events lie where the written force crosses PLATE_FLOOR_N (10 N) above the
    # swing's baseline (the contact model's tail of a few N), outside the trial's own 0.05-BW
    # events
    threshold = CONTACT_THRESHOLD_BW * walking.participant.mass_kg * GRAVITY_MPS2
    floors = [_plate_floor_n(plate["force_n"][:, 2], content.analog_rate_hz, threshold)
              for plate in content.plates]
    assert all(PLATE_FLOOR_N + 1.0 < f < PLATE_FLOOR_N + 5.0 for f in floors)
    at_floor = {side: gait_events(walking.time_s, forces.T, 1.0, floor)[side]
                for side, floor in zip("rl", floors, strict=True)}
    for side in "rl":
        for kind, sign in (("heel_strike_s", -1), ("toe_off_s", 1)):
            ours, floor, trial = (getattr(e[side], kind) for e in (
                imported.trial.events, at_floor, walking.events))
            assert len(ours) == len(floor) == len(trial)
            assert np.abs(ours - floor).max() < 0.001
            assert np.all(0.0 < sign * (ours - trial)) and np.all(sign * (ours - trial) < 0.02)

    def shrink(c3d):  # plate 1 becomes a 10-cm square far from the walk
        corners = c3d["parameters"]["FORCE_PLATFORM"]["CORNERS"]["value"]
        corners[:2, :, 0] = [[5050, 4950, 4950, 5050], [4950, 4950, 5050, 5050]]

    moved = _edit(path, tmp_path / "moved.c3d", shrink)
    with pytest.raises(InputError, match="plate 1: centre of pressure"):
        read_c3d_trial(moved, load_marker_map(MAPS / "pinid_export.toml"),
                       rate_hz=walking.sample_rate_hz, events_from="plates")


def test_marker_gaps_filled_or_refused(walking, tmp_path):
    path = write_c3d_trial(walking, tmp_path / "full.c3d", plates=False)
    marker_map = load_marker_map(MAPS / "pinid_export.toml")

    def lose(frames):
        def edit(c3d):
            labels = c3d["parameters"]["POINT"]["LABELS"]["value"]
            c3d["data"]["points"][:3, labels.index("RLEK"), frames] = np.nan
        return edit

    short = _edit(path, tmp_path / "short.c3d", lose(slice(40, 44)))   # 80 ms
    imported = read_c3d_trial(short, marker_map, start_s=0.0, rate_hz=walking.sample_rate_hz)
    assert [g.label for g in imported.gaps_filled] == ["RLEK"]
    assert np.degrees(np.abs(imported.trial.q[:, 4] - walking.q[:, 4])).max() < 1.0
    long = _edit(path, tmp_path / "long.c3d", lose(slice(40, 50)))     # 200 ms
    with pytest.raises(InputError, match=r"RLEK: is unseen for 0\.200 s from 0\.800 s"):
        read_c3d_trial(long, marker_map, start_s=0.0, rate_hz=walking.sample_rate_hz)


@pytest.mark.parametrize("name", ["opensim_walking", "qualisys_lower_body", "cgm_lower_body",
                                  "plug_in_gait_markers", "pinid_export"])
def test_shipped_maps_load(name):
    marker_map = load_marker_map(MAPS / f"{name}.toml")
    assert marker_map.trunk_measured == (name not in ("cgm_lower_body", "plug_in_gait_markers"))
    assert all(len(marker_map.legs[s]) >= 5 for s in "rl")


def test_a_y_up_lab_reads_the_same(walking5, tmp_path):
    def y_up(c3d):  # lab (x, y, z) -> (x, z, -y): the same walk in a lab with y up
        points = c3d["data"]["points"]
        c3d["data"]["points"] = np.stack([points[0], points[2], -points[1], points[3]])
        corners = c3d["parameters"]["FORCE_PLATFORM"]["CORNERS"]["value"]
        c3d["parameters"]["FORCE_PLATFORM"]["CORNERS"]["value"] = np.stack(
            [corners[0], corners[2], -corners[1]])

    path = _edit(WALKING5, tmp_path / "y_up.c3d", y_up)
    imported = read_c3d_trial(path, load_marker_map(MAPS / "opensim_walking.toml"),
                              mass_kg=72.0, height_m=1.8)
    assert imported.vertical == "+Y" and walking5.vertical == "+Z"
    assert np.abs(imported.trial.q - walking5.trial.q).max() < 1e-6
    for side in "rl":
        assert np.allclose(imported.trial.events[side].heel_strike_s,
                           walking5.trial.events[side].heel_strike_s)


def test_qualisys_style_event_labels(walking, tmp_path):
    path = write_c3d_trial(walking, tmp_path / "vicon.c3d", plates=False)

    def qualisys(c3d):  # LHS/RTO labels, no contexts (as QTM writes them)
        event = c3d["parameters"]["EVENT"]
        event["LABELS"]["value"] = [
            context[0] + ("HS" if "Strike" in label else "TO")
            for label, context in zip(event["LABELS"]["value"], event["CONTEXTS"]["value"],
                                      strict=True)]
        event["CONTEXTS"]["value"] = [""] * len(event["LABELS"]["value"])

    edited = _edit(path, tmp_path / "qtm.c3d", qualisys)
    marker_map = load_marker_map(MAPS / "pinid_export.toml")
    ours = read_c3d_trial(edited, marker_map, rate_hz=walking.sample_rate_hz)
    assert ours.event_source == "the file's EVENT group"
    for side in "rl":
        assert np.allclose(ours.trial.events[side].toe_off_s, walking.events[side].toe_off_s,
                           atol=1e-5)
        assert np.allclose(ours.trial.events[side].heel_strike_s,
                           walking.events[side].heel_strike_s, atol=1e-5)


def test_harrington_hips():
    from pinid.io.c3d import harrington_hips

    # a pelvis square to the lab (x forward, y left, z up): PW 0.24 m, PD 0.15 m
    markers = {"RASI": np.array([[0.0, -0.12, 1.0]]), "LASI": np.array([[0.0, 0.12, 1.0]]),
               "RPSI": np.array([[-0.15, -0.05, 1.0]]), "LPSI": np.array([[-0.15, 0.05, 1.0]])}
    pelvis = {"right_asis": ("RASI",), "left_asis": ("LASI",), "right_psis": ("RPSI",),
              "left_psis": ("LPSI",)}
    hips = harrington_hips(markers, pelvis)
    forward, up, lateral = -0.24 * 0.15 - 0.0099, -0.30 * 0.24 - 0.0109, 0.33 * 0.24 + 0.0073
    assert np.allclose(hips["r"][0], [forward, -lateral, 1.0 + up])
    assert np.allclose(hips["l"][0], [forward, lateral, 1.0 + up])
    legs = {s: {"knee": "B", "ankle": "C", "heel": "D", "toe": "E"} for s in ("right", "left")}
    with pytest.raises(InputError, match="right.hip"):
        marker_map_from_dict(legs)
    with pytest.raises(InputError, match="pelvis"):
        marker_map_from_dict({**legs, "pelvis": {"right_asis": "RASI"}})
    marker_map = marker_map_from_dict({**legs, "pelvis": {k: k for k in pelvis}})
    assert "RHJC (Harrington)" in marker_map.labels
    assert "RHJC (Harrington)" not in marker_map.file_labels


def test_cgm_excerpt_against_its_own_model_angles():
    """kineticstoolkit's walk.c3d (CGM2.1): the Plug-in Gait markers alone, hips by Harrington,
    against the file's own joint angles (x: flexion; the ankle's dorsiflexion)."""
    import ezc3d

    path = REPO / "tests" / "data" / "walk_cgm_excerpt.c3d"
    imported = read_c3d_trial(path, load_marker_map(MAPS / "plug_in_gait_markers.toml"))
    trial = imported.trial
    assert trial.participant.mass_kg == pytest.approx(73.4) and trial.unmeasured == ("trunk",)
    assert trial.participant.height_m == pytest.approx(1.639)
    assert imported.event_source == "the file's EVENT group"
    assert np.allclose(trial.events["r"].heel_strike_s + imported.window_s[0], [1.6605, 2.74],
                       atol=1e-4)
    c3d = ezc3d.c3d(str(path))
    labels = c3d["parameters"]["POINT"]["LABELS"]["value"]
    frames = (c3d["header"]["points"]["first_frame"]
              + np.arange(c3d["data"]["points"].shape[2])) / 100.0
    time = imported.window_s[0] + trial.time_s
    for side, column in (("R", 3), ("L", 6)):
        for j, (name, sign) in enumerate((("Hip", 1), ("Knee", 1), ("Ankle", -1))):
            theirs = sign * np.interp(time, frames,
                                      c3d["data"]["points"][0, labels.index(f"{side}{name}Angles")])
            ours = np.degrees(trial.q[:, column + j])
            offset = np.mean(ours - theirs)
            assert np.sqrt(np.mean((ours - theirs - offset) ** 2)) < 2.5
            assert np.corrcoef(ours, theirs)[0, 1] > 0.99
            assert abs(offset) < 10.0


def test_cgm_excerpt_plate_events_against_its_event_group():
    """walk.c3d's plates (Nexus events in its EVENT group): the plates' events, found at 0.05
    body weights and timed at the plates' 10-N floor, and the marker events shifted to them, lie
    within 10 ms of the group's (at the 0.05-BW crossing itself a toe-off lies 18 ms early)."""
    path = REPO / "tests" / "data" / "walk_cgm_excerpt.c3d"
    marker_map = load_marker_map(MAPS / "plug_in_gait_markers.toml")
    auto = read_c3d_trial(path, marker_map)
    assert auto.plates_hit == 3 and auto.plate_agreement is not None
    count, largest = auto.plate_agreement
    assert count == 5 and largest < 0.010
    plates = read_c3d_trial(path, marker_map, events_from="plates")
    assert plates.event_source.startswith("the plates (5 events")
    for side in "rl":
        for kind in ("heel_strike_s", "toe_off_s"):
            ours = getattr(plates.trial.events[side], kind)
            theirs = getattr(auto.trial.events[side], kind)
            assert len(ours) == len(theirs) == 2
            assert np.abs(ours - theirs).max() < 0.010, (side, kind, ours - theirs)
