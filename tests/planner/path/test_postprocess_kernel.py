"""The compiled post-processing passes (modelgen/kernels/postprocess.c) against their Python
statements (planner.path.postprocess's *_reference, planner.path.smooth): on paths of real
searches they must make the same decisions, trial for trial, hence the same points to the bit:
the shortcutting, and the corner rounding of its result."""
from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np
import pytest

from planner import registry
from planner.context import PlanningContext
from planner.model import load_model
from planner.path.connect import choose_connection
from planner.path.postprocess import resample_collision_free, round_path_corners, shortcut_path, shortcut_path_reference
from planner.path.postprocess_kernel import _check_layout, _checker_struct, has_postprocess_kernel
from planner.path.smooth import cosine_resample
from planner.scenario import load_scenario, with_settings
from planner.search.pep import find_peps

ROOT = Path(__file__).resolve().parents[3]


def _raw_path(name, seed, iterations=2000, planner="birrt-pvm"):
    sc = load_scenario(ROOT / "params" / "scenarios" / f"{name}.toml")
    sc = with_settings(sc, {"seed": seed, "iterations": iterations, "planner": planner}, "test")
    model = load_model(sc.robot.path)
    ctx = PlanningContext.build(sc, model)
    entry = registry.get(planner)
    peps = (find_peps(model, sc, ctx.search_reference, ctx.com, sc.settings).nodes if entry.trees == 2
            else np.zeros((0, model.node_size)))
    found = entry.search_function()(ctx, peps, np.random.default_rng(seed), entry=entry)
    raw, _ = choose_connection(model, found, ctx.search_validator, ctx.com, ctx.goal)
    return ctx, raw.q


def _same_shortcut(ctx, points):
    """Shortcutting, then the corner rounding of its result, compiled and in Python."""
    fast, fast_moves = shortcut_path(ctx, points)
    slow, slow_moves = shortcut_path_reference(ctx, points)
    assert fast_moves == slow_moves
    assert np.array_equal(fast, slow)
    rounded, sweeps = round_path_corners(ctx, fast)
    reference, reference_sweeps = round_path_corners(ctx, fast, compiled=False)
    assert sweeps == reference_sweeps == ctx.settings.smooth_rounding_sweeps
    assert np.array_equal(rounded, reference)
    return fast_moves, not np.array_equal(rounded, fast)


@pytest.mark.parametrize("name,seed", [("scenario_a", 3), ("scenario_b", 2)])
def test_shortcut_kernel_makes_the_reference_decisions(name, seed):
    ctx, raw = _raw_path(name, seed)
    assert has_postprocess_kernel(ctx.model)
    points = resample_collision_free(ctx, raw, ctx.settings.smooth_points)
    moves, rounded = _same_shortcut(ctx, points)
    assert rounded        # the corners moved
    assert 0 < moves      # moves were accepted, and (below) some trials were not
    assert moves < ctx.settings.smooth_sweeps * (len(points) - ctx.settings.smooth_window)


def test_shortcut_kernel_on_a_densified_path_with_a_wider_window_and_stride():
    """Four times smooth_points: window 4 z, stride 4 (the kernel's increments cache is exercised)."""
    ctx, raw = _raw_path("scenario_a", 5)
    moves, rounded = _same_shortcut(ctx, cosine_resample(raw, 4 * ctx.settings.smooth_points))
    assert moves > 0 and rounded


@pytest.mark.slow
@pytest.mark.parametrize("name,planner,seed", [("scenario_a", "rrt-pvm", 1), ("scenario_b", "birrt-torque", 2),
                                               ("scenario_b", "birrt-pvm", 6), ("scenario_a", "birrt-pvm", 7)])
def test_shortcut_kernel_makes_the_reference_decisions_for_every_planner(name, planner, seed):
    ctx, raw = _raw_path(name, seed, iterations=10000, planner=planner)
    _same_shortcut(ctx, resample_collision_free(ctx, raw, ctx.settings.smooth_points))


