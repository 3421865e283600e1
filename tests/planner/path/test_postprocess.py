"""planner.path.postprocess, the smoothing stage on a planning context (Scenario A's robot, obstacles left to
stand-in validators): the shortcut limits worked out by hand, the resampling's doublings until both gates pass,
the reference shortcutting's moves judged by a full re-integration of Θ (tip within the limits, a final Θ in range
kept in range), the fallback to it without the kernel, corner rounding held back by a refusing validator, and the
stage's assembly.  (That the compiled passes make the reference's decisions is test_postprocess_kernel.py's.)"""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from planner.context import PlanningContext
from planner.kinematics import TipErrors
from planner.model import load_model
from planner.path import postprocess
from planner.path.postprocess import (
    resample_collision_free,
    round_path_corners,
    shortcut_limits,
    shortcut_path,
    shortcut_path_reference,
    smooth_stage,
)
from planner.scenario import load_scenario, with_settings

ROOT = Path(__file__).resolve().parents[3]


class Stand:
    """A validator: accepts (or refuses) everything, or only paths of at least ``min_points`` configurations;
    counts its calls."""

    def __init__(self, accept: bool = True, min_points: int = 0):
        self.accept, self.min_points, self.paths = accept, min_points, []

    def valid_path(self, configs):
        self.paths.append(len(configs))
        return self.accept and len(configs) >= self.min_points

    def __call__(self, start, states):
        return np.full(len(start), self.accept)


def _zigzag(q0, count=40):
    s = np.linspace(0.0, 1.0, count)[:, None]
    return q0 + s * np.array([0.4, -0.3, 0.3]) + 0.04 * np.sin(7 * np.pi * s) * np.array([1.0, 1.0, -1.0])


@pytest.fixture(scope="module")
def base():
    sc = load_scenario(ROOT / "params" / "scenarios" / "scenario_a.toml")
    return with_settings(sc, {"smooth_points": 40}, "test"), load_model(sc.robot.path)


def _ctx(base, goal_at=None, sat_range=None, search=None, scenario_margin=None, smoothing=None):
    """The context, its goal optionally moved to the tip pose at the end of the path ``goal_at`` (with its Θ)."""
    sc, model = base
    ctx = PlanningContext.build(sc, model)
    if goal_at is not None:
        sat = ctx.satellite_angles(goal_at)
        tip = model.tip_pose(sat[-1], goal_at[-1], ctx.com)
        lo, hi = sat_range(sat[-1]) if sat_range else (-1.0, 1.0)
        goal = dataclasses.replace(sc.goal, tip_position=(tip[0], tip[1]), tip_angle=tip[2], sat_angle_range=(lo, hi))
        ctx = dataclasses.replace(ctx, scenario=dataclasses.replace(sc, goal=goal))
    return dataclasses.replace(ctx, search_validator=search or Stand(), validator=scenario_margin or Stand(),
                               smoothing_validator=smoothing or Stand())


def _limits(position, angle, sat_last=0.0, sat_range=(-0.1, 0.1)):
    goal = SimpleNamespace(position_tolerance=0.05, angle_tolerance=math.radians(5), sat_angle_range=sat_range,
                           tip_position=(1.0, -0.5), tip_angle=0.3)
    ctx = SimpleNamespace(goal=goal, tip_errors=lambda sat, q: TipErrors(position, angle, sat))
    return shortcut_limits(ctx, np.zeros((3, 2)), np.array([0.0, 0.0, sat_last]))


def test_shortcut_limits_allow_a_tenth_of_the_tolerance_never_past_it():
    tol_ang = math.radians(5)
    # Well inside: e0 + tol/10.  Near the tolerance: the tolerance.  Beyond it: e0 itself (never worse).
    for e0, expected in ((0.001, 0.006), (0.048, 0.05), (0.08, 0.08)):
        assert _limits(e0, 0.0).position_limit == pytest.approx(expected)
    for e0, expected in ((0.01, 0.01 + tol_ang / 10), (0.085, tol_ang), (0.2, 0.2)):
        assert _limits(0.0, e0).angle_limit == pytest.approx(expected)
    limits = _limits(0.0, 0.0, sat_last=0.05)
    assert limits.goal == (1.0, -0.5, 0.3) and limits.sat_range == (-0.1, 0.1) and limits.keep_range
    assert not _limits(0.0, 0.0, sat_last=0.2).keep_range


def test_resampling_doubles_until_the_path_and_its_timing_pass(base):
    sc, model = base
    q = _zigzag(np.array(sc.start.joints))
    # The path gate (planning margin) passes from 80 points; the timing gate (scenario margin) refuses the first
    # timed trajectory (of the 80 points) and accepts the second (of 160).
    search, timed = Stand(min_points=80), Stand()
    timed.valid_path = lambda configs: timed.paths.append(len(configs)) or len(timed.paths) >= 2
    points = resample_collision_free(_ctx(base, search=search, scenario_margin=timed), q, 20)
    assert search.paths == [20, 40, 80, 160] and len(points) == 160
    assert timed.paths == [int(sc.duration * sc.settings.sample_rate) + 1] * 2      # the timed samples, twice
    np.testing.assert_allclose(points[[0, -1]], q[[0, -1]], atol=1e-15)


