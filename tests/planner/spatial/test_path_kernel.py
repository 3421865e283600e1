"""planner.spatial.path_kernel (modelgen/kernels/path3d.c) against the statements it compiles.
The shortcutting against planner.spatial.smooth.shortcut_reference, on spatial-hinge's Panda: a kinked
joint path from the start (60 resampled points, 5 sweeps), the goal at its end within loose and tight
tolerances (each of the position, angle and tilt limits rejecting moves), a fine resolution, and
checkers at growing margins (the path's own limit, just past it, and one that rejects every move):
the same moves and the same points to the last bit, with the segments of the rest a move turns skipped
once checked (while they turn less than they allow); the same on a real plan's path (spatial-handle,
where moves are also rejected for collisions).  The dense check against SpatialContext.valid_path
on stretches of the path, with and without their first point, and on a segment whose collision
lies between every eighth of its 64 subdivisions (a small sphere placed there).  A NaN path (found before any
check, as NumPy does) and a wrong shape are refused."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from spatial_paths import POINTS, goal_at_the_end, kinked_path, smoothing_context

from planner.path.smooth import cosine_resample
from planner.spatial.path_kernel import SpatialShortcutLimits
from planner.spatial.smooth import _limits, _shortcut, shortcut_reference


@pytest.fixture(scope="module")
def ctx():
    return smoothing_context()


@pytest.fixture(scope="module")
def kinked(ctx):
    """The kinked path's resampled points."""
    return cosine_resample(kinked_path(ctx), POINTS)


# (position tolerance, angle tolerance, the tilt limit's fraction of the unsmoothed tilt, resolution):
# loose; tight (the position limit rejects); the angle limit alone tight; the tilt limit below the
# path's own (moves must lower it); a fine resolution (segments subdivided up to the 64 times the
# dense check allows).
CASES = {"loose": (0.05, 0.05, None, None), "tight": (1e-4, 1e-4, None, None),
         "tight-angle": (0.05, 1e-5, None, None), "tight-tilt": (0.05, 0.05, 0.999, None),
         "fine": (0.05, 0.05, None, 1e-4)}


def _case(ctx, kinked, name, extra):
    """(the context, the shortcut's limits) of a case."""
    pos, ang, tilt, resolution = CASES[name]
    at = goal_at_the_end(ctx, kinked, pos, ang)
    at = dataclasses.replace(at, smoothing_checker=at.checker_at(extra))
    if resolution is not None:
        at = dataclasses.replace(at, resolution=resolution)
    limits = _limits(at, at.path_errors(kinked))
    if tilt is not None:
        limits = dataclasses.replace(limits, tilt_limit=tilt * at.path_errors(kinked).satellite_tilt_rad)
    return at, limits


@pytest.mark.parametrize("name", list(CASES))
@pytest.mark.parametrize("extra", [0.0, 0.105, 0.106, 0.5])
def test_the_compiled_shortcut_makes_the_reference_moves(ctx, kinked, name, extra):
    at, limits = _case(ctx, kinked, name, extra)
    fast, fast_moves = _shortcut(at, kinked, limits)
    slow, slow_moves = shortcut_reference(at, kinked, limits)
    assert fast_moves == slow_moves
    np.testing.assert_array_equal(fast, slow)
    if fast_moves > 10:              # the turned rests' segments checked before are skipped
        assert at.path_kernel(at.smoothing_checker).last_shortcut.skipped > 0


def test_the_hinge_cases_keep_every_move_or_reject_some_for_each_limit_or_all(ctx, kinked):
    moves = {}
    for name in CASES:
        for extra in (0.0, 0.5):
            at, limits = _case(ctx, kinked, name, extra)
            moves[name, extra] = shortcut_reference(at, kinked, limits)[1]
    for name in ("tight", "tight-angle", "tight-tilt"):
        assert 0 <= moves[name, 0.0] < moves["loose", 0.0], name
    assert all(moves[name, 0.5] == 0 for name in CASES)
    fine, _ = _case(ctx, kinked, "fine", 0.0)
    assert fine._steps(fine.configs(kinked)[:-1], fine.configs(kinked)[1:]) == 64


