import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

from pinid import TABLE1, urdf_string
from pinid.conventions import COORDINATES

ROOT = Path(__file__).resolve().parents[1]


def test_pinocchio_model_matches_design(reference_urdf):
    model = pin.buildModelFromUrdf(reference_urdf)
    assert (model.nq, model.nv) == (9, 9)
    assert tuple(model.names[1:]) == COORDINATES
    assert pin.computeTotalMass(model) == pytest.approx(75.0, abs=1e-9)
    by_joint = {model.names[i]: model.inertias[i] for i in range(1, model.njoints)}
    expected = {  # joint carrying the segment: (mass, pitch inertia, COM x, COM z)
        "trunk": (50.85, 3.1777, 0.0, 0.3155),
        "r_hip": (7.5, 0.1522, 0.0, -0.433 * 0.441),
        "r_knee": (3.4875, 0.0624, 0.0, -0.433 * 0.4428),
        "l_ankle": (1.0875, 0.0184, 0.0768, -0.0351),
    }
    for joint, (mass, inertia, com_x, com_z) in expected.items():
        body = by_joint[joint]
        assert body.mass == pytest.approx(mass, rel=5e-3)
        assert body.inertia[1, 1] == pytest.approx(inertia, rel=5e-3)
        assert body.lever[0] == pytest.approx(com_x, rel=5e-3, abs=1e-12)
        assert body.lever[2] == pytest.approx(com_z, rel=5e-3)
    placements = {model.names[i]: model.jointPlacements[i].translation for i in range(1, 10)}
    assert -placements["r_knee"][2] == pytest.approx(0.441, rel=5e-3)
    assert -placements["l_ankle"][2] == pytest.approx(0.4428, rel=5e-3)
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    ankle_z = data.oMi[model.getJointId("r_ankle")].translation[2]
    for side in ("r", "l"):
        heel = data.oMf[model.getFrameId(f"{side}_heel")].translation
        toe = data.oMf[model.getFrameId(f"{side}_toe")].translation
        assert heel[0] == pytest.approx(-0.06, rel=5e-3)
        assert heel[2] - ankle_z == pytest.approx(-0.0702, rel=5e-3)
        assert toe[0] == pytest.approx(0.1636, rel=5e-3)
        assert toe[2] - ankle_z == pytest.approx(-0.0702, rel=5e-3)
    assert np.allclose(data.oMf[model.getFrameId("pelvis")].translation, 0.0)


def test_joint_signs(reference_urdf):
    """Hip flexion: knee forward; knee flexion: ankle back; plantarflexion: toe down."""
    model = pin.buildModelFromUrdf(reference_urdf)
    data = model.createData()

    def point(frame, **angles):
        q = pin.neutral(model)
        for name, value in angles.items():
            q[COORDINATES.index(name)] = value
        pin.framesForwardKinematics(model, data, q)
        return data.oMf[model.getFrameId(frame)].translation

    assert point("r_shank", r_hip=0.3)[0] > 0.1
    assert point("r_foot", r_knee=0.3)[0] < -0.1
    assert point("r_toe", r_ankle=0.3)[2] < point("r_toe")[2] - 0.03
    point("pelvis", trunk=0.3)
    trunk_up = data.oMi[model.getJointId("trunk")].rotation @ np.array([0.0, 0.0, 1.0])
    assert trunk_up[0] > 0.25  # forward lean puts the top of the trunk toward +x
    # Hip angles are relative to the trunk: leaning forward with fixed hip angles swings legs back.
    assert point("r_heel", trunk=0.3)[0] < point("r_heel")[0] - 0.2
    assert point("pelvis", pelvis_x=0.2, pelvis_z=1.0)[[0, 2]] == pytest.approx([0.2, 1.0])


def test_yourdfpy_round_trip(reference_urdf):
    robot = yourdfpy.URDF.load(reference_urdf, build_scene_graph=True, load_meshes=False)
    assert robot.validate()
    assert set(COORDINATES) <= set(robot.actuated_joint_names)
    assert len(robot.robot.links) == 16
    materials = {v.material.name for link in robot.robot.links for v in link.visuals}
    assert {"r", "l", "trunk"} <= materials


def test_urdfdom_check_urdf_accepts(reference_urdf):
    import cmeel

    prefix = Path(cmeel.__file__).resolve().parents[1] / "cmeel.prefix"
    binary = prefix / "bin" / "check_urdf"
    if not binary.exists():
        pytest.skip("cmeel-urdfdom's check_urdf is not installed (install pinid[test])")
    env = dict(os.environ, LD_LIBRARY_PATH=str(prefix / "lib"))
    out = subprocess.run([str(binary), reference_urdf], capture_output=True, text=True, env=env)
    assert out.returncode == 0, out.stderr
    assert "Successfully Parsed XML" in out.stdout


def test_committed_table1_urdfs_are_up_to_date(tmp_path):
    result = subprocess.run([sys.executable, "-P", "-m", "pinid.cli", "urdf", "--table1",
                             "--out-dir", "."], capture_output=True, text=True, cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    for name, participant in TABLE1.items():
        committed = (ROOT / "urdf" / f"{name}.urdf").read_bytes()
        assert committed == (tmp_path / f"{name}.urdf").read_bytes(), f"urdf/{name}.urdf is stale"
        model = pin.buildModelFromUrdf(str(tmp_path / f"{name}.urdf"))
        assert pin.computeTotalMass(model) == pytest.approx(participant.mass_kg, abs=1e-9)
        assert urdf_string(participant).encode() == committed
    assert sorted(p.name for p in (ROOT / "urdf").glob("*.urdf")) == sorted(
        f"{n}.urdf" for n in TABLE1)
