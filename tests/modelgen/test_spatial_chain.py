"""modelgen.spatial_chain.Chain on a random arm with revolute and prismatic joints, a massive base
branch and a massless spacer (tests/spatial_models.py), evaluated at numbers and checked against a
plain NumPy forward kinematics of the robot's dataclasses (URDF semantics) and finite differences of
it: every body frame and the tip, the quaternion chain of the tip, the system CoM, the zero-momentum
maps J_ω and J_v (the momentum of every body's motion vanishes), the joint-space inertia and the
reduced inertia (kinetic energies), the fixed-base Jacobian, the base solve, and the Newton-Euler
bias (a rigidly accelerated system; the power balance of the velocity terms)."""
from __future__ import annotations

import warnings

import casadi as ca
import numpy as np
import pytest
from models import derivative
from scipy.spatial.transform import Rotation
from spatial_models import write_random_robot

from modelgen.spatial_chain import Chain
from modelgen.spatial_math import quat_matrix
from modelgen.spec import load_robot

H = 1e-3            # step of the fourth-order differences (error ~H⁴ times the fifth derivative)


@pytest.fixture(scope="module")
def arm(tmp_path_factory):
    """(robot, {name: CasADi function of q (and more)}) of the random arm with a prismatic joint 3."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")                         # its URDF names meshes on purpose
        robot = load_robot(write_random_robot(tmp_path_factory.mktemp("arm"), "random-b"))
    n = robot.n
    q, dq, v0, a0, f = ca.SX.sym("q", n), ca.SX.sym("dq", n), ca.SX.sym("v0", 6), ca.SX.sym("a0", 6), ca.SX.sym("f", 6)
    ch = Chain(robot, q)
    bb, bm = ch.bias(v0, dq, a0)
    fn = {
        "frames": ca.Function("frames", [q], [ca.horzcat(*ch.pos), ca.vertcat(*ch.rot)]),
        "tip": ca.Function("tip", [q], [ch.tip, ch.tip_rot, ch.tip_quaternion()]),
        "com": ca.Function("com", [q], [ch.r, ch.total_mass]),
        "maps": ca.Function("maps", [q], [ch.J_v, ch.J_w, ch.Hbm]),
        "inertia": ca.Function("inertia", [q], [ch.joint_inertia(), ch.reduced_inertia()]),
        "jacobian": ca.Function("jacobian", [q], [ch.fixed_base_jacobian(ch.tip)]),
        "base_solve": ca.Function("base_solve", [q, f], [ch.base_solve(f)]),
        "bias": ca.Function("bias", [q, v0, dq, a0], [bb, bm]),
    }
    return robot, fn


def rotation(axis, angle):
    return Rotation.from_rotvec(np.asarray(axis) * angle).as_matrix()


def kinematics(robot, q):
    """Frames (R_k, p_k) of base_link (k = 0) and bodies 1..n in satellite axes, and the tip (R, p)."""
    sat = robot.satellite
    rots, pos = [np.array(sat.mount_rotation)], [np.array(sat.mount_position)]
    for link, qk in zip(robot.links, q):
        r_pre = rots[-1] @ np.array(link.origin_rotation)
        p = pos[-1] + rots[-1] @ np.array(link.origin_position)
        if link.joint_type == "revolute":
            rots.append(r_pre @ rotation(link.axis, qk))
            pos.append(p)
        else:
            rots.append(r_pre)
            pos.append(p + r_pre @ np.array(link.axis) * qk)
    tip = (rots[-1] @ np.array(robot.tip_rotation), pos[-1] + rots[-1] @ np.array(robot.tip_position))
    return rots, pos, tip


def bodies(robot, q):
    """(mass, CoM, rotation, inertia about the CoM in satellite axes) of every rigid part: the satellite
    (its CoM is the origin), the base branch, the links."""
    rots, pos, _ = kinematics(robot, q)
    sat, base = robot.satellite, robot.satellite.base
    out = [(sat.mass, np.zeros(3), np.eye(3), np.array(sat.inertia)),
           (base.mass, pos[0] + rots[0] @ np.array(base.com), rots[0], np.array(base.inertia))]
    for k, link in enumerate(robot.links, start=1):
        b = link.body
        out.append((b.mass, pos[k] + rots[k] @ np.array(b.com), rots[k], np.array(b.inertia)))
    return [(m, c, r, r @ i @ r.T) for m, c, r, i in out]


def vee(w):
    return np.array([w[2, 1], w[0, 2], w[1, 0]])


def body_rates(robot, q, dq):
    """(CoM velocity, angular velocity) of every part when the joints move at dq, the satellite fixed."""
    out = []
    for k in range(len(bodies(robot, q))):
        dc = derivative(lambda s: bodies(robot, q + s * dq)[k][1], H)
        dr = derivative(lambda s: bodies(robot, q + s * dq)[k][2], H)
        out.append((dc, vee(dr @ bodies(robot, q)[k][2].T)))
    return out


def momentum(robot, q, dq, v0, w0):
    """Linear and angular momentum (about the satellite origin, satellite axes) of the whole system."""
    lin, ang = np.zeros(3), np.zeros(3)
    for (m, c, _, i), (dc, w) in zip(bodies(robot, q), body_rates(robot, q, dq)):
        v = v0 + np.cross(w0, c) + dc
        lin += m * v
        ang += m * np.cross(c, v) + i @ (w0 + w)
    return lin, ang


def kinetic(robot, q, dq, v0, w0):
    energy = 0.0
    for (m, c, _, i), (dc, w) in zip(bodies(robot, q), body_rates(robot, q, dq)):
        v, omega = v0 + np.cross(w0, c) + dc, w0 + w
        energy += 0.5 * m * v @ v + 0.5 * omega @ i @ omega
    return energy


def system_inertia(robot, q):
    """H_b: the whole system's 6x6 spatial inertia at the origin, linear part first."""
    parts = bodies(robot, q)
    mass = sum(m for m, *_ in parts)
    h = sum(m * c for m, c, *_ in parts)
    j = sum(i + m * (c @ c * np.eye(3) - np.outer(c, c)) for m, c, _, i in parts)
    sh = np.array([[0, -h[2], h[1]], [h[2], 0, -h[0]], [-h[1], h[0], 0]])
    return np.block([[mass * np.eye(3), -sh], [sh, j]])


