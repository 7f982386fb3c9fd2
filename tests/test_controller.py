import numpy as np
import pinocchio as pin
import pytest

from pinid.controller import SwingController, foot_placement
from pinid.gains import Gains
from pinid.kinematics import ankle_relative_to_pelvis, swing_leg_ik
from pinid.swing_path import default_swing_path


def test_ankle_kinematics_match_pinocchio(reference_urdf):
    model = pin.buildModelFromUrdf(reference_urdf)
    data = model.createData()
    rng = np.random.default_rng(1)
    for _ in range(50):
        q = rng.uniform(-0.6, 0.6, 9)
        pin.framesForwardKinematics(model, data, q)
        for side in ("r", "l"):
            ankle = data.oMf[model.getFrameId(f"{side}_foot")].translation
            x, z = ankle_relative_to_pelvis(q, side, 0.441, 0.4428)
            assert float(x) == pytest.approx(ankle[0] - q[0], abs=1e-12)
            assert float(z) == pytest.approx(ankle[2] - q[1], abs=1e-12)


def test_ik_inverts_forward_kinematics():
    rng = np.random.default_rng(2)
    for _ in range(50):
        q = np.zeros(9)
        q[2], q[3], q[4] = rng.uniform(-0.2, 0.2), rng.uniform(-0.4, 0.8), rng.uniform(0.2, 1.4)
        x, z = ankle_relative_to_pelvis(q, "r", 0.441, 0.4428)
        hip, knee = swing_leg_ik(x, z, q[2], 0.441, 0.4428)
        assert float(hip) == pytest.approx(q[3], abs=1e-6)
        assert float(knee) == pytest.approx(q[4], abs=1e-6)


def test_foot_placement_is_capture_point_for_unit_gains():
    leg, omega = 0.954, np.sqrt(9.81 / 0.954)
    value = float(foot_placement(1.0, 1.0, 0.1, 1.2, leg, 0.0))
    assert value == pytest.approx(0.1 + 1.2 / omega)
    later = float(foot_placement(1.0, 1.0, 0.1, 1.2, leg, 0.2))
    assert later == pytest.approx(value * np.exp(omega * 0.2))


def test_swing_reference_ends_at_start_and_lifts():
    controller = SwingController(0.441, 0.4428, 0.954, default_swing_path())
    q_start = np.array([0, 0.93, 0.0, -0.3, 0.6, 0.2, 0.2, 0.05, 0.0])
    q = q_start.copy()
    v = np.zeros(9)
    v[6] = -1.0  # stance hip extending: pelvis moves forward over the stance foot
    hip, knee = controller.reference(q, v, q_start, "r", 0.0, 0.4, 0.7, 0.85)
    assert float(hip) == pytest.approx(q_start[3], abs=1e-6)
    assert float(knee) == pytest.approx(q_start[4], abs=1e-6)
    mid = np.array(q_start)
    mid[3], mid[4] = [float(a) for a in controller.reference(q, v, q_start, "r", 0.5, 0.2,
                                                             0.7, 0.85)]
    stance = ankle_relative_to_pelvis(q, "l", 0.441, 0.4428)
    swing = ankle_relative_to_pelvis(mid, "r", 0.441, 0.4428)
    assert float(swing[1]) - float(stance[1]) > 0.03  # ankle lifted above the stance ankle


def test_gains_round_trip():
    gains = Gains(0.7, 0.85, 1500, 150, 1000, 120)
    assert Gains.from_dict(gains.to_dict()) == gains
    assert Gains.from_array(gains.to_array()) == gains
