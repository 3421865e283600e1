"""Small symbolic building blocks of the spatial derivation (CasADi SX): quaternions (Hamilton,
scalar first), skew matrices and axis rotations, a 3x3 symmetric inverse and a Cholesky solve
written out, and the spatial-vector algebra of the recursions (motion and force cross products,
inertia times twist, composite-inertia matrices)."""
from __future__ import annotations

import casadi as ca
import numpy as np

from .settings import SNAP_BELOW  # constant matrix entries below it are set to 0 (part of the spatial cache key)

__all__ = ["SNAP_BELOW", "snap", "dm", "cross", "skew", "axis_rotation", "quat_matrix", "quat_mul", "quat_conj",
           "matrix_quat", "sym_inv3", "cholesky_solve", "parallel_axis", "inertia_times", "motion_cross", "force_cross",
           "body_force", "composite_matrix", "rotation_vector"]


def snap(m) -> np.ndarray:
    """Constant matrices with entries below 1e-14 set to 0 (cos(π/2) of an rpy): smaller graphs."""
    m = np.array(m, dtype=float)
    m[np.abs(m) < SNAP_BELOW] = 0.0
    return m


def dm(m) -> ca.DM:
    return ca.DM(snap(m))


def cross(a, b):
    return ca.vertcat(a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def skew(v):
    return ca.vertcat(ca.horzcat(0, -v[2], v[1]), ca.horzcat(v[2], 0, -v[0]), ca.horzcat(-v[1], v[0], 0))


def axis_rotation(axis: np.ndarray, angle):
    """Rodrigues: rotation by ``angle`` about the constant unit vector ``axis``."""
    k = snap(np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]]))
    return ca.DM.eye(3) + ca.sin(angle) * ca.DM(k) + (1 - ca.cos(angle)) * ca.DM(snap(k @ k))


