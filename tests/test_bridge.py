"""The CasADi Functions of pinid.bridge against numeric Pinocchio, at 1,000 random states."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from pinid import bridge

N_STATES = 1000
TOL = 1e-9


def _link(name: str, mass: float = 0.0, com=(0.0, 0.0, 0.0), inertia=(0.0,) * 6) -> str:
    if mass == 0.0:
        return f'  <link name="{name}"/>\n'
    ixx, iyy, izz, ixy, ixz, iyz = inertia
    return (
        f'  <link name="{name}"><inertial><origin xyz="{com[0]} {com[1]} {com[2]}" rpy="0 0 0"/>'
        f'<mass value="{mass}"/><inertia ixx="{ixx}" iyy="{iyy}" izz="{izz}" ixy="{ixy}" '
        f'ixz="{ixz}" iyz="{iyz}"/></inertial></link>\n'
    )


def _joint(name, kind, parent, child, xyz=(0.0, 0.0, 0.0), axis=None) -> str:
    axis_tag = f'<axis xyz="{axis[0]} {axis[1]} {axis[2]}"/>' if axis else ""
    limit = '<limit lower="-10" upper="10" effort="1e4" velocity="1e3"/>' if kind != "fixed" else ""
    return (
        f'  <joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz[0]} {xyz[1]} {xyz[2]}" rpy="0 0 0"/>{axis_tag}{limit}</joint>\n'
    )


def planar_robot_urdf() -> str:
    """A 9-DoF planar biped in the layout of :mod:`pinid.conventions`, with generic numbers.

    Root: prismatic x, prismatic z, revolute pitch (massless links ``base_x``, ``base_z``) carrying
    the trunk; then right and left hip, knee, ankle (revolute about +-y), heel and toe frames on
    fixed joints. Inertias have off-diagonal terms and the COMs are off-axis so that nothing is
    special-cased by symmetry.
    """
    parts = ['<?xml version="1.0"?>\n<robot name="planar_biped">\n', _link("world")]
    parts += [_link("base_x"), _link("base_z")]
    parts.append(_joint("pelvis_x", "prismatic", "world", "base_x", axis=(1, 0, 0)))
    parts.append(_joint("pelvis_z", "prismatic", "base_x", "base_z", axis=(0, 0, 1)))
    parts.append(_link("trunk", 50.0, (0.01, 0.0, 0.32), (3.2, 3.1, 0.4, 0.01, 0.05, 0.02)))
    parts.append(_joint("trunk", "revolute", "base_z", "trunk", axis=(0, 1, 0)))
    for side, dx in (("r", 0.003), ("l", -0.002)):
        parts.append(
            _link(f"{side}_thigh", 7.5, (0.005, 0.0, -0.19), (0.15, 0.152, 0.03, 0, 0.01, 0))
        )
        parts.append(
            _link(f"{side}_shank", 3.5, (0.0, 0.0, -0.19), (0.06, 0.062, 0.01, 0, 0, 0.001))
        )
        parts.append(
            _link(f"{side}_foot", 1.1, (0.077, 0.0, -0.035), (0.005, 0.018, 0.017, 0, 0, 0))
        )
        parts += [_link(f"{side}_heel"), _link(f"{side}_toe")]
        parts.append(
            _joint(f"{side}_hip", "revolute", "trunk", f"{side}_thigh", (dx, 0.0, 0.0), (0, -1, 0))
        )
        parts.append(
            _joint(
                f"{side}_knee",
                "revolute",
                f"{side}_thigh",
                f"{side}_shank",
                (0.0, 0.0, -0.44),
                (0, 1, 0),
            )
        )
        parts.append(
            _joint(
                f"{side}_ankle",
                "revolute",
                f"{side}_shank",
                f"{side}_foot",
                (0.0, 0.0, -0.443),
                (0, 1, 0),
            )
        )
        parts.append(
            _joint(f"{side}_heel_joint", "fixed", f"{side}_foot", f"{side}_heel", (-0.06, 0, -0.07))
        )
        parts.append(
            _joint(f"{side}_toe_joint", "fixed", f"{side}_foot", f"{side}_toe", (0.164, 0, -0.07))
        )
    parts.append("</robot>\n")
    return "".join(parts)


FRAMES = ("trunk", "r_ankle", "r_heel", "r_toe", "l_heel", "l_toe", "l_knee")


@pytest.fixture(scope="module")
def urdf() -> str:
    return planar_robot_urdf()


@pytest.fixture(scope="module")
def fns(urdf) -> bridge.ModelFunctions:
    return bridge.build_functions(urdf, FRAMES)


@pytest.fixture(scope="module")
def model(urdf) -> pin.Model:
    return pin.buildModelFromXML(urdf)


@pytest.fixture(scope="module")
def states(model):
    rng = np.random.default_rng(20240613)
    q = rng.uniform(-np.pi, np.pi, (N_STATES, model.nq))
    q[:, :2] = rng.uniform(-1.0, 1.0, (N_STATES, 2))
    v = rng.normal(0.0, 2.0, (N_STATES, model.nv))
    a = rng.normal(0.0, 5.0, (N_STATES, model.nv))
    tau = rng.normal(0.0, 50.0, (N_STATES, model.nv))
    return q, v, a, tau


def _mapped(f: ca.Function, *args: np.ndarray) -> list[np.ndarray]:
    """Evaluate ``f`` at N states (rows of each arg) with one mapped call; outputs per state."""
    out = f.map(N_STATES)(*[x.T for x in args])
    out = out if isinstance(out, tuple) else (out,)
    rows = f.size1_out(0)
    return [np.asarray(o).reshape(rows, N_STATES, -1).transpose(1, 0, 2) for o in out]


def _rel(got: np.ndarray, ref: np.ndarray) -> float:
    """Max over states of |got - ref| / (1 + |ref|) (infinity norms per state)."""
    got, ref = got.reshape(N_STATES, -1), ref.reshape(N_STATES, -1)
    return float(np.max(np.abs(got - ref).max(axis=1) / (1.0 + np.abs(ref).max(axis=1))))


ERRORS: dict[str, float] = {}


def _check(name: str, got, ref) -> None:
    err = _rel(np.asarray(got), np.asarray(ref))
    ERRORS[name] = err
    assert err <= TOL, f"{name}: relative error {err:.3e}"


def test_dimensions_and_names(fns, model):
    assert (fns.nq, fns.nv) == (model.nq, model.nv) == (9, 9)
    assert fns.joint_names == tuple(model.names[1:])
    assert fns.frame_names == FRAMES
    assert fns.frame_index("r_heel") == 2
    assert fns.aba.name_in() == ["q", "v", "tau"] and fns.aba.name_out() == ["a"]
    assert fns.rnea.name_in() == ["q", "v", "a"] and fns.rnea.name_out() == ["tau"]
    assert fns.frame_planar_pose.size_out(0) == (3, len(FRAMES))
    assert fns.frame_rotation.size_out(0) == (3, 3 * len(FRAMES))
    assert fns.crba.size_out(0) == (9, 9) and fns.crba.sparsity_out(0).is_dense()


def test_dynamics(fns, model, states):
    q, v, a, tau = states
    data = model.createData()
    aba_ref = np.array([pin.aba(model, data, *x) for x in zip(q, v, tau, strict=True)])
    rnea_ref = np.array([pin.rnea(model, data, *x) for x in zip(q, v, a, strict=True)])
    crba_ref = []
    for qi in q:
        m = pin.crba(model, data, qi).copy()
        crba_ref.append(np.triu(m) + np.triu(m, 1).T)
    (aba_got,) = _mapped(fns.aba, q, v, tau)
    (rnea_got,) = _mapped(fns.rnea, q, v, a)
    (crba_got,) = _mapped(fns.crba, q)
    _check("aba", aba_got[:, :, 0], aba_ref)
    _check("rnea", rnea_got[:, :, 0], rnea_ref)
    _check("crba", crba_got, np.array(crba_ref))
    np.testing.assert_array_equal(crba_got, crba_got.transpose(0, 2, 1))
    # round trip: forward dynamics undoes inverse dynamics
    (round_trip,) = _mapped(fns.aba, q, v, rnea_got[:, :, 0])
    _check("aba(rnea)", round_trip[:, :, 0], a)


def _frame_id(model: pin.Model, name: str) -> int:
    """The bridge's rule: a link (BODY) frame wins over a joint frame of the same name."""
    if model.existFrame(name, pin.BODY):
        return model.getFrameId(name, pin.BODY)
    return model.getFrameId(name)


