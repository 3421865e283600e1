"""planner.search.pep_spatial: the attitude samples follow the Haar measure of the tilt ball (angle CDF
(θ − sin θ)/(T − sin T), isotropic axes, composed with the centre), and on spatial-hinge's Panda with few starts:
the PEP nodes' layout and counts, and the two refusals (goal out of reach; every solution outside the limits or
in collision) naming the key, the reason and the counts; by default the roots are attitude-consistent
(the attitude a straight joint path from the start reaches); the generated residual and the iteration give
the doubles of the CasADi residual and full-batch iteration the search used until generator 14."""
from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import kstest

from planner.scenario_spatial import SphereObstacle, load_spatial_scenario, quaternion_angle
from planner.search.pep import NoPEPError
from planner.search.pep_spatial import find_spatial_peps, sample_attitudes
from planner.validity.spatial import SpatialChecker, allowed_collisions

HINGE = Path(__file__).resolve().parents[3] / "params" / "scenarios" / "spatial_hinge.toml"
ATTITUDES, STARTS = 2, 4


def test_attitude_angles_follow_the_haar_measure_of_the_ball():
    tilt = math.radians(25)
    center = np.array([0.5, 0.5, -0.5, 0.5])
    att = sample_attitudes(center, tilt, 3001, np.random.default_rng(8))
    assert att.shape == (3001, 4) and np.array_equal(att[0], center)
    angles = quaternion_angle(att[1:], center)
    # A uniform rotation's angle has density (1 − cos θ)/π: within the ball, CDF (θ − sin θ)/(T − sin T).
    p = kstest(angles, lambda x: (x - np.sin(x)) / (tilt - math.sin(tilt))).pvalue
    assert p > 1e-3, p
    # The rotation carrying the centre to each sample, δ = c* ⊗ a, has isotropic axes.
    w, v = center[0], -center[1:]
    axes = w * att[1:, 1:] + att[1:, :1] * v + np.cross(v, att[1:, 1:])
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    np.testing.assert_allclose(axes.mean(axis=0), 0.0, atol=0.05)
    np.testing.assert_allclose((axes ** 2).mean(axis=0), 1 / 3, atol=0.03)


def test_the_attitudes_are_the_quaternion_products_with_numpys_cross_to_the_last_bit():
    """The sampler's written-out cross product is np.cross's, product for product."""
    center, tilt = np.array([0.5, 0.5, -0.5, 0.5]), 0.4
    for count in (2, 3, 50):
        got = sample_attitudes(center, tilt, count, np.random.default_rng(count))
        rng = np.random.default_rng(count)
        grid = np.linspace(0.0, tilt, 4001)
        angles = np.interp(rng.random(count - 1), (grid - np.sin(grid)) / (tilt - math.sin(tilt)), grid)
        axes = rng.normal(size=(count - 1, 3))
        axes /= np.linalg.norm(axes, axis=1, keepdims=True)
        delta = np.column_stack([np.cos(angles / 2), np.sin(angles / 2)[:, None] * axes])
        w, v = center[0], center[1:]
        vector = w * delta[:, 1:] + delta[:, :1] * v + np.cross(v, delta[:, 1:])
        assert got[1:, 1:].tobytes() == vector.tobytes()
        assert got[1:, 0].tobytes() == (w * delta[:, 0] - delta[:, 1:] @ v).tobytes()


def test_one_attitude_is_the_centre_alone():
    center = np.array([1.0, 0.0, 0.0, 0.0])
    np.testing.assert_array_equal(sample_attitudes(center, 0.1, 1, np.random.default_rng(0)), center[None])


@pytest.fixture(scope="module")
def hinge():
    from planner.model.spatial import load_spatial_model
    sc = load_spatial_scenario(HINGE)
    sm = load_spatial_model(sc.robot.path)
    e0, q0 = np.array(sc.start.sat_quat), np.array(sc.start.joints)
    com = sm.system_com(e0, q0)
    allowed = allowed_collisions(sc.robot, lambda q: sm.fn["joint_positions"].batch(np.tile(e0, (len(q), 1)), q, com),
                                 samples=300)
    return sc, sm, com, allowed


