"""modelgen.nlp_blocks: the derivatives a refinement block needs (patterns by hand), the
satellite-angle and separation blocks compiled into planar models and the attitude block compiled
into spatial ones: the same doubles as the SX functions the planner would otherwise evaluate,
residuals that mean what they say (the model's own sat_angle_increment; the moving points' and
corners' signed distances to a line; one RK4 step of the attitude kinematics, close to the
model's own attitude_increment), and derivatives that agree with finite differences."""
from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from modelgen.nlp_blocks import (
    OBSTACLE_CORNERS,
    block_derivatives,
    satellite_angle_residual,
    satellite_corners,
    separation_kind_names,
    separation_kinds,
    separation_residual,
    spatial_attitude_residual,
)
from modelgen.settings import REFINE_KINDS, SPATIAL_REFINE_KINDS

REPO = Path(__file__).resolve().parents[2]


def test_the_patterns_of_a_hand_made_block():
    z, p = ca.SX.sym("z", 3), ca.SX.sym("p", 1)
    fn = ca.Function("f", [z, p], [ca.vertcat(z[0] * z[1], p[0] * ca.sin(z[2]))])
    d = block_derivatives(fn)
    # r0 = z0 z1 depends on z0, z1; r1 = p sin z2 on z2: three Jacobian nonzeros.
    assert sorted(zip(*d.jacobian_pattern)) == [(0, 0), (0, 1), (1, 2)]
    # l0 z0 z1 + l1 p sin z2: upper triangle nonzeros (0, 1) and (2, 2).
    assert sorted(zip(*d.hessian_pattern)) == [(0, 1), (2, 2)]
    jac = np.asarray(d.jacobian([2.0, 3.0, 0.5], [4.0])).ravel()
    want = {(0, 0): 3.0, (0, 1): 2.0, (1, 2): 4.0 * np.cos(0.5)}
    assert np.allclose(jac, [want[rc] for rc in zip(*d.jacobian_pattern)], rtol=0, atol=1e-15)
    hess = np.asarray(d.hessian([2.0, 3.0, 0.5], [4.0], [5.0, 7.0])).ravel()
    want = {(0, 1): 5.0, (2, 2): -7.0 * 4.0 * np.sin(0.5)}
    assert np.allclose(hess, [want[rc] for rc in zip(*d.hessian_pattern)], rtol=0, atol=1e-14)
    without = block_derivatives(fn, curvature=False)
    assert without.hessian is None and without.hessian_pattern == ([], [])


@pytest.fixture(scope="module")
def planar():
    from planner.model import load_model
    return load_model(REPO / "params" / "robots" / "servicer_planar_4dof.toml")


def random_z(model, count, seed):
    rng = np.random.default_rng(seed)
    n = model.n
    q0 = rng.uniform(-1.5, 1.5, (count, n))
    q1 = q0 + rng.uniform(-0.2, 0.2, (count, n))
    return np.column_stack([q0, rng.uniform(-3, 3, count), q1, rng.uniform(-3, 3, count)])


def test_the_compiled_block_computes_the_doubles_of_the_symbolic_one(planar):
    n = planar.n
    fn = satellite_angle_residual(planar.casadi("sat_angle_increment"), n)
    d = block_derivatives(fn)
    z = random_z(planar, 40, 1)
    lam = np.random.default_rng(2).normal(size=40)
    residual, jacobian, hessian = (planar.fn[k] for k in REFINE_KINDS)
    none = np.zeros(0)
    for k in range(len(z)):
        assert residual(z[k]) == float(fn(z[k], none))
        assert np.array_equal(jacobian(z[k]), np.asarray(d.jacobian(z[k], none)).ravel())
        assert np.array_equal(hessian(z[k], lam[k]), np.asarray(d.hessian(z[k], none, lam[k])).ravel())
    # The batch wrapper, as the NLP calls it: every instance in one call.
    assert np.array_equal(hessian.batch(z, lam), np.array([hessian(z[k], lam[k]) for k in range(len(z))]))


