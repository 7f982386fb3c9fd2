"""GaitModel dynamics: contact, actuation, forward simulation."""

import numpy as np
import pytest

from pinid.contact import ContactParameters
from pinid.errors import InputError
from pinid.model import GaitModel
from pinid.simulate import pd_posture_torque, simulate


@pytest.fixture(scope="module")
def model(reference_urdf):
    return GaitModel.from_urdf(reference_urdf)


def test_residual_and_forward_dynamics_agree(model):
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = rng.uniform(-0.5, 0.5, 9)
        q[1] = model.leg_length_m + rng.uniform(-0.01, 0.02)
        v, tau = rng.uniform(-1, 1, 9), rng.uniform(-100, 100, 6)
        a = np.array(model.forward_dynamics(q, v, tau, 1.2)).ravel()
        residual = np.array(model.residual(q, v, a, tau, 1.2)).ravel()
        assert np.max(np.abs(residual)) < 1e-8


def test_contact_force_law(model):
    q = np.zeros(9)
    q[1] = model.leg_length_m - 0.003  # feet 3 mm into the ground
    forces = np.array(model.contact_forces(q, np.zeros(9), 0.0))
    depth = (np.sqrt(0.003**2 + 0.002**2) + 0.003) / 2
    assert forces[1] == pytest.approx(np.full(4, 1e5 * depth))
    assert forces[0] == pytest.approx(np.zeros(4), abs=1e-9)
    moving_belt = np.array(model.contact_forces(q, np.zeros(9), 1.2))
    assert np.all(moving_belt[0] < -0.99 * moving_belt[1])  # belt drags the feet backward


def test_landing_settles_to_body_weight(model):
    lean = 0.045  # rigid forward lean that puts the centre of mass over the middle of the feet
    posture = np.array([0.0, 0.0, lean, 0.0, 0.0, -lean, 0.0, 0.0, -lean])
    q0 = posture.copy()
    q0[1] = model.leg_length_m * np.cos(lean) + 0.05  # soles 5 cm above the ground
    sim = simulate(model, q0, np.zeros(9), 2.2, pd_posture_torque(posture, 1000, 200),
                   samples=111)
    weight = model.mass_kg * 9.81
    vertical = np.array([np.array(model.contact_forces(q, v, 0.0))[1].sum()
                         for q, v in zip(sim.q, sim.v, strict=True)])
    touchdown_s = sim.time_s[np.argmax(vertical > 0.1 * weight)]
    assert 0.08 < touchdown_s < 0.12  # a 5 cm drop takes 0.10 s
    settled = sim.time_s >= touchdown_s + 1.0
    assert vertical[settled] == pytest.approx(np.full(settled.sum(), weight), rel=0.01)


def test_free_motion_conserves_energy(reference_urdf):
    free = GaitModel.from_urdf(reference_urdf, with_contact=False, gravity=False)
    rng = np.random.default_rng(7)
    q0, v0 = rng.uniform(-0.5, 0.5, 9), rng.uniform(-1.0, 1.0, 9)
    sim = simulate(free, q0, v0, 1.0, samples=11, rtol=1e-11, atol=1e-12)
    energy = np.array([float(free.energy(q, v)) for q, v in zip(sim.q, sim.v, strict=True)])
    assert np.max(np.abs(energy - energy[0])) / energy[0] < 1e-6


def test_bad_input():
    with pytest.raises(InputError, match="urdf"):
        GaitModel.from_urdf("/nonexistent.urdf")
    with pytest.raises(InputError, match="stiffness_npm"):
        ContactParameters(stiffness_npm=-1)


def test_model_is_a_value_built_in_memory_and_pickled_by_its_xml(reference_participant,
                                                                  reference_urdf):
    import pickle

    from pinid.urdf import urdf_string

    model = GaitModel.from_participant(reference_participant)
    assert model.urdf_xml == urdf_string(reference_participant)
    from_file = GaitModel.from_urdf(reference_urdf)
    assert from_file.urdf_xml == model.urdf_xml
    copy = pickle.loads(pickle.dumps(model))
    assert copy.urdf_xml == model.urdf_xml and copy.contact == model.contact
    q, v = np.linspace(-0.2, 0.3, 9), np.linspace(0.5, -0.5, 9)
    tau = np.linspace(-10.0, 10.0, 6)
    np.testing.assert_allclose(np.array(copy.forward_dynamics(q, v, tau, 1.2)),
                               np.array(model.forward_dynamics(q, v, tau, 1.2)), rtol=1e-12)
    assert len(pickle.dumps(model)) < 2 * len(model.urdf_xml)
