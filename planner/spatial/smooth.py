"""The smoothing stage of a spatial plan: cosine resampling that stays collision-free,
shortcutting that keeps the final tip within bounds and the tilt within its bound, and corner
rounding ahead of the refinement.  The path operations are :mod:`planner.path.smooth`'s, shared
with the planar pipeline; only what a move must keep is spatial."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..path.smooth import cosine_resample, round_corners, shortcut
from .context import SpatialContext, SpatialTipErrors
from .path_kernel import SpatialShortcutLimits
from .quaternion import quat_cumprod, quat_mul

__all__ = ["SpatialSmoothedPath", "smooth_spatial", "shortcut_reference"]


@dataclass(frozen=True)
class SpatialSmoothedPath:
    resampled: np.ndarray       # the cosine-resampled path (collision-free where possible)
    points: np.ndarray          # after shortcutting (the resampled path if nothing moved)
    moves: int                  # shortcut moves kept
    errors: SpatialTipErrors    # final tip errors of ``points``


def _resample(ctx: SpatialContext, q: np.ndarray, n_points: int, doublings: int = 3) -> np.ndarray:
    """Cosine resampling, the number of points doubled (up to ``doublings`` times) until the
    resampled path is collision-free at the planning margin."""
    for k in range(doublings + 1):
        points = cosine_resample(q, n_points * 2 ** k)
        if ctx.valid_path(ctx.configs(points), ctx.search_checker):
            break
    return points


def _limits(ctx: SpatialContext, errors: SpatialTipErrors) -> SpatialShortcutLimits:
    """A move never pushes the final tip error past the tolerances (nor more than a tenth of them
    beyond the unsmoothed error ``errors``) nor the tilt past its bound."""
    goal = ctx.goal
    pos = errors.tip_position_error_m
    ang = errors.tip_angle_error_rad
    return SpatialShortcutLimits(
        goal_position=tuple(goal.tip_position), goal_quat=tuple(goal.tip_quat), e0=tuple(ctx.e0),
        position_limit=max(pos, min(goal.position_tolerance, pos + goal.position_tolerance / 10)),
        angle_limit=max(ang, min(goal.angle_tolerance, ang + goal.angle_tolerance / 10)),
        tilt_limit=max(errors.satellite_tilt_rad, goal.satellite_max_tilt))


def _window(ctx: SpatialContext, points: np.ndarray) -> tuple[int, int]:
    """The shortcut's window and stride: the settings' window in points of the resampled path."""
    s = ctx.settings
    dense = max(1, len(points) // s.smooth_points)
    return s.smooth_window * dense, dense


def _shortcut(ctx: SpatialContext, points: np.ndarray,
              limits: SpatialShortcutLimits | None = None) -> tuple[np.ndarray, int]:
    """Shortcutting at the smoothing margin (:func:`shortcut_reference`) in one compiled call."""
    e = ctx.attitudes(points)
    window, stride = _window(ctx, points)
    limits = limits or _limits(ctx, ctx.tip_errors(e[-1], points[-1]))
    return ctx.path_kernel(ctx.smoothing_checker).shortcut(points, e, limits, window, ctx.settings.smooth_sweeps,
                                                           stride)


def shortcut_reference(ctx: SpatialContext, points: np.ndarray,
                       limits: SpatialShortcutLimits | None = None) -> tuple[np.ndarray, int]:
    """Shortcutting at the smoothing margin that keeps the final tip and the tilt within
    ``limits`` (default :func:`_limits`): a move changes the attitude, so the final tip pose, too.
    The statement the compiled shortcut (``modelgen/kernels/path3d.c``) is tested against."""
    increment = ctx.model.fn["attitude_increment"]
    state = {"e": ctx.attitudes(points)}
    limits = limits or _limits(ctx, ctx.tip_errors(state["e"][-1], points[-1]))

    def acceptable(candidate, i, j):
        # Only segments i..j moved; every later attitude turns by the same rotation, on the left
        # (ε_k = ε_j ⊗ δ_(j..k), so ε_k' = ε_j' ⊗ ε_j⁻¹ ⊗ ε_k).
        inc = increment.batch(np.ascontiguousarray(candidate[i:j]), np.ascontiguousarray(candidate[i + 1:j + 1]))
        e = state["e"].copy()
        e[i:j + 1] = quat_cumprod(e[i], inc)
        turn = quat_mul(e[j], np.r_[state["e"][j][:1], -state["e"][j][1:]])
        tail = quat_mul(turn, state["e"][j + 1:])
        e[j + 1:] = tail / np.linalg.norm(tail, axis=-1, keepdims=True)     # no drift over many moves
        err = ctx.tip_errors(e[-1], candidate[-1])
        if (err.tip_position_error_m > limits.position_limit or err.tip_angle_error_rad > limits.angle_limit
                or err.satellite_tilt_rad > limits.tilt_limit):
            return False
        configs = np.column_stack([e, candidate])
        for a, b in ((i, j + 1), (j, len(e))):
            if b - a > 1 and not ctx.valid_path(configs[a:b], ctx.smoothing_checker):
                return False
        state["e"] = e
        return True

    window, stride = _window(ctx, points)
    return shortcut(points, window, ctx.settings.smooth_sweeps, acceptable, stride=stride)


def round_spatial_corners(ctx: SpatialContext, points: np.ndarray) -> tuple[np.ndarray, int]:
    """Corner rounding of the shortcut path (:func:`planner.path.smooth.round_corners`) at the
    planning margin; the refinement restores the final pose it changes."""
    def segments_ok(candidate):
        return ctx.valid_segments(ctx.configs(candidate), ctx.search_checker)

    return round_corners(points, ctx.settings.smooth_rounding_sweeps, segments_ok,
                         lambda q: cosine_resample(q, len(q)))


def smooth_spatial(ctx: SpatialContext, q: np.ndarray, smooth: bool) -> SpatialSmoothedPath:
    """Resampling, then (if ``smooth`` and sweeps are set) shortcutting."""
    s = ctx.settings
    resampled = _resample(ctx, q, s.smooth_points)
    points, moves = resampled, 0
    if smooth and s.smooth_sweeps > 0:
        points, moves = _shortcut(ctx, resampled)
    return SpatialSmoothedPath(resampled=resampled, points=points, moves=moves, errors=ctx.path_errors(points))
