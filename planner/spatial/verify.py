"""Verification of a delivered spatial trajectory on the full, unreduced (6+n)-DoF equations.

The joint torques are the reduced model's inverse dynamics along the planned spline (the
feed-forward the plan implies); the full equations — base position and attitude free, no
momentum assumed — are integrated independently (DOP853: compiled, modelgen/kernels/verify3d.c,
steps ending at the spline's knots; SciPy's one integration per piece is the oracle) from rest:
    ṙ₀ = R(ε) v₀,  ε̇ = ½ ε ⊗ (0, ω₀),  q̇ = dq,  (v̇₀, ω̇₀, q̈) = full_forward_dynamics(Q, dQ, u).
A correct reduction reproduces the plan and keeps linear and angular momentum at zero and the
system CoM where it was.
"""
from __future__ import annotations

import math

import numpy as np

from ..model import Model
from ..path.verify import judge
from ..path.verify_kernel import FullMotion, has_verify_kernel, integrate_full
from .quaternion import quat_angle, quat_rate, quat_rotate
from .timing import SpatialTrajectory

__all__ = ["simulate_full_spatial", "integrate_full_spatial_scipy", "judge_spatial", "SPATIAL_TOLERANCES"]

SPATIAL_TOLERANCES = {
    "final_tip_deviation_m": 1e-3,          # the full equations' final tip position against the plan's
    "final_tip_angle_deviation_rad": 1e-3,
    "max_joint_deviation_rad": 1e-2,
    "max_attitude_deviation_rad": 1e-2,     # geodesic angle between the simulated and planned attitudes
    "max_sat_position_deviation_m": 1e-3,
    "max_com_drift_m": 1e-6,
}
"""What a verified spatial trajectory may deviate by on the full equations."""


def integrate_full_spatial_scipy(model: Model, spline, y0: np.ndarray, t_eval: np.ndarray, rtol: float = 1e-10,
                                 atol: float = 1e-10) -> FullMotion:
    """What the compiled integrator (:func:`planner.path.verify_kernel.integrate_full`, the model's
    ``verify3d.c``) computes, by SciPy's DOP853 with a Python right-hand side, one ``solve_ivp``
    per piece of the spline: the oracle it is tested against."""
    # here: planner.api imports this module for planar users too, who need no SciPy
    from ..path.verify_reference import integrate_pieces, joint_motion
    n = model.n
    inverse, full_fd = model.fn["inverse_dynamics"], model.fn["full_forward_dynamics"]
    motion, zero = joint_motion(spline), np.zeros(3)

    def rhs(t, y):
        qd = motion(t)
        u = inverse(qd[:n], qd[n:2 * n], qd[2 * n:])
        Q, dQ = y[:7 + n], y[7 + n:]
        e = Q[3:7]
        return np.concatenate([quat_rotate(e, dQ[:3]), quat_rate(e, dQ[3:6]), dQ[6:], full_fd(Q, dQ, u, zero)])

    ok, message, Y, nfev = integrate_pieces(rhs, spline.x, y0, t_eval, rtol, atol)
    if not ok:
        return FullMotion(False, message, nfev=nfev)
    return FullMotion(True, "", Y[:, :7 + n], Y[:, 7 + n:], nfev)


def simulate_full_spatial(model: Model, com, traj: SpatialTrajectory, rtol: float = 1e-10,
                          atol: float = 1e-10, integrate=None) -> dict:
    """The full equations driven by the plan's torques; the deviations and momenta (a dict).
    ``integrate(model, spline, y0, t_eval, rtol, atol) -> FullMotion``: the integrator (default the
    compiled one, SciPy's where the model has none)."""
    if integrate is None:
        integrate = integrate_full if has_verify_kernel(model) else integrate_full_spatial_scipy
    n = model.n
    y0 = np.concatenate([traj.sat_position[0], traj.attitude[0], traj.q[0], np.zeros(6 + n)])
    motion = integrate(model, traj.spline, y0, traj.t, rtol, atol)
    if not motion.success:
        return {"success": False, "message": motion.message}
    nfev = motion.nfev
    Q, dQ = motion.Q, motion.dQ              # batch makes its arguments contiguous
    e = Q[:, 3:7] / np.linalg.norm(Q[:, 3:7], axis=1, keepdims=True)
    momentum = model.fn["full_momentum"].batch(Q, dQ)
    com_drift = np.linalg.norm(model.fn["full_com"].batch(Q) - np.asarray(com), axis=1)
    tip = model.fn["tip_pose"].batch(e, Q[:, 7:], np.asarray(com, dtype=float))
    points = model.fn["joint_positions"](traj.attitude[0], traj.q[0], np.asarray(com, dtype=float))
    reach = float(np.linalg.norm(points - points[0], axis=1).max())
    arm_mass = sum(link.body.mass for link in model.robot.links)
    rate = float(np.abs(traj.dq).max())
    return {
        "success": True,
        "rhs_evaluations": int(nfev),
        "max_joint_deviation_rad": float(np.abs(Q[:, 7:] - traj.q).max()),
        "max_attitude_deviation_rad": float(quat_angle(e, traj.attitude).max()),
        "max_sat_position_deviation_m": float(np.linalg.norm(Q[:, :3] - traj.sat_position, axis=1).max()),
        "final_tip_deviation_m": math.hypot(*(tip[-1, :3] - traj.tip[-1, :3])),
        "final_tip_angle_deviation_rad": float(quat_angle(tip[-1, 3:], traj.tip[-1, 3:])),
        "max_linear_momentum": float(np.linalg.norm(momentum[:, :3], axis=1).max()),
        "max_angular_momentum": float(np.linalg.norm(momentum[:, 3:], axis=1).max()),
        # What the arm's own motion would carry: max rate x arm mass x reach (squared).
        "momentum_scale": max(1e-12, rate * arm_mass * reach ** 2),
        "linear_momentum_scale": max(1e-12, rate * arm_mass * reach),
        "max_com_drift_m": float(com_drift.max()),
        "max_quaternion_norm_drift": float(np.abs(np.linalg.norm(Q[:, 3:7], axis=1) - 1).max()),
        "final_tip": tip[-1].tolist(),
    }


def judge_spatial(figures: dict) -> tuple[bool | None, list[str]]:
    """Whether a spatial verification passes :data:`SPATIAL_TOLERANCES` (see :func:`planner.path.verify.judge`)."""
    return judge(figures, SPATIAL_TOLERANCES)
