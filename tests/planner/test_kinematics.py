"""planner.kinematics on the repository's 3-joint planar model: the satellite angle along a
piecewise-linear joint path against a quadrature of the zero-momentum rate map (and its
non-holonomy: out and back returns, a closed loop does not), its short-path edge cases, and the tip
errors against a goal (Euclidean distance, wrapped angle, the satellite angle carried over)."""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.integrate import quad

from planner.kinematics import TipErrors, satellite_angles, tip_errors
from planner.model import load_model

ROBOT = Path(__file__).resolve().parents[2] / "params" / "robots" / "cbk_pan_planar_3dof.toml"


@pytest.fixture(scope="module")
def model():
    return load_model(ROBOT)


def test_paths_of_no_segment_keep_the_start_angle(model):
    assert satellite_angles(model, 0.25, np.zeros((0, 3))).shape == (0,)
    one = satellite_angles(model, 1, np.array([[0.1, 0.2, 0.3]]))
    assert one.dtype == float and one.tolist() == [1.0]


def test_satellite_angle_is_the_integral_of_the_rate_map_along_each_segment(model):
    q = np.array([[1.2, -1.5, -0.3], [1.0, -1.2, 0.1], [0.6, -1.3, 0.4], [0.7, -0.9, 0.2]])
    got = satellite_angles(model, -0.2, q)
    want = [-0.2]
    for a, b in zip(q[:-1], q[1:]):
        # dΘ/ds = J_s(q(s)) (b − a) on q(s) = a + s (b − a): the zero-momentum rate at joint rates b − a.
        inc, _ = quad(lambda s: float(model.sat_rate(a + s * (b - a), b - a)), 0.0, 1.0, epsabs=1e-14)
        want.append(want[-1] + inc)
    assert got[0] == -0.2
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-11)
    assert abs(got[-1] - got[0]) > 1e-3                         # the satellite really turned


def test_out_and_back_returns_but_a_closed_loop_does_not(model):
    a, b, c = np.array([1.2, -1.5, -0.3]), np.array([0.6, -1.0, 0.3]), np.array([1.4, -0.8, 0.5])
    back = satellite_angles(model, 0.0, np.array([a, b, a]))
    assert back[1] != 0.0 and back[-1] == pytest.approx(0.0, abs=1e-14)
    loop = satellite_angles(model, 0.0, np.array([a, b, c, a]))
    assert abs(loop[-1]) > 1e-4                                 # non-holonomic: the path matters


def test_tip_errors_measure_distance_and_wrapped_angle_against_the_goal(model):
    com = np.array([0.1, -0.05])
    sat, q = 0.3, np.array([1.0, -1.2, 0.4])
    tip = model.tip_pose(sat, q, com)
    # The goal 0.3 m and 0.4 m off (a 0.5 m miss) and a full turn plus 0.2 rad off in angle.
    goal = SimpleNamespace(tip_position=(tip[0] + 0.3, tip[1] - 0.4), tip_angle=tip[2] + 2 * math.pi + 0.2)
    errors = tip_errors(model, com, sat, q.tolist(), goal)
    assert errors.tip_position_error_m == pytest.approx(0.5, abs=1e-12)
    assert errors.tip_angle_error_rad == pytest.approx(0.2, abs=1e-12)
    assert errors.final_satellite_angle_rad == 0.3
    assert all(type(v) is float for v in dataclasses.astuple(errors))
    behind = SimpleNamespace(tip_position=tuple(tip[:2]), tip_angle=tip[2] - 3.0)
    assert tip_errors(model, com, sat, q, behind) == TipErrors(0.0, pytest.approx(3.0, abs=1e-12), 0.3)
    with pytest.raises(dataclasses.FrozenInstanceError):
        errors.tip_angle_error_rad = 0.0
