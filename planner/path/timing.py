"""Time parametrisation: the smoothed joint points at knot times over the scenario duration
(uniform, or redistributed so that the torques keep the limits: :func:`torque_limited_knots`),
a C2 cubic spline through them with zero end velocities, and every derived quantity sampled at
the output rate (satellite angle by Simpson integration of Θ̇ = J_s θ̇, satellite position from
the CoM reconstruction, tip pose, inverse-dynamics torques)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import Model
from .spline import ClampedSpline

__all__ = ["Trajectory", "time_parametrise", "torque_limited_knots", "redistribute_knots"]


@dataclass(frozen=True)
class Trajectory:
    t: np.ndarray
    sat_angle: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    sat_rate: np.ndarray
    sat_position: np.ndarray   # (T, 2)
    tip: np.ndarray            # (T, 3) x, y, angle
    torque: np.ndarray         # (T, n) from inverse dynamics
    spline: ClampedSpline      # q(t), for the verification's continuous torque

    @property
    def configs(self) -> np.ndarray:
        return np.column_stack([self.sat_angle, self.q])


def time_parametrise(model: Model, com, sat0: float, points: np.ndarray, duration: float,
                     rate: float, knots: np.ndarray | None = None) -> Trajectory:
    """The timed trajectory through `points`; knot times uniform over the duration by default."""
    knots = np.linspace(0.0, duration, len(points)) if knots is None else np.asarray(knots, dtype=float)
    spline = ClampedSpline(knots, points)
    count = int(np.ceil(duration * rate)) + 1
    t = np.linspace(0.0, duration, count)
    q, dq, ddq = spline(t), spline(t, 1), spline(t, 2)
    rate_fn = model.fn["sat_rate"]
    f = rate_fn.batch(q, dq)
    tm = 0.5 * (t[:-1] + t[1:])
    f_mid = rate_fn.batch(spline(tm), spline(tm, 1))
    h = np.diff(t)
    sat = float(sat0) + np.concatenate([[0.0], np.cumsum(h / 6 * (f[:-1] + 4 * f_mid + f[1:]))])
    com = np.asarray(com, dtype=float)
    return Trajectory(t=t, sat_angle=sat, q=q, dq=dq, ddq=ddq, sat_rate=f,
                      sat_position=model.fn["sat_position"].batch(sat, q, com),
                      tip=model.fn["tip_pose"].batch(sat, q, com),
                      torque=model.fn["inverse_dynamics"].batch(q, dq, ddq), spline=spline)


def torque_limited_knots(model: Model, com, sat0: float, points: np.ndarray, duration: float, rate: float,
                         rounds: int = 15, target: float = 0.95) -> tuple[np.ndarray, Trajectory, list[float]]:
    """Knot times over the fixed duration that keep the inverse-dynamics torques within each
    joint's max_torque where the duration allows (:func:`redistribute_knots` on this model's
    timing).  Returns the best knots found, their trajectory and the largest |u|/max_torque of
    each round."""
    limits = np.array([link.max_torque for link in model.robot.links])
    return redistribute_knots(lambda knots: time_parametrise(model, com, sat0, points, duration, rate, knots),
                              len(points), duration, limits, rounds, target)


def redistribute_knots(parametrise, count: int, duration: float, limits: np.ndarray, rounds: int = 15,
                       target: float = 0.95):
    """The knot redistribution behind :func:`torque_limited_knots`, for any timing
    ``parametrise(knots) -> trajectory`` (with ``t`` and ``torque``) of ``count`` points.
    Starting from uniform knots, every interval whose samples exceed `target` times the limits is
    stretched by the square root of the excess (the torques of a free-floating arm, inertial and
    Coriolis alike, scale as 1/T² along a fixed path), its neighbours by the same (so the spline
    stays gentle), and all intervals are then scaled back to the duration, which the slack
    elsewhere absorbs."""
    knots = np.linspace(0.0, duration, count)
    best, history = None, []
    for _ in range(max(1, rounds)):
        traj = parametrise(knots)
        ratio = (np.abs(traj.torque) / limits).max(axis=1)
        history.append(float(ratio.max()))
        if best is None or history[-1] < best[2]:
            best = (knots, traj, history[-1])
        if history[-1] <= target or not np.isfinite(history[-1]):
            break
        interval = np.clip(np.searchsorted(knots, traj.t, side="right") - 1, 0, len(knots) - 2)
        peak = np.ones(len(knots) - 1)
        np.maximum.at(peak, interval, ratio / target)
        peak = np.maximum.reduce([peak, np.r_[peak[1:], 1.0], np.r_[1.0, peak[:-1]]])
        # At most 4x per round, so the rest of the path is never squeezed to nothing at once.
        steps = np.diff(knots) * np.minimum(np.sqrt(peak), 4.0)
        knots = np.concatenate([[0.0], np.cumsum(steps)]) * (duration / steps.sum())
        if not np.all(np.diff(knots) > 0):
            break
        knots[-1] = duration
    return best[0], best[1], history