def test_frames(fns, model, states):
    q, v, _, _ = states
    data = model.createData()
    ids = [_frame_id(model, f) for f in FRAMES]
    p_ref, r_ref, vel_ref = [], [], []
    for qi, vi in zip(q, v, strict=True):
        pin.forwardKinematics(model, data, qi, vi)
        pin.updateFramePlacements(model, data)
        p_ref.append(np.column_stack([data.oMf[i].translation for i in ids]))
        r_ref.append(np.hstack([data.oMf[i].rotation for i in ids]))
        vel_ref.append(
            np.column_stack(
                [pin.getFrameVelocity(model, data, i, pin.LOCAL_WORLD_ALIGNED).vector for i in ids]
            )
        )
    p_ref, r_ref, vel_ref = np.array(p_ref), np.array(r_ref), np.array(vel_ref)
    # framesForwardKinematics gives the same placements
    pin.framesForwardKinematics(model, data, q[-1])
    np.testing.assert_allclose(data.oMf[ids[2]].translation, p_ref[-1][:, 2], atol=1e-14)

    (p_got,) = _mapped(fns.frame_translation, q)
    (r_got,) = _mapped(fns.frame_rotation, q)
    (pose_got,) = _mapped(fns.frame_planar_pose, q)
    (vel_got,) = _mapped(fns.frame_velocity, q, v)
    (pvel_got,) = _mapped(fns.frame_planar_velocity, q, v)
    _check("frame_translation", p_got, p_ref)
    _check("frame_rotation", r_got, r_ref)
    _check("frame_velocity", vel_got, vel_ref)
    _check("frame_planar_velocity", pvel_got, vel_ref[:, [0, 2, 4], :])
    _check("frame_planar_pose[x,z]", pose_got[:, :2], p_ref[:, [0, 2]])
    # pitch: the rotation about +y; for this planar robot R = R_y(pitch) exactly
    pitch = pose_got[:, 2]
    c, s = np.cos(pitch), np.sin(pitch)
    r = r_ref.reshape(N_STATES, 3, len(FRAMES), 3)  # [state, row, frame, col]
    _check("frame_planar_pose[pitch] cos", c, r[:, 0, :, 0])
    _check("frame_planar_pose[pitch] sin", s, r[:, 0, :, 2])
    assert np.all(np.abs(pitch) <= np.pi)
    # trunk pitch is the trunk joint angle (wrapped)
    wrapped = np.angle(np.exp(1j * (pitch[:, 0] - q[:, 2])))
    assert np.max(np.abs(wrapped)) < 1e-12


