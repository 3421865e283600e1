"""planner.refine.separation: the max-margin separating line of two point sets (hand-worked squares, apart,
diagonal and overlapping; random rectangles against geometry.box_box_distance, every point on its side), the
selection of a pair's points at consecutive waypoints, and the waypoint geometry of Scenario A's robot: its
collision pairs, the moving points in each pair's frame written out by hand, and its clearances against the
reference geometry's distances."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from planner.model import load_model
from planner.refine.separation import Pair, pair_separations, segment_points, separations, waypoint_geometry
from planner.scenario import load_scenario
from planner.validity import CollisionChecker
from planner.validity.geometry import box_box_distance, box_corners, point_segment_distance, segment_box_distance

ROOT = Path(__file__).resolve().parents[3]
UNIT_SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])


def test_separating_lines_of_hand_worked_squares():
    moving = np.stack([UNIT_SQUARE, UNIT_SQUARE + [0.0, 0.5]])          # T = 2 placements of the moving set
    alpha, b, gap = separations(moving, UNIT_SQUARE + [3.0, 0.0])
    # Apart along x by 2: normal (1, 0), the line half way at x = 2.
    np.testing.assert_allclose(alpha, 0.0, atol=1e-15)
    np.testing.assert_allclose(b, 2.0)
    np.testing.assert_allclose(gap, 2.0)
    # Diagonal: corner (1, 1) to corner (2, 2); normal at 45°, n·p from √2 (moving) to 2√2 (fixed).
    alpha, b, gap = separations(UNIT_SQUARE[None], UNIT_SQUARE + [2.0, 2.0])
    assert alpha[0] == pytest.approx(math.pi / 4) and gap[0] == pytest.approx(math.sqrt(2))
    assert b[0] == pytest.approx(1.5 * math.sqrt(2))
    # Overlapping by 0.25 along x: a negative gap, the least penetration along an edge normal.
    alpha, b, gap = separations(UNIT_SQUARE[None], UNIT_SQUARE + [0.75, 0.0])
    assert gap[0] == pytest.approx(-0.25) and alpha[0] == pytest.approx(0.0, abs=1e-15)


def test_separating_lines_of_random_rectangles_keep_every_point_on_its_side():
    rng = np.random.default_rng(6)
    T = 400
    c1, c2 = rng.uniform(-1, 1, (T, 2)), rng.uniform(-1, 1, 2)
    a1, a2 = rng.uniform(-math.pi, math.pi, T), 0.4
    h1, h2 = rng.uniform(0.05, 0.5, (T, 2)), np.array([0.3, 0.15])
    moving = box_corners(c1, np.cos(a1), np.sin(a1), h1)                 # (T, 4, 2)
    fixed = box_corners(c2, math.cos(a2), math.sin(a2), h2)              # (4, 2)
    alpha, b, gap = separations(moving, fixed)
    exact = box_box_distance(c1, np.cos(a1), np.sin(a1), h1, c2, math.cos(a2), math.sin(a2), h2)
    apart = exact > 0
    assert 0.3 < apart.mean() < 0.9
    np.testing.assert_allclose(gap[apart], exact[apart], rtol=1e-12, atol=1e-12)
    assert np.all(gap[~apart] <= 1e-12)
    # n·x <= b − gap/2 for the moving points and >= b + gap/2 for the fixed ones (equality at the witnesses).
    n = np.stack([np.cos(alpha), np.sin(alpha)], axis=-1)
    near = np.einsum("tmk,tk->tm", moving, n).max(axis=1)
    far = np.einsum("ck,tk->tc", fixed, n).min(axis=1)
    np.testing.assert_allclose(near[apart], (b - gap / 2)[apart], atol=1e-12)
    np.testing.assert_allclose(far[apart], (b + gap / 2)[apart], atol=1e-12)


def test_segment_points_take_the_pair_columns_at_waypoints_k_and_k_plus_1():
    points = np.arange(4 * 2 * 5, dtype=float).reshape(4, 2, 5)       # K = 4 waypoints, (x, y) rows, P = 5
    pair = Pair("test", np.array([1, 3]), np.zeros((4, 2)))
    out = segment_points(points, pair, np.array([0, 2]))
    assert out.shape == (2, 4, 2)
    for row, k in enumerate((0, 2)):
        expected = [points[k][:, 1], points[k][:, 3], points[k + 1][:, 1], points[k + 1][:, 3]]
        np.testing.assert_array_equal(out[row], expected)


@pytest.fixture(scope="module")
def geometry():
    sc = load_scenario(ROOT / "params" / "scenarios" / "scenario_a.toml")
    model = load_model(sc.robot.path)
    checker = CollisionChecker.for_scenario(sc)
    com = model.system_com(sc.start.sat_angle, np.array(sc.start.joints))
    points, pairs = waypoint_geometry(model, checker)
    fn = lambda sat, q: points(sat, q, com)                              # noqa: E731
    return sc, model, checker, com, fn, {p.name: p for p in pairs}


def _rot(a):
    return np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])


def test_the_pairs_mirror_the_checkers_rules(geometry):
    *_, pairs = geometry
    # Three links and one obstacle: each link and the satellite against it, links 2 and 3 against the
    # satellite, and the one non-adjacent link pair.
    assert sorted(pairs) == sorted(["link1-obstacle1", "link2-obstacle1", "link3-obstacle1", "satellite-obstacle1",
                                    "link2-satellite", "link3-satellite", "link3-link1"])


def test_the_moving_points_in_each_pairs_frame(geometry):
    sc, model, checker, com, fn, pairs = geometry
    sat, q = 0.2, np.array(sc.start.joints) + [0.1, -0.2, 0.3]
    pts = np.asarray(fn(sat, q))                                        # 2 x P
    joints = model.joint_positions(sat, q, com)                         # satellite CoM, joints 1..3, tip
    col = lambda name: pts[:, pairs[name].columns].T                    # noqa: E731
    np.testing.assert_allclose(col("link2-obstacle1"), joints[[2, 3]], atol=1e-12)
    # Satellite corners: its CoM plus R(Θ) (±hx, ±hy).
    hx, hy = checker.satellite_half
    corners = joints[0] + np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]]) @ _rot(sat).T
    np.testing.assert_allclose(col("satellite-obstacle1"), corners, atol=1e-12)
    # Link 3 in the satellite frame, and in link 1's frame (joint 1 at the origin, along φ1 = Θ + θ1).
    np.testing.assert_allclose(col("link3-satellite"), (joints[[3, 4]] - joints[0]) @ _rot(sat), atol=1e-12)
    np.testing.assert_allclose(col("link3-link1"), (joints[[3, 4]] - joints[1]) @ _rot(sat + q[0]), atol=1e-12)
    np.testing.assert_allclose(pairs["link3-link1"].fixed, [[0.0, 0.0], [sc.robot.links[0].length, 0.0]])
    # The obstacle's corners, inflated by the margin, in the inertial frame.
    ob = sc.obstacles[0]
    half = np.asarray(ob.size) / 2 + sc.margin
    expected = np.asarray(ob.center) + np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]]) * half @ _rot(ob.angle).T
    np.testing.assert_allclose(pairs["link1-obstacle1"].fixed, expected, atol=1e-12)


def test_a_resting_segments_clearances_are_the_reference_distances(geometry):
    sc, model, checker, com, fn, pairs = geometry
    sat, q = 0.0, np.array(sc.start.joints)
    pts = np.asarray(fn(sat, q))
    points = np.stack([pts, pts])                                      # two identical waypoints: one segment
    joints = model.joint_positions(sat, q, com)
    ob = sc.obstacles[0]
    for i in range(3):
        _, _, gap = separations(segment_points(points, pairs[f"link{i + 1}-obstacle1"], np.array([0])),
                                pairs[f"link{i + 1}-obstacle1"].fixed)
        exact = segment_box_distance(joints[i + 1], joints[i + 2], np.asarray(ob.center), math.cos(ob.angle),
                                     math.sin(ob.angle), np.asarray(ob.size) / 2 + sc.margin)
        assert gap[0] == pytest.approx(float(exact), abs=1e-12)
    # Links 1 and 3 (disjoint segments): the least endpoint-to-segment distance.
    _, _, gap = separations(segment_points(points, pairs["link3-link1"], np.array([0])), pairs["link3-link1"].fixed)
    a, b, c, d = joints[1], joints[2], joints[3], joints[4]
    exact = min(point_segment_distance(c, a, b), point_segment_distance(d, a, b), point_segment_distance(a, c, d),
                point_segment_distance(b, c, d))
    assert gap[0] == pytest.approx(float(exact), abs=1e-12)


def test_the_pairs_of_one_shape_in_one_call_give_each_pairs_own_numbers(geometry):
    """pair_separations groups the pairs by shape (2 or 4 moving points, 2 or 4 fixed corners):
    bit for bit what one call per pair gives, on random waypoints of Scenario A's robot."""
    sc, model, checker, com, fn, pairs = geometry
    rng = np.random.default_rng(8)
    K = 40
    sat = rng.uniform(-0.5, 0.5, K)
    q = rng.uniform(checker.joint_lower, checker.joint_upper, (K, model.n))
    points = np.stack([np.asarray(fn(s, qk)) for s, qk in zip(sat, q)])          # (K, 2, P)
    ks = np.arange(K - 1)
    listed = list(pairs.values())
    shapes = {(len(p.columns), len(p.fixed)) for p in listed}
    assert len(shapes) > 1 and len(shapes) < len(listed)        # some groups hold several pairs
    for pr, grouped in zip(listed, pair_separations(points, listed, ks)):
        alone = separations(segment_points(points, pr, ks), pr.fixed)
        for a, g in zip(alone, grouped):
            assert np.array_equal(a, g), pr.name
    # The model's compiled kernel (modelgen/kernels/separation.c): the same doubles again.
    for pr, grouped in zip(listed, pair_separations(points, listed, ks, model)):
        alone = separations(segment_points(points, pr, ks), pr.fixed)
        for a, g in zip(alone, grouped):
            assert _same_bits(a, g), pr.name


