"""Out-of-class synthetic trials: the perturbed body, the walker's contact, correlated angle
noise, the belt speed's mean, and ``pinid synth``'s checks of their options."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from pinid.anthropometry import SEGMENTS, Participant, scaled_body
from pinid.cli import main
from pinid.errors import ParticipantError
from pinid.synthetic import (
    SyntheticSettings,
    angle_noise_rad,
    belt_speed_profile,
    body_factors,
    truth_walker,
    walker_model,
)

BODY = Participant(1.80, 75.0, "S1")


@pytest.fixture(scope="module")
def nominal_model():
    from pinid.model import GaitModel

    return GaitModel.from_participant(BODY)


@pytest.mark.parametrize("speed", [0.8, 1.2, 1.6])
@pytest.mark.parametrize("seed", [1, 2, 3, 7])
def test_belt_mean_is_the_requested_speed(speed, seed):
    time_s = np.linspace(0.0, 10.0, 501)
    belt = belt_speed_profile(time_s, speed, 0.1, seed=seed, centred=True)
    assert abs(belt.mean() - speed) < 0.005
    assert belt[0] == pytest.approx(speed) and belt[-1] == pytest.approx(speed)
    assert np.std(belt) == pytest.approx(0.1, rel=1e-9)


def test_body_factors_are_seeded_and_within_the_spread():
    factors = body_factors(0.1, seed=3)
    assert set(factors) == set(SEGMENTS)
    values = np.array([list(f.values()) for f in factors.values()])
    assert values.shape == (4, 3) and np.all(np.abs(values - 1.0) <= 0.1)
    assert np.std(values) > 0.02  # spread out, not all at 1
    assert body_factors(0.1, seed=3) == factors and body_factors(0.1, seed=4) != factors
    assert all(v == 1.0 for f in body_factors(0.0, seed=3).values() for v in f.values())


def test_scaled_body_scales_each_quantity():
    factors = {"thigh": {"length": 1.1, "mass": 0.9, "inertia": 1.2}, "foot": {"length": 0.8}}
    segments, foot = scaled_body(BODY, factors)
    nominal, nominal_foot = BODY.segments(), BODY.foot_geometry()
    thigh = segments["thigh"]
    assert thigh.length_m == pytest.approx(1.1 * nominal["thigh"].length_m)
    assert thigh.mass_kg == pytest.approx(0.9 * nominal["thigh"].mass_kg)
    assert thigh.pitch_inertia_kgm2 == pytest.approx(1.2 * nominal["thigh"].pitch_inertia_kgm2)
    assert thigh.com_m[1] == pytest.approx(1.1 * nominal["thigh"].com_m[1])
    assert foot.ankle_height_m == pytest.approx(0.8 * nominal_foot.ankle_height_m)
    assert segments["shank"] == nominal["shank"]
    for bad, field in (({"thigh": {"mass": 3.0}}, "body_factors.thigh.mass"),
                       ({"arm": {}}, "body_factors"), ({"thigh": {"density": 1.0}},
                                                       "body_factors.thigh")):
        with pytest.raises(ParticipantError, match=field.replace(".", r"\.")):
            scaled_body(BODY, bad)


def test_walker_model_has_the_perturbed_body_and_contact(nominal_model):
    assert walker_model(nominal_model, BODY) is nominal_model
    factors = body_factors(0.1, seed=5)
    walker = walker_model(nominal_model, BODY, factors, 7e4, 0.8)
    nominal = nominal_model.segment_lengths_m
    lengths = walker.segment_lengths_m
    for segment in ("thigh", "shank"):
        assert lengths[segment] == pytest.approx(nominal[segment] * factors[segment]["length"])
    assert lengths["ankle_height"] == pytest.approx(
        nominal["ankle_height"] * factors["foot"]["length"])
    masses = {name: s.mass_kg for name, s in BODY.segments().items()}
    expected = sum(masses[n] * factors[n]["mass"] * (1 if n == "trunk" else 2) for n in masses)
    assert walker.mass_kg == pytest.approx(expected)
    assert walker.contact.stiffness_npm == 7e4 and walker.contact.damping_spm == 0.8
    assert nominal_model.contact.stiffness_npm == 1e5  # the identification's model untouched
    # a trial's truth gives the walker back
    trial = SimpleNamespace(participant=BODY, truth={
        "body": {"spread": 0.1, "factors": factors}, "contact": walker.contact.to_dict()})
    again = truth_walker(trial, nominal_model)
    assert again.urdf_xml == walker.urdf_xml and again.contact == walker.contact
    in_class = SimpleNamespace(participant=BODY, truth={
        "body": {"spread": 0.0, "factors": None}, "contact": nominal_model.contact.to_dict()})
    assert truth_walker(in_class, nominal_model) is nominal_model
    contact_only = walker_model(nominal_model, BODY, None, None, 0.5)
    assert contact_only.urdf_xml == nominal_model.urdf_xml
    assert contact_only.contact.stiffness_npm == 1e5 and contact_only.contact.damping_spm == 0.5


def _autocorrelation(x: np.ndarray, lag: int) -> float:
    x = x - x.mean(axis=0)
    return float(np.mean(np.sum(x[lag:] * x[:-lag], axis=0) / np.sum(x * x, axis=0)))


def test_correlated_noise_has_the_sd_and_time_constant():
    shape, dt = (20001, 7), 0.02
    noise = angle_noise_rad(np.random.default_rng(0), shape, 0.5, 0.1, dt)
    assert np.std(noise, axis=0) == pytest.approx(np.full(7, np.radians(0.5)), rel=1e-9)
    assert _autocorrelation(noise, 5) == pytest.approx(np.exp(-1.0), abs=0.03)  # lag 0.1 s
    assert _autocorrelation(noise, 10) == pytest.approx(np.exp(-2.0), abs=0.03)
    white = angle_noise_rad(np.random.default_rng(0), shape, 0.5, 0.0, dt)
    assert np.array_equal(white, np.random.default_rng(0).normal(0.0, np.radians(0.5), shape))
    assert abs(_autocorrelation(white, 5)) < 0.02


def test_settings_check_the_new_fields():
    settings = SyntheticSettings(body_spread=0.1, contact_stiffness_npm=7e4,
                                 contact_damping_spm=0.8, noise_correlation_s=0.1,
                                 torque_knot_interval=None)
    assert settings.contact_damping_spm == 0.8 and settings.torque_knot_interval is None
    assert SyntheticSettings().contact_stiffness_npm is None


def test_a_given_periodic_gait_is_refused_for_another_walker(nominal_model):
    from pinid.errors import InputError
    from pinid.synthetic import make_synthetic_trial

    with pytest.raises(InputError, match="periodic"):
        make_synthetic_trial(nominal_model, BODY, 1.2, 2.0, contact_damping_spm=0.8,
                             periodic=object())
    for field, value in (("body_spread", 0.31), ("contact_damping_spm", 6.0),
                         ("noise_correlation_s", float("nan"))):
        with pytest.raises(InputError, match=field):
            SyntheticSettings(**{field: value})


SYNTH = ["synth", "--participant", "F1", "-o", "t.json"]
BAD_OPTIONS = [
    (["--body-spread", "0.5"], "body_spread", "0 to 0.3"),
    (["--body-spread", "-0.1"], "body_spread", "0 to 0.3"),
    (["--body-spread", "nan"], "body_spread", "0 to 0.3"),
    (["--contact-stiffness", "10"], "contact_stiffness_npm", "10000 to 1e+06 N/m"),
    (["--contact-stiffness", "inf"], "contact_stiffness_npm", "N/m"),
    (["--contact-damping", "-1"], "contact_damping_spm", "0 to 5 s/m"),
    (["--noise-correlation-s", "5"], "noise_correlation_s", "0 to 2 s"),
    (["--noise-correlation-s", "-0.1"], "noise_correlation_s", "0 to 2 s"),
    (["--torque-knots", "0"], "torque_knot_interval", "1 to 50"),
    (["--torque-knots", "1.5"], "--torque-knots", ""),
    (["--free-torques", "--torque-knots", "5"], "--free-torques", "one of them"),
]


@pytest.mark.parametrize("options, field, expected", BAD_OPTIONS,
                         ids=[" ".join(o) for o, _, _ in BAD_OPTIONS])
def test_synth_refuses_out_of_range_options(tmp_path, monkeypatch, capsys, options, field,
                                            expected):
    import pinid.synthetic

    def forbidden(*args, **kwargs):
        raise AssertionError("a bad option reached a solve")

    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(pinid.synthetic, "periodic_gait", forbidden)
    monkeypatch.setattr(pinid.synthetic, "make_synthetic_trial", forbidden)
    assert main([*SYNTH, *options]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pinid: error: "), lines
    assert field in lines[0] and expected in lines[0], lines[0]
    assert not list(tmp_path.iterdir())


@pytest.mark.slow
def test_contact_kind_synthesises_a_short_trial(tmp_path, nominal_model):
    """A 2-s trial made by a walker of softer, less damped contact."""
    from pinid.synthetic import make_synthetic_trial
    from pinid.trial import load_trial, save_trial

    made = make_synthetic_trial(nominal_model, BODY, 1.2, 2.0, contact_stiffness_npm=7e4,
                                contact_damping_spm=0.8, noise_correlation_s=0.1, belt_centred=True)
    trial = made.trial
    assert trial.participant == BODY
    assert trial.truth["contact"]["stiffness_npm"] == 7e4
    assert trial.truth["contact"]["damping_spm"] == 0.8
    assert trial.truth["noise_correlation_s"] == 0.1
    assert abs(trial.belt_speed_mps.mean() - 1.2) < 0.005
    walker = truth_walker(trial, nominal_model)
    q, v = np.asarray(trial.truth["q"]), np.asarray(trial.truth["v"])
    k = len(trial.time_s) // 2
    forces = np.array(walker.contact_forces(q[k], v[k], trial.belt_speed_mps[k])).ravel("F")
    assert forces == pytest.approx(np.asarray(trial.truth["grf"]["forces"])[k], abs=1e-6)
    save_trial(trial, tmp_path / "t.json")
    assert load_trial(tmp_path / "t.json").truth["contact"]["damping_spm"] == 0.8
