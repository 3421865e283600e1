"""planner.validity: the compiled validity kernel gives the same answer as the NumPy reference
(planner.validity.reference.CollisionChecker) on random configurations of both scenarios, on
configurations found by bisection right next to every kind of collision boundary, and on
hand-built near-touching and collinear configurations."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from planner.scenario import Obstacle, load_scenario
from planner.validity import CompiledChecker
from planner.validity.geometry import (
    box_box_intersect,
    point_segment_distance,
    segment_box_intersect,
    segments_intersect,
)
from planner.validity.reference import CollisionChecker

ROOT = Path(__file__).resolve().parents[3]
SCENARIOS = {x: ROOT / "params" / "scenarios" / f"scenario_{x}.toml" for x in "ab"}
RANDOM_CONFIGURATIONS = 150_000
BOUNDARY_PAIRS = 3000
# Distance (in configuration space, rad) from a bisected boundary at which both checkers must
# agree.  It moves the arm by about a nanometre, far above the 1e-12 m touching tolerance.
NEAR = 1e-9


@pytest.fixture(scope="module")
def model():
    from planner.model import load_model
    return load_model(load_scenario(SCENARIOS["a"]).robot.path)


@pytest.fixture(scope="module", params=["a", "b"])
def setup(request, model):
    sc = load_scenario(SCENARIOS[request.param])
    ref = CollisionChecker(sc.robot, sc.obstacles, sc.margin)
    com = model.system_com(sc.start.sat_angle, np.array(sc.start.joints))
    return sc, ref, CompiledChecker(model, ref), com


def both(model, ref, compiled, com, cfg):
    cfg = np.atleast_2d(cfg)
    return (ref.valid_configurations(model, cfg[:, 0], cfg[:, 1:], com),
            compiled.valid_configurations(model, cfg[:, 0], cfg[:, 1:], com))


def classify(model, ref, sc, com, cfg):
    """Which rules each configuration breaks (the reference's geometry, rule by rule)."""
    n = model.n
    pts = model.joint_positions(cfg[:, 0], cfg[:, 1:], com)
    p0, p1 = pts[:, 1:n + 1], pts[:, 2:n + 2]
    sat, centre = cfg[:, 0], pts[:, 0]
    out = {"limits": ~ref.within_limits(cfg[:, 1:])}
    if sc.obstacles:
        oc, co, si, oh = ref.obstacle_center, ref.obstacle_cos, ref.obstacle_sin, ref.inflated_half
        out["link-obstacle"] = segment_box_intersect(p0[:, :, None], p1[:, :, None], oc, co, si, oh).any(axis=(1, 2))
        out["satellite-obstacle"] = box_box_intersect(centre[:, None], np.cos(sat)[:, None], np.sin(sat)[:, None],
                                                      ref.satellite_half, oc, co, si, oh).any(axis=1)
    out["link-satellite"] = segment_box_intersect(p0[:, 1:], p1[:, 1:], centre[:, None], np.cos(sat)[:, None],
                                                  np.sin(sat)[:, None], ref.satellite_half).any(axis=1)
    out["link-link"] = np.zeros(len(cfg), dtype=bool)
    for i in range(n):
        for j in range(i + 2, n):
            out["link-link"] |= segments_intersect(p0[:, i], p1[:, i], p0[:, j], p1[:, j])
    return out


def _possible_rules(sc):
    rules = ["limits", "link-obstacle", "satellite-obstacle", "link-satellite", "link-link"]
    if sc.name == "scenario-a":     # its one obstacle is out of the satellite box's reach
        rules.remove("satellite-obstacle")
    return rules


def test_random_configurations_agree(model, setup):
    sc, ref, compiled, com = setup
    rng = np.random.default_rng(2024 + len(sc.obstacles))
    N = RANDOM_CONFIGURATIONS
    lo, hi = ref.joint_lower, ref.joint_upper
    cfg = np.column_stack([rng.uniform(-math.pi, math.pi, N), rng.uniform(lo - 0.15, hi + 0.15, (N, model.n))])
    expected, got = both(model, ref, compiled, com, cfg)
    bad = np.flatnonzero(expected != got)
    assert len(bad) == 0, f"{len(bad)} disagreements, first {cfg[bad[:3]].tolist()} (reference {expected[bad[:3]]})"
    # The sample exercises every rule, and both answers are common.
    assert 0.2 < expected.mean() < 0.8
    rules = classify(model, ref, sc, com, cfg)
    for name in _possible_rules(sc):
        assert rules[name].sum() > 100, name
    broken = np.any(list(rules.values()), axis=0)
    assert np.array_equal(broken, ~expected)       # the classification accounts for every rejection


def test_single_and_batch_calls_agree(model, setup):
    sc, ref, compiled, com = setup
    rng = np.random.default_rng(5)
    cfg = np.column_stack([rng.uniform(-0.4, 0.4, 200), rng.uniform(ref.joint_lower, ref.joint_upper, (200, 3))])
    batch = compiled.valid_configurations(model, cfg[:, 0], cfg[:, 1:], com)
    single = [compiled.valid_configurations(model, float(c[0]), c[1:], com) for c in cfg]
    assert all(np.ndim(s) == 0 for s in single)
    assert np.array_equal(batch, np.array(single, dtype=bool))
    nodes = np.column_stack([cfg, rng.normal(size=(200, 4))])
    assert np.array_equal(compiled.valid_nodes(model, nodes, com), ref.valid_nodes(model, nodes, com))


def test_boundaries_found_by_bisection_agree(model, setup):
    """Bisect between a valid and an invalid configuration (within the limits) with the
    reference; NEAR either side of the boundary found, the two checkers agree, and the boundary
    cases cover every collision rule."""
    sc, ref, compiled, com = setup
    rng = np.random.default_rng(77)
    N = 20000
    cfg = np.column_stack([rng.uniform(-math.pi, math.pi, N), rng.uniform(ref.joint_lower, ref.joint_upper, (N, 3))])
    ok = ref.valid_configurations(model, cfg[:, 0], cfg[:, 1:], com)
    m = min(BOUNDARY_PAIRS, ok.sum(), (~ok).sum())
    good, bad = cfg[ok][:m], cfg[~ok][:m]
    a, b = good.copy(), bad.copy()
    for _ in range(60):
        mid = 0.5 * (a + b)
        v = ref.valid_configurations(model, mid[:, 0], mid[:, 1:], com)
        a[v], b[~v] = mid[v], mid[~v]
    assert np.max(np.abs(b - a)) < 1e-14
    u = (bad - good) / np.linalg.norm(bad - good, axis=1)[:, None]     # the line's direction
    inside, outside = a - NEAR * u, b + NEAR * u
    for cfgs, valid in ((inside, True), (outside, False)):
        expected, got = both(model, ref, compiled, com, cfgs)
        assert np.all(expected == valid)       # the boundary is a real boundary of the reference
        mismatch = np.flatnonzero(got != expected)
        assert len(mismatch) == 0, (f"{len(mismatch)} disagreements {NEAR} rad on the "
                                    f"{'valid' if valid else 'invalid'} side, e.g. {cfgs[mismatch[:2]].tolist()}")
    rules = classify(model, ref, sc, com, b + NEAR * u)
    for name in _possible_rules(sc):
        if name != "limits":
            assert rules[name].sum() >= 5, f"too few boundary cases of rule {name}"


def test_joint_limits_are_inclusive(model, setup):
    sc, ref, compiled, com = setup
    q0 = np.array(sc.start.joints)
    for j in range(model.n):
        for bound, beyond in ((ref.joint_lower[j], -math.inf), (ref.joint_upper[j], math.inf)):
            at, past = q0.copy(), q0.copy()
            at[j], past[j] = bound, np.nextafter(bound, beyond)
            exp_at, got_at = both(model, ref, compiled, com, np.r_[0.0, at])
            exp_past, got_past = both(model, ref, compiled, com, np.r_[0.0, past])
            assert not exp_past[0] and not got_past[0]         # one ulp past a limit
            assert exp_at[0] == got_at[0]
    # On a limit (inclusive) and otherwise free: valid for both.
    bare = CollisionChecker(sc.robot, (), 0.0)
    c = np.array([0.0, 0.0, 0.0, ref.joint_upper[2]])
    exp, got = both(model, bare, CompiledChecker(model, bare), com, c)
    assert exp[0] and got[0]


# ---- hand-built configurations ------------------------------------------------------------------

def _solve_tip_line_offset(model, com, sat, q1, q2, delta, q3_bracket):
    """q3 that puts the tip at signed distance delta from link 1's line (bisection in q3)."""
    def f(q3):
        p = model.joint_positions(sat, np.array([q1, q2, q3]), com)
        a, b, tip = p[1], p[2], p[4]
        e = (b - a) / np.linalg.norm(b - a)
        return e[0] * (tip[1] - a[1]) - e[1] * (tip[0] - a[0]) - delta

    lo, hi = q3_bracket
    flo = f(lo)
    assert flo * f(hi) < 0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        fm = f(mid)
        if fm == 0:
            return mid
        if (fm < 0) == (flo < 0):
            lo, flo = mid, fm
        else:
            hi = mid
    return 0.5 * (lo + hi)


@pytest.mark.parametrize("q2_deg", [130.0, -130.0])
def test_tip_touching_link_one(model, setup, q2_deg):
    """The arm folded back (q2 = ±130°, q3 ≈ ±150°) so that the tip comes down onto the middle of
    link 1: free on one side of it, touching on it, colliding past it; both checkers agree."""
    sc, _, _, com = setup
    bare = CollisionChecker(sc.robot, (), 0.0)
    compiled = CompiledChecker(model, bare)
    q1, q2 = 0.0, math.radians(q2_deg)
    # Tip height above link 1's line as q3 varies: find a bracket where it crosses the line
    # with the crossing inside link 1.
    q3s = np.linspace(-math.radians(160.0), math.radians(160.0), 641)
    cfg = np.column_stack([np.zeros_like(q3s), np.full_like(q3s, q1), np.full_like(q3s, q2), q3s])
    pts = model.joint_positions(cfg[:, 0], cfg[:, 1:], com)
    a, b, tip = pts[:, 1], pts[:, 2], pts[:, 4]
    e = (b - a) / np.linalg.norm(b - a, axis=1)[:, None]
    height = e[:, 0] * (tip[:, 1] - a[:, 1]) - e[:, 1] * (tip[:, 0] - a[:, 0])
    along = ((tip - a) * e).sum(axis=1) / np.linalg.norm(b - a, axis=1)
    k = next(k for k in range(len(q3s) - 1)
             if height[k] * height[k + 1] < 0 and 0.1 < along[k] < 0.9)
    results = {}
    for delta in (1e-3, 1e-6, 1e-9, 1e-11, 0.0, -1e-11, -1e-9, -1e-6):
        q3 = _solve_tip_line_offset(model, com, 0.0, q1, q2, delta, (q3s[k - 3], q3s[k + 4]))
        c = np.array([0.0, q1, q2, q3])
        p = model.joint_positions(0.0, c[1:], com)
        d = point_segment_distance(p[4], p[1], p[2])
        assert abs(d - abs(delta)) < 1e-13       # the construction did what it says
        expected, got = both(model, bare, compiled, com, c)
        results[delta] = bool(expected[0])
        assert expected[0] == got[0], f"tip {delta:g} m from link 1: reference {expected[0]}, compiled {got[0]}"
    sign = 1.0 if results[1e-3] else -1.0       # which side of the line is free
    assert results[sign * 1e-9] and not results[-sign * 1e-9] and not results[0.0]


@pytest.mark.xfail(strict=True, reason=(
    "modelgen/kernels/collision.c seg_seg: the touching band is |orient| <= 1e-12 (not scaled "
    "by the segment length) and the on-segment test is a bounding box widened by 1e-12, so for an "
    "axis-aligned link 1 a tip 1.5-2e-12 m past it is neither a proper crossing nor 'near': the "
    "kernel calls a crossing configuration valid; the NumPy reference calls it a collision"))
def test_tip_a_few_picometres_past_axis_aligned_link_one(model):
    sc = load_scenario(SCENARIOS["a"])
    com = model.system_com(sc.start.sat_angle, np.array(sc.start.joints))
    bare = CollisionChecker(sc.robot, (), 0.0)
    compiled = CompiledChecker(model, bare)
    q2 = math.radians(130.0)
    q3 = _solve_tip_line_offset(model, com, 0.0, 0.0, q2, -2e-12, (math.radians(127.0), math.radians(131.0)))
    c = np.array([0.0, 0.0, q2, q3])       # Θ = q1 = 0: link 1 lies along the x axis
    p = model.joint_positions(0.0, c[1:], com)
    assert abs(p[2, 1] - p[1, 1]) < 1e-15 and 1e-12 < point_segment_distance(p[4], p[1], p[2]) < 3e-12
    expected, got = both(model, bare, compiled, com, c)
    assert not expected[0]
    assert expected[0] == got[0]


def test_stretched_arm_collinear_links(model, setup):
    """q2 = q3 = 0: links 1 and 3 are collinear and disjoint (link 2 between them): free."""
    sc, _, _, com = setup
    bare = CollisionChecker(sc.robot, (), 0.0)
    compiled = CompiledChecker(model, bare)
    for sat in (0.0, math.pi / 2, 0.3, -2.0):                   # axis-aligned and oblique lines
        for q1 in (0.0, math.pi / 2, 1.1, -0.7):
            c = np.array([sat, q1, 0.0, 0.0])
            expected, got = both(model, bare, compiled, com, c)
            assert expected[0] and got[0]


def _obstacle_near_tip(model, com, cfg, delta, margin, lateral):
    """An obstacle whose inflated edge is at distance delta from link 3: head-on at the tip
    (lateral=False) or parallel beside the link (lateral=True)."""
    p = model.joint_positions(cfg[0], cfg[1:], com)
    j3, tip = p[3], p[4]
    e = (tip - j3) / np.linalg.norm(tip - j3)
    nrm = np.array([-e[1], e[0]])
    h = 0.05
    angle = math.atan2(e[1], e[0])
    if lateral:     # a long box beside the link: its inflated edge parallel to link 3
        centre = 0.5 * (j3 + tip) + (delta + margin + h) * nrm
        return Obstacle(center=tuple(centre), size=(0.2, 2 * h), angle=angle)
    centre = tip + (delta + margin + h) * e
    return Obstacle(center=tuple(centre), size=(2 * h, 2 * h), angle=angle)


@pytest.mark.parametrize("lateral", [False, True])
def test_link_near_touching_obstacle(model, setup, lateral):
    sc, _, _, com = setup
    cfg = np.array([0.1, 0.4, -0.9, 0.5])
    margin = 0.02
    seen = {}
    for delta in (1e-3, 1e-9, 0.0, -1e-9):
        obstacle = _obstacle_near_tip(model, com, cfg, delta, margin, lateral)
        ref = CollisionChecker(sc.robot, (obstacle,), margin)
        expected, got = both(model, ref, CompiledChecker(model, ref), com, cfg)
        seen[delta] = bool(expected[0])
        assert expected[0] == got[0], f"delta {delta}: reference {expected[0]}, compiled {got[0]}"
    assert seen == {1e-3: True, 1e-9: True, 0.0: False, -1e-9: False}


def test_satellite_near_touching_obstacle(model, setup):
    """An obstacle beside the satellite box's +x face (rotated with it), delta from the face."""
    sc, _, _, com = setup
    cfg = np.array([0.35, 1.2, 0.5, 0.3])          # arm up and away from the +x face below it
    p = model.joint_positions(cfg[0], cfg[1:], com)
    centre, sat = p[0], cfg[0]
    ux, uy = np.array([math.cos(sat), math.sin(sat)]), np.array([-math.sin(sat), math.cos(sat)])
    half = np.asarray(sc.robot.satellite.size) / 2
    seen = {}
    for delta in (1e-3, 1e-9, 0.0, -1e-9):
        h = 0.03
        c = centre + (half[0] + delta + h) * ux - 0.2 * uy
        obstacle = Obstacle(center=tuple(c), size=(2 * h, 2 * h), angle=sat)
        ref = CollisionChecker(sc.robot, (obstacle,), 0.0)
        expected, got = both(model, ref, CompiledChecker(model, ref), com, cfg)
        seen[delta] = bool(expected[0])
        assert expected[0] == got[0], f"delta {delta}: reference {expected[0]}, compiled {got[0]}"
    assert seen == {1e-3: True, 1e-9: True, 0.0: False, -1e-9: False}


def test_bound_checker_answers_as_the_batched_kernel(model, setup):
    """CompiledChecker.bound (OMPL's per-state callbacks): the same verdicts, one row or a batch
    at a time, batches larger than its preallocated buffer included."""
    sc, ref, compiled, com = setup
    rng = np.random.default_rng(7)
    lo = np.r_[-0.4, [l.joint_limits[0] for l in sc.robot.links]] - 0.2
    hi = np.r_[0.4, [l.joint_limits[1] for l in sc.robot.links]] + 0.2
    cfg = lo + (hi - lo) * rng.random((3000, model.n + 1))
    expected = compiled.valid_config_rows(model, cfg, com)
    assert 0.1 < expected.mean() < 0.9
    bound = compiled.bound(com)
    assert [bound.valid(row) for row in cfg[:400]] == expected[:400].tolist()
    assert [bound.valid(list(row) + [9.0, 9.0]) for row in cfg[:50]] == expected[:50].tolist()  # a node's rates
    for k in (1, 2, 5, 1500, 3000):
        assert bound.all_valid(cfg[:k]) == bool(expected[:k].all())
    valid_rows = cfg[expected]
    assert bound.all_valid(valid_rows) and not bound.all_valid(np.vstack([valid_rows, cfg[~expected][:1]]))


def test_clearance_is_the_references(model, setup):
    """The report's clearance to the real obstacles (the kernel's points_clearance) against the
    reference's: the same distances where the bodies are clear, 0 where they meet one, and the
    reference's shapes of answer for one configuration and for a batch."""
    sc, ref, compiled, com = setup
    rng = np.random.default_rng(31)
    cfg = np.column_stack([rng.uniform(-math.pi, math.pi, 4000),
                           rng.uniform(ref.joint_lower - 0.1, ref.joint_upper + 0.1, (4000, model.n))])
    pts = model.joint_positions(cfg[:, 0], cfg[:, 1:], com)
    expected, got = ref.clearance(cfg[:, 0], pts), compiled.clearance(cfg[:, 0], pts)
    assert got.shape == expected.shape == (4000,)
    meets = expected == 0.0
    assert 0.02 < meets.mean() < 0.9 and expected.max() > 0.1     # both kinds of answer are common
    np.testing.assert_array_equal(got == 0.0, meets)
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-13)
    one = compiled.clearance(float(cfg[7, 0]), pts[7])
    assert np.ndim(one) == 0 and one == got[7]
    assert compiled.clearance(cfg[:0, 0], pts[:0]).shape == (0,)
    with pytest.raises(ValueError, match="points must be"):
        compiled.clearance(cfg[:3, 0], pts[:3, :2])


