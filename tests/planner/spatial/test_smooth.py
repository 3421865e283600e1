"""planner.spatial.smooth on spatial-hinge, a kinked joint path from the start (60 resampled points,
a few sweeps, for speed): the cosine resampling (points on the input path at the cosine arc lengths),
its densification when it collides, shortcutting that shortens the path while the final tip errors
stay within the rule's limits (max(e₀, min(tol, e₀ + tol/10))), and corner rounding that keeps the ends
and softens the corners without leaving free space."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from spatial_paths import POINTS, goal_at_the_end, kinked_path, smoothing_context

from planner.spatial.smooth import round_spatial_corners, smooth_spatial


@pytest.fixture(scope="module")
def ctx():
    return smoothing_context()


@pytest.fixture(scope="module")
def kinked(ctx):
    return kinked_path(ctx)


def _length(q) -> float:
    return float(np.linalg.norm(np.diff(q, axis=0), axis=1).sum())


def test_without_shortcutting_the_path_is_cosine_resampled(ctx, kinked):
    out = smooth_spatial(ctx, kinked, smooth=False)
    assert out.moves == 0 and out.points is out.resampled and len(out.resampled) == POINTS
    # Point i lies on the input path at arc length S/2 (1 - cos(π i / (N - 1))) (docs/design.md 3.8).
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(kinked, axis=0), axis=1))]
    at = s[-1] / 2 * (1 - np.cos(np.pi * np.arange(POINTS) / (POINTS - 1)))
    expected = np.column_stack([np.interp(at, s, kinked[:, j]) for j in range(kinked.shape[1])])
    np.testing.assert_allclose(out.resampled, expected, atol=1e-12)
    assert out.errors == ctx.path_errors(out.points)


def test_a_resampling_that_collides_everywhere_is_the_densest(ctx, kinked):
    """The point count is doubled up to three times while the resampled path collides; if it never
    stops colliding the densest (8 x) goes on."""
    nowhere = dataclasses.replace(ctx, search_checker=ctx.checker_at(0.5))      # nothing is valid
    out = smooth_spatial(nowhere, kinked, smooth=False)
    assert len(out.resampled) == 8 * POINTS
    np.testing.assert_array_equal(out.resampled[[0, -1]], kinked[[0, -1]])


@pytest.mark.parametrize("tolerance", [0.05, 1e-4])
def test_shortcutting_shortens_the_path_within_the_tip_error_limits(ctx, kinked, tolerance):
    at = goal_at_the_end(ctx, kinked, tolerance)
    out = smooth_spatial(at, kinked, smooth=True)
    assert out.moves > 0 and _length(out.points) < _length(out.resampled) - 1e-3
    np.testing.assert_array_equal(out.points[[0, -1]], out.resampled[[0, -1]])
    # Judged against the resampled path's own errors e0: at most max(e0, min(tol, e0 + tol/10)).
    e0, err = at.path_errors(out.resampled), at.path_errors(out.points)
    assert err.tip_position_error_m <= max(e0.tip_position_error_m,
                                           min(tolerance, e0.tip_position_error_m + tolerance / 10)) + 1e-12
    assert err.tip_angle_error_rad <= max(e0.tip_angle_error_rad,
                                          min(tolerance, e0.tip_angle_error_rad + tolerance / 10)) + 1e-12
    assert err.satellite_tilt_rad <= max(e0.satellite_tilt_rad, at.goal.satellite_max_tilt)
    assert out.errors.tip_position_error_m == pytest.approx(err.tip_position_error_m, rel=1e-6, abs=1e-12)
    assert at.valid_path(at.configs(out.points), at.smoothing_checker)


def test_a_looser_tolerance_lets_the_shortcut_go_further(ctx, kinked):
    loose = smooth_spatial(goal_at_the_end(ctx, kinked, 0.05), kinked, smooth=True)
    tight = smooth_spatial(goal_at_the_end(ctx, kinked, 1e-4), kinked, smooth=True)
    assert _length(loose.points) < _length(tight.points)
    # Never shorter than the straight line from the start to the end.
    assert _length(loose.points) >= np.linalg.norm(kinked[-1] - kinked[0]) - 1e-12


def test_no_sweeps_means_no_shortcutting(ctx, kinked):
    none = dataclasses.replace(ctx, scenario=dataclasses.replace(
        ctx.scenario, settings=ctx.settings.replace(smooth_sweeps=0)))
    out = smooth_spatial(goal_at_the_end(none, kinked, 0.05), kinked, smooth=True)
    assert out.moves == 0 and out.points is out.resampled


def test_corner_rounding_keeps_the_ends_and_softens_the_corners_in_free_space(ctx, kinked):
    shortcut = smooth_spatial(goal_at_the_end(ctx, kinked, 0.05), kinked, smooth=True).points
    rounded, sweeps = round_spatial_corners(ctx, shortcut)
    assert rounded.shape == shortcut.shape and 1 <= sweeps <= ctx.settings.smooth_rounding_sweeps
    np.testing.assert_array_equal(rounded[[0, -1]], shortcut[[0, -1]])
    corner = lambda q: float(np.abs(np.diff(q, 2, axis=0)).max())    # noqa: E731
    assert corner(rounded) < 0.7 * corner(shortcut)
    assert np.all(ctx.valid_segments(ctx.configs(rounded), ctx.search_checker))