def _point_sets(rng, rows, m, c):
    """Moving and fixed point sets, apart, touching and overlapping, with repeated and rounded points."""
    scale = rng.choice([0.05, 1.0, 3.0], size=(rows, 1, 1))
    moving = rng.normal(size=(rows, m, 2)) * scale
    fixed = rng.normal(size=(rows, c, 2)) * scale + rng.normal(size=(rows, 1, 2)) * 2 * scale
    fixed[::5] = fixed[::5].round(1)
    moving[::7, 1] = moving[::7, 0]                             # a zero-length segment
    fixed[::9, :2] = moving[::9, :2]                            # shared points: touching
    return moving, fixed


def _grid_sets(rng, rows, m, c):
    """Points on a small integer grid, zeros of both signs: exact ties and zero products everywhere."""
    sets = [rng.integers(-3, 4, size=(rows, k, 2)).astype(float) for k in (m, c)]
    for x in sets:
        zero = x == 0
        x[zero] = rng.choice([0.0, -0.0], size=zero.sum())
    return sets


def _same_bits(a, b):
    """Equal doubles, the sign of zero included (np.array_equal takes -0 for +0)."""
    return a.shape == b.shape and np.array_equal(a.view(np.uint64), b.view(np.uint64))


@pytest.mark.parametrize("m, c", [(4, 4), (8, 4), (4, 2), (2, 2), (3, 5), (16, 16)])
def test_the_compiled_separations_are_numpys_bit_for_bit(geometry, m, c):
    from planner.refine.separation import compiled_separations

    model = geometry[1]
    compiled = compiled_separations(model)
    assert compiled is not None
    rng = np.random.default_rng(m * 31 + c)
    rows = 4000 if m * c <= 40 else 300                         # NumPy's all-pairs work grows as (m c)²
    for moving, fixed in (_point_sets(rng, 400, m, c), _grid_sets(rng, rows, m, c)):
        for a, k in zip(separations(moving, fixed), compiled(moving, fixed)):
            assert _same_bits(a, k)