def test_the_residual_is_the_models_own_satellite_angle_step(planar):
    n = planar.n
    z = random_z(planar, 20, 3)
    increment = planar.fn["sat_angle_increment"].batch(z[:, :n], z[:, n + 1:2 * n + 1])
    want = z[:, 2 * n + 1] - z[:, n] - increment
    assert np.allclose(planar.fn["refine_sat_angle"].batch(z), want, rtol=0, atol=1e-15)


def test_the_compiled_derivatives_agree_with_finite_differences(planar):
    n = planar.n
    fn = satellite_angle_residual(planar.casadi("sat_angle_increment"), n)
    d = block_derivatives(fn)
    rows, cols = (np.asarray(v) for v in d.jacobian_pattern)
    hr, hc = (np.asarray(v) for v in d.hessian_pattern)
    residual, jacobian, hessian = (planar.fn[k] for k in REFINE_KINDS)
    z0 = random_z(planar, 1, 4)[0]
    h = 1e-6
    dense_jac = np.zeros(len(z0))
    dense_jac[cols] = jacobian(z0)
    hess_triu = np.zeros((len(z0), len(z0)))
    hess_triu[hr, hc] = hessian(z0, 1.0)
    hess = hess_triu + np.triu(hess_triu, 1).T
    for i in range(len(z0)):
        e = np.zeros(len(z0))
        e[i] = h
        fd = (residual(z0 + e) - residual(z0 - e)) / (2 * h)
        assert abs(fd - dense_jac[i]) < 1e-8, i
        col_plus, col_minus = np.zeros(len(z0)), np.zeros(len(z0))
        col_plus[cols], col_minus[cols] = jacobian(z0 + e), jacobian(z0 - e)
        col = (col_plus - col_minus) / (2 * h)
        assert np.allclose(col, hess[:, i], rtol=0, atol=1e-6), i
    assert set(rows) == {0}
    # Θ enters linearly: no Hessian entry involves Θ_k or Θ_k+1.
    assert not {n, 2 * n + 1} & (set(hr) | set(hc))


# --------------------------------------------------------------------------------------------
# Separation blocks.

def _separation(model, kind):
    return separation_residual(model.casadi("joint_positions"), [link.length for link in model.robot.links],
                               model.robot.satellite.size, kind)


def random_separation_inputs(model, kind, count, seed):
    """z = (q_k, Θ_k, q_k+1, Θ_k+1, α, b) and p = (half width, CoM[, an obstacle's corners])."""
    rng = np.random.default_rng(seed)
    z = np.column_stack([random_z(model, count, seed), rng.uniform(-np.pi, np.pi, count), rng.normal(size=count)])
    corners = 2 * OBSTACLE_CORNERS if kind.endswith("_obstacle") else 0
    p = np.column_stack([rng.uniform(0, 0.01, count), rng.normal(size=(count, 2)),
                         rng.uniform(-2, 2, (count, corners))])
    return z, p


def test_a_model_has_a_separation_block_per_kind_of_the_checkers_pairs(planar):
    # Four joints: links 1-4 and the satellite against obstacles, links 2-4 against the
    # satellite, links 3 and 4 against link 1 and link 4 against link 2.
    assert separation_kinds(4) == ["link1_obstacle", "link2_obstacle", "link3_obstacle", "link4_obstacle",
                                   "satellite_obstacle", "link2_satellite", "link3_satellite", "link4_satellite",
                                   "link3_link1", "link4_link1", "link4_link2"]
    for kind in separation_kinds(planar.n):
        assert all(name in planar.fn for name in separation_kind_names(kind))


