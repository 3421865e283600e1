"""planner.path.timing: knot times that keep the torque limits (torque_limited_knots)."""
from __future__ import annotations

import numpy as np
from timed_moves import planar_start

from planner.path.timing import time_parametrise, torque_limited_knots


def test_torque_limited_knots_bring_a_corner_within_the_limits():
    sc, model, q0, com = planar_start()
    # A sharp corner in joint space, traversed in 30 s with uniform knots: a torque spike.
    s = np.linspace(0.0, 1.0, 101)[:, None]
    leg1, leg2 = q0 + s[:51] * np.array([0.8, 0.0, 0.0]), q0 + [0.8, 0.0, 0.0] + s[1:51] * np.array([0.0, -0.8, 0.0])
    points = np.vstack([leg1, leg2])
    limits = np.array([link.max_torque for link in model.robot.links])
    uniform = time_parametrise(model, com, 0.0, points, sc.duration, 100.0)
    before = (np.abs(uniform.torque) / limits).max()
    knots, traj, history = torque_limited_knots(model, com, 0.0, points, sc.duration, 100.0)
    after = (np.abs(traj.torque) / limits).max()
    assert before > 1.5 and after <= 1.0 and history[0] == before and history[-1] == after
    assert knots[0] == 0.0 and knots[-1] == sc.duration and np.all(np.diff(knots) > 0)
    # Same geometry: the spline passes through the same points, only later or earlier.
    assert np.allclose(traj.spline(knots), points, atol=1e-12)
    assert np.allclose(traj.q[[0, -1]], points[[0, -1]], atol=1e-12)


def test_knots_stay_uniform_when_the_limits_are_kept():
    sc, model, q0, com = planar_start()
    points = q0 + np.linspace(0.0, 1.0, 50)[:, None] * np.array([0.2, -0.1, 0.1])
    knots, _, history = torque_limited_knots(model, com, 0.0, points, sc.duration, 100.0)
    assert len(history) == 1 and history[0] <= 0.95
    assert np.allclose(knots, np.linspace(0.0, sc.duration, len(points)))