def test_com_and_energy(fns, model, states):
    q, v, _, _ = states
    data = model.createData()
    com_ref, vcom_ref, t_ref, v_ref = [], [], [], []
    for qi, vi in zip(q, v, strict=True):
        pin.centerOfMass(model, data, qi, vi)
        com_ref.append(data.com[0].copy())
        vcom_ref.append(data.vcom[0].copy())
        t_ref.append(pin.computeKineticEnergy(model, data, qi, vi))
        v_ref.append(pin.computePotentialEnergy(model, data, qi))
    (com_got,) = _mapped(fns.com, q)
    (vcom_got,) = _mapped(fns.com_velocity, q, v)
    (t_got,) = _mapped(fns.kinetic_energy, q, v)
    (v_got,) = _mapped(fns.potential_energy, q)
    _check("com", com_got[:, :, 0], np.array(com_ref))
    _check("com_velocity", vcom_got[:, :, 0], np.array(vcom_ref))
    _check("kinetic_energy", t_got.ravel(), np.array(t_ref))
    _check("potential_energy", v_got.ravel(), np.array(v_ref))
    # T = v' M v / 2
    (m_got,) = _mapped(fns.crba, q)
    _check("kinetic_energy vs crba", t_got.ravel(), 0.5 * np.einsum("ni,nij,nj->n", v, m_got, v))


def test_the_comparison_fails_beyond_its_tolerance():
    """``_check``, behind every comparison above, measures the error relative to 1 + |ref|
    per state, records it, and fails once it exceeds :data:`TOL`."""
    ref = np.linspace(-3.0, 3.0, 4 * N_STATES)
    _check("planted exact", ref.copy(), ref)
    assert ERRORS["planted exact"] == 0.0
    shifted = ref.copy()
    shifted[5] += 0.5 * TOL * (1.0 + np.abs(ref.reshape(N_STATES, -1)[1]).max())
    _check("planted within", shifted, ref)
    assert ERRORS["planted within"] == pytest.approx(0.5 * TOL, rel=1e-6)
    shifted[5] += 2.0 * TOL * (1.0 + np.abs(ref.reshape(N_STATES, -1)[1]).max())
    with pytest.raises(AssertionError, match="planted beyond: relative error"):
        _check("planted beyond", shifted, ref)
    assert ERRORS["planted beyond"] == pytest.approx(2.5 * TOL, rel=1e-6)


def test_build_gives_every_function_for_every_frame(urdf):
    """One build holds the dynamics and a kinematics row per requested frame (its speed is
    ``bench/dynamics.py``'s to measure, not a test's)."""
    fns = bridge.build_functions(urdf, FRAMES)
    assert fns.frame_names == tuple(FRAMES)
    assert fns.frame_translation.size_out(0) == (3, len(FRAMES))
    assert fns.aba.size_out(0) == (9, 1) and fns.crba.size_out(0) == (9, 9)


def test_path_input(urdf, tmp_path):
    path = tmp_path / "robot.urdf"
    path.write_text(urdf)
    fns = bridge.build_functions(path, ["r_toe"])
    assert fns.nq == 9 and fns.frame_names == ("r_toe",)
    assert bridge.build_functions(str(path)).frame_translation.size_out(0) == (3, 0)


def test_unknown_frame(urdf, fns):
    with pytest.raises(bridge.UnknownFrameError) as info:
        bridge.build_functions(urdf, ["r_toe", "nose"])
    assert isinstance(info.value, KeyError)
    message = str(info.value)
    assert "'nose'" in message and "r_heel" in message and "trunk" in message
    with pytest.raises(KeyError):
        fns.frame_index("nose")


@pytest.mark.parametrize(
    "bad",
    [
        "<robot name='x'><link name='a'/><joint name='j' type='revolute'></robot>",
        "<not-a-robot/>",
        "<robot name='x'><link name='a'/><link name='a'/></robot>",
    ],
)
def test_bad_urdf(bad):
    with pytest.raises(bridge.URDFError):
        bridge.build_functions(bad)


def test_missing_file(tmp_path):
    with pytest.raises(bridge.URDFError, match="does not exist"):
        bridge.build_functions(tmp_path / "nope.urdf")
