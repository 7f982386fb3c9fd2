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
