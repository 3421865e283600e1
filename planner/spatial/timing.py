"""Time parametrisation of a spatial plan: the joint points at knot times over the scenario's
duration (redistributed so that the torques keep the limits, :func:`planner.path.timing.redistribute_knots`),
a C2 cubic spline through them with zero end velocities, and every derived quantity at the output
rate: the attitude integrated from ε̇ = ½ ε ⊗ (0, ω), ω = J_ω(q) q̇ (RK4 per output interval, the
spline evaluated at its ends and middle), the satellite position from the CoM reconstruction,
the tip pose, the inverse-dynamics torques."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import Model
from ..path.spline import ClampedSpline
from ..path.timing import redistribute_knots
from .quaternion import quat_cumprod, rk4_increments, sign_continuous

__all__ = ["SpatialTrajectory", "time_parametrise_spatial", "torque_limited_spatial"]


@dataclass(frozen=True)
class SpatialTrajectory:
    t: np.ndarray
    attitude: np.ndarray        # (T, 4) satellite quaternion
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    omega: np.ndarray           # (T, 3) satellite angular velocity, satellite axes
    sat_position: np.ndarray    # (T, 3)
    tip: np.ndarray             # (T, 7) position, quaternion (sign continuous)
    torque: np.ndarray          # (T, n) from inverse dynamics
    spline: ClampedSpline       # q(t), for the verification's continuous torque

    @property
    def configs(self) -> np.ndarray:
        return np.column_stack([self.attitude, self.q])


def _integrate_attitude(model: Model, e0, spline: ClampedSpline, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    omega_fn = model.fn["sat_angular_velocity"]
    omega = omega_fn.batch(spline(t), spline(t, 1))
    tm = 0.5 * (t[:-1] + t[1:])
    omega_mid = omega_fn.batch(spline(tm), spline(tm, 1))
    return quat_cumprod(e0, rk4_increments(omega[:-1], omega_mid, omega[1:], np.diff(t))), omega


def time_parametrise_spatial(model: Model, com, e0, points: np.ndarray, duration: float, rate: float,
                             knots: np.ndarray | None = None) -> SpatialTrajectory:
    """The timed trajectory through ``points``; knot times uniform over the duration by default."""
    knots = np.linspace(0.0, duration, len(points)) if knots is None else np.asarray(knots, dtype=float)
    spline = ClampedSpline(knots, points)
    t = np.linspace(0.0, duration, int(np.ceil(duration * rate)) + 1)
    q, dq, ddq = spline(t), spline(t, 1), spline(t, 2)
    e, omega = _integrate_attitude(model, np.asarray(e0, float), spline, t)
    com = np.asarray(com, dtype=float)
    tip = model.fn["tip_pose"].batch(e, q, com)
    tip[:, 3:] = sign_continuous(tip[:, 3:])
    return SpatialTrajectory(t=t, attitude=e, q=q, dq=dq, ddq=ddq, omega=omega,
                             sat_position=model.fn["sat_position"].batch(e, q, com), tip=tip,
                             torque=model.fn["inverse_dynamics"].batch(q, dq, ddq), spline=spline)


def torque_limited_spatial(model: Model, com, e0, points: np.ndarray, duration: float, rate: float,
                           rounds: int = 15, target: float = 0.95):
    """Knots that keep the torque limits where the duration allows; (knots, trajectory, history)."""
    limits = np.array([link.max_torque for link in model.robot.links])
    return redistribute_knots(lambda knots: time_parametrise_spatial(model, com, e0, points, duration, rate, knots),
                              len(points), duration, limits, rounds, target)