def test_clearance_within_the_touching_band_is_the_distance(model, setup):
    """A link 1e-13 m from an obstacle is that far, not touching: the checks' 1e-12 m touching band
    is not the clearance's (the reference's meeting test has none).  A NaN point gives NaN."""
    sc, ref, compiled, com = setup
    n = model.n
    c, co, si, half = ref.obstacle_center[0], ref.obstacle_cos[0], ref.obstacle_sin[0], ref.obstacle_half[0]
    u, v = np.array([co, si]), np.array([-si, co])
    for gap in (0.0, 1e-13, 5e-13, 2e-12):
        pts = np.array([c + 1000.0 * v + (500 + 100 * k) * u for k in range(n + 2)])    # far from everything
        top = c + (half[1] + gap) * v                                                   # above the top edge
        pts[1], pts[2] = top - 0.5 * half[0] * u, top + 0.5 * half[0] * u              # link 1 along it
        pts[3:] = pts[2] + 1000.0 * v + np.arange(1, n)[:, None] * u
        want, got = ref.clearance(0.0, pts), compiled.clearance(0.0, pts)
        assert (want == 0.0) == (gap == 0.0) and got == pytest.approx(want, rel=1e-3, abs=1e-16), gap
    pts[2, 0] = np.nan
    assert np.isnan(ref.clearance(0.0, pts)) and np.isnan(compiled.clearance(0.0, pts))
    # The satellite box beside that obstacle alone (it would reach others), aligned with it, its
    # face `gap` from the obstacle's.
    alone = CollisionChecker(sc.robot, sc.obstacles[:1], sc.margin)
    alone_compiled = CompiledChecker(model, alone)
    sat_half = np.asarray(ref.satellite_half, dtype=float)
    angle = math.atan2(si, co)
    for gap in (-1e-9, 1e-13, 2e-12):
        pts = np.array([c + 1000.0 * v + (500 + 100 * k) * u for k in range(n + 2)])
        pts[0] = c + (half[0] + sat_half[0] + gap) * u
        want, got = alone.clearance(angle, pts), alone_compiled.clearance(angle, pts)
        assert (want == 0.0) == (gap < 0.0) and got == pytest.approx(want, rel=1e-2, abs=1e-16), gap
