import math

import pytest

from pinid import TABLE1, Participant, ParticipantError, table1_participant
from pinid.anthropometry import check_inertia

# gait2d's constants for H = 1.80 m, M = 75 kg (the planar gait model of Ackermann & van den
# Bogert 2010), which the Winter fractions of pinid.anthropometry must reproduce.
GAIT2D = {
    "trunk": dict(mass=50.85, inertia=3.1777, com=(0.0, 0.3155)),
    "thigh": dict(mass=7.5, length=0.441, inertia=0.1522),
    "shank": dict(mass=3.4875, length=0.4428, inertia=0.0624),
    "foot": dict(mass=1.0875, inertia=0.0184, com=(0.0768, -0.0351)),
}


def test_segments_match_gait2d(reference_participant):
    segments = reference_participant.segments()
    for name, expected in GAIT2D.items():
        segment = segments[name]
        assert segment.mass_kg == pytest.approx(expected["mass"], rel=5e-3)
        assert segment.pitch_inertia_kgm2 == pytest.approx(expected["inertia"], rel=5e-3)
        if "length" in expected:
            assert segment.length_m == pytest.approx(expected["length"], rel=5e-3)
        if "com" in expected:
            assert segment.com_m[0] == pytest.approx(expected["com"][0], rel=5e-3, abs=1e-9)
            assert segment.com_m[1] == pytest.approx(expected["com"][1], rel=5e-3)
        assert check_inertia(segment.inertia_kgm2)
    foot = reference_participant.foot_geometry()
    assert foot.heel == pytest.approx((-0.06, -0.0702), rel=5e-3)
    assert foot.toe == pytest.approx((0.1636, -0.0702), rel=5e-3)
    assert reference_participant.leg_length_m == pytest.approx(0.530 * 1.80, rel=1e-9)


def test_total_mass_is_body_mass(reference_participant):
    segments = reference_participant.segments()
    total = segments["trunk"].mass_kg + 2 * sum(
        segments[s].mass_kg for s in ("thigh", "shank", "foot"))
    assert total == pytest.approx(75.0, abs=1e-9)


def test_measured_lengths_override_fractions():
    p = Participant(1.80, 75, segment_lengths_m={"thigh": 0.47, "foot": 0.30})
    assert p.segments()["thigh"].length_m == 0.47
    assert p.segments()["shank"].length_m == pytest.approx(0.246 * 1.80)
    assert p.foot_geometry().toe_x_m == pytest.approx(0.0909 * 0.30 / 0.152)


def test_table1():
    assert list(TABLE1) == ["F1", "F2", "F3", "F4", "M1", "M2", "M3", "M4", "M5"]
    assert table1_participant("M4").mass_kg == 86.8
    assert table1_participant("F2").height_m == 1.62
    assert table1_participant("F1").sex == "female"


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(height_m=0, mass_kg=70), "height_m"),
        (dict(height_m=-1.7, mass_kg=70), "height_m"),
        (dict(height_m=math.nan, mass_kg=70), "height_m"),
        (dict(height_m=3.0, mass_kg=70), "height_m"),
        (dict(height_m="tall", mass_kg=70), "height_m"),
        (dict(height_m=1.7, mass_kg=5), "mass_kg"),
        (dict(height_m=1.7, mass_kg=math.inf), "mass_kg"),
        (dict(height_m=1.7, mass_kg=70, segment_lengths_m={"thigh": -0.4}),
         "segment_lengths_m.thigh"),
        (dict(height_m=1.7, mass_kg=70, segment_lengths_m={"shank": 1.5}),
         "segment_lengths_m.shank"),
        (dict(height_m=1.7, mass_kg=70, segment_lengths_m={"arm": 0.3}), "segment_lengths_m"),
        (dict(height_m=1.7, mass_kg=70, sex="x"), "sex"),
    ],
)
def test_bad_participant_names_the_field(kwargs, field):
    with pytest.raises(ParticipantError) as info:
        Participant(**kwargs)
    assert info.value.field == field
    assert field in str(info.value)


def test_unknown_table1_name():
    with pytest.raises(ParticipantError, match="F1, F2"):
        table1_participant("X7")
