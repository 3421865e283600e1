"""planner.model.spatial: the probe interface of a compiled spatial model, on the repository's UR5
model (committed in generated/): it refuses a planar model, loads without a rebuild, and each
probe method calls its own generated function (checked through identities between them: ω = J_ω dq,
inverse and forward dynamics, H* and c* inside the inverse dynamics, the CoM reconstruction, the tip
as the last joint position, the node layout of propagate), single and batched."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from modelgen.spatial_spec import SpatialRobot
from planner.model import load_model
from planner.model.spatial import SpatialModel, load_spatial_model

ROBOTS = Path(__file__).resolve().parents[3] / "params" / "robots"


@pytest.fixture(scope="module")
def ur5():
    messages = []
    model = load_spatial_model(ROBOTS / "ur5_servicer_6dof.toml", log=messages.append)
    assert messages == [], messages             # the committed model is current: nothing rebuilt
    return model


def state(model, seed, count=None):
    rng = np.random.default_rng(seed)
    shape = () if count is None else (count,)
    e = rng.normal(size=shape + (4,))
    e /= np.linalg.norm(e, axis=-1, keepdims=True)
    lo, hi = np.array([l.joint_limits for l in model.robot.links]).T
    return e, 0.5 * rng.uniform(lo, hi, shape + (model.n,)), rng.normal(size=shape + (model.n,))


def test_a_planar_model_is_refused_naming_robot_and_kind():
    planar = ROBOTS / "cbk_pan_planar_3dof.toml"
    with pytest.raises(TypeError, match="cbk-pan-planar-3dof is a planar robot, not a spatial one"):
        SpatialModel(load_model(planar))
    with pytest.raises(TypeError, match="not a spatial one"):
        load_spatial_model(planar)


def test_sizes_and_the_wrapped_model(ur5):
    assert isinstance(ur5.robot, SpatialRobot) and ur5.robot is ur5.model.robot and ur5.fn is ur5.model.fn
    assert ur5.n == 6 and ur5.node_size == 7 + 2 * 6


def test_satellite_rate_is_the_rate_map_times_the_joint_rates_single_and_batched(ur5):
    _, q, dq = state(ur5, 1)
    jw = ur5.sat_rate_map(q)
    assert jw.shape == (3, 6)
    np.testing.assert_allclose(ur5.sat_angular_velocity(q, dq), jw @ dq, rtol=1e-13, atol=1e-15)
    _, qs, dqs = state(ur5, 2, count=5)
    omega = ur5.sat_angular_velocity(qs, dqs)
    assert omega.shape == (5, 3)
    np.testing.assert_allclose(omega, np.einsum("kij,kj->ki", ur5.sat_rate_map(qs), dqs), rtol=1e-13, atol=1e-15)


def test_inverse_dynamics_inverts_forward_dynamics_and_holds_h_star_and_c_star(ur5):
    _, q, dq = state(ur5, 3)
    u = np.linspace(-2.0, 3.0, ur5.n)
    ddq = ur5.forward_dynamics(q, dq, u)
    np.testing.assert_allclose(ur5.inverse_dynamics(q, dq, ddq), u, rtol=1e-10, atol=1e-10)
    c = ur5.reduced_coriolis(q, dq)
    np.testing.assert_allclose(ur5.inverse_dynamics(q, dq, np.zeros(ur5.n)), c, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(ur5.inverse_dynamics(q, dq, ddq) - c, ur5.reduced_inertia(q) @ ddq,
                               rtol=1e-10, atol=1e-10)


def test_system_com_round_trips_the_com_reconstruction(ur5):
    e, q, _ = state(ur5, 4)
    com = np.array([0.4, -1.2, 2.0])
    r0 = ur5.sat_position(e, q, com)
    np.testing.assert_allclose(ur5.system_com(e, q, r0), com, atol=1e-14)
    np.testing.assert_allclose(ur5.system_com(e, q) + r0, com, atol=1e-14)    # the satellite at the origin


def test_tip_is_the_last_joint_position_and_the_last_frame(ur5):
    e, q, _ = state(ur5, 5)
    com = np.array([1.0, 2.0, 3.0])
    tip, points, frames = ur5.tip_pose(e, q, com), ur5.joint_positions(e, q, com), ur5.link_frames(e, q, com)
    assert tip.shape == (7,) and points.shape == (ur5.n + 1, 3) and frames.shape == (ur5.n + 2, 12)
    np.testing.assert_allclose(points[-1], tip[:3], atol=1e-14)
    np.testing.assert_allclose(frames[-1, :3], tip[:3], atol=1e-14)
    assert ur5.tip_jacobian(e, q).shape == (6, ur5.n)


def test_propagate_extend_and_attitude_increment_at_zero_time_or_at_rest(ur5):
    e, q, dq = state(ur5, 6)
    node = np.r_[e, q, np.zeros(3), dq]
    still = ur5.propagate(node, np.zeros(ur5.n), 0.0)
    want = np.r_[e, q, ur5.sat_angular_velocity(q, dq), dq]    # ω filled in from dq
    np.testing.assert_allclose(still, np.tile(want, (len(still), 1)), rtol=1e-14, atol=1e-15)
    # At rest at its own seed the extension has no pseudo-velocity: no torque, no motion.
    rest = np.r_[e, q, np.zeros(3 + ur5.n)]
    states, u = ur5.extend_pvm(rest, np.r_[e, q], np.array([0.5, 2.0, 0.3, 1.0, 0.4, 1.0]))
    np.testing.assert_array_equal(u, np.zeros(ur5.n))
    np.testing.assert_allclose(states, np.tile(rest, (len(states), 1)), atol=1e-15)
    np.testing.assert_array_equal(ur5.attitude_increment(q, q), [1.0, 0.0, 0.0, 0.0])
