"""planner.path.verify_kernel, the compiled DOP853 integration of the full equations on Scenario A's robot: which
models have it, the spline's (q, q̇, q̈) coefficients against the spline's own derivatives, the arguments it
refuses, a trajectory at rest that stays at rest, momentum and CoM conserved along a moving one, states at the
requested times only, and the step limit's failure.  (Agreement with SciPy's integration is test_verify.py's.)"""
from __future__ import annotations

import ctypes
import dataclasses

import numpy as np
import pytest
from scipy.interpolate import PPoly
from timed_moves import initial_full_state, planar_start

from planner.path import verify_kernel
from planner.path.timing import time_parametrise
from planner.path.verify_kernel import FullMotion, has_verify_kernel, integrate_full, joint_motion_coefficients


@pytest.fixture(scope="module")
def setup():
    _, model, q0, com = planar_start()
    return model, q0, com


def _timed(setup, points, duration=3.0, rate=20.0):
    model, q0, com = setup
    return time_parametrise(model, com, 0.0, np.asarray(points), duration, rate)


def test_only_a_library_with_the_integrator_has_the_kernel(setup):
    model = setup[0]
    assert has_verify_kernel(model)
    assert not has_verify_kernel(dataclasses.replace(model, lib=None))
    # A library without the symbol (this process's own): ctypes answers AttributeError.
    assert not has_verify_kernel(dataclasses.replace(model, lib=ctypes.CDLL(None)))


def test_the_coefficients_evaluate_to_the_splines_derivatives(setup):
    model, q0, _ = setup
    s = np.linspace(0, 1, 6)[:, None]
    traj = _timed(setup, q0 + s * [0.3, -0.2, 0.4] + 0.1 * np.sin(3 * s) * [1.0, 0.0, -1.0])      # 5 pieces
    breaks, coeffs = joint_motion_coefficients(traj.spline)
    n = model.n
    assert coeffs.shape == (4, 5, 3 * n) and coeffs.flags.c_contiguous and breaks.flags.c_contiguous
    t = np.linspace(0.0, 3.0, 37)
    values = PPoly(coeffs, breaks)(t)
    for k in range(3):                       # q, q̇, q̈ side by side
        np.testing.assert_allclose(values[:, k * n:(k + 1) * n], traj.spline(t, k), rtol=1e-12, atol=1e-12)


def test_bad_arguments_are_refused(setup):
    model, q0, _ = setup
    traj = _timed(setup, [q0, q0 + 0.1])
    y0 = initial_full_state(traj, model.n)
    for bad_y0, t_eval in ((y0[:-1], traj.t), (y0, traj.t[::-1]), (y0, np.zeros(0)), (y0, traj.t[None, :])):
        with pytest.raises(ValueError, match=f"y0 of {2 * (3 + model.n)} numbers \\(Q, dQ\\) and increasing t_eval"):
            integrate_full(model, traj.spline, bad_y0, t_eval)


def test_a_trajectory_at_rest_stays_at_rest(setup):
    model, q0, _ = setup
    traj = _timed(setup, [q0, q0, q0])
    y0 = initial_full_state(traj, model.n)
    motion = integrate_full(model, traj.spline, y0, traj.t)
    assert motion.success and motion.message == "" and motion.Q.shape == motion.dQ.shape == (len(traj.t), model.n + 3)
    # No torque, no field: nothing moves.
    np.testing.assert_allclose(motion.Q, np.broadcast_to(y0[:model.n + 3], motion.Q.shape), rtol=0, atol=1e-14)
    np.testing.assert_allclose(motion.dQ, 0.0, atol=1e-14)


def test_momentum_and_the_system_com_are_conserved_along_a_motion(setup):
    model, q0, com = setup
    traj = _timed(setup, [q0, q0 + [0.5, -0.4, 0.3], q0 + [0.2, 0.1, 0.4]])
    y0 = initial_full_state(traj, model.n)
    t_eval = traj.t[::6]
    motion = integrate_full(model, traj.spline, y0, t_eval)
    assert motion.success and len(motion.Q) == len(t_eval) and motion.steps > 0 and motion.nfev > motion.steps
    np.testing.assert_array_equal(motion.Q[0], y0[:model.n + 3])          # the first requested time is y0's
    # Started at rest, with internal torques only: P = L = 0 and the CoM fixed, to the integration error.
    scale = np.abs(traj.dq).max() * sum(link.mass * link.length ** 2 for link in model.robot.links)
    momentum = model.fn["full_momentum"].batch(motion.Q, motion.dQ)
    assert np.abs(momentum).max() < 1e-7 * scale
    np.testing.assert_allclose(model.fn["full_com"].batch(motion.Q), np.broadcast_to(com, (len(t_eval), 2)),
                               atol=1e-9)
    # The joints move as planned (the reduced inverse dynamics drive the full equations along the spline).
    np.testing.assert_allclose(motion.Q[:, 3:], traj.spline(t_eval), atol=1e-7)


def test_the_step_limit_ends_the_integration_with_a_message(setup, monkeypatch):
    model, q0, _ = setup
    traj = _timed(setup, [q0, q0 + [0.5, -0.4, 0.3]])
    monkeypatch.setattr(verify_kernel, "MAX_STEPS", 3)
    motion = integrate_full(model, traj.spline, initial_full_state(traj, model.n), traj.t)
    assert motion == FullMotion(False, motion.message, nfev=motion.nfev, steps=3, rejected=motion.rejected)
    assert motion.message == "more than 3 steps" and motion.nfev > 0      # the limit in force, not the default


def test_a_relative_tolerance_below_100_eps_is_raised_to_it(setup):
    """As SciPy's solve_ivp does: rtol 1e-20 integrates exactly as rtol = 100 eps (and in as many steps)."""
    model, q0, _ = setup
    traj = _timed(setup, [q0, q0 + [0.2, -0.1, 0.1]])
    y0 = initial_full_state(traj, model.n)
    tiny = integrate_full(model, traj.spline, y0, traj.t, rtol=1e-20, atol=1e-10)
    floor = integrate_full(model, traj.spline, y0, traj.t, rtol=100 * np.finfo(float).eps, atol=1e-10)
    assert tiny.success and tiny.steps == floor.steps and np.array_equal(tiny.Q, floor.Q)
    assert verify_kernel.MIN_RTOL == 100 * np.finfo(float).eps
