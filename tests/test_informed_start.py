"""The informed start's least squares on constructed data whose gains are known exactly."""

import math

import numpy as np
import pytest

from pinid import Participant
from pinid.controller import SwingController, ankle_relative_to_pelvis, swing_leg_ik
from pinid.conventions import GRAVITY_MPS2
from pinid.errors import InputError
from pinid.identification.informed import (
    PD_FALLBACK,
    backward_velocities,
    estimate_foot_placement,
    estimate_pd_gains,
    informed_gains,
    swing_references,
)
from pinid.model import GaitModel
from pinid.phases import phase_schedule
from pinid.swing_path import default_swing_path
from pinid.trial import GaitEvents, Trial

RATE_HZ = 50.0


@pytest.fixture(scope="module")
def model():
    return GaitModel.from_participant(Participant(1.80, 75.0, "S1", "male"))


def _walk(seconds=4.0, seed=0):
    """Time grid, alternating gait events (0.4-s swings, 1.1-s stride) and a wobbly gait."""
    time_s = np.arange(0.0, seconds + 1e-9, 1 / RATE_HZ)
    events = {"r": GaitEvents(np.arange(0.7, seconds, 1.1), np.arange(0.3, seconds, 1.1)),
              "l": GaitEvents(np.arange(1.25, seconds, 1.1), np.arange(0.85, seconds, 1.1))}
    rng = np.random.default_rng(seed)
    phase = 2 * np.pi * time_s / 1.1
    q = np.zeros((9, len(time_s)))
    q[1] = 0.9
    q[2] = 0.05 + 0.02 * np.sin(phase)
    for side, shift in (("r", 0.0), ("l", np.pi)):
        base = 3 if side == "r" else 6
        q[base] = 0.15 + 0.35 * np.sin(phase + shift) + 0.03 * rng.standard_normal()
        q[base + 1] = 0.5 + 0.4 * np.sin(phase + shift + 1.0) ** 2
        q[base + 2] = 0.1 * np.sin(phase + shift)
    return time_s, events, q


def _lengths(model):
    lengths = model.segment_lengths_m
    return lengths["thigh"], lengths["shank"]


def _place_swing_ankle(model, q, node, side, x, reach_m=0.8):
    """Set the ``side`` hip and knee at ``node`` so that its ankle sits ``x`` ahead of the
    pelvis, ``reach_m`` from it (inside the leg's reach, where the IK is exact)."""
    thigh, shank = _lengths(model)
    assert abs(x) < reach_m
    z = -math.sqrt(reach_m**2 - x**2)
    hip, knee = swing_leg_ik(x, z, q[2, node], thigh, shank)
    base = 3 if side == "r" else 6
    q[base, node], q[base + 1, node] = float(hip), float(knee)


def _pelvis_state(model, q, v, node, stance):
    thigh, shank = _lengths(model)
    x = float(ankle_relative_to_pelvis(q[:, node], stance, thigh, shank)[0])
    step = 1e-7
    ahead = float(ankle_relative_to_pelvis(q[:, node] + step * v[:, node], stance, thigh,
                                           shank)[0])
    return -x, -(ahead - x) / step


def test_heel_strike_placements_made_by_the_law_give_back_p1_p2(model):
    time_s, events, q = _walk()
    v = backward_velocities(q, time_s)
    schedule = phase_schedule(time_s, events)
    p1, p2 = 0.63, 1.07
    omega0 = math.sqrt(GRAVITY_MPS2 / model.leg_length_m)
    for swing in schedule.swings:
        stance = "l" if swing.side == "r" else "r"
        pelvis_x, pelvis_xdot = _pelvis_state(model, q, v, swing.end, stance)
        placement = p1 * pelvis_x + p2 * pelvis_xdot / omega0  # Eq. 3 at Δt = 0
        _place_swing_ankle(model, q, swing.end, swing.side, placement - pelvis_x)
    estimate = estimate_foot_placement(model, schedule, q, v, "heel_strike")
    assert estimate.P1 == pytest.approx(p1, abs=1e-6)
    assert estimate.P2 == pytest.approx(p2, abs=1e-6)
    assert estimate.steps == len(schedule.swings) >= 5 and estimate.residual_rms_m < 1e-6


def test_swing_paths_made_by_the_law_give_back_p1_p2(model):
    time_s, events, q = _walk(seed=1)
    v = backward_velocities(q, time_s)
    schedule = phase_schedule(time_s, events)
    path = default_swing_path()
    p1, p2 = 0.81, 0.74
    leg = model.leg_length_m
    omega0 = math.sqrt(GRAVITY_MPS2 / leg)
    thigh, shank = _lengths(model)
    for swing in schedule.swings:
        stance = "l" if swing.side == "r" else "r"
        x0 = float(ankle_relative_to_pelvis(q[:, swing.start], swing.side, thigh, shank)[0])
        for node in range(swing.start + 1, swing.end + 1):
            tau = (node - swing.start) / (swing.end - swing.start)
            left = (swing.end - node) * schedule.h_s
            pelvis_x, pelvis_xdot = _pelvis_state(model, q, v, node, stance)
            placement = (p1 * pelvis_x + p2 * pelvis_xdot / omega0) * math.exp(omega0 * left)
            then = (pelvis_x * math.cosh(omega0 * left)
                    + pelvis_xdot / omega0 * math.sinh(omega0 * left))
            x = x0 + (placement - then - x0) * path.shape(tau)[0]
            _place_swing_ankle(model, q, node, swing.side, x)
    estimate = estimate_foot_placement(model, schedule, q, v, "path", path)
    assert estimate.P1 == pytest.approx(p1, abs=1e-6)
    assert estimate.P2 == pytest.approx(p2, abs=1e-6)
    assert estimate.rows == int(sum(s.end - s.start for s in schedule.swings))


