"""modelgen.spatial_math, evaluated on numbers (CasADi DM): snapping of constants, cross products and
skew matrices, Rodrigues rotations, quaternions (Hamilton, scalar first) against SciPy, Shepperd's
matrix-to-quaternion on all four of its branches, the quaternion logarithm, the 3x3 symmetric
inverse and the written-out LDLᵀ solve against NumPy, and the spatial-vector algebra (momentum,
Newton-Euler force, the 6x6 inertia) against bodies made of point masses, plus the Lie-algebra
identities of the motion and force cross products."""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from modelgen import spatial_math as sm

RNG_SEED = 20240


def num(x) -> np.ndarray:
    return np.array(ca.DM(x).full(), dtype=float).squeeze()


def scipy_quat(e) -> Rotation:
    return Rotation.from_quat([e[1], e[2], e[3], e[0]])         # SciPy is scalar last


def random_unit_quaternions(rng, count):
    e = rng.normal(size=(count, 4))
    return e / np.linalg.norm(e, axis=1, keepdims=True)


def point_body(rng, count=4):
    """Point masses (m_i, p_i) and their spatial inertia (m, h, J) at the origin, by definition."""
    m, p = rng.uniform(0.5, 3.0, count), rng.normal(size=(count, 3))
    h = (m[:, None] * p).sum(axis=0)
    j = sum(mi * (pi @ pi * np.eye(3) - np.outer(pi, pi)) for mi, pi in zip(m, p))
    return (m, p), (float(m.sum()), ca.DM(h), ca.DM(j))


def test_snap_zeroes_only_entries_below_the_threshold_and_copies():
    m = np.array([[np.cos(np.pi / 2), 2e-14], [-5e-15, 1.0]])
    out = sm.snap(m)
    np.testing.assert_array_equal(out, [[0.0, 2e-14], [0.0, 1.0]])
    assert m[0, 0] != 0.0                                      # the input is not changed
    np.testing.assert_array_equal(sm.dm(m).full(), out)


def test_cross_and_skew_are_the_vector_product():
    rng = np.random.default_rng(RNG_SEED)
    for _ in range(5):
        a, b = rng.normal(size=3), rng.normal(size=3)
        np.testing.assert_allclose(num(sm.cross(ca.DM(a), ca.DM(b))), np.cross(a, b), rtol=1e-15, atol=1e-15)
        np.testing.assert_allclose(num(sm.skew(ca.DM(a)) @ ca.DM(b)), np.cross(a, b), rtol=1e-15, atol=1e-15)


def test_axis_rotation_is_the_rotation_vector_of_axis_times_angle():
    rng = np.random.default_rng(RNG_SEED + 1)
    for axis in (np.array([0.0, 0.0, 1.0]), *rng.normal(size=(4, 3))):
        axis = axis / np.linalg.norm(axis)
        angle = rng.uniform(-3, 3)
        np.testing.assert_allclose(num(sm.axis_rotation(axis, angle)), Rotation.from_rotvec(angle * axis).as_matrix(),
                                   atol=1e-15)


def test_quaternion_matrix_product_and_conjugate_match_scipy():
    rng = np.random.default_rng(RNG_SEED + 2)
    for a, b in zip(random_unit_quaternions(rng, 5), random_unit_quaternions(rng, 5)):
        ra = num(sm.quat_matrix(ca.DM(a)))
        np.testing.assert_allclose(ra, scipy_quat(a).as_matrix(), atol=1e-15)
        ab = num(sm.quat_mul(ca.DM(a), ca.DM(b)))
        np.testing.assert_allclose(num(sm.quat_matrix(ca.DM(ab))), (scipy_quat(a) * scipy_quat(b)).as_matrix(),
                                   atol=1e-15)
        np.testing.assert_allclose(num(sm.quat_mul(ca.DM(a), sm.quat_conj(ca.DM(a)))), [1.0, 0, 0, 0], atol=1e-15)


@pytest.mark.parametrize("rotvec", [[0.1, -0.2, 0.3], [np.pi, 0, 0], [0, np.pi * 0.99, 0], [0, 0, -np.pi],
                                    [2.0, 1.5, -0.5], [0.0, 0.0, 0.0]],
                         ids=["small (trace branch)", "x 180", "y 178", "z 180", "large", "identity"])
def test_matrix_quat_inverts_quat_matrix_on_every_branch(rotvec):
    rot = Rotation.from_rotvec(rotvec)
    e = sm.matrix_quat(rot.as_matrix())
    assert np.linalg.norm(e) == pytest.approx(1.0, abs=1e-15)
    np.testing.assert_allclose(num(sm.quat_matrix(ca.DM(e))), rot.as_matrix(), atol=1e-15)
    want = rot.as_quat()[[3, 0, 1, 2]]                         # the same rotation: e or -e
    assert min(np.abs(e - want).max(), np.abs(e + want).max()) < 1e-15