def configuration(robot, seed):
    rng = np.random.default_rng(seed)
    lo, hi = np.array([l.joint_limits for l in robot.links]).T
    return lo + (hi - lo) * rng.uniform(0.2, 0.8, robot.n), rng.normal(size=robot.n)


def test_frames_and_tip_are_the_urdf_forward_kinematics(arm):
    robot, fn = arm
    assert [l.joint_type for l in robot.links].count("prismatic") == 1
    q, _ = configuration(robot, 1)
    rots, pos, (tip_rot, tip) = kinematics(robot, q)
    got_pos, got_rot = (x.full() for x in fn["frames"](q))
    np.testing.assert_allclose(got_pos.T, np.array(pos), atol=1e-14)
    np.testing.assert_allclose(got_rot, np.vstack(rots), atol=1e-14)
    p, r, e = (x.full() for x in fn["tip"](q))
    np.testing.assert_allclose(p.ravel(), tip, atol=1e-14)
    np.testing.assert_allclose(r, tip_rot, atol=1e-14)
    # The quaternion chain is a separate product: the same orientation, a unit quaternion.
    assert np.linalg.norm(e) == pytest.approx(1.0, abs=1e-14)
    np.testing.assert_allclose(quat_matrix(ca.DM(e)).full(), tip_rot, atol=1e-14)


def test_system_com_and_total_mass(arm):
    robot, fn = arm
    q, _ = configuration(robot, 2)
    parts = bodies(robot, q)
    mass = sum(m for m, *_ in parts)
    r, total = fn["com"](q)
    assert float(total) == pytest.approx(robot.total_mass, rel=1e-15) and mass == pytest.approx(robot.total_mass)
    np.testing.assert_allclose(r.full().ravel(), sum(m * c for m, c, *_ in parts) / mass, atol=1e-15)