class _CountingChecker:
    """A compiled checker that counts the batches with an invalid configuration."""

    def __init__(self, checker):
        self.checker, self.failed = checker, 0

    def valid_configs(self, configs, com):
        ok = self.checker.valid_configs(configs, com)
        self.failed += not ok.all()
        return ok

    def __getattr__(self, name):
        return getattr(self.checker, name)


def test_a_plans_shortcut_makes_the_reference_moves(handle_plan):
    # A real path (spatial-handle, the shared fixture's plan) and the full 20 sweeps: moves are
    # rejected for collisions there too.
    from planner.spatial.smooth import _resample
    ctx = handle_plan.context
    points = _resample(ctx, handle_plan.raw_path.q, ctx.settings.smooth_points)
    counting = _CountingChecker(ctx.smoothing_checker)
    slow, slow_moves = shortcut_reference(dataclasses.replace(ctx, smoothing_checker=counting), points)
    fast, fast_moves = _shortcut(ctx, points)
    assert counting.failed > 0 and 0 < slow_moves
    assert fast_moves == slow_moves
    np.testing.assert_array_equal(fast, slow)
    counts = ctx.path_kernel(ctx.smoothing_checker).last_shortcut
    assert counts.moves == fast_moves and counts.skipped > counts.kept > 0    # turned rests checked once


def test_a_nan_path_and_a_wrong_shape_are_refused(ctx, kinked):
    e = ctx.attitudes(kinked)
    limits = SpatialShortcutLimits(tuple(ctx.goal.tip_position), tuple(ctx.goal.tip_quat), tuple(ctx.e0), 1.0, 1.0, 1.0)
    bad = kinked.copy()
    bad[30, 2] = np.nan
    for extra in (0.0, 0.5):            # at 0.5 every configuration is invalid: NaN is found first all the same
        kernel = ctx.path_kernel(ctx.checker_at(extra))
        with pytest.raises(ValueError, match="NaN"):
            kernel.shortcut(bad, ctx.attitudes(bad), limits, 10, 2)
        with pytest.raises(ValueError, match="NaN"):
            kernel.valid_path(ctx.configs(bad))
        with pytest.raises(ValueError, match="NaN"):
            kernel.valid_path(ctx.configs(bad), skip_first=True)
    with pytest.raises(ValueError, match="attitudes"):
        kernel.shortcut(kinked, e[:-1], limits, 10, 2)
    with pytest.raises(ValueError, match="expected"):
        kernel.valid_path(kinked)


@pytest.mark.parametrize("resolution", [None, 1e-4])
@pytest.mark.parametrize("extra", [0.0, 0.105, 0.106, 0.12])
def test_the_compiled_path_check_is_valid_path(ctx, kinked, extra, resolution):
    # Whole paths, stretches of them, single points and edges without their first point, at margins
    # around the kinked path's own, at the context's resolution and a fine one (64 subdivisions):
    # the verdicts of SpatialContext.valid_path (of the dense rows after the first, for an edge).
    if resolution is not None:
        ctx = dataclasses.replace(ctx, resolution=resolution)
    checker = ctx.checker_at(extra)
    kernel = ctx.path_kernel(checker)
    configs = ctx.configs(kinked)
    rng = np.random.default_rng(int(extra * 1000))
    stretches = [(0, len(configs)), (0, 1), (59, 60)] + [tuple(sorted(rng.choice(61, 2, replace=False)))
                                                         for _ in range(40)]
    verdicts = set()
    for a, b in stretches:
        part = configs[a:b]
        want = ctx.valid_path(part, checker)
        assert kernel.valid_path(part) == want, (a, b)
        edge = bool(np.all(ctx.valid_configs(ctx.dense(part)[1:], checker))) if len(part) else True
        assert kernel.valid_path(part, skip_first=True) == edge, (a, b)
        verdicts |= {want, edge}
    assert verdicts == ({True} if extra <= 0.105 else {True, False})   # the path's own limit: 0.105-0.106 m
    assert ctx.path_kernel(checker) is kernel                   # built once per checker


