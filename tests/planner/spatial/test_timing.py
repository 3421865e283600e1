"""planner.spatial.timing on the Panda of spatial-hinge, a kinked 7-point joint path: the samples of the
clamped spline through the points, the attitude against a DOP853 integration of ε̇ = ½ ε ⊗ (0, J_ω q̇)
in time, the satellite position keeping the system CoM fixed, the torques as H* q̈ + c*, the scaling
of a timed path with its duration (torques as 1/T², attitudes unchanged), and the torque-limited
knots (uniform where the limits allow, the best round kept where they do not)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from timed_moves import SPATIAL_HINGE, spatial_start

from planner.spatial.quaternion import quat_angle, quat_rate
from planner.spatial.timing import time_parametrise_spatial, torque_limited_spatial


@pytest.fixture(scope="module")
def setup():
    _, model, e0, q0, com = spatial_start(SPATIAL_HINGE)
    q1 = q0 + np.array([0.25, 0.2, -0.2, 0.25, 0.3, -0.2, 0.3])
    mid = 0.5 * (q0 + q1) + np.array([0.15, -0.1, 0.1, 0.1, -0.1, 0.1, 0.1])
    points = np.vstack([np.linspace(q0, mid, 4), np.linspace(mid, q1, 4)[1:]])
    return model, com, e0, points


@pytest.fixture(scope="module")
def traj(setup):
    model, com, e0, points = setup
    return time_parametrise_spatial(model, com, e0, points, 10.0, 20.0)


def test_samples_are_the_clamped_spline_through_the_points(setup, traj):
    model, com, e0, points = setup
    np.testing.assert_allclose(traj.t, np.linspace(0.0, 10.0, 201), atol=1e-15)
    knots = np.linspace(0.0, 10.0, len(points))
    np.testing.assert_allclose(traj.spline(knots), points, atol=1e-14)
    np.testing.assert_allclose(traj.dq[[0, -1]], np.zeros((2, 7)), atol=1e-15)     # at rest at both ends
    np.testing.assert_allclose(traj.q, traj.spline(traj.t), atol=0)
    np.testing.assert_allclose(traj.ddq, traj.spline(traj.t, 2), atol=0)
    np.testing.assert_array_equal(traj.configs, np.column_stack([traj.attitude, traj.q]))
    # ceil(duration x rate) + 1 samples from 0 to the duration; given knots are the spline's.
    other = time_parametrise_spatial(model, com, e0, points, 1.05, 10.0, knots=[0, 0.1, 0.2, 0.5, 0.6, 0.9, 1.05])
    assert len(other.t) == 12 and other.t[-1] == pytest.approx(1.05)
    np.testing.assert_array_equal(other.spline.x, [0, 0.1, 0.2, 0.5, 0.6, 0.9, 1.05])


def test_attitude_integrates_the_zero_momentum_rate_in_time(setup, traj):
    model, _, e0, _ = setup
    jw = model.fn["sat_rate_map"]
    omega = np.array([jw(q) @ dq for q, dq in zip(traj.q, traj.dq)])
    np.testing.assert_allclose(traj.omega, omega, atol=1e-15)
    sol = solve_ivp(lambda t, y: quat_rate(y, jw(traj.spline(t)) @ traj.spline(t, 1)), (0.0, 10.0), e0,
                    method="DOP853", rtol=1e-12, atol=1e-13, t_eval=traj.t)
    ref = sol.y.T / np.linalg.norm(sol.y.T, axis=1, keepdims=True)
    assert quat_angle(ref, traj.attitude).max() < 1e-7
    assert quat_angle(traj.attitude[0], traj.attitude[-1]) > 5e-3       # the satellite turned
    np.testing.assert_allclose(np.linalg.norm(traj.attitude, axis=1), 1.0, atol=1e-14)


def test_satellite_position_keeps_the_system_com_where_it_started(setup, traj):
    model, com, _, _ = setup
    Q = np.ascontiguousarray(np.column_stack([traj.sat_position, traj.attitude, traj.q]))
    np.testing.assert_allclose(model.fn["full_com"].batch(Q), np.tile(com, (len(Q), 1)), atol=1e-12)
    assert np.linalg.norm(traj.sat_position[-1] - traj.sat_position[0]) > 1e-3     # the satellite moved


def test_torques_are_the_reduced_dynamics_along_the_spline(setup, traj):
    model = setup[0]
    inertia, coriolis = model.fn["reduced_inertia"], model.fn["reduced_coriolis"]
    expected = np.array([inertia(q) @ a + np.ravel(coriolis(q, dq)) for q, dq, a in zip(traj.q, traj.dq, traj.ddq)])
    np.testing.assert_allclose(traj.torque, expected, rtol=1e-10, atol=1e-14)


def test_tip_pose_is_the_models_with_sign_continuous_quaternions(setup, traj):
    model, com, _, _ = setup
    assert np.all(np.sum(traj.tip[1:, 3:] * traj.tip[:-1, 3:], axis=1) > 0)
    tip = model.fn["tip_pose"].batch(traj.attitude, traj.q, com)
    np.testing.assert_allclose(traj.tip[:, :3], tip[:, :3], atol=1e-15)
    assert quat_angle(traj.tip[:, 3:], tip[:, 3:]).max() < 1e-7


def test_a_faster_timing_of_the_same_path_scales_torques_as_one_over_t_squared(setup, traj):
    """The same normalised instants (61 samples) at a tenth of the duration: q̇ x 10, q̈ and c* x 100,
    so u x 100; the attitude depends on the path's geometry only, and its RK4 steps are the same."""
    model, com, e0, points = setup
    slow = time_parametrise_spatial(model, com, e0, points, 3.0, 20.0)
    fast = time_parametrise_spatial(model, com, e0, points, 0.3, 200.0)
    assert len(slow.t) == len(fast.t) == 61
    np.testing.assert_allclose(fast.q, slow.q, atol=1e-13)
    np.testing.assert_allclose(fast.torque, 100.0 * slow.torque, rtol=1e-9, atol=1e-12)
    assert quat_angle(fast.attitude, slow.attitude).max() < 1e-12


def test_torque_limited_knots_are_uniform_where_the_limits_allow(setup):
    model, com, e0, points = setup
    limits = np.array([link.max_torque for link in model.robot.links])
    knots, traj, history = torque_limited_spatial(model, com, e0, points, 10.0, 20.0)
    np.testing.assert_allclose(knots, np.linspace(0.0, 10.0, len(points)), atol=1e-15)
    assert history == [pytest.approx(float((np.abs(traj.torque) / limits).max()), rel=1e-12)]
    assert history[0] < 0.95


def test_torque_limited_knots_keep_the_best_round_where_the_duration_is_too_short(setup):
    model, com, e0, points = setup
    limits = np.array([link.max_torque for link in model.robot.links])
    knots, traj, history = torque_limited_spatial(model, com, e0, points, 0.3, 200.0)
    assert history[0] > 0.95 and 1 < len(history) <= 15
    assert min(history) < history[0]                                   # redistributing helped
    assert float((np.abs(traj.torque) / limits).max()) == pytest.approx(min(history), rel=1e-12)
    assert knots[0] == 0.0 and knots[-1] == pytest.approx(0.3) and np.all(np.diff(knots) > 0)
    assert not np.allclose(knots, np.linspace(0.0, 0.3, len(points)))
    assert math.isclose(traj.t[-1], 0.3)
