"""modelgen.spatial at the unit level, on the CasADi functions of the repository's UR5 robot (built,
not compiled): the function list and settings, the CoM reconstruction shared by sat_position,
system_com and full_com, one tip pose from three outputs (the quaternion chain and the frame
rotations), the node layout (the ω entries ignored and filled in), attitude_increment's identity
and reversal, the PVM extension at rest at its seed, full_forward_dynamics_function in a uniform
field, and the PEP residual against tip_pose and finite differences.  The compiled functions are
tested against Pinocchio, SciPy and finite differences in test_spatial_dynamics.py and
test_spatial_pinocchio.py."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from modelgen.settings import SPATIAL_REFINE_KINDS
from modelgen.spatial import (
    ATTITUDE_STEPS,
    FUNCTION_DOCS,
    NOT_SERIALIZED,
    SETTINGS,
    build_spatial_functions,
    full_forward_dynamics_function,
    node_size,
)
from modelgen.spatial_math import SNAP_BELOW
from modelgen.spec import load_robot

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def ur5():
    robot = load_robot(REPO / "params" / "robots" / "ur5_servicer_6dof.toml")
    funcs = build_spatial_functions(robot)
    return robot, funcs, {f.name()[len(robot.c_name) + 1:]: f for f in funcs}


def call(f, *args):
    out = f(*args)
    return [np.array(o.full()) for o in out] if isinstance(out, tuple) else np.array(out.full())


def matrix(e):
    return Rotation.from_quat([e[1], e[2], e[3], e[0]]).as_matrix()


def state(robot, seed):
    rng = np.random.default_rng(seed)
    e = rng.normal(size=4)
    lo, hi = np.array([l.joint_limits for l in robot.links]).T
    return e / np.linalg.norm(e), rng.uniform(lo, hi) * 0.5, rng.normal(size=robot.n), rng.normal(size=3)


def test_functions_in_documented_order_and_settings(ur5):
    robot, funcs, by_kind = ur5
    assert [f.name() for f in funcs] == [f"{robot.c_name}_{k}" for k in FUNCTION_DOCS]
    assert set(NOT_SERIALIZED) <= set(FUNCTION_DOCS)
    # The three the planner's C calls are MX graphs calling one SX copy of the dynamics; the
    # refinement's compiled block is left out too (the planner derives it from sat_rate_map).
    mx = {k for k, f in by_kind.items() if f.is_a("MXFunction")}
    assert mx == {"propagate", "extend_pvm", "attitude_increment"}
    assert set(NOT_SERIALIZED) == mx | set(SPATIAL_REFINE_KINDS)
    assert SETTINGS == {"attitude_steps": ATTITUDE_STEPS, "snap_below": SNAP_BELOW}
    assert node_size(0) == 7 and node_size(robot.n) == 19          # ε (4), q (6), ω (3), dq (6)
    assert by_kind["propagate"].size1_in(0) == node_size(robot.n) == by_kind["propagate"].size2_out(0)


def test_com_reconstruction_is_shared_by_sat_position_system_com_and_full_com(ur5):
    robot, _, fn = ur5
    e, q, _, com = state(robot, 1)
    r0 = call(fn["sat_position"], e, q, com).ravel()
    offset = call(fn["system_com"], e, q).ravel()
    np.testing.assert_allclose(r0 + offset, com, atol=1e-14)
    np.testing.assert_allclose(call(fn["full_com"], np.r_[r0, e, q]).ravel(), com, atol=1e-14)
    assert np.linalg.norm(offset) > 1e-3                           # the arm does move the CoM


def test_tip_pose_joint_positions_and_link_frames_agree(ur5):
    robot, _, fn = ur5
    e, q, _, com = state(robot, 2)
    tip = call(fn["tip_pose"], e, q, com).ravel()
    points = call(fn["joint_positions"], e, q, com)
    frames = call(fn["link_frames"], e, q, com)
    assert points.shape == (robot.n + 1, 3) and frames.shape == (robot.n + 2, 12)
    np.testing.assert_allclose(points[-1], tip[:3], atol=1e-14)
    np.testing.assert_allclose(frames[1:, :3], points, atol=1e-14)
    np.testing.assert_allclose(frames[-1, 3:].reshape(3, 3), matrix(tip[3:]), atol=1e-13)
    # Row 0 is the satellite: at the reconstructed position, rotated by ε.
    np.testing.assert_allclose(frames[0, :3], call(fn["sat_position"], e, q, com).ravel(), atol=1e-14)
    np.testing.assert_allclose(frames[0, 3:].reshape(3, 3), matrix(e), atol=1e-15)


def test_propagate_ignores_the_nodes_omega_and_fills_it_in(ur5):
    robot, _, fn = ur5
    n = robot.n
    e, q, dq, _ = state(robot, 3)
    node = np.r_[e, q, [5.0, -6.0, 7.0], dq]
    u = np.linspace(-1.0, 1.0, n)
    states = call(fn["propagate"], node, u, 0.2)
    other = node.copy()
    other[4 + n:7 + n] = 0.0
    np.testing.assert_array_equal(call(fn["propagate"], other, u, 0.2), states)
    still = call(fn["propagate"], node, u, 0.0)
    omega = call(fn["sat_angular_velocity"], q, dq).ravel()
    np.testing.assert_allclose(still, np.tile(np.r_[e, q, omega, dq], (len(still), 1)), rtol=1e-15, atol=1e-15)


def test_attitude_increment_of_no_motion_is_the_identity_and_reversing_undoes_it(ur5):
    robot, _, fn = ur5
    _, q0, _, _ = state(robot, 4)
    q1 = q0 + 0.3 * np.random.default_rng(5).normal(size=robot.n)
    np.testing.assert_array_equal(call(fn["attitude_increment"], q0, q0).ravel(), [1.0, 0.0, 0.0, 0.0])
    there = call(fn["attitude_increment"], q0, q1).ravel()
    back = call(fn["attitude_increment"], q1, q0).ravel()
    assert 2 * np.arccos(abs(there[0])) > 1e-3                     # the satellite turned
    # δ(q0 -> q1) then δ(q1 -> q0): the same straight path backwards, up to the RK4 error.
    np.testing.assert_allclose((Rotation.from_matrix(matrix(there)) * Rotation.from_matrix(matrix(back))).as_rotvec(),
                               np.zeros(3), atol=1e-8)


def test_extension_at_rest_at_its_seed_applies_no_torque_and_stays(ur5):
    robot, _, fn = ur5
    n = robot.n
    e, q, _, _ = state(robot, 6)
    node = np.r_[e, q, np.zeros(3 + n)]
    for direction in (1.0, -1.0):
        states, u = call(fn["extend_pvm"], node, np.r_[e, q], [0.5, 3.0, 0.3, direction, 0.4, 1.0])
        np.testing.assert_array_equal(u.ravel(), np.zeros(n))
        np.testing.assert_allclose(states, np.tile(node, (len(states), 1)), atol=1e-15)


def test_full_dynamics_function_in_a_uniform_field_moves_everything_alike(ur5):
    """At rest without torques every body falls with the field g: the satellite's linear acceleration
    in its own axes is R(ε)ᵀ g, its angular acceleration and the joints' are zero."""
    robot, _, fn = ur5
    f = full_forward_dynamics_function(robot)
    assert f.name() == fn["full_forward_dynamics"].name() and f.size1_out(0) == 6 + robot.n
    e, q, _, _ = state(robot, 7)
    g = np.array([0.3, -0.8, 0.5])
    ddq = call(f, np.r_[1.0, 2.0, 3.0, e, q], np.zeros(6 + robot.n), np.zeros(robot.n), g).ravel()
    np.testing.assert_allclose(ddq, np.r_[matrix(e).T @ g, np.zeros(3 + robot.n)], atol=1e-12)