def test_rotation_vector_is_the_shorter_rotation_and_exact_near_identity():
    rng = np.random.default_rng(RNG_SEED + 3)
    for e in random_unit_quaternions(rng, 6):
        want = scipy_quat(e).as_rotvec()                       # SciPy returns the angle in [0, π]
        np.testing.assert_allclose(num(sm.rotation_vector(ca.DM(e))), want, atol=1e-14)
        np.testing.assert_allclose(num(sm.rotation_vector(ca.DM(-e))), want, atol=1e-14)
    np.testing.assert_array_equal(num(sm.rotation_vector(ca.DM([1.0, 0, 0, 0]))), [0.0, 0.0, 0.0])
    tiny = ca.DM([np.cos(5e-10), 0.0, 0.0, np.sin(5e-10)])     # 1e-9 rad about z
    np.testing.assert_allclose(num(sm.rotation_vector(tiny)), [0.0, 0.0, 1e-9], rtol=1e-12, atol=0)


def test_symmetric_inverse_and_cholesky_solve_match_numpy():
    rng = np.random.default_rng(RNG_SEED + 4)
    for size in (3, 6):
        a = rng.normal(size=(size, size))
        spd = a @ a.T + size * np.eye(size)
        b = rng.normal(size=size)
        np.testing.assert_allclose(num(sm.cholesky_solve(ca.DM(spd), ca.DM(b))), np.linalg.solve(spd, b), rtol=1e-13)
        if size == 3:
            np.testing.assert_allclose(num(sm.sym_inv3(ca.DM(spd))), np.linalg.inv(spd), rtol=1e-13)


def test_parallel_axis_by_hand():
    # m (|d|² 1 − d dᵀ) with m = 2, d = (1, 2, 0): |d|² = 5.
    np.testing.assert_array_equal(sm.parallel_axis(2.0, [1.0, 2.0, 0.0]), [[8, -4, 0], [-4, 2, 0], [0, 0, 10]])


def test_momentum_and_inertia_matrix_of_point_masses():
    rng = np.random.default_rng(RNG_SEED + 5)
    (m, p), body = point_body(rng)
    v, w = rng.normal(size=3), rng.normal(size=3)
    vel = [v + np.cross(w, pi) for pi in p]                    # each point's velocity
    lin = sum(mi * vi for mi, vi in zip(m, vel))
    ang = sum(mi * np.cross(pi, vi) for mi, pi, vi in zip(m, p, vel))       # about the origin
    twist = ca.DM(np.r_[v, w])
    np.testing.assert_allclose(num(sm.inertia_times(body, twist)), np.r_[lin, ang], rtol=1e-13, atol=1e-13)
    matrix = num(sm.composite_matrix(body))
    np.testing.assert_allclose(matrix, matrix.T, atol=0)
    np.testing.assert_allclose(matrix @ np.r_[v, w], np.r_[lin, ang], rtol=1e-13, atol=1e-13)


def test_body_force_is_newtons_law_for_point_masses():
    """A point p of a body with twist (v, ω) and spatial acceleration (v̇, ω̇) at the origin accelerates
    by v̇ + ω̇ × p + ω × (v + ω × p); the force and moment about the origin are the sums of m a."""
    rng = np.random.default_rng(RNG_SEED + 6)
    (m, p), body = point_body(rng)
    v, w, dv, dw = rng.normal(size=(4, 3))
    acc = [dv + np.cross(dw, pi) + np.cross(w, v + np.cross(w, pi)) for pi in p]
    force = sum(mi * ai for mi, ai in zip(m, acc))
    moment = sum(mi * np.cross(pi, ai) for mi, pi, ai in zip(m, p, acc))
    got = num(sm.body_force(body, ca.DM(np.r_[v, w]), ca.DM(np.r_[dv, dw])))
    np.testing.assert_allclose(got, np.r_[force, moment], rtol=1e-12, atol=1e-12)


def test_motion_and_force_cross_products_obey_jacobi_and_duality():
    rng = np.random.default_rng(RNG_SEED + 7)
    a, b, c, f = (ca.DM(x) for x in rng.normal(size=(4, 6)))
    mx = sm.motion_cross
    jacobi = mx(a, mx(b, c)) + mx(b, mx(c, a)) + mx(c, mx(a, b))
    np.testing.assert_allclose(num(jacobi), np.zeros(6), atol=1e-13)
    np.testing.assert_array_equal(num(mx(a, a)), np.zeros(6))
    # (a ×* f) · m = −f · (a × m): the force product is the dual of the motion product.
    lhs, rhs = float(ca.dot(sm.force_cross(a, f), b)), -float(ca.dot(f, mx(a, b)))
    assert lhs == pytest.approx(rhs, rel=1e-13)
