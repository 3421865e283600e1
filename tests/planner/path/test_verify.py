"""planner.path.verify: the compiled DOP853 integration of the full equations
(modelgen/kernels/verify.c) against SciPy's (planner.path.verify_reference), on timed joint paths."""
from __future__ import annotations

import numpy as np
import pytest
from timed_moves import initial_full_state, planar_start

from planner.path.timing import time_parametrise
from planner.path.verify import judge, simulate_full
from planner.path.verify_kernel import has_verify_kernel, integrate_full, joint_motion_coefficients
from planner.path.verify_reference import integrate_full_scipy, joint_motion


@pytest.fixture(scope="module")
def setup():
    return planar_start()


def _timed(setup, points, duration=10.0):
    sc, model, _, com = setup
    return time_parametrise(model, com, sc.start.sat_angle, points, duration, 100.0)


def _wiggle(q0, count=60):
    """A curved joint path of `count` points (count - 1 spline pieces) from the start."""
    s = np.linspace(0.0, 1.0, count)[:, None]
    return q0 + s * np.array([0.6, -0.5, 0.4]) + 0.15 * np.sin(3 * np.pi * s) * np.array([1.0, 0.5, -1.0])


def test_the_kernel_is_there_and_evaluates_the_reference_motion_as_scipy_does(setup):
    sc, model, q0, _ = setup
    assert has_verify_kernel(model)
    traj = _timed(setup, _wiggle(q0))
    breaks, coeffs = joint_motion_coefficients(traj.spline)
    ppoly = joint_motion(traj.spline)
    np.testing.assert_array_equal(breaks, ppoly.x)
    np.testing.assert_array_equal(coeffs, ppoly.c)


def test_without_knot_stops_the_steps_are_scipys(setup):
    """One spline piece (a smooth torque): the same DOP853 steps, so the same evaluations and the
    same states to rounding."""
    sc, model, q0, _ = setup
    traj = _timed(setup, np.vstack([q0, q0 + [0.5, -0.4, 0.3]]))
    y0 = initial_full_state(traj, model.n)
    ours = integrate_full(model, traj.spline, y0, traj.t, knot_stops=False)
    scipy = integrate_full_scipy(model, traj.spline, y0, traj.t, knot_stops=False)
    assert ours.success and scipy.success
    assert ours.nfev == scipy.nfev and ours.steps >= 5
    np.testing.assert_allclose(ours.Q, scipy.Q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ours.dQ, scipy.dQ, rtol=0, atol=1e-12)


def test_knot_stops_agree_with_scipy_piece_by_piece_and_beat_scipy_across_the_knots(setup):
    sc, model, q0, _ = setup
    traj = _timed(setup, _wiggle(q0))
    y0 = initial_full_state(traj, model.n)
    ours = integrate_full(model, traj.spline, y0, traj.t)
    pieces = integrate_full_scipy(model, traj.spline, y0, traj.t)
    across = integrate_full_scipy(model, traj.spline, y0, traj.t, knot_stops=False)
    assert ours.success and pieces.success and across.success
    assert ours.Q.shape == (len(traj.t), model.n + 3)
    deviation = np.abs(ours.Q - pieces.Q).max()
    assert deviation < 1e-8, deviation
    # Steps across the knots are SciPy's weak point: many more evaluations, a larger global error.
    assert ours.nfev < across.nfev
    assert np.abs(across.Q - pieces.Q).max() > deviation
    # Both follow the plan (the reduction is consistent): joints to the integration error.
    assert np.abs(ours.Q[:, 3:] - traj.q).max() < 1e-7
    assert np.abs(ours.Q[:, 2] - traj.sat_angle).max() < 1e-7


def test_simulate_full_gives_scipys_figures(setup):
    sc, model, q0, com = setup
    traj = _timed(setup, _wiggle(q0, 40), duration=6.0)
    ours = simulate_full(model, com, traj)
    ref = simulate_full(model, com, traj, integrate=integrate_full_scipy)
    assert ours.keys() == ref.keys() and ours["success"] and ref["success"]
    for key in ("max_joint_deviation_rad", "max_sat_angle_deviation_rad", "max_sat_position_deviation_m",
                "final_tip_deviation_m", "max_com_drift_m"):
        assert abs(ours[key] - ref[key]) < 1e-9, (key, ours[key], ref[key])
    # Momentum is conserved to the integration error, a few 1e-9 of its scale in either integration.
    for key, scale in (("max_linear_momentum", "linear_momentum_scale"), ("max_angular_momentum", "momentum_scale")):
        assert ours[scale] == ref[scale] > 0
        assert abs(ours[key] - ref[key]) < 1e-8 * ours[scale], (key, ours[key], ref[key])
    np.testing.assert_allclose(ours["final_tip"], ref["final_tip"], rtol=0, atol=1e-9)
    assert judge(ours) == (True, [])