def quat_matrix(e):
    """R(ε) of a unit quaternion (w, x, y, z)."""
    w, x, y, z = e[0], e[1], e[2], e[3]
    return ca.vertcat(
        ca.horzcat(1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
        ca.horzcat(2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
        ca.horzcat(2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)))


def quat_mul(a, b):
    """Hamilton product a ⊗ b, scalar first."""
    aw, av, bw, bv = a[0], a[1:4], b[0], b[1:4]
    return ca.vertcat(aw * bw - ca.dot(av, bv), aw * bv + bw * av + cross(av, bv))


def quat_conj(a):
    return ca.vertcat(a[0], -a[1:4])


def matrix_quat(m) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix (Shepperd's method), NumPy."""
    m = np.asarray(m, dtype=float)
    t = np.trace(m)
    cands = [t, m[0, 0], m[1, 1], m[2, 2]]
    k = int(np.argmax(cands))
    if k == 0:
        w = 0.5 * np.sqrt(1 + t)
        q = [w, (m[2, 1] - m[1, 2]) / (4 * w), (m[0, 2] - m[2, 0]) / (4 * w), (m[1, 0] - m[0, 1]) / (4 * w)]
    elif k == 1:
        x = 0.5 * np.sqrt(1 + 2 * m[0, 0] - t)
        q = [(m[2, 1] - m[1, 2]) / (4 * x), x, (m[0, 1] + m[1, 0]) / (4 * x), (m[0, 2] + m[2, 0]) / (4 * x)]
    elif k == 2:
        y = 0.5 * np.sqrt(1 + 2 * m[1, 1] - t)
        q = [(m[0, 2] - m[2, 0]) / (4 * y), (m[0, 1] + m[1, 0]) / (4 * y), y, (m[1, 2] + m[2, 1]) / (4 * y)]
    else:
        z = 0.5 * np.sqrt(1 + 2 * m[2, 2] - t)
        q = [(m[1, 0] - m[0, 1]) / (4 * z), (m[0, 2] + m[2, 0]) / (4 * z), (m[1, 2] + m[2, 1]) / (4 * z), z]
    q = np.array(q)
    return q / np.linalg.norm(q)


def sym_inv3(a):
    """Inverse of a symmetric 3x3 SX matrix (adjugate over determinant)."""
    c00 = a[1, 1] * a[2, 2] - a[1, 2] * a[1, 2]
    c01 = a[0, 2] * a[1, 2] - a[0, 1] * a[2, 2]
    c02 = a[0, 1] * a[1, 2] - a[0, 2] * a[1, 1]
    c11 = a[0, 0] * a[2, 2] - a[0, 2] * a[0, 2]
    c12 = a[0, 1] * a[0, 2] - a[0, 0] * a[1, 2]
    c22 = a[0, 0] * a[1, 1] - a[0, 1] * a[0, 1]
    inv_det = 1 / (a[0, 0] * c00 + a[0, 1] * c01 + a[0, 2] * c02)
    return inv_det * ca.vertcat(ca.horzcat(c00, c01, c02), ca.horzcat(c01, c11, c12), ca.horzcat(c02, c12, c22))


def cholesky_solve(h, b):
    """Solve h x = b for a symmetric positive definite SX matrix (LDLᵀ written out, no pivoting)."""
    n = h.shape[0]
    lo = [[None] * n for _ in range(n)]
    d = [None] * n
    for j in range(n):
        s = h[j, j]
        for k in range(j):
            s = s - lo[j][k] * lo[j][k] * d[k]
        d[j] = s
        for i in range(j + 1, n):
            s = h[i, j]
            for k in range(j):
                s = s - lo[i][k] * lo[j][k] * d[k]
            lo[i][j] = s / d[j]
    y = [None] * n
    for i in range(n):
        s = b[i]
        for k in range(i):
            s = s - lo[i][k] * y[k]
        y[i] = s
    x = [None] * n
    for i in reversed(range(n)):
        s = y[i] / d[i]
        for k in range(i + 1, n):
            s = s - lo[k][i] * x[k]
        x[i] = s
    return ca.vertcat(*x)


def parallel_axis(m, d):
    d = np.asarray(d, dtype=float)
    return m * (d @ d * np.eye(3) - np.outer(d, d))


def inertia_times(body, twist):
    """Momentum (m v + ω × h, h × v + J ω) of a spatial inertia (m, h, J) moving with twist (v, ω)."""
    m, h, j = body
    v, w = twist[:3], twist[3:]
    return ca.vertcat(m * v + cross(w, h), cross(h, v) + j @ w)


def motion_cross(a, b):
    """Spatial motion cross product a × b, linear part first."""
    return ca.vertcat(cross(a[3:], b[:3]) + cross(a[:3], b[3:]), cross(a[3:], b[3:]))


def force_cross(a, f):
    """Spatial force cross product a ×* f."""
    return ca.vertcat(cross(a[3:], f[:3]), cross(a[3:], f[3:]) + cross(a[:3], f[:3]))


def body_force(body, vel, accel):
    """Newton-Euler: I a + V ×* (I V) for a body with twist V and spatial acceleration a."""
    return inertia_times(body, accel) + force_cross(vel, inertia_times(body, vel))


def composite_matrix(body):
    """The 6x6 matrix of a spatial inertia (m, h, J), linear part first."""
    m, h, j = body
    sh = skew(h)
    return ca.vertcat(ca.horzcat(m * ca.DM.eye(3), -sh), ca.horzcat(sh, j))


def rotation_vector(e):
    """log of a unit quaternion: the rotation vector (angle times unit axis) of the shorter rotation."""
    sign = ca.if_else(e[0] < 0, -1, 1)
    w, v = sign * e[0], sign * e[1:4]
    s = ca.norm_2(v)
    # atan2(s, w) / s is accurate down to tiny s; at s = 0 the vector v is zero anyway.
    return 2 * ca.atan2(s, w) / ca.fmax(s, 1e-300) * v
