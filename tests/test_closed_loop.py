"""Piecewise-linear open-loop torques and the torque-rate prior (fast)."""

import casadi as ca
import numpy as np
import pytest

from pinid.closed_loop import knot_basis, masked_torque_rate, phase_change_nodes, torque_knots


@pytest.mark.parametrize(("nodes", "interval"), [(501, 5), (23, 5), (10, 1), (7, 6)])
def test_knot_basis_interpolates_linearly_and_keeps_the_ends(nodes, interval):
    knots = torque_knots(nodes, interval)
    assert knots[0] == 0 and knots[-1] == nodes - 1 and np.all(np.diff(knots) <= interval)
    basis = knot_basis(nodes, interval)
    assert basis.shape == (len(knots), nodes)
    np.testing.assert_allclose(basis.sum(axis=0), 1.0)  # a partition of unity
    line = 3.0 - 0.25 * np.arange(nodes)
    np.testing.assert_allclose(line[knots] @ basis, line, atol=1e-12)  # lines are exact
    np.testing.assert_array_equal(basis[:, knots], np.eye(len(knots)))


def test_phase_changes_add_knots_on_both_sides_of_each_switch():
    active = np.ones((6, 40), bool)
    active[0, 12:21] = False  # right hip under PD from node 12 (toe-off) to 20 (heel strike)
    active[1, 12:21] = False
    breaks = phase_change_nodes(active)
    np.testing.assert_array_equal(breaks, [11, 12, 20, 21])
    knots = torque_knots(40, 5, breaks)
    np.testing.assert_array_equal(knots, [0, 5, 10, 11, 12, 15, 20, 21, 25, 30, 35, 39])
    basis = knot_basis(40, 5, breaks)
    np.testing.assert_array_equal(basis[:, knots], np.eye(len(knots)))
    np.testing.assert_allclose(basis.sum(axis=0), 1.0)
    # a torque with a kink at the heel strike (node 21) is exact only with the phase knots
    kinked = np.where(np.arange(40) < 21, 0.0, np.arange(40) - 21.0)
    np.testing.assert_allclose(kinked[knots] @ basis, kinked, atol=1e-12)
    plain = torque_knots(40, 5)
    assert np.abs(kinked[plain] @ knot_basis(40, 5) - kinked).max() > 0.5
    assert phase_change_nodes(np.ones((6, 9), bool)).size == 0


def test_torque_rate_skips_the_switch_to_pd():
    active = np.ones((6, 6), bool)
    active[0, 3:] = False  # hip 0 switches to PD at node 3
    tau = ca.DM(np.tile(np.arange(6.0) * 1000.0, (6, 1)))  # 1 kN per node at 50 Hz
    rate = np.array(masked_torque_rate(tau, active, 50.0))
    assert rate.shape == (6, 4)
    np.testing.assert_allclose(rate[1:], 50.0)
    np.testing.assert_allclose(rate[0], [50.0, 0.0, 0.0, 0.0])


def _sketched_gait():
    """(time_s, events, q, v) of a 1.6-s sketched gait at 50 Hz: one swing of each leg."""
    from pinid.trial import GaitEvents

    time_s = np.arange(0.0, 1.6 + 1e-9, 0.02)
    events = {"r": GaitEvents(np.array([0.7]), np.array([0.3])),
              "l": GaitEvents(np.array([1.25]), np.array([0.85]))}
    phase = 2 * np.pi * time_s / 1.1
    q = np.zeros((9, len(time_s)))
    q[1], q[3], q[4] = 0.9, 0.15 + 0.35 * np.sin(phase), 0.5 + 0.2 * np.sin(phase)
    q[6], q[7] = 0.15 - 0.35 * np.sin(phase), 0.5 - 0.2 * np.sin(phase)
    return time_s, events, q, np.gradient(q, time_s, axis=1)


def _walking_problem(gains=None, gain_guess=None):
    """A 1.6-s closed loop of a sketched gait (S1), tracking its angles."""
    from pinid import Participant
    from pinid.closed_loop import build_closed_loop_problem
    from pinid.model import GaitModel
    from pinid.phases import phase_schedule
    from pinid.swing_path import default_swing_path

    model = GaitModel.from_participant(Participant(1.80, 75.0, "S1", "male"))
    time_s, events, q, v = _sketched_gait()
    schedule = phase_schedule(time_s, events)
    built = build_closed_loop_problem(
        model, time_s, np.full(len(time_s), 1.2), schedule, default_swing_path(),
        lambda blocks: ca.sumsqr(blocks["q"] - q), q, v, gains=gains, gain_guess=gain_guess)
    return built, schedule


