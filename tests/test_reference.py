"""Winter's normal-gait reference: the packaged file's shape, units and signs, the stride
averaging and features the realism bench uses, and the periodic gait's tracking target."""

from __future__ import annotations

import numpy as np
import pytest

from pinid.errors import InputError
from pinid.periodic import solve_periodic_gait, winter_tracking_target
from pinid.reference import (
    WINTER_CYCLE_S,
    WINTER_SPEED_MPS,
    gait_features,
    mean_stride,
    stance_percent,
    winter_normal,
)


@pytest.fixture(scope="module")
def winter():
    return winter_normal()


def test_winter_file_shape_and_header(winter):
    assert winter.percent.shape == (51,)
    assert np.allclose(winter.percent, np.arange(0.0, 100.1, 2.0))
    assert winter.angles_deg.shape == (3, 51)
    assert winter.speed_mps == pytest.approx(WINTER_SPEED_MPS)
    assert winter.cycle_s == pytest.approx(WINTER_CYCLE_S)


def test_winter_angles_are_degrees_in_pinid_signs(winter):
    features = gait_features(winter.percent, winter.angles_deg, winter.stance_percent)
    hip, knee, ankle = winter.angles_deg
    assert 60.0 <= features["knee_swing_peak_deg"] <= 70.0  # degrees, flexion positive
    assert 66.0 <= features["knee_swing_peak_pct"] <= 76.0
    assert 28.0 <= features["hip_range_deg"] <= 40.0
    assert hip[0] > 10.0  # flexed at heel strike
    assert 15.0 <= features["knee_stance_peak_deg"] <= 25.0
    assert 8.0 <= features["knee_stance_peak_pct"] <= 20.0
    assert 15.0 <= features["ankle_pushoff_deg"] <= 25.0  # plantarflexion positive
    assert -15.0 <= ankle.min() <= -5.0  # late-stance dorsiflexion
    assert abs(features["swing_ankle_deg"]) < 3.0
    assert 58.0 <= winter.stance_percent <= 64.0
    assert np.all(np.abs(winter.angles_deg) < 70.0)
    assert np.max(winter.vertical_grf_n_per_kg) == pytest.approx(10.82)  # N/kg: ~1.1 BW


def test_features_of_winter_against_itself(winter):
    features = gait_features(winter.percent, winter.angles_deg, winter.stance_percent, winter)
    for joint in ("hip", "knee", "ankle"):
        assert features[f"{joint}_rms_deg"] == pytest.approx(0.0, abs=1e-9)
        assert features[f"{joint}_r"] == pytest.approx(1.0)
    shifted = gait_features(winter.percent, winter.angles_deg + 5.0, winter.stance_percent,
                            winter)
    assert shifted["knee_rms_deg"] == pytest.approx(0.0, abs=1e-9)  # offset removed


def test_mean_stride_and_stance_of_a_periodic_signal(winter):
    time_s = np.linspace(0.0, 5.0, 501)
    cycle = 1.1
    strikes = np.arange(0.3, 5.0, cycle)
    phase = 100.0 * np.mod(time_s - 0.3, cycle) / cycle
    signal = winter.at(phase)
    percent = np.linspace(0.0, 100.0, 51)
    mean, strides = mean_stride(time_s, signal, strikes, percent)
    assert strides == len(strikes) - 1
    assert np.allclose(mean[:, 1:-1], winter.at(percent)[:, 1:-1], atol=0.6)
    assert stance_percent(strikes, strikes + 0.6 * cycle) == pytest.approx(60.0)
    with pytest.raises(InputError):
        mean_stride(time_s, signal, strikes[:1], percent)


def test_winter_tracking_target_is_the_half_cycle_mirrored(winter):
    target = winter_tracking_target(26)
    assert target.shape == (6, 26)
    assert np.allclose(np.degrees(target[:3, 0]), winter.angles_deg[:, 0])  # right heel strike
    assert np.allclose(np.degrees(target[3:, 0]), winter.angles_deg[:, 25])  # left at 50 %
    assert np.allclose(target[:3, -1], target[3:, 0])  # periodic: the legs swap at 50 %


def test_tracking_weight_is_checked():
    with pytest.raises(InputError, match="tracking_weight"):
        solve_periodic_gait(None, 1.2, tracking_weight=-1.0)  # type: ignore[arg-type]
