"""Unit quaternions (w, x, y, z), Hamilton convention, rotating body axes into inertial axes:
products, geodesic angles, interpolation and the kinematics ε̇ = ½ ε ⊗ (0, ω)."""
from __future__ import annotations

import numpy as np

from ..libm import arctan2

__all__ = ["quat_mul", "quat_conj", "quat_angle", "slerp_steps", "quat_rate", "quat_rotate", "quat_cumprod",
           "rk4_increments", "interp_quaternions", "sign_continuous"]


def quat_mul(a, b) -> np.ndarray:
    """Hamilton products a ⊗ b of quaternions (..., 4)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    w1, x1, y1, z1 = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    w2, x2, y2, z2 = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    return np.stack([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
                     w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                     w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2], axis=-1)


def quat_conj(a) -> np.ndarray:
    a = np.asarray(a, dtype=float)
    return np.concatenate([a[..., :1], -a[..., 1:]], axis=-1)


def quat_angle(a, b) -> np.ndarray:
    """Geodesic angle (rad, in [0, π]) between attitudes (..., 4): 2 atan2(|v|, |w|) of a⁻¹ ⊗ b,
    accurate near zero (2 acos |⟨a, b⟩| cannot resolve angles below about 3e-8)."""
    rel = quat_mul(quat_conj(a), b)
    return 2.0 * arctan2(np.linalg.norm(rel[..., 1:], axis=-1), np.abs(rel[..., 0]))   # libm's (planner.libm)


def slerp_steps(a, b, t) -> np.ndarray:
    """(K, M, 4): normalised linear interpolation from a (K, 4) toward b (K, 4) at fractions t
    (1, M, 1), b's sign flipped onto a's hemisphere (for the small steps of a dense check the
    angle error against a true slerp is third order in the step)."""
    a, b = np.asarray(a)[:, None, :], np.asarray(b)[:, None, :]
    b = np.where(np.sum(a * b, axis=-1, keepdims=True) < 0, -b, b)
    m = a + t * (b - a)
    return m / np.linalg.norm(m, axis=-1, keepdims=True)


def quat_rate(e, omega) -> np.ndarray:
    """ε̇ = ½ ε ⊗ (0, ω) for body-axes angular velocities ω (..., 3)."""
    omega = np.asarray(omega, dtype=float)
    return 0.5 * quat_mul(e, np.concatenate([np.zeros(omega.shape[:-1] + (1,)), omega], axis=-1))


def quat_rotate(e, v) -> np.ndarray:
    """R(ε) v for vectors v (..., 3)."""
    v = np.asarray(v, dtype=float)
    p = np.concatenate([np.zeros(v.shape[:-1] + (1,)), v], axis=-1)
    return quat_mul(quat_mul(e, p), quat_conj(e))[..., 1:]


def quat_cumprod(start, deltas) -> np.ndarray:
    """(K+1, 4): start, start ⊗ δ_0, start ⊗ δ_0 ⊗ δ_1, ... for unit increments δ (K, 4).  The
    product is associative, so it is a prefix scan (Hillis-Steele: log2 K vectorised steps)."""
    p = np.array(deltas, dtype=float)
    d = 1
    while d < len(p):
        p[d:] = quat_mul(p[:-d], p[d:])
        d *= 2
    out = quat_mul(np.asarray(start, dtype=float)[None, :], np.concatenate([[[1.0, 0, 0, 0]], p]))
    return out / np.linalg.norm(out, axis=1, keepdims=True)


def rk4_increments(omega0, omega_mid, omega1, h) -> np.ndarray:
    """(K, 4) unit δ_k = one RK4 step of δ̇ = ½ δ ⊗ (0, ω(t)) from δ = 1 over each interval of
    length h (K,), ω at its start, middle and end.  The kinematics is linear in ε, so the step of
    ε from ε_k is exactly ε_k ⊗ δ_k: the increments are independent and vectorised."""
    one = np.tile([1.0, 0.0, 0.0, 0.0], (len(omega0), 1))
    h = np.asarray(h, dtype=float)[:, None]
    k1 = quat_rate(one, omega0)
    k2 = quat_rate(one + h / 2 * k1, omega_mid)
    k3 = quat_rate(one + h / 2 * k2, omega_mid)
    k4 = quat_rate(one + h * k3, omega1)
    delta = one + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return delta / np.linalg.norm(delta, axis=1, keepdims=True)


def interp_quaternions(times, t, quats) -> np.ndarray:
    """Sign-continuous samples ``quats`` (T, 4) at times ``t``, interpolated componentwise at
    ``times`` and renormalised (held at the last sample after it): samples at 100 Hz or more are
    close enough for slerp and this to agree far below any tolerance they are compared with."""
    inside = np.minimum(times, t[-1])
    e = np.column_stack([np.interp(inside, t, quats[:, k]) for k in range(4)])
    return e / np.linalg.norm(e, axis=1, keepdims=True)


def sign_continuous(quats) -> np.ndarray:
    """q and −q are the same rotation: the rows of ``quats`` (T, 4), each flipped where needed so
    that neighbours point the same way (what interpolating between samples needs)."""
    quats = np.array(quats, dtype=float)
    flip = np.r_[1.0, np.sign(np.sum(quats[1:] * quats[:-1], axis=1))]
    return quats * np.cumprod(np.where(flip == 0, 1.0, flip))[:, None]
