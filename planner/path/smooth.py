"""Trajectory smoothing (paper Sec. 3.5): cosine re-spacing by arc length, then windowed
shortcutting that keeps a move only if the path stays collision-free.

Both steps change the joint path's geometry and therefore the satellite's final attitude (the
system is nonholonomic), so the satellite angle is re-integrated after every accepted move.
"""
from __future__ import annotations

from typing import Callable

import numpy as np

__all__ = ["cosine_resample", "shortcut", "round_corners", "corner_sweeps"]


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
             acceptable: Callable[[np.ndarray, int, int], bool], stride: int = 1) -> tuple[np.ndarray, int]:
    """Move the points between i and i+z onto the straight line from point i to point i+z,
    sweeping from the start to the end (i advancing by `stride`), `sweeps` times or until a sweep
    changes nothing.
    ``acceptable(candidate, i, i + z)`` decides each move (only points strictly between i and
    i + z differ from the current path).  Returns the new path and the number of accepted moves."""
    q = np.array(q, dtype=float)
    z = int(window)
    if z < 2 or len(q) <= z:
        return q, 0
    accepted = 0
    for _ in range(sweeps):
        changed = 0
        for i in range(0, len(q) - z, max(1, int(stride))):
            # The paper spaces the moved points evenly (j/z); we keep their arc-length fractions
            # instead, so the cosine spacing (and with it the smooth timing) survives.
            seg = np.linalg.norm(np.diff(q[i:i + z + 1], axis=0), axis=1)
            total = seg.sum()
            if total <= 0:
                continue
            frac = (np.cumsum(seg)[:-1] / total)[:, None]
            line = q[i] + frac * (q[i + z] - q[i])
            if np.abs(line - q[i + 1:i + z]).max() <= 1e-9:
                continue
            candidate = q.copy()
            candidate[i + 1:i + z] = line
            if acceptable(candidate, i, i + z):
                q = candidate
                changed += 1
        accepted += changed
        if not changed:
            break
    return q, accepted


def round_corners(q: np.ndarray, sweeps: int, segments_ok: Callable[[np.ndarray], np.ndarray],
                  respace: Callable[[np.ndarray], np.ndarray], rate: float = 0.25,
                  sweep: Callable[[np.ndarray, int, float], np.ndarray] | None = None) -> tuple[np.ndarray, int]:
    """Corner rounding (beyond the paper).  Shortcutting leaves a corner at each end of a moved
    window, and the timing spline turns every corner into a torque spike (several times the
    limits).  :func:`corner_sweeps` moves the points (``sweep(q, sweeps, rate)`` instead, if given:
    a compiled statement of the same sweeps); the result is re-spaced (``respace``) and must pass
    ``segments_ok`` too, else it is used without re-spacing.
    Returns the path and the number of sweeps kept."""
    q0 = np.array(q, dtype=float)
    count = int(sweeps)
    if count > 0 and len(q0) > 2:
        q = sweep(q0, count, rate) if sweep is not None else corner_sweeps(q0, count, segments_ok, rate)
        spaced = respace(q)
        return (spaced if segments_ok(spaced).all() else q), count
    return q0, 0


def corner_sweeps(q: np.ndarray, sweeps: int, segments_ok: Callable[[np.ndarray], np.ndarray],
                  rate: float = 0.25) -> np.ndarray:
    """The sweeps of :func:`round_corners`: Laplacian steps in red-black order move each interior
    point by `rate` times the part of its second difference across the path, toward its
    neighbours.  After each half-sweep ``segments_ok(path)`` judges every segment of the whole path
    (its satellite angles move with every point), and moved points next to a failing segment go
    back, until the path passes (up to 8 times; a half-sweep that still fails is dropped).
    A sweep that keeps neither half leaves the path as it found it, and the next would repeat it
    exactly (every step is a function of the path): the sweeps end there, as in the compiled
    statement (``postprocess.c``)."""
    q = np.array(q, dtype=float)
    for _ in range(int(sweeps)):
        kept = False
        for first in (1, 2):
            idx = np.arange(first, len(q) - 1, 2)
            # Only the step across the path: along it, the step would even out the cosine
            # spacing that the timing relies on.
            step = rate * (q[idx - 1] - 2 * q[idx] + q[idx + 1])
            tangent = q[idx + 1] - q[idx - 1]
            along = (step * tangent).sum(axis=1) / np.maximum((tangent * tangent).sum(axis=1), 1e-300)
            trial = q.copy()
            trial[idx] = q[idx] + step - along[:, None] * tangent
            for _attempt in range(8):
                bad = ~segments_ok(trial)
                if not bad.any():
                    break
                # Segment k joins points k and k+1: put back the moved ones among them.
                back = np.intersect1d(idx, np.union1d(np.nonzero(bad)[0], np.nonzero(bad)[0] + 1))
                if not len(back):
                    break
                trial[back] = q[back]
            else:
                bad = ~segments_ok(trial)
            if not bad.any():
                q, kept = trial, True
        if not kept:
            break
    return q