def test_zero_momentum_maps_leave_no_momentum(arm):
    robot, fn = arm
    q, dq = configuration(robot, 3)
    jv, jw, _ = (x.full() for x in fn["maps"](q))
    lin, ang = momentum(robot, q, dq, jv @ dq, jw @ dq)
    scale = sum(m for m, *_ in bodies(robot, q)) * np.abs(dq).max()
    assert np.abs(lin).max() < 1e-10 * scale and np.abs(ang).max() < 1e-10 * scale
    # Without the satellite's reaction the arm's motion does carry momentum (the check can fail).
    assert np.abs(momentum(robot, q, dq, np.zeros(3), np.zeros(3))[1]).max() > 1e-3 * scale


def test_joint_and_reduced_inertia_are_the_kinetic_energies(arm):
    robot, fn = arm
    q, _ = configuration(robot, 4)
    hmm, hstar = (x.full() for x in fn["inertia"](q))
    jv, jw, _ = (x.full() for x in fn["maps"](q))
    rng = np.random.default_rng(5)
    for dq in rng.normal(size=(3, robot.n)):
        fixed = kinetic(robot, q, dq, np.zeros(3), np.zeros(3))
        assert 0.5 * dq @ hmm @ dq == pytest.approx(fixed, rel=1e-9)
        free = kinetic(robot, q, dq, jv @ dq, jw @ dq)
        assert 0.5 * dq @ hstar @ dq == pytest.approx(free, rel=1e-9)
        assert free < fixed                                     # the floating base takes some of it


def test_fixed_base_jacobian_is_the_tip_velocity(arm):
    robot, fn = arm
    q, _ = configuration(robot, 6)
    jac = fn["jacobian"](q).full()
    for j in range(robot.n):
        e = np.eye(robot.n)[j]
        lin = derivative(lambda s: kinematics(robot, q + s * e)[2][1], H)
        dr = derivative(lambda s: kinematics(robot, q + s * e)[2][0], H)
        np.testing.assert_allclose(jac[:3, j], lin, atol=1e-10)
        np.testing.assert_allclose(jac[3:, j], vee(dr @ kinematics(robot, q)[2][0].T), atol=1e-10)


def test_base_solve_inverts_the_system_inertia(arm):
    robot, fn = arm
    q, _ = configuration(robot, 7)
    f = np.random.default_rng(8).normal(size=6)
    x = fn["base_solve"](q, f).full().ravel()
    np.testing.assert_allclose(system_inertia(robot, q) @ x, f, rtol=1e-12, atol=1e-12)


def test_bias_of_a_rigidly_accelerated_system_is_its_inertia_times_the_acceleration(arm):
    robot, fn = arm
    q, _ = configuration(robot, 9)
    a0 = np.random.default_rng(10).normal(size=6)
    bb, bm = (x.full().ravel() for x in fn["bias"](q, np.zeros(6), np.zeros(robot.n), a0))
    np.testing.assert_allclose(bb, system_inertia(robot, q) @ a0, rtol=1e-12, atol=1e-12)
    # Joint j's force is its motion's momentum (the column of H_bm) against a0.
    columns = np.array([np.concatenate(momentum(robot, q, e, np.zeros(3), np.zeros(3))) for e in np.eye(robot.n)])
    np.testing.assert_allclose(bm, columns @ a0, rtol=1e-8, atol=1e-8)


def test_velocity_terms_of_the_fixed_base_balance_the_change_of_kinetic_energy(arm):
    """With the base fixed and no torque, d/dt (½ q̇ᵀ H q̇) = 0, so q̇ᵀ b_m = ½ q̇ᵀ Ḣ q̇."""
    robot, fn = arm
    q, dq = configuration(robot, 11)
    _, bm = (x.full().ravel() for x in fn["bias"](q, np.zeros(6), dq, np.zeros(6)))
    h_dot = derivative(lambda s: fn["inertia"](q + s * dq)[0].full(), H)
    assert dq @ bm == pytest.approx(0.5 * dq @ h_dot @ dq, rel=1e-8)
    assert abs(dq @ bm) > 1e-3                                  # not trivially zero