def test_pep_nodes_are_at_rest_at_the_goal_within_the_tilt(hinge):
    sc, sm, com, allowed = hinge
    checker = SpatialChecker(sc.robot, sc.obstacles, sc.margin, allowed)
    peps = find_spatial_peps(sm.model, sc, checker, com, attitudes=ATTITUDES, starts=STARTS, consistent=False)
    n = sm.model.n
    assert not peps.consistent and peps.attitudes_sampled == ATTITUDES and len(peps.nodes)
    assert peps.nodes.shape[1] == 7 + 2 * n and np.all(peps.nodes[:, 4 + n:] == 0.0)
    # The counts: distinct solutions, of them outside the limits, of the rest in collision; the others are kept.
    assert peps.solutions == len(peps.nodes) + peps.outside_limits + peps.in_collision <= ATTITUDES * STARTS
    for node in peps.nodes:
        e, q = node[:4], node[4:4 + n]
        assert quaternion_angle(e, sc.start.sat_quat) <= sc.goal.satellite_max_tilt + 1e-12
        tip = sm.model.fn["tip_pose"](e, q, com)
        assert np.linalg.norm(tip[:3] - sc.goal.tip_position) < 1e-9
        assert quaternion_angle(tip[3:], sc.goal.tip_quat) < 1e-6
        assert checker.within_limits(q)


def test_consistent_peps_sit_at_the_attitude_the_straight_joint_path_from_the_start_reaches(hinge):
    """The default: each root is a fixed point ε = ε₀ ⊗ δ(q₀, q) (δ the model's attitude_increment along the
    straight joint path), at the goal pose, within the tilt."""
    from planner.spatial.quaternion import quat_mul
    sc, sm, com, allowed = hinge
    checker = SpatialChecker(sc.robot, sc.obstacles, sc.margin, allowed)
    peps = find_spatial_peps(sm.model, sc, checker, com, attitudes=ATTITUDES, starts=STARTS)
    n, e0, q0 = sm.model.n, np.array(sc.start.sat_quat), np.array(sc.start.joints)
    assert peps.consistent and len(peps.nodes) and np.all(peps.nodes[:, 4 + n:] == 0.0)
    for node in peps.nodes:
        e, q = node[:4], node[4:4 + n]
        reached = quat_mul(e0, np.ravel(sm.model.fn["attitude_increment"](q0, q)))
        assert quaternion_angle(e, reached) < 1e-6
        assert quaternion_angle(e, e0) <= sc.goal.satellite_max_tilt
        tip = sm.model.fn["tip_pose"](e, q, com)
        assert np.linalg.norm(tip[:3] - sc.goal.tip_position) < 1e-9
        assert quaternion_angle(tip[3:], sc.goal.tip_quat) < 1e-6


def test_a_goal_out_of_reach_is_refused_as_unreachable(hinge):
    sc, sm, com, allowed = hinge
    far = dataclasses.replace(sc, goal=dataclasses.replace(sc.goal, tip_position=(5.0, 0.0, 0.0)))
    with pytest.raises(NoPEPError) as err:
        find_spatial_peps(sm.model, far, SpatialChecker(sc.robot, [], sc.margin, allowed), com,
                          attitudes=ATTITUDES, starts=STARTS)
    e = err.value
    assert e.reason == "unreachable" and e.key == "goal.tip_position" and str(HINGE.name) in str(e)
    assert (f"no inverse-kinematics solution for {ATTITUDES} satellite attitudes within 10 deg of the start "
            f"({STARTS} starts each)") in str(e)


def test_a_goal_inside_an_obstacle_is_refused_with_the_counts(hinge):
    sc, sm, com, allowed = hinge
    # A sphere around the goal: every solution that is within the limits collides.
    blocked = SpatialChecker(sc.robot, [SphereObstacle(tuple(sc.goal.tip_position), 0.2)], sc.margin, allowed)
    with pytest.raises(NoPEPError) as err:
        find_spatial_peps(sm.model, sc, blocked, com, attitudes=ATTITUDES, starts=STARTS)
    e = err.value
    assert e.reason == "limits+collision" and e.key == "goal.tip_position"
    found = re.search(r"of (\d+) solutions .*, (\d+) are outside the joint limits and (\d+) in collision", str(e))
    assert found, str(e)
    solutions, outside, colliding = map(int, found.groups())
    assert solutions == outside + colliding > 0