def test_resampling_gives_the_densest_when_nothing_passes(base):
    sc, model = base
    q = _zigzag(np.array(sc.start.joints))
    search = Stand(accept=False)
    points = resample_collision_free(_ctx(base, search=search), q, 20, doublings=2)
    assert search.paths == [20, 40, 80] and len(points) == 80


def test_reference_shortcuts_keep_the_re_integrated_tip_within_the_limits(base):
    sc, model = base
    q = _zigzag(np.array(sc.start.joints))
    ctx = _ctx(base, goal_at=q)                       # e0 = 0: each move may cost up to a tenth of the tolerance
    limits = shortcut_limits(ctx, q, ctx.satellite_angles(q))
    points, moves = shortcut_path_reference(ctx, q)
    assert moves > 0 and not np.allclose(points, q)
    np.testing.assert_array_equal(points[[0, -1]], q[[0, -1]])
    # Θ integrated afresh along the result (the moves updated it incrementally).
    err = ctx.path_errors(points)
    assert err.tip_position_error_m <= limits.position_limit and err.tip_angle_error_rad <= limits.angle_limit
    assert err.tip_position_error_m > 0                 # the moves did turn the satellite


def test_reference_shortcuts_keep_a_final_satellite_angle_in_its_range(base):
    sc, model = base
    q = _zigzag(np.array(sc.start.joints))
    ctx = _ctx(base, goal_at=q, sat_range=lambda end: (end - 1e-5, end + 1e-5))
    lo, hi = ctx.goal.sat_angle_range
    points, moves = shortcut_path_reference(ctx, q)
    free, free_moves = shortcut_path_reference(_ctx(base, goal_at=q), q)
    assert not lo <= ctx.satellite_angles(free)[-1] <= hi      # unconstrained, the moves leave the range
    assert lo <= ctx.satellite_angles(points)[-1] <= hi and moves < free_moves


def test_refused_moves_leave_the_path(base):
    sc, model = base
    q = _zigzag(np.array(sc.start.joints))
    points, moves = shortcut_path_reference(_ctx(base, goal_at=q, smoothing=Stand(accept=False)), q)
    assert moves == 0 and np.array_equal(points, q)


def test_without_the_kernel_shortcutting_is_the_reference(base, monkeypatch):
    sc, model = base
    q = _zigzag(np.array(sc.start.joints))
    ctx = _ctx(base, goal_at=q)
    monkeypatch.setattr(postprocess, "has_postprocess_kernel", lambda model: False)
    fallback = shortcut_path(ctx, q)
    reference = shortcut_path_reference(ctx, q)
    assert fallback[1] == reference[1] > 0 and np.array_equal(fallback[0], reference[0])


def test_corner_rounding_moves_only_what_the_validator_allows(base):
    sc, model = base
    # A gentle wave across the chord (rounding moves points only across the path).
    s = np.linspace(0.0, 1.0, 40)[:, None]
    q = np.array(sc.start.joints) + s * [0.4, -0.3, 0.3] + 0.02 * np.sin(5 * np.pi * s) * np.array([0.0, 1.0, 1.0])
    sweeps = sc.settings.smooth_rounding_sweeps
    rounded, count = round_path_corners(_ctx(base), q, compiled=False)
    held, held_count = round_path_corners(_ctx(base, search=Stand(accept=False)), q, compiled=False)
    assert count == held_count == sweeps
    # Accepted: the zigzag flattens toward its chord, the ends stay.  Refused: nothing moves.
    chord = (q[-1] - q[0]) / np.linalg.norm(q[-1] - q[0])
    off_chord = lambda p: np.linalg.norm((p - q[0]) - np.outer((p - q[0]) @ chord, chord), axis=1).max()  # noqa: E731
    assert off_chord(rounded) < 0.5 * off_chord(q)
    np.testing.assert_allclose(rounded[[0, -1]], q[[0, -1]], atol=1e-12)
    np.testing.assert_array_equal(held, q)
    none = dataclasses.replace(_ctx(base), scenario=with_settings(sc, {"smooth_rounding_sweeps": 0}, "test"))
    unrounded, zero = round_path_corners(none, q, compiled=False)
    assert zero == 0 and np.array_equal(unrounded, q)


def test_smooth_stage_without_smoothing_is_the_resampled_path(base, monkeypatch):
    sc, model = base
    monkeypatch.setattr(postprocess, "has_postprocess_kernel", lambda model: False)     # stand-in validators
    q = _zigzag(np.array(sc.start.joints))
    ctx = _ctx(base, goal_at=q)
    off = smooth_stage(ctx, q, smooth=False)
    assert off.moves == 0 and off.points is off.resampled and len(off.points) == sc.settings.smooth_points
    assert off.errors == ctx.path_errors(off.points)
    on = smooth_stage(ctx, q, smooth=True)
    assert on.moves > 0 and np.array_equal(on.resampled, off.resampled) and not np.allclose(on.points, off.points)
    assert on.errors == ctx.path_errors(on.points)
