"""Honest output of an identification: gains on bounds, the fit per joint, the data's noise
level and the note on a fit far above it; the result file with them (fast)."""

import json

import numpy as np
import pytest

from pinid.conventions import LEG_JOINTS
from pinid.errors import InputError
from pinid.gains import GAIN_NAMES, PAPER_GAIN_BOUNDS, Gains
from pinid.identification import (
    IdentificationResult,
    StartResult,
    fit_metrics,
    fit_note,
    format_identification,
    gains_on_bound,
    joint_rms_deg,
    noise_level_deg,
)
from pinid.swing_path import default_swing_path


def _gait_like(seconds=10.0, rate_hz=50.0, seed=0) -> tuple[np.ndarray, np.ndarray]:
    """(time s, n × 6 leg angles in rad): six harmonics of a 0.9-Hz stride, the h-th of
    5–20° / h²."""
    rng = np.random.default_rng(seed)
    time_s = np.arange(0.0, seconds, 1 / rate_hz)
    angles = np.zeros((time_s.size, 6))
    for j in range(6):
        for harmonic in range(1, 7):
            amplitude = np.radians(rng.uniform(5, 20)) / harmonic**2
            angles[:, j] += amplitude * np.sin(2 * np.pi * 0.9 * harmonic * time_s
                                               + rng.uniform(0, 2 * np.pi))
    return time_s, angles


def test_gains_on_bound_name_the_bound_within_the_tolerance():
    gains = Gains(P1=5.0, P2=0.85, Kp_hip=500.0 + 4.0, Kd_hip=150.0, Kp_knee=5000.0 - 4.6,
                  Kd_knee=100.0 + 0.8).to_dict()
    # within 1e-3 of the range: Kp_hip 4 of 4.5, Kd_knee 0.8 of 0.9; Kp_knee 4.6 is not
    assert gains_on_bound(gains, PAPER_GAIN_BOUNDS) == {"P1": "upper", "Kp_hip": "lower",
                                                   "Kd_knee": "lower"}
    assert gains_on_bound(gains, PAPER_GAIN_BOUNDS, tolerance=0.0) == {"P1": "upper"}
    assert gains_on_bound(Gains().to_dict(), PAPER_GAIN_BOUNDS) == {}
    assert gains_on_bound({}, PAPER_GAIN_BOUNDS) == {}  # a failed start has no gains
    with pytest.raises(InputError, match="tolerance"):
        gains_on_bound(gains, PAPER_GAIN_BOUNDS, tolerance=0.6)


def test_per_joint_r2_and_rms():
    time_s, measured = _gait_like()
    offsets_deg = np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    identified = measured + np.radians(offsets_deg)  # a constant error per joint
    r2, rms, r2_per_joint = fit_metrics(identified, measured)
    rms_per_joint = joint_rms_deg(identified, measured)
    assert list(rms_per_joint) == list(LEG_JOINTS)
    np.testing.assert_allclose(list(rms_per_joint.values()), offsets_deg, rtol=1e-12)
    variance = np.var(measured, axis=0)
    expected = 1 - np.radians(offsets_deg) ** 2 / variance
    np.testing.assert_allclose([r2_per_joint[j] for j in LEG_JOINTS], expected, rtol=1e-12)
    assert rms == pytest.approx(np.sqrt(np.mean(offsets_deg**2)))
    assert r2 == pytest.approx(1 - np.sum(np.radians(offsets_deg) ** 2) / np.sum(variance))
    with pytest.raises(InputError, match="identified"):
        joint_rms_deg(identified[:-1], measured)
    with pytest.raises(InputError, match="measured"):
        joint_rms_deg(identified, measured[:, :5])


@pytest.mark.parametrize("noise_deg", [0.2, 0.5, 2.0])
def test_noise_level_returns_the_white_noise_sd(noise_deg):
    """Within 15 % on each joint of 30 s at 50 Hz (one SD of the estimate: ~4 %), 5 % over
    the six."""
    _, angles = _gait_like(seconds=30.0)
    rng = np.random.default_rng(1)
    noisy = angles + np.radians(noise_deg) * rng.standard_normal(angles.shape)
    estimate = noise_level_deg(noisy)
    assert list(estimate) == list(LEG_JOINTS)
    for value in estimate.values():
        assert value == pytest.approx(noise_deg, rel=0.15)
    assert np.sqrt(np.mean(np.square(list(estimate.values())))) == pytest.approx(noise_deg,
                                                                                 rel=0.05)
    clean = noise_level_deg(angles)  # the gait signal alone leaks little into the estimate
    assert max(clean.values()) < 0.05


def test_noise_level_ignores_a_few_impacts():
    _, angles = _gait_like()
    rng = np.random.default_rng(2)
    noisy = angles + np.radians(0.5) * rng.standard_normal(angles.shape)
    noisy[::55, 2] += np.radians(3.0)  # a 3° spike at every heel strike
    assert noise_level_deg(noisy)["r_ankle"] == pytest.approx(0.5, rel=0.15)


def test_noise_level_rejects_bad_input():
    with pytest.raises(InputError, match="angles"):
        noise_level_deg(np.zeros((100, 5)))
    with pytest.raises(InputError, match="angles"):
        noise_level_deg(np.zeros((8, 6)))
    with pytest.raises(InputError, match="order"):
        noise_level_deg(np.zeros((100, 6)), order=0)


