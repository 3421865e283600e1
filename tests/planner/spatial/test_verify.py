"""planner.spatial.verify: a consistent timed plan (the Panda of spatial-hinge, a straight 4 s joint move)
reproduced on the full (6+n) equations with momentum and CoM conserved; planned satellite positions,
attitudes or joints that the full equations do not follow fail the verification by name; the compiled
integration against SciPy's; the judge against the tolerances of docs/design.md 11.5."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from timed_moves import SPATIAL_HINGE, spatial_move

from planner.spatial.quaternion import quat_angle, quat_mul
from planner.spatial.verify import SPATIAL_TOLERANCES, judge_spatial, simulate_full_spatial


@pytest.fixture(scope="module")
def setup():
    _, model, com, traj = spatial_move(SPATIAL_HINGE, [0.25, 0.2, -0.2, 0.25, 0.3, -0.2, 0.3], 4, 4.0, 25.0)
    return model, com, traj


@pytest.fixture(scope="module")
def figures(setup):
    model, com, traj = setup
    return simulate_full_spatial(model, com, traj)


def test_a_consistent_plan_is_reproduced_and_conserves_momentum_and_the_com(setup, figures):
    model, com, traj = setup
    f = figures
    assert f["success"] and f["rhs_evaluations"] > 0
    for key in ("max_joint_deviation_rad", "max_attitude_deviation_rad", "max_sat_position_deviation_m",
                "final_tip_deviation_m", "final_tip_angle_deviation_rad"):
        assert f[key] < 1e-6, (key, f[key])
    assert f["max_com_drift_m"] < 1e-9 and f["max_quaternion_norm_drift"] < 1e-11
    assert f["max_linear_momentum"] < 1e-7 * f["linear_momentum_scale"]
    assert f["max_angular_momentum"] < 1e-7 * f["momentum_scale"]
    np.testing.assert_allclose(f["final_tip"][:3], traj.tip[-1, :3], atol=1e-6)
    assert quat_angle(np.array(f["final_tip"][3:]), traj.tip[-1, 3:]) < 1e-6
    assert judge_spatial(f) == (True, [])


def test_momentum_scales_are_what_the_arms_own_motion_carries(setup, figures):
    """max |q̇| x arm mass x reach, and x reach² (reach: the farthest joint point from the first)."""
    model, com, traj = setup
    points = model.fn["joint_positions"](traj.attitude[0], traj.q[0], com)
    reach = max(np.linalg.norm(p - points[0]) for p in points)
    mass = sum(link.body.mass for link in model.robot.links)
    rate = np.abs(traj.dq).max()
    assert figures["linear_momentum_scale"] == pytest.approx(rate * mass * reach, rel=1e-12)
    assert figures["momentum_scale"] == pytest.approx(rate * mass * reach ** 2, rel=1e-12)


def _ramp(traj, size):
    """0 at the first sample, ``size`` at the last: the simulation starts where the plan starts."""
    return np.linspace(0.0, 1.0, len(traj.t))[:, None] * size


def test_a_satellite_position_the_equations_do_not_follow_fails_by_name(setup):
    model, com, traj = setup
    bad = dataclasses.replace(traj, sat_position=traj.sat_position + _ramp(traj, np.array([0.002, 0.0, 0.0])))
    f = simulate_full_spatial(model, com, bad)
    assert f["max_sat_position_deviation_m"] == pytest.approx(0.002, abs=1e-6)
    assert judge_spatial(f) == (False, ["max_sat_position_deviation_m 0.002 > 0.001"])


def test_an_attitude_the_equations_do_not_follow_fails_by_name(setup):
    model, com, traj = setup
    angle = _ramp(traj, 0.02)[:, 0]
    turn = np.column_stack([np.cos(angle / 2), np.zeros_like(angle), np.sin(angle / 2), np.zeros_like(angle)])
    bad = dataclasses.replace(traj, attitude=quat_mul(traj.attitude, turn))
    f = simulate_full_spatial(model, com, bad)
    assert f["max_attitude_deviation_rad"] == pytest.approx(0.02, abs=1e-6)
    passed, failures = judge_spatial(f)
    assert passed is False and "max_attitude_deviation_rad 0.02 > 0.01" in failures


def test_joints_the_equations_do_not_follow_fail_by_name(setup):
    model, com, traj = setup
    bad = dataclasses.replace(traj, q=traj.q + _ramp(traj, np.r_[0.0, 0.0, 0.03, 0.0, 0.0, 0.0, 0.0]))
    f = simulate_full_spatial(model, com, bad)
    assert f["max_joint_deviation_rad"] == pytest.approx(0.03, abs=1e-6)
    assert "max_joint_deviation_rad 0.03 > 0.01" in judge_spatial(f)[1]


def _good_figures() -> dict:
    f = {key: 0.5 * limit for key, limit in SPATIAL_TOLERANCES.items()}
    f.update(success=True, max_linear_momentum=1e-9, linear_momentum_scale=1.0, max_angular_momentum=1e-9,
             momentum_scale=1.0)
    return f


def test_the_tolerances_are_the_documented_ones():
    assert SPATIAL_TOLERANCES == {"final_tip_deviation_m": 1e-3, "final_tip_angle_deviation_rad": 1e-3,
                                  "max_joint_deviation_rad": 1e-2, "max_attitude_deviation_rad": 1e-2,
                                  "max_sat_position_deviation_m": 1e-3, "max_com_drift_m": 1e-6}


@pytest.mark.parametrize("key", sorted(SPATIAL_TOLERANCES))
def test_judge_fails_a_figure_just_beyond_its_tolerance(key):
    f = _good_figures()
    assert judge_spatial(f) == (True, [])
    f[key] = SPATIAL_TOLERANCES[key]                    # at the tolerance: passes
    assert judge_spatial(f) == (True, [])
    f[key] = 1.5 * SPATIAL_TOLERANCES[key]
    passed, failures = judge_spatial(f)
    assert passed is False and len(failures) == 1 and failures[0].startswith(f"{key} ")


def test_judge_weighs_the_momenta_against_their_own_scales():
    f = _good_figures()
    f.update(max_angular_momentum=2e-6, momentum_scale=3.0)         # 2e-6 <= 1e-6 x 3
    assert judge_spatial(f) == (True, [])
    f.update(max_linear_momentum=2e-6, linear_momentum_scale=1.0)   # 2e-6 > 1e-6 x 1
    passed, failures = judge_spatial(f)
    assert passed is False and failures == ["max_linear_momentum 2e-06 > 1e-06 x 1"]
    assert judge_spatial({"success": False, "message": "skipped"}) == (None, [])
    assert judge_spatial({"success": False, "message": "step size too small"}) == (False, ["step size too small"])


def test_the_compiled_integration_gives_scipys_figures(setup, figures):
    """The default integrator is the model's compiled DOP853 (verify3d.c); SciPy's, one solve_ivp
    per spline piece with the Python right-hand side, is its oracle: the same figures within the
    integrations' own errors."""
    from planner.path.verify_kernel import has_verify_kernel
    from planner.spatial.verify import integrate_full_spatial_scipy
    model, com, traj = setup
    assert has_verify_kernel(model)
    slow = simulate_full_spatial(model, com, traj, integrate=integrate_full_spatial_scipy)
    for key in ("max_joint_deviation_rad", "max_attitude_deviation_rad", "max_sat_position_deviation_m",
                "final_tip_deviation_m", "final_tip_angle_deviation_rad", "max_com_drift_m"):
        assert abs(figures[key] - slow[key]) < 1e-9, (key, figures[key], slow[key])
    for key, scale in (("max_linear_momentum", "linear_momentum_scale"), ("max_angular_momentum", "momentum_scale")):
        assert figures[key] < 1e-7 * figures[scale] and slow[key] < 1e-7 * slow[scale]
    np.testing.assert_allclose(figures["final_tip"], slow["final_tip"], atol=1e-9)
    assert figures["rhs_evaluations"] > 0 and slow["rhs_evaluations"] > 0