class _Turned:
    """``<robot>_valid_turned`` on one certificate: is a stretch (a point, m = 0, or a segment's m
    interpolations) valid, by the certificate of its last check or by checking it."""

    def __init__(self, ctx):
        self.model, self.validator = ctx.model, ctx.smoothing_validator
        size = _check_layout(self.model)
        n = self.model.n
        assert size == 8 * (2 * n + 5)
        self.fn = self.model.lib[f"{self.model.robot.c_name}_valid_turned"]
        self.fn.argtypes = [ctypes.c_void_p] * 2 + [ctypes.c_double] * 2 + [ctypes.c_void_p] * 2 + [ctypes.c_longlong]
        self.fn.restype = ctypes.c_int
        self.checker, self.keep = _checker_struct(self.validator)
        self.cert = np.zeros(2 * n + 5)
        self.cert[2 * n + 2] = -1.0                                 # clear: nothing certified
        self.n = n

    @property
    def certified_sat(self) -> float:
        return float(self.cert[2 * self.n])

    def __call__(self, sat, step, qa, qb, m) -> int:
        qa, qb = np.ascontiguousarray(qa, dtype=float), np.ascontiguousarray(qb, dtype=float)
        return self.fn(ctypes.addressof(self.checker), self.cert.ctypes.data, float(sat), float(step),
                       qa.ctypes.data, qb.ctypes.data, int(m))

    def checked(self, sat, step, qa, qb, m) -> bool:
        """The plain answer: every configuration of the stretch, computed as the kernel does."""
        if m == 0:
            configs = np.concatenate([[sat], qa])[None]
        else:
            f = np.arange(1, m + 1) / m
            configs = np.column_stack([sat + f * step, qa + f[:, None] * (np.asarray(qb) - qa)])
        return bool(self.validator.checker.valid_config_rows(self.model, configs, self.validator.com).all())


def _valid_point(ctx, rng):
    lo, hi = ctx.reference.joint_lower, ctx.reference.joint_upper
    while True:
        q = rng.uniform(lo, hi)
        if ctx.smoothing_validator.checker.valid_config_rows(ctx.model, np.concatenate([[ctx.sat0], q])[None],
                                                             ctx.smoothing_validator.com)[0]:
            return q


def test_a_certificate_serves_only_the_same_joints_turned_within_its_clearance():
    sc = load_scenario(ROOT / "params" / "scenarios" / "scenario_a.toml")
    ctx = PlanningContext.build(sc, load_model(sc.robot.path))
    turned, rng, sat = _Turned(ctx), np.random.default_rng(3), ctx.sat0
    turns = np.linspace(0.0, 2 * np.pi, 4001)[1:]
    while True:        # joints that some turn of Θ brings into collision
        q = _valid_point(ctx, rng)
        colliding = [d for d in turns if not turned.checked(sat + d, 0.0, q, q, 0)]
        if colliding:
            break
    assert turned(sat, 0.0, q, q, 0) == 1 and turned.certified_sat == sat        # checked, then certified
    assert turned(sat + 1e-7, 0.0, q, q, 0) == 1 and turned.certified_sat == sat   # served by the certificate
    # Other joints are checked, not certified: a colliding configuration is refused.
    lo, hi = ctx.reference.joint_lower, ctx.reference.joint_upper
    bad = next(c for c in rng.uniform(lo, hi, (500, ctx.model.n)) if not turned.checked(sat, 0.0, c, c, 0))
    turned(sat, 0.0, q, q, 0)
    assert turned(sat, 0.0, bad, bad, 0) == 0
    # The same joints turned until they collide: refused, whatever the certificate said before.
    turned(sat, 0.0, q, q, 0)
    assert turned(sat + colliding[0], 0.0, q, q, 0) == 0