def test_a_collision_between_coarse_samples_is_found_at_64_subdivisions(ctx, kinked):
    """A long segment (64 subdivisions at a fine resolution) and a small sphere placed off the tip's
    path between two of every eighth sample: the dense check finds it, as SpatialContext.valid_path
    does, where eight subdivisions pass."""
    from planner.scenario_spatial import SphereObstacle
    from planner.validity.spatial import SpatialChecker
    from planner.validity.spatial_compiled import CompiledSpatialChecker

    ctx = dataclasses.replace(ctx, resolution=1e-4)
    part = ctx.configs(kinked)[[0, 30]]
    fine, coarse = ctx.dense(part), ctx.dense(part, 8)
    assert len(fine) == 65 and ctx.valid_path(part)
    tips = ctx.model.fn["tip_pose"].batch(fine[:, :4].copy(), fine[:, 4:].copy(), ctx.com)[:, :3]
    out = np.cross(tips[37] - tips[35], tips[36] - ctx.com)
    center = tips[36] + 0.1 * out / np.linalg.norm(out)        # sample 36 of 64: between 32 and 40
    sc = ctx.scenario

    def checker(radius):
        obstacles = (*sc.obstacles, SphereObstacle(center=tuple(center), radius=radius))
        return CompiledSpatialChecker(ctx.model, SpatialChecker(sc.robot, obstacles, sc.margin, ctx.allowed))

    def largest_passing(states):
        lo, hi = 0.0, 0.1
        for _ in range(40):
            mid = (lo + hi) / 2
            lo, hi = (mid, hi) if ctx.valid_configs(states, checker(mid)).all() else (lo, mid)
        return lo

    fine_radius, coarse_radius = largest_passing(fine), largest_passing(coarse)
    assert fine_radius < coarse_radius
    between = checker((fine_radius + coarse_radius) / 2)
    assert ctx.valid_configs(coarse, between).all()
    assert not ctx.valid_path(part, between)
    assert not ctx.path_kernel(between).valid_path(part)
    assert not ctx.path_kernel(between).valid_path(part, skip_first=True)


@pytest.mark.parametrize("fraction", [1 / 3, 0.6])
def test_a_rest_turned_into_an_obstacle_is_checked_again(ctx, kinked, fraction):
    """A small sphere where the moves' turns carry the path's last tip (that fraction of the way
    from where it starts to where the unobstructed shortcut leaves it: its joints stay, its
    attitude turns): the reference rejects the moves that would turn the rest into it, and the
    compiled shortcut, which skips a segment checked before only while it has turned by less than
    it allows, makes the same moves."""
    from planner.scenario_spatial import SphereObstacle
    from planner.validity.spatial import SpatialChecker
    from planner.validity.spatial_compiled import CompiledSpatialChecker

    at, limits = _case(ctx, kinked, "loose", 0.0)
    free, free_moves = shortcut_reference(at, kinked, limits)
    tip = at.model.fn["tip_pose"]
    start = np.asarray(tip(at.attitudes(kinked)[-1], kinked[-1], at.com))[:3].ravel()
    end = np.asarray(tip(at.attitudes(free)[-1], free[-1], at.com))[:3].ravel()
    way = end - start
    radius, link = 0.005, at.smoothing_checker.reference.radius[-1]
    center = start + fraction * way + way / np.linalg.norm(way) * (radius + link + at.smoothing_checker.margin)
    sc = at.scenario
    obstacles = (*sc.obstacles, SphereObstacle(center=tuple(center), radius=radius))
    blocked = dataclasses.replace(at, smoothing_checker=CompiledSpatialChecker(
        at.model, SpatialChecker(sc.robot, obstacles, at.smoothing_checker.margin, at.allowed)))
    assert blocked.valid_path(blocked.configs(kinked), blocked.smoothing_checker)
    slow, slow_moves = shortcut_reference(blocked, kinked, limits)
    fast, fast_moves = _shortcut(blocked, kinked, limits)
    assert slow_moves < free_moves                                  # the sphere turned moves away
    assert fast_moves == slow_moves
    np.testing.assert_array_equal(fast, slow)
    assert blocked.path_kernel(blocked.smoothing_checker).last_shortcut.skipped > 0