def test_fit_note_speaks_only_far_above_the_noise():
    per_joint = {"r_hip": 1.2, "r_knee": 2.0, "r_ankle": 1.5, "l_hip": 1.1, "l_knee": 4.1,
                 "l_ankle": 2.2}
    assert fit_note(2.6, per_joint, 0.5) == (
        "note: the fit's RMS 2.60° is 5.2× the data's noise 0.50° (worst: l_knee 4.10°): "
        "the model does not explain the motion to the noise level")
    assert fit_note(0.9, per_joint, 0.5) is None  # within 2× the noise
    assert fit_note(1.1, per_joint, 0.5, factor=3.0) is None
    assert fit_note(0.6, per_joint, 0.001).startswith(
        "note: the fit's RMS 0.60° is over 12× the data's noise, below 0.05° as if low-passed "
        "(worst: l_knee 4.10°)")
    assert fit_note(0.08, per_joint, 0.001) is None  # the floor: no note on a near-exact fit
    assert fit_note(float("nan"), per_joint, 0.5) is None
    with pytest.raises(InputError, match="factor"):
        fit_note(2.6, per_joint, 0.5, factor=0.0)


def _result(on_bound: dict[str, str], rms_deg=2.6) -> IdentificationResult:
    gains = Gains(Kp_hip=5000.0).to_dict() if "Kp_hip" in on_bound else Gains().to_dict()
    errors = {n: (None if n in on_bound else 0.01) for n in GAIN_NAMES}
    r2 = dict.fromkeys(LEG_JOINTS, 0.99) | {"l_knee": 0.95}
    rms = dict.fromkeys(LEG_JOINTS, 2.0) | {"l_knee": 4.1}
    start = StartResult(1, "converged", 1.0, gains, gains, rms_deg, 0.98, 50, 1.0, "msg", r2,
                        q=np.zeros((3, 9)), grf=np.zeros((3, 8)), gain_standard_errors=errors,
                        rms_per_joint_deg=rms, gains_on_bound=on_bound)
    return IdentificationResult("ipopt", "t", [start], {}, default_swing_path(),
                                np.linspace(0, 0.04, 3),
                                data_noise_deg=dict.fromkeys(LEG_JOINTS, 0.5))


def test_printout_shows_bounds_joints_noise_and_the_note():
    text = format_identification(_result({"Kp_hip": "upper"}))
    print(text)
    lines = {line.split()[0]: line for line in text.splitlines()}
    assert "on upper bound" in lines["Kp_hip"] and "±" not in lines["Kp_hip"]
    assert "± 0.01" in lines["Kd_hip"]
    assert lines["r_hip"].split() == list(LEG_JOINTS)
    assert lines["R²"].split()[1:] == ["0.9900"] * 4 + ["0.9500", "0.9900"]
    assert lines["RMS"].split()[2:] == ["2.00"] * 4 + ["4.10", "2.00"]
    assert lines["noise"].split()[2:] == ["0.50"] * 6
    assert lines["data"].startswith("data noise 0.50°")
    assert lines["note:"] == ("note: the fit's RMS 2.60° is 5.2× the data's noise 0.50° "
                              "(worst: l_knee 4.10°): the model does not explain the motion "
                              "to the noise level")
    quiet = format_identification(_result({}, rms_deg=0.45))
    assert "note:" not in quiet and "bound" not in quiet


def test_result_file_keeps_the_flags_the_joints_and_the_noise(tmp_path):
    result = _result({"Kp_hip": "upper"})
    path = result.save(tmp_path / "r.json")
    data = json.loads(path.read_text())
    assert data["best"]["gains_on_bound"] == {"Kp_hip": "upper"}
    assert data["best"]["gain_standard_errors"]["Kp_hip"] is None
    assert data["best"]["rms_per_joint_deg"]["l_knee"] == 4.1
    assert data["best"]["r2_per_joint"]["l_knee"] == 0.95
    assert data["data_noise"] == {"rms_deg": pytest.approx(0.5),
                                  "per_joint_deg": dict.fromkeys(LEG_JOINTS, 0.5)}
    loaded = IdentificationResult.load(path)
    assert json.dumps(loaded.to_dict(), indent=1) == path.read_text()
    assert loaded.best.gains_on_bound == {"Kp_hip": "upper"}
    assert loaded.fit_note() == result.fit_note() is not None


def test_a_file_from_before_the_flags_loads_and_finds_them(tmp_path):
    data = _result({"Kp_hip": "upper"}).to_dict()
    for start in (data["best"], *data["starts"]):
        del start["gains_on_bound"], start["rms_per_joint_deg"]
        start["gain_standard_errors"]["Kp_hip"] = 3.0  # a meaningless error on the bound
    del data["data_noise"]
    loaded = IdentificationResult.from_dict(data)
    assert loaded.best.gains_on_bound == {"Kp_hip": "upper"}  # from the gains and the bounds
    assert loaded.best.gain_standard_errors["Kp_hip"] is None
    assert loaded.data_noise_deg is None and loaded.fit_note() is None
    assert loaded.best.rms_per_joint_deg == {}
    text = format_identification(loaded)
    assert "on upper bound" in text and "noise" not in text and "RMS (°)" not in text
    with pytest.raises(InputError, match="data_noise"):
        IdentificationResult.from_dict(data | {"data_noise": {"per_joint_deg": {"r_hip": "x"}}})