def _pd_data(model, kp_hip, kd_hip, kp_knee, kd_knee, p1=0.7, p2=0.85):
    time_s, events, q = _walk(seed=2)
    v = backward_velocities(q, time_s)
    schedule = phase_schedule(time_s, events)
    path = default_swing_path()
    reference, rate = swing_references(model, schedule, path, q, v, p1, p2)
    tau = np.zeros((6, len(time_s)))
    for side, row, base in (("r", 0, 3), ("l", 2, 6)):
        on = schedule.swinging[side]
        tau[base - 3, on] = (kp_hip * (reference[row, on] - q[base, on])
                             + kd_hip * (rate[row, on] - v[base, on]))
        tau[base - 2, on] = (kp_knee * (reference[row + 1, on] - q[base + 1, on])
                             + kd_knee * (rate[row + 1, on] - v[base + 1, on]))
    return schedule, path, q, v, tau


def test_swing_references_match_the_controller(model):
    time_s, events, q = _walk(seed=3)
    v = backward_velocities(q, time_s)
    schedule = phase_schedule(time_s, events)
    path = default_swing_path()
    reference, rate = swing_references(model, schedule, path, q, v, 0.7, 0.85)
    thigh, shank = _lengths(model)
    controller = SwingController(thigh, shank, model.leg_length_m, path)
    swing = schedule.swings[1]
    node = (swing.start + swing.end) // 2
    tau = (node - swing.start) / (swing.end - swing.start)
    left = (swing.end - node) * schedule.h_s
    hip, knee = controller.reference(q[:, node], v[:, node], q[:, swing.start], swing.side,
                                     tau, left, 0.7, 0.85)
    rows = (0, 1) if swing.side == "r" else (2, 3)
    assert reference[rows[0], node] == pytest.approx(float(hip), abs=1e-12)
    assert reference[rows[1], node] == pytest.approx(float(knee), abs=1e-12)
    before = controller.reference(q[:, node - 1], v[:, node - 1], q[:, swing.start],
                                  swing.side, tau - 1 / (swing.end - swing.start),
                                  left + schedule.h_s, 0.7, 0.85)
    assert rate[rows[0], node] == pytest.approx((float(hip) - float(before[0])) / schedule.h_s,
                                                abs=1e-9)
    assert not reference[:, ~(schedule.swinging["r"] | schedule.swinging["l"])].any()


def test_pd_torques_made_by_the_law_give_back_the_gains(model):
    schedule, path, q, v, tau = _pd_data(model, 1234.0, 156.0, 789.0, 123.0)
    estimate = estimate_pd_gains(model, schedule, path, q, v, tau, 0.7, 0.85)
    expected = {"Kp_hip": 1234.0, "Kd_hip": 156.0, "Kp_knee": 789.0, "Kd_knee": 123.0}
    for name, value in expected.items():
        assert estimate.gains[name] == pytest.approx(value, rel=1e-6)
        assert not estimate.on_bound[name]
    assert estimate.residual_rms_nm["hip"] < 1e-6 * estimate.torque_rms_nm["hip"]


def test_pd_gains_beyond_a_bound_stop_on_it(model):
    schedule, path, q, v, tau = _pd_data(model, 8000.0, 150.0, 800.0, 40.0)
    from pinid.gains import PAPER_GAIN_BOUNDS

    estimate = estimate_pd_gains(model, schedule, path, q, v, tau, 0.7, 0.85,
                                 gain_bounds=PAPER_GAIN_BOUNDS)
    assert estimate.gains["Kp_hip"] == pytest.approx(5000.0)
    assert estimate.gains["Kd_knee"] == pytest.approx(100.0)
    assert estimate.on_bound["Kp_hip"] and estimate.on_bound["Kd_knee"]
    assert not estimate.on_bound["Kd_hip"]


def test_informed_gains_on_constructed_motion_and_torques(model):
    schedule, path, q, v, tau = _pd_data(model, 1500.0, 200.0, 900.0, 140.0)
    time_s, events, _ = _walk(seed=2)
    trial = Trial(Participant(1.80, 75.0, "S1", "male"), time_s, np.full(len(time_s), 1.2),
                  q.T, events)
    start = informed_gains(trial, model, path, tau=tau, motion=(q, v))
    estimate = estimate_foot_placement(model, schedule, q, v, "path", path)
    assert start.gains.P1 == pytest.approx(np.clip(estimate.P1, -5, 5))
    assert start.summary()["torques"] == "given" and start.pd.nodes > 50
    assert start.diagnostics["pd_fallback"] == []
    # Torques that the tracking errors cannot explain (noise): the fallback replaces the fit.
    noise = np.random.default_rng(5).normal(0.0, 30.0, tau.shape)
    blind = informed_gains(trial, model, path, tau=noise, motion=(q, v))
    assert blind.diagnostics["pd_fallback"] == ["hip", "knee"]
    assert blind.gains.Kp_hip == pytest.approx(PD_FALLBACK["Kp_hip"])
    assert blind.gains.Kd_knee == pytest.approx(PD_FALLBACK["Kd_knee"])
    with pytest.raises(InputError, match="motion"):
        informed_gains(trial, model, path, tau=tau, motion=(q[:, :-1], v[:, :-1]))


def test_too_few_swings_is_an_input_error(model):
    time_s, events, q = _walk(seconds=1.5)
    v = backward_velocities(q, time_s)
    with pytest.raises(InputError, match="swings"):
        estimate_foot_placement(model, phase_schedule(time_s, events), q, v, "heel_strike")
    with pytest.raises(InputError, match="method"):
        estimate_foot_placement(model, phase_schedule(time_s, events), q, v, "decision")
