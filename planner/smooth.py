"""Trajectory smoothing (paper Sec. 3.5): cosine re-spacing by arc length, then windowed
shortcutting that keeps a move only if the path stays collision-free.

Both steps change the joint path's geometry and therefore the satellite's final attitude (the
system is nonholonomic), so the satellite angle is re-integrated after every accepted move.
"""
from __future__ import annotations

from typing import Callable

import numpy as np

__all__ = ["cosine_resample", "shortcut"]


def cosine_resample(q: np.ndarray, n_points: int) -> np.ndarray:
    """n_points along the piecewise-linear path q (K, n) at arc lengths
    s_i = (S/2)(1 − cos(π i / (n_p − 1))): dense near both ends, so that uniform timing gives a
    smooth acceleration and deceleration."""
    seg = np.linalg.norm(np.diff(q, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    total = s[-1]
    if total <= 0:
        return np.repeat(q[:1], n_points, axis=0)
    targets = total / 2 * (1 - np.cos(np.pi * np.arange(n_points) / (n_points - 1)))
    targets[-1] = total
    return np.column_stack([np.interp(targets, s, q[:, j]) for j in range(q.shape[1])])


def shortcut(q: np.ndarray, window: int, sweeps: int,
             acceptable: Callable[[np.ndarray, int], bool]) -> tuple[np.ndarray, int]:
    """Move the points between i and i+z onto the straight line from point i to point i+z,
    sweeping from the start to the end, `sweeps` times or until a sweep changes nothing.
    ``acceptable(candidate, i)`` decides each move (points before i are unchanged).
    Returns the new path and the number of accepted moves."""
    q = np.array(q, dtype=float)
    z = int(window)
    if z < 2 or len(q) <= z:
        return q, 0
    accepted = 0
    for _ in range(sweeps):
        changed = 0
        for i in range(0, len(q) - z):
            # The paper spaces the moved points evenly (j/z); we keep their arc-length fractions
            # instead, so the cosine spacing (and with it the smooth timing) survives.
            seg = np.linalg.norm(np.diff(q[i:i + z + 1], axis=0), axis=1)
            total = seg.sum()
            if total <= 0:
                continue
            frac = (np.cumsum(seg)[:-1] / total)[:, None]
            line = q[i] + frac * (q[i + z] - q[i])
            if np.allclose(line, q[i + 1:i + z], atol=1e-9, rtol=0):
                continue
            candidate = q.copy()
            candidate[i + 1:i + z] = line
            if acceptable(candidate, i):
                q = candidate
                changed += 1
        accepted += changed
        if not changed:
            break
    return q, accepted