def test_certified_answers_are_the_checks_on_turned_segments():
    """Stretches near the obstacles, each turned again and again by small angles (as the shortcut's
    rest is), now and then given another Θ step, other end joints or another subdivision: every
    answer equals the plain check."""
    sc = load_scenario(ROOT / "params" / "scenarios" / "scenario_b.toml")
    ctx = PlanningContext.build(sc, load_model(sc.robot.path))
    turned, rng = _Turned(ctx), np.random.default_rng(4)
    served = answers = invalid = 0
    for _ in range(80):
        qa = _valid_point(ctx, rng)
        qb = qa + rng.normal(0.0, 0.05, ctx.model.n)
        m = int(rng.integers(0, 4))
        sat, step = ctx.sat0, float(rng.normal(0.0, 0.01))
        for _ in range(30):
            change = rng.uniform()
            if change < 0.1:
                step = float(rng.normal(0.0, 0.3))
            elif change < 0.2:
                qb = qa + rng.normal(0.0, 0.3, ctx.model.n)
            elif change < 0.3:
                m = int(rng.integers(0, 4))
            else:
                sat += float(rng.normal(0.0, 0.004))
            b = qb if m else qa
            before = turned.certified_sat
            got = turned(sat, step, qa, b, m)
            assert got == turned.checked(sat, step, qa, b, m)
            served += got == 1 and turned.certified_sat == before
            invalid += got == 0
            answers += 1
    assert served > answers / 5 and invalid > 50


@pytest.mark.parametrize("name,seed", [("scenario_a", 3), ("scenario_b", 2)])
def test_corner_sweeps_make_the_reference_decisions_on_wiggled_paths(name, seed):
    """Shortcut paths with wiggles across them, at several sweep counts: the compiled sweeps
    (which end at a sweep that keeps nothing, and reuse a segment's increment while its points
    stay) give the reference's points.  Wiggles next to failing segments are taken back until the
    path is valid (its sweeps keep moving it), or, at the largest amplitude, kept (every
    half-sweep is dropped: the compiled sweeps end after the first)."""
    from planner.path.postprocess_kernel import corner_sweeps_compiled
    from planner.path.smooth import corner_sweeps

    ctx, raw = _raw_path(name, seed)
    path, _ = shortcut_path(ctx, resample_collision_free(ctx, raw, ctx.settings.smooth_points))
    validator = ctx.search_validator

    def segments_ok(candidate):
        configs = np.column_stack([ctx.satellite_angles(candidate), candidate])
        return validator(configs[:-1], configs[1:, None, :])

    rng = np.random.default_rng(9)
    outcomes = set()
    for amplitude, repair in ((0.005, True), (0.02, True), (0.05, True), (0.1, False)):
        wiggled = path.copy()
        wiggled[1:-1] += amplitude * rng.normal(size=(len(path) - 2, ctx.model.n))
        for _ in range(50 if repair else 0):
            bad = np.flatnonzero(~segments_ok(wiggled))
            back = np.union1d(bad, bad + 1)
            back = back[(back > 0) & (back < len(path) - 1)]
            if not len(back):
                break
            wiggled[back] = path[back]
        for sweeps in (1, 3, 20):
            fast = corner_sweeps_compiled(ctx.model, validator, wiggled, ctx.sat0, sweeps)
            slow = corner_sweeps(wiggled, sweeps, segments_ok)
            assert np.array_equal(fast, slow), (amplitude, sweeps)
            outcomes.add(bool(np.array_equal(slow, wiggled)))
    assert outcomes == {True, False}          # paths the sweeps moved, and one they could not


def test_a_nan_path_is_refused_as_by_the_python_statements():
    # The statements raise (NumPy does not turn a NaN subdivision into an integer); the compiled
    # passes refused nothing before (they skipped NaN steps and rejected the moves).
    ctx, q = _raw_path("scenario_a", 3, iterations=600)
    points = resample_collision_free(ctx, q, ctx.settings.smooth_points)
    bad = points.copy()
    bad[len(bad) // 2, 1] = np.nan
    with pytest.raises(ValueError):
        shortcut_path_reference(ctx, bad)
    with pytest.raises(ValueError, match="NaN"):
        shortcut_path(ctx, bad)
    with pytest.raises(ValueError):
        round_path_corners(ctx, bad, compiled=False)
    with pytest.raises(ValueError, match="NaN"):
        round_path_corners(ctx, bad)