def test_the_compiled_separations_leave_what_they_do_not_take_to_numpy(geometry):
    """More than 16 points, or numbers that are not finite, are NumPy's to answer (the same
    arrays, NaN where NumPy gives NaN); shapes that are not (T, m, 2) and (T, c, 2) are refused;
    no rows give no lines."""
    from planner.refine.separation import compiled_separations

    compiled = compiled_separations(geometry[1])
    rng = np.random.default_rng(4)
    moving, fixed = _point_sets(rng, 20, 17, 4)                 # 17 points: beyond the kernel's 16
    for a, k in zip(separations(moving, fixed), compiled(moving, fixed)):
        assert _same_bits(a, k)
    moving, fixed = _point_sets(rng, 20, 4, 4)
    moving[3, 1, 0], fixed[5, 2, 1] = np.nan, np.inf
    with np.errstate(invalid="ignore"):                         # NumPy's NaN arithmetic, as expected
        for a, k in zip(separations(moving, fixed), compiled(moving, fixed)):
            np.testing.assert_array_equal(a, k)
    for bad in (fixed[:10], fixed[..., None], fixed[..., :1]):
        with pytest.raises(ValueError, match="not \\(T, m, 2\\)"):
            compiled(moving, bad)
    assert all(len(x) == 0 for x in compiled(np.zeros((0, 4, 2)), np.zeros((0, 4, 2))))
    assert compiled_separations(None) is None