def test_fixed_gains_are_a_parameter_so_starts_share_one_structure():
    from backends.cache import structure_key
    from pinid.gains import Gains

    soft, schedule = _walking_problem(Gains())
    stiff = _walking_problem(Gains(Kp_hip=3000.0, Kd_hip=300.0))[0]
    assert structure_key(soft.nlp) == structure_key(stiff.nlp)
    np.testing.assert_array_equal(stiff.nlp.p_value, Gains(Kp_hip=3000.0, Kd_hip=300.0)
                                  .to_array())
    # The unpacked torques use each problem's own gains: PD torque scales with Kp, Kd.
    x = soft.nlp.x0
    swinging = schedule.swinging["r"]
    pd_soft = soft.unpack(x)["tau_total"][0] - soft.unpack(x)["tau_open"][0]
    pd_stiff = stiff.unpack(x)["tau_total"][0] - stiff.unpack(x)["tau_open"][0]
    assert np.abs(pd_soft[swinging]).max() > 1.0
    np.testing.assert_allclose(pd_soft[~swinging], 0.0)
    assert not np.allclose(pd_soft, pd_stiff)


def test_held_gains_keep_the_identification_structure_and_their_start():
    from backends import get_backend
    from backends.cache import structure_key
    from pinid.gains import Gains
    from pinid.identification.start import held_gains

    start = Gains(Kp_hip=900.0, Kd_knee=120.0)
    free = _walking_problem(gain_guess=Gains())[0]
    held = held_gains(_walking_problem(gain_guess=start)[0])
    assert structure_key(held.nlp) == structure_key(free.nlp)  # one solver for both stages
    index, scale = held.variables.locate("gains")
    np.testing.assert_allclose(held.nlp.lbx[index] * scale, start.to_array())
    np.testing.assert_array_equal(held.nlp.lbx[index], held.nlp.ubx[index])
    others = np.setdiff1d(np.arange(held.nlp.n), index)
    np.testing.assert_array_equal(held.nlp.lbx[others], free.nlp.lbx[others])
    # IPOPT moves everything but the gains
    result = get_backend("ipopt", max_iter=3).solve(held.nlp)
    moved = held.unpack(result.x)
    np.testing.assert_allclose(moved["gains"], start.to_array(), rtol=1e-12)
    assert np.abs(result.x[others] - held.nlp.x0[others]).max() > 1e-6


@pytest.mark.parametrize("free_gains", [True, False])
def test_node_rows_equal_the_transcription_of_the_whole_grid(free_gains):
    """The closed loop's g, built node by node (pinid.closed_loop._separable_rows), equals
    backward-Euler defects of the whole grid driven by the unpacked total torques, and the
    legs' vertical loads from the contact model, at a point away from the guess."""
    from pinid import Participant
    from pinid.closed_loop import build_closed_loop_problem
    from pinid.collocation import backward_euler_defects
    from pinid.conventions import GRAVITY_MPS2
    from pinid.gains import Gains
    from pinid.model import GaitModel
    from pinid.phases import phase_schedule
    from pinid.swing_path import default_swing_path

    model = GaitModel.from_participant(Participant(1.70, 62.0, "F1", "female"))
    time_s, events, q, v = _sketched_gait()
    belt = 1.1 + 0.1 * np.sin(time_s)
    schedule = phase_schedule(time_s, events)
    gains = None if free_gains else Gains(Kp_hip=1500.0, Kd_hip=150.0)
    built = build_closed_loop_problem(
        model, time_s, belt, schedule, default_swing_path(),
        lambda blocks: ca.sumsqr(blocks["q"] - q), q, v, gains=gains,
        gain_guess=Gains(P1=1.3, P2=0.4, Kp_knee=900.0), contact_margin_bw=0.02,
        torque_knot_interval=5)
    x = built.nlp.x0 + 0.01 * np.random.default_rng(4).standard_normal(built.nlp.n)
    p = built.nlp.p_or_empty()
    g = np.array(ca.Function("g", [built.nlp.x] + ([built.nlp.p] if p.size else []),
                             [built.nlp.g])(x, *([p] if p.size else []))).ravel()
    values = built.unpack(x)
    defects = np.array(backward_euler_defects(model, ca.DM(values["q"]), ca.DM(values["v"]),
                                              ca.DM(values["tau_total"]), ca.DM(belt).T,
                                              0.02)).ravel()
    forces = np.array(model.contact_forces.map(len(time_s))(values["q"], values["v"],
                                                            belt[None, :]))
    vertical = forces[1].reshape(len(time_s), 4).T / (model.mass_kg * GRAVITY_MPS2)
    loads = np.concatenate([vertical[0] + vertical[1], vertical[2] + vertical[3]])
    assert np.abs(defects).max() > 1.0  # away from a solution: the rows are not all ~0
    np.testing.assert_allclose(g, np.concatenate([defects, loads]), rtol=1e-9, atol=1e-9)