@pytest.mark.parametrize("kind", separation_kinds(4))
def test_the_compiled_separation_block_computes_the_doubles_of_the_symbolic_one(planar, kind):
    fn = _separation(planar, kind)
    d = block_derivatives(fn)
    z, p = random_separation_inputs(planar, kind, 30, 5)
    lam = np.random.default_rng(6).uniform(0, 1, (30, fn.size1_out(0)))
    residual, jacobian, hessian = (planar.fn[k] for k in separation_kind_names(kind))
    for k in range(len(z)):
        assert np.array_equal(residual(z[k], p[k]), np.asarray(fn(z[k], p[k])).ravel())
        assert np.array_equal(jacobian(z[k], p[k]), np.asarray(d.jacobian(z[k], p[k])).ravel())
        assert np.array_equal(hessian(z[k], p[k], lam[k]), np.asarray(d.hessian(z[k], p[k], lam[k])).ravel())


def _frame_points(model, kind, sat, q, com):
    """The moving points of a pair kind and the fixed corners, in the fixed body's frame, from
    the model's compiled joint positions (independent of moving_groups)."""
    pts = model.joint_positions(sat, q, com)                            # satellite CoM, joints, tip

    def rot(a):
        return np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])

    moving, fixed = kind.split("_")
    i = int(moving[4:]) if moving.startswith("link") else None
    if fixed == "obstacle":
        if i is None:
            return pts[0] + satellite_corners(model.robot.satellite.size) @ rot(sat).T, None
        return pts[[i, i + 1]], None
    if fixed == "satellite":
        return (pts[[i, i + 1]] - pts[0]) @ rot(sat), satellite_corners(model.robot.satellite.size)
    j = int(fixed[4:])
    segment = np.array([[0.0, 0.0], [model.robot.links[j - 1].length, 0.0]])
    return (pts[[i, i + 1]] - pts[j]) @ rot(sat + q[:j].sum()), segment


@pytest.mark.parametrize("kind", ["link1_obstacle", "satellite_obstacle", "link2_satellite", "link4_link1"])
def test_the_separation_residual_is_each_points_signed_distance_to_the_slab(planar, kind):
    """Moving points at both waypoints: n·x − b + hw; fixed corners: b − n·x + hw (n = (cos α, sin α))."""
    n = planar.n
    fn = _separation(planar, kind)
    z, p = random_separation_inputs(planar, kind, 10, 7)
    for zk, pk in zip(z, p):
        hw, com = pk[0], pk[1:3]
        a, b = zk[-2], zk[-1]
        normal = np.array([np.cos(a), np.sin(a)])
        m0, fixed = _frame_points(planar, kind, zk[n], zk[:n], com)
        m1, _ = _frame_points(planar, kind, zk[2 * n + 1], zk[n + 1:2 * n + 1], com)
        if fixed is None:
            fixed = pk[3:].reshape(2, OBSTACLE_CORNERS).T
        want = np.concatenate([np.vstack([m0, m1]) @ normal - b + hw, b - fixed @ normal + hw])
        np.testing.assert_allclose(np.asarray(fn(zk, pk)).ravel(), want, rtol=0, atol=1e-12)


def test_the_compiled_separation_derivatives_agree_with_finite_differences(planar):
    kind = "link4_link2"
    fn = _separation(planar, kind)
    d = block_derivatives(fn)
    residual, jacobian, hessian = (planar.fn[k] for k in separation_kind_names(kind))
    z, p = random_separation_inputs(planar, kind, 1, 8)
    z0, p0 = z[0], p[0]
    m = fn.size1_out(0)
    lam = np.random.default_rng(9).uniform(0, 1, m)
    rows, cols = (np.asarray(v) for v in d.jacobian_pattern)
    hr, hc = (np.asarray(v) for v in d.hessian_pattern)

    def dense_jacobian(zz):
        out = np.zeros((m, len(z0)))
        out[rows, cols] = jacobian(zz, p0)
        return out

    hess_triu = np.zeros((len(z0), len(z0)))
    hess_triu[hr, hc] = hessian(z0, p0, lam)
    hess = hess_triu + np.triu(hess_triu, 1).T
    h = 1e-6
    for i in range(len(z0)):
        e = np.zeros(len(z0))
        e[i] = h
        fd = (residual(z0 + e, p0) - residual(z0 - e, p0)) / (2 * h)
        np.testing.assert_allclose(dense_jacobian(z0)[:, i], fd, rtol=0, atol=1e-8)
        fd2 = lam @ (dense_jacobian(z0 + e) - dense_jacobian(z0 - e)) / (2 * h)
        np.testing.assert_allclose(hess[:, i], fd2, rtol=0, atol=1e-6)