def _casadi_residual(model, goal, com):
    """The PEP residual as the search built it with CasADi until generator 14 (the goal and the
    CoM folded in as constants, evaluated by CasADi's virtual machine)."""
    import casadi as ca

    from modelgen.spatial_math import quat_matrix
    e, q = ca.SX.sym("e", 4), ca.SX.sym("q", model.n)
    pose = model.casadi("tip_pose")(e, q, ca.DM(com))
    rotation_error = quat_matrix(pose[3:]) - quat_matrix(ca.DM(goal.tip_quat))
    res = ca.vertcat(pose[:3] - ca.DM(goal.tip_position), ca.vec(rotation_error))
    fn = ca.Function("pep_residual", [e, q], [res, ca.jacobian(res, q)])

    def evaluate(att, qs):
        r, J = fn.map(len(qs))(att.T, qs.T)
        return np.asarray(r).T, np.asarray(J).reshape(12, len(qs), -1).transpose(1, 0, 2)
    return evaluate


def _starts(hinge, count, seed):
    sc, sm, com, allowed = hinge
    checker = SpatialChecker(sc.robot, sc.obstacles, sc.margin, allowed)
    rng = np.random.default_rng(seed)
    att = np.repeat(sample_attitudes(sc.start.sat_quat, sc.goal.satellite_max_tilt, count, rng), 7, axis=0)
    return att, rng.uniform(checker.lower, checker.upper, (len(att), sm.model.n))


def test_the_generated_residual_is_the_casadi_one_to_the_last_bit(hinge):
    from planner.search import pep_spatial as ps
    sc, sm, com, _ = hinge
    att, q = _starts(hinge, 40, 11)
    q = np.r_[q, q + 1e-3]
    att = np.r_[att, att]
    r, J = ps._residual(sm.model, sc.goal, com)(att, q)
    r_ref, J_ref = _casadi_residual(sm.model, sc.goal, com)(att, q)
    assert r.shape == (len(q), 12) and J.shape == (len(q), 12, sm.model.n)
    np.testing.assert_array_equal(r, r_ref)
    np.testing.assert_array_equal(J, J_ref)


def test_the_roots_are_those_of_the_full_batch_casadi_iteration(hinge):
    # Until generator 14 the search evaluated every row at every step, through CasADi.  It now
    # evaluates, and steps, the rows still iterating, in compiled code: the same roots to the last
    # bit.  The steps of both are batch_linalg's (BLAS's @ and solve vary by CPU).
    from planner.search import pep_spatial as ps
    from planner.search.batch_linalg import matmul, solve_spd
    sc, sm, com, _ = hinge
    att, q0 = _starts(hinge, 3, 3)
    evaluate = _casadi_residual(sm.model, sc.goal, com)

    def full_batch(q):
        r, J = evaluate(att, q)
        norm, lam = np.linalg.norm(r, axis=1), np.full(len(q), 1e-3)
        for _ in range(ps.MAX_ITERATIONS):
            active = (norm >= ps.TOLERANCE) & (lam < 1e8)
            if not active.any():
                break
            Jt = np.swapaxes(J, 1, 2)
            A = matmul(Jt, J) + (lam * (1 + np.sum(J * J, axis=(1, 2))))[:, None, None] * np.eye(J.shape[2])
            dq = -solve_spd(A, matmul(Jt, r[..., None]))[..., 0]
            dq *= np.minimum(1.0, ps.MAX_STEP / np.maximum(np.abs(dq).max(axis=1), 1e-300))[:, None]
            trial = np.where(active[:, None], q + dq, q)
            r_t, J_t = evaluate(att, trial)
            n_t = np.linalg.norm(r_t, axis=1)
            better = active & (n_t < norm)
            q = np.where(better[:, None], trial, q)
            r, J, norm = (np.where(better[:, None], r_t, r), np.where(better[:, None, None], J_t, J),
                          np.where(better, n_t, norm))
            lam = np.where(better, np.maximum(lam * 0.1, 1e-16), np.where(active, lam * 10.0, lam))
        return q, norm

    q_ref, n_ref = full_batch(q0)
    q, norm = ps._solve(ps._residual(sm.model, sc.goal, com), att, q0)
    assert (n_ref < ps.TOLERANCE).sum() >= 3 and (n_ref >= ps.TOLERANCE).any()   # both kinds of rows
    np.testing.assert_array_equal(q, q_ref)
    np.testing.assert_array_equal(norm, n_ref)
