"""Verification of a delivered trajectory on the full, unreduced (3+n)-DoF equations.

The joint torques are the reduced model's inverse dynamics along the planned spline; the full
equations are integrated independently (SciPy DOP853).  A correct reduction reproduces the plan
and keeps linear and angular momentum at zero.
"""
from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline, PPoly

from .model import Model
from .trajectory import Trajectory

__all__ = ["simulate_full"]


def _joint_motion(spline: CubicSpline) -> PPoly:
    """(q, dq, ddq)(t) of a cubic spline as one piecewise polynomial: one evaluation per
    right-hand side instead of three (the integrator evaluates it tens of thousands of times)."""
    parts = [spline, spline.derivative(1), spline.derivative(2)]
    degree = spline.c.shape[0]
    coeffs = [np.concatenate([np.zeros((degree - p.c.shape[0],) + p.c.shape[1:]), p.c]) for p in parts]
    return PPoly(np.concatenate(coeffs, axis=2), spline.x)


def simulate_full(model: Model, com, traj: Trajectory, rtol: float = 1e-10, atol: float = 1e-10) -> dict:
    n = model.n
    inverse, full_fd = model.fn["inverse_dynamics"], model.fn["full_forward_dynamics"]
    zero_acc = np.zeros(2)
    motion = _joint_motion(traj.spline)

    def rhs(t, y):
        q_dq_ddq = motion(t)
        u = inverse(q_dq_ddq[:n], q_dq_ddq[n:2 * n], q_dq_ddq[2 * n:])
        return np.concatenate([y[n + 3:], full_fd(y[:n + 3], y[n + 3:], u, zero_acc)])

    sat0 = float(traj.sat_angle[0])
    y0 = np.concatenate([traj.sat_position[0], [sat0], traj.q[0], np.zeros(n + 3)])
    sol = solve_ivp(rhs, (traj.t[0], traj.t[-1]), y0, method="DOP853", rtol=rtol, atol=atol, t_eval=traj.t)
    if not sol.success:
        return {"success": False, "message": sol.message}
    Q, dQ = sol.y[:n + 3].T, sol.y[n + 3:].T
    momentum = model.fn["full_momentum"].batch(Q, dQ)
    com_drift = np.linalg.norm(model.fn["full_com"].batch(Q) - np.asarray(com), axis=1)
    tip = model.fn["tip_pose"].batch(Q[:, 2], Q[:, 3:], np.asarray(com, dtype=float))
    # Scale for the momentum: what the bodies' motions would carry on their own.
    scale = max(1e-12, float(np.abs(traj.dq).max()) * sum(l.mass * l.length ** 2 for l in model.robot.links))
    return {
        "success": True,
        "rhs_evaluations": int(sol.nfev),
        "max_joint_deviation_rad": float(np.abs(Q[:, 3:] - traj.q).max()),
        "max_sat_angle_deviation_rad": float(np.abs(Q[:, 2] - traj.sat_angle).max()),
        "max_sat_position_deviation_m": float(np.linalg.norm(Q[:, :2] - traj.sat_position, axis=1).max()),
        "final_tip_deviation_m": float(np.hypot(*(tip[-1, :2] - traj.tip[-1, :2]))),
        "max_linear_momentum": float(np.abs(momentum[:, :2]).max()),
        "max_angular_momentum": float(np.abs(momentum[:, 2]).max()),
        "momentum_scale": scale,
        "max_com_drift_m": float(com_drift.max()),
        "final_tip": tip[-1].tolist(),
    }