def test_pep_residual_is_the_tip_pose_error_and_its_jacobian(ur5):
    robot, _, fn = ur5
    e, q, _, com = state(robot, 7)
    goal_quat = np.random.default_rng(8).normal(size=4)
    goal_quat /= np.linalg.norm(goal_quat)
    goal_position = np.array([0.3, -0.2, 0.5])
    r, J = call(fn["pep_residual"], e, q, com, goal_position, goal_quat)
    tip = call(fn["tip_pose"], e, q, com).ravel()
    # The position error, then R(tip) - R(goal) column by column (CasADi's vec).
    expect = np.r_[tip[:3] - goal_position, (matrix(tip[3:]) - matrix(goal_quat)).ravel(order="F")]
    np.testing.assert_allclose(r.ravel(), expect, atol=1e-14)
    assert J.shape == (12, robot.n)
    h = 1e-6
    for k in range(robot.n):
        dq = np.zeros(robot.n)
        dq[k] = h
        up, _ = call(fn["pep_residual"], e, q + dq, com, goal_position, goal_quat)
        down, _ = call(fn["pep_residual"], e, q - dq, com, goal_position, goal_quat)
        np.testing.assert_allclose(J[:, k], (up - down).ravel() / (2 * h), atol=1e-8)
    # Zero at the tip's own pose.
    r0, _ = call(fn["pep_residual"], e, q, com, tip[:3], tip[3:])
    np.testing.assert_allclose(r0.ravel(), 0.0, atol=1e-14)
