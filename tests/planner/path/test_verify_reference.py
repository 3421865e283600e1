"""planner.path.verify_reference, the SciPy statement of the verification's integration: the spline's (q, q̇, q̈)
as one piecewise polynomial against the spline's derivatives, the piecewise DOP853 on ODEs with closed-form
solutions (knots inside the span split it, knots outside do not, a blow-up fails with SciPy's message), and the
full equations of Scenario A's robot (at rest nothing moves; a motion conserves momentum; a failed integration
is reported, not raised)."""
from __future__ import annotations

import numpy as np
import pytest
from timed_moves import initial_full_state, planar_start

from planner.path import verify_reference
from planner.path.timing import time_parametrise
from planner.path.verify_reference import integrate_full_scipy, integrate_pieces, joint_motion


@pytest.fixture(scope="module")
def setup():
    _, model, q0, com = planar_start()
    return model, q0, com


def _timed(setup, points, duration=2.0, rate=20.0):
    model, _, com = setup
    return time_parametrise(model, com, 0.0, np.asarray(points), duration, rate)


def test_joint_motion_is_the_spline_and_its_two_derivatives(setup):
    model, q0, _ = setup
    s = np.linspace(0.0, 1.0, 5)[:, None]
    traj = _timed(setup, q0 + s * [0.3, -0.2, 0.4] + 0.1 * np.sin(4 * s) * [1.0, -1.0, 0.0])
    motion = joint_motion(traj.spline)
    t = np.linspace(0.0, 2.0, 41)
    n = model.n
    values = motion(t)
    assert values.shape == (len(t), 3 * n)
    for k in range(3):
        np.testing.assert_allclose(values[:, k * n:(k + 1) * n], traj.spline(t, k), rtol=1e-12, atol=1e-12)


def test_integrate_pieces_solves_decay_and_splits_only_at_inner_knots():
    rates = np.array([1.0, 3.0])
    rhs = lambda t, y: -rates * y              # noqa: E731   y = y0 exp(-rate t)
    y0, t_eval = np.array([1.0, 2.0]), np.linspace(0.0, 2.0, 9)
    ok, message, states, nfev = integrate_pieces(rhs, (), y0, t_eval)
    assert ok and message == "" and states.shape == (9, 2)
    np.testing.assert_array_equal(states[0], y0)
    np.testing.assert_allclose(states, y0 * np.exp(-np.outer(t_eval, rates)), rtol=1e-8)
    # Knots at and beyond the span's ends change nothing; knots inside restart the integration at each.
    outside = integrate_pieces(rhs, (-1.0, 0.0, 2.0, 7.0), y0, t_eval)
    assert outside[3] == nfev and np.array_equal(outside[2], states)
    inside = integrate_pieces(rhs, (0.5, 1.25), y0, t_eval)        # 0.5 is one of the requested times
    assert inside[0] and inside[3] > nfev and inside[2].shape == (9, 2)
    np.testing.assert_allclose(inside[2], y0 * np.exp(-np.outer(t_eval, rates)), rtol=1e-8)


def test_integrate_pieces_reports_a_blow_up():
    # y' = y², y(0) = 1: y = 1 / (1 − t) has no solution past t = 1.
    ok, message, states, nfev = integrate_pieces(lambda t, y: y ** 2, (), [1.0], [0.0, 2.0])
    assert not ok and states is None and nfev > 0
    assert message == "Required step size is less than spacing between numbers."


def test_at_rest_the_full_equations_stay_at_rest(setup):
    model, q0, _ = setup
    traj = _timed(setup, [q0, q0])
    y0 = initial_full_state(traj, model.n)
    motion = integrate_full_scipy(model, traj.spline, y0, traj.t)
    assert motion.success and motion.Q.shape == (len(traj.t), model.n + 3)
    np.testing.assert_allclose(motion.Q, np.broadcast_to(y0[:model.n + 3], motion.Q.shape), atol=1e-14)
    np.testing.assert_allclose(motion.dQ, 0.0, atol=1e-14)


def test_a_motion_conserves_momentum_and_follows_the_plan(setup):
    model, q0, com = setup
    traj = _timed(setup, [q0, q0 + [0.4, -0.3, 0.3]])            # one spline piece: one solve_ivp
    motion = integrate_full_scipy(model, traj.spline, initial_full_state(traj, model.n), traj.t)
    assert motion.success and motion.nfev > 0
    scale = np.abs(traj.dq).max() * sum(link.mass * link.length ** 2 for link in model.robot.links)
    assert np.abs(model.fn["full_momentum"].batch(motion.Q, motion.dQ)).max() < 1e-7 * scale
    np.testing.assert_allclose(model.fn["full_com"].batch(motion.Q), np.broadcast_to(com, (len(traj.t), 2)),
                               atol=1e-9)
    np.testing.assert_allclose(motion.Q[:, 3:], traj.q, atol=1e-7)


def test_a_failed_integration_is_reported(setup, monkeypatch):
    model, q0, _ = setup
    traj = _timed(setup, [q0, q0 + 0.1])
    calls = []

    def failing(rhs, knots, y0, t_eval, rtol, atol):
        calls.append((list(knots), rtol, atol))
        return False, "the step size became too small", None, 17

    monkeypatch.setattr(verify_reference, "integrate_pieces", failing)
    motion = integrate_full_scipy(model, traj.spline, initial_full_state(traj, model.n), traj.t, rtol=1e-9, atol=1e-8,
                                  knot_stops=False)
    assert not motion.success and motion.message == "the step size became too small" and motion.nfev == 17
    assert motion.Q is None and calls == [([], 1e-9, 1e-8)]          # no knot stops: no knots passed
