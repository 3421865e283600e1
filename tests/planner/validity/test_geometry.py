"""planner.validity.geometry on its own: the rectangle corners, the TOUCH tolerance of the intersection tests
(touching within TOUCH is a collision, the distances stay exact), degenerate segments, and broadcasting of
batches of segments against batches of rectangles (the hand-built known answers and the sampling oracles
are in test_reference.py)."""
from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from planner.validity.geometry import (
    TOUCH,
    box_box_distance,
    box_box_intersect,
    box_corners,
    point_segment_distance,
    segment_box_distance,
    segment_box_intersect,
    segments_intersect,
)

ORIGIN, UNIT = np.zeros(2), np.ones(2)


def test_box_corners_are_counter_clockwise_and_rotate_with_the_box():
    # Half extents (2, 1) turned by 90 degrees: the long side lies along y.  Corners (+hx, +hy), (-hx, +hy), ...
    # map to R(90°)(x, y) = (-y, x), shifted by the centre (1, -1).
    corners = box_corners(np.array([1.0, -1.0]), 0.0, 1.0, np.array([2.0, 1.0]))
    np.testing.assert_allclose(corners, [[0.0, 1.0], [0.0, -3.0], [2.0, -3.0], [2.0, 1.0]], atol=1e-15)
    # Shoelace area is +(2 hx)(2 hy) = 8 for a counter-clockwise polygon.
    x, y = corners[:, 0], corners[:, 1]
    assert 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) == pytest.approx(8.0)


def test_box_corners_broadcast_over_a_batch_of_boxes():
    rng = np.random.default_rng(4)
    centre, angle, half = rng.normal(size=(5, 2)), rng.uniform(-math.pi, math.pi, 5), rng.uniform(0.1, 1, (5, 2))
    corners = box_corners(centre, np.cos(angle), np.sin(angle), half)
    assert corners.shape == (5, 4, 2)
    for k in range(5):
        # Each corner lies at distance |half| from the centre, and opposite corners are 2|half| apart.
        np.testing.assert_allclose(np.linalg.norm(corners[k] - centre[k], axis=1), np.hypot(*half[k]))
        np.testing.assert_allclose(np.linalg.norm(corners[k, 0] - corners[k, 2]), 2 * np.hypot(*half[k]))


def test_a_segment_within_touch_of_a_box_collides_but_keeps_its_exact_distance():
    # A vertical segment at x = 1 + gap beside the unit box (half 1): within TOUCH it counts as touching.
    near, far = 0.5 * TOUCH, 1e-9
    for gap, hit in ((near, True), (far, False)):
        p0, p1 = np.array([1.0 + gap, -3.0]), np.array([1.0 + gap, 3.0])
        assert bool(segment_box_intersect(p0, p1, ORIGIN, 1.0, 0.0, UNIT)) is hit
        # The distance is exact: it does not round a near-touch down to zero.
        assert segment_box_distance(p0, p1, ORIGIN, 1.0, 0.0, UNIT) == pytest.approx(gap, rel=1e-3)
    # With tol=0, exact contact still counts (the tests are >=, not >).
    p0, p1 = np.array([1.0, -3.0]), np.array([1.0, 3.0])
    assert segment_box_intersect(p0, p1, ORIGIN, 1.0, 0.0, UNIT, tol=0.0)
    assert not segment_box_intersect(p0 + [near, 0], p1 + [near, 0], ORIGIN, 1.0, 0.0, UNIT, tol=0.0)


def test_segments_and_boxes_within_touch_count_as_touching():
    a, b = np.array([0.0, 0.0]), np.array([2.0, 0.0])
    for gap, hit in ((0.5 * TOUCH, True), (1e-10, False)):
        # A T whose stem stops `gap` short of the bar.
        assert bool(segments_intersect(a, b, np.array([1.0, gap]), np.array([1.0, 1.0]))) is hit
        # Two unit boxes side by side, `gap` apart.
        assert bool(box_box_intersect(ORIGIN, 1.0, 0.0, UNIT, np.array([2.0 + gap, 0.0]), 1.0, 0.0, UNIT)) is hit


def test_point_segment_distance_clamps_to_the_ends_and_handles_a_point_segment():
    a, b = np.array([0.0, 0.0]), np.array([4.0, 0.0])
    points = np.array([[2.0, 3.0], [-3.0, 4.0], [7.0, -4.0]])
    # Foot inside: the height 3; beyond a: |p − a| = 5; beyond b: |p − b| = 5.
    np.testing.assert_allclose(point_segment_distance(points, a, b), [3.0, 5.0, 5.0])
    # A zero-length segment is its point; no division by zero (no warning either).
    with np.errstate(all="raise"):
        np.testing.assert_allclose(point_segment_distance(points, a, a), np.hypot(points[:, 0], points[:, 1]))


def test_box_box_distance_is_symmetric_and_corner_to_corner():
    # Two unit boxes (half 1) along the diagonal: corner (1, 1) to corner (d − 1, d − 1).
    d = 5.0
    other = np.array([d, d])
    expected = math.sqrt(2) * (d - 2)
    assert box_box_distance(ORIGIN, 1.0, 0.0, UNIT, other, 1.0, 0.0, UNIT) == pytest.approx(expected)
    assert box_box_distance(other, 1.0, 0.0, UNIT, ORIGIN, 1.0, 0.0, UNIT) == pytest.approx(expected)
    # A diamond (45°) whose corner points at the square's face: only box 2's corner is near box 1's edge,
    # which box 1's edges to box 2 must still see (swapped order as well).
    c45 = s45 = math.sqrt(0.5)
    diamond = np.array([4.0, 0.0])
    gap = 4.0 - math.sqrt(2) - 1.0
    assert box_box_distance(ORIGIN, 1.0, 0.0, UNIT, diamond, c45, s45, UNIT) == pytest.approx(gap)
    assert box_box_distance(diamond, c45, s45, UNIT, ORIGIN, 1.0, 0.0, UNIT) == pytest.approx(gap)


def test_segment_box_tests_broadcast_segments_against_boxes():
    # Three horizontal segments y = 0, 2, 4 (x from -10 to 10) against two unit boxes at y = 0 and y = 4.
    ys = np.array([0.0, 2.0, 4.0])
    p0 = np.column_stack([np.full(3, -10.0), ys])[:, None, :]            # (3, 1, 2)
    p1 = np.column_stack([np.full(3, 10.0), ys])[:, None, :]
    centres = np.array([[0.0, 0.0], [0.0, 4.0]])                          # (2, 2)
    cos, sin, half = np.ones(2), np.zeros(2), np.ones((2, 2))
    hit = segment_box_intersect(p0, p1, centres, cos, sin, half)
    dist = segment_box_distance(p0, p1, centres, cos, sin, half)
    assert hit.shape == dist.shape == (3, 2)
    np.testing.assert_array_equal(hit, [[True, False], [False, False], [False, True]])
    np.testing.assert_allclose(dist, [[0.0, 3.0], [1.0, 1.0], [3.0, 0.0]])


def test_touch_is_the_compiled_kernels_tolerance():
    # The compiled checker must draw the same line between touching and not (modelgen/kernels/collision.c).
    source = (Path(__file__).resolve().parents[3] / "modelgen" / "kernels" / "collision.c").read_text()
    defined = re.search(r"^#define TOUCH (\S+)$", source, re.MULTILINE)
    assert defined and float(defined.group(1)) == TOUCH == 1e-12
