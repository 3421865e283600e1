"""Tree connection (paper Sec. 3.4) and the satellite angle along a joint path.

The closest cross-tree pair (a, b) is joined by shifting tree 2's branch (b -> PEP) by the
offset Δ = θ_a − θ_b.  The joint path is then piecewise linear through the stored states and
the satellite angle along it is the line integral of J_s, which depends on the path's geometry
only (not its timing): recomputed for the whole path from the start.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .birrt import TreeSearchResult
from .model import Model

__all__ = ["JointPath", "satellite_angles", "connected_path", "tip_errors"]


@dataclass(frozen=True)
class JointPath:
    q: np.ndarray            # (K, n) joint configurations
    sat_angle: np.ndarray    # (K,) satellite angle, integrated along the path
    offset: np.ndarray       # (n,) the connection offset added to tree 2's branch (zeros for RRT)
    split: int               # index of the connection node (first point of the shifted branch)

    @property
    def configs(self) -> np.ndarray:
        return np.column_stack([self.sat_angle, self.q])


def satellite_angles(model: Model, sat0: float, q: np.ndarray) -> np.ndarray:
    """Θ along the piecewise-linear joint path q (K, n), starting from sat0."""
    if len(q) < 2:
        return np.full(len(q), float(sat0))
    inc = model.fn["sat_angle_increment"].batch(q[:-1], q[1:])
    return float(sat0) + np.concatenate([[0.0], np.cumsum(inc)])


def connected_path(model: Model, result: TreeSearchResult) -> JointPath:
    n = model.n
    t1 = result.trees[0]
    a, b = result.pair
    first = t1.branch_states(a)
    sat0 = float(t1.nodes[0, 0])
    if b < 0:     # single tree (RRT): no connection
        q = first[:, 1:n + 1]
        return JointPath(q=q, sat_angle=satellite_angles(model, sat0, q), offset=np.zeros(n), split=len(q))
    t2 = result.trees[1]
    second = t2.branch_states(b)[::-1]          # executed forward: from b to its PEP
    offset = t1.nodes[a, 1:n + 1] - t2.nodes[b, 1:n + 1]
    q = np.concatenate([first[:, 1:n + 1], second[1:, 1:n + 1] + offset], axis=0)
    return JointPath(q=q, sat_angle=satellite_angles(model, sat0, q), offset=offset, split=len(first) - 1)


def tip_errors(model: Model, com, sat_angle: float, q: np.ndarray, goal) -> dict:
    tip = model.tip_pose(float(sat_angle), np.asarray(q, dtype=float), com)
    dang = float(np.angle(np.exp(1j * (tip[2] - goal.tip_angle))))
    return {"tip_position_error_m": float(np.hypot(tip[0] - goal.tip_position[0], tip[1] - goal.tip_position[1])),
            "tip_angle_error_rad": abs(dang),
            "final_satellite_angle_rad": float(sat_angle)}
