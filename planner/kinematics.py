"""Model quantities along joint paths: the satellite angle integrated along a piecewise-linear
joint path (it depends on the path's geometry only, not on its timing: the system is
nonholonomic) and the final tip errors against a goal."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .model import Model

__all__ = ["TipErrors", "satellite_angles", "tip_errors"]


@dataclass(frozen=True)
class TipErrors:
    """The tip's final errors against the goal, and the final satellite angle."""
    tip_position_error_m: float
    tip_angle_error_rad: float          # |wrapped tip angle - goal angle|
    final_satellite_angle_rad: float


def satellite_angles(model: Model, sat0: float, q: np.ndarray) -> np.ndarray:
    """Θ along the piecewise-linear joint path q (K, n), starting from sat0."""
    if len(q) < 2:
        return np.full(len(q), float(sat0))
    inc = model.fn["sat_angle_increment"].batch(q[:-1], q[1:])
    return float(sat0) + np.concatenate([[0.0], np.cumsum(inc)])


def tip_errors(model: Model, com, sat_angle: float, q: np.ndarray, goal) -> TipErrors:
    """The tip pose at (sat_angle, q) against ``goal`` (its tip_position and tip_angle)."""
    tip = model.tip_pose(float(sat_angle), np.asarray(q, dtype=float), com)
    turn = complex(np.exp(1j * (tip[2] - goal.tip_angle)))
    dang = math.atan2(turn.imag, turn.real)        # np.angle, by libm's atan2 on every CPU (planner.libm)
    return TipErrors(tip_position_error_m=float(np.hypot(tip[0] - goal.tip_position[0],
                                                          tip[1] - goal.tip_position[1])),
                     tip_angle_error_rad=abs(dang), final_satellite_angle_rad=float(sat_angle))