@pytest.fixture(scope="module")
def panda():
    from planner.model import load_model
    return load_model(REPO / "params" / "robots" / "panda_servicer_7dof.toml")


def random_spatial_z(model, count, seed):
    """Segments (q_k, ε_k, q_k+1, ε_k+1): joints within half their limits, short steps, unit
    attitudes, the next one near the first."""
    rng = np.random.default_rng(seed)
    lo, hi = (np.array([link.joint_limits[i] for link in model.robot.links]) for i in (0, 1))
    q0 = rng.uniform(lo / 2, hi / 2, (count, model.n))
    q1 = q0 + rng.uniform(-0.05, 0.05, (count, model.n))
    e0 = rng.normal(size=(count, 4))
    e0 /= np.linalg.norm(e0, axis=1, keepdims=True)
    e1 = e0 + rng.normal(scale=1e-3, size=(count, 4))
    return np.column_stack([q0, e0, q1, e1])


def test_the_compiled_attitude_block_computes_the_doubles_of_the_symbolic_one(panda):
    fn = spatial_attitude_residual(panda.casadi("sat_rate_map"), panda.n)
    d = block_derivatives(fn, curvature=False)
    residual, jacobian = (panda.fn[k] for k in SPATIAL_REFINE_KINDS)
    z, none = random_spatial_z(panda, 40, 4), np.zeros(0)
    for k in range(len(z)):
        assert np.array_equal(residual(z[k]).ravel(), np.asarray(fn(z[k], none)).ravel())
        assert np.array_equal(jacobian(z[k]).ravel(), np.asarray(d.jacobian(z[k], none)).ravel())
    assert np.array_equal(jacobian.batch(z), np.array([jacobian(z[k]).ravel() for k in range(len(z))]))


def test_the_attitude_residual_is_the_models_attitude_step_and_its_jacobian_finite_differences(panda):
    n = panda.n
    fn = spatial_attitude_residual(panda.casadi("sat_rate_map"), n)
    z = random_spatial_z(panda, 10, 5)
    # ε_k+1 set to ε_k ⊗ δ by the model's own 16-step attitude_increment: the one-step RK4 defect
    # is that integration's difference, small over a short segment.
    from planner.spatial.quaternion import quat_mul
    delta = panda.fn["attitude_increment"].batch(np.ascontiguousarray(z[:, :n]),
                                                 np.ascontiguousarray(z[:, n + 4:2 * n + 4]))
    z[:, 2 * n + 4:] = quat_mul(z[:, n:n + 4], delta)
    defect = panda.fn["refine_attitude"].batch(z)
    assert np.abs(defect).max() < 1e-7 and np.abs(defect).max() > 0
    d = block_derivatives(fn, curvature=False)
    rows, cols = (np.asarray(v) for v in d.jacobian_pattern)
    jac = panda.fn["refine_attitude_jacobian"].batch(z)
    h = 1e-6
    for k in range(len(z)):
        full = np.zeros((4, len(z[k])))
        for j in range(len(z[k])):
            step = np.zeros(len(z[k]))
            step[j] = h
            full[:, j] = (panda.fn["refine_attitude"](z[k] + step).ravel()
                          - panda.fn["refine_attitude"](z[k] - step).ravel()) / (2 * h)
        np.testing.assert_allclose(jac[k], full[rows, cols], rtol=0, atol=1e-7)
        assert np.count_nonzero(np.abs(full) > 1e-9) <= len(rows)     # the pattern holds every nonzero
