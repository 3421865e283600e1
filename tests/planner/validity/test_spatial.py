"""planner.validity.spatial on a hand-made straight arm (three capsules along x), a cube satellite and hand-placed
obstacles: every clearance kind against hand-worked distances, the strict margin, allowed self-collision pairs,
the satellite boxes turning with the attitude, box-box overlap against a linear-programming oracle, joint limits,
and allowed_collisions on joint points built to touch always, sometimes or never."""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
from scipy.optimize import linprog

from planner.validity.spatial import SpatialChecker, _box_box_overlap, allowed_collisions, quat_rotation

RADIUS = 0.05
EYE = tuple(map(tuple, np.eye(3)))


def robot(n: int = 3, radius: float = RADIUS, limits=(-1.0, 1.0)):
    """A spatial robot as the checker reads it: capsule radii, joint limits, a unit-cube satellite (half 0.5)
    without extra boxes."""
    links = [SimpleNamespace(capsule_radius=radius, joint_limits=limits) for _ in range(n)]
    return SimpleNamespace(n=n, links=links, satellite=SimpleNamespace(size=(1.0, 1.0, 1.0), boxes=()))


def box(center, size, rotation=EYE):
    return SimpleNamespace(center=tuple(center), size=tuple(size), rotation=rotation)


def sphere(center, radius):
    return SimpleNamespace(center=tuple(center), radius=radius)


IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])
# Joints at x = 1, 2, 3 and the tip at x = 4 (on the x axis), the satellite at the origin.
ARM = np.array([[1.0, 0, 0], [2.0, 0, 0], [3.0, 0, 0], [4.0, 0, 0]])


def test_quat_rotation_of_a_quarter_turn_and_of_batches():
    quarter = np.array([math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4)])      # 90° about z
    np.testing.assert_allclose(quat_rotation(quarter) @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(quat_rotation(quarter) @ [0.0, 0.0, 1.0], [0.0, 0.0, 1.0], atol=1e-15)
    rng = np.random.default_rng(2)
    q = rng.normal(size=(2, 5, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    r = quat_rotation(q)
    assert r.shape == (2, 5, 3, 3)
    np.testing.assert_allclose(np.einsum("...ji,...jk->...ik", r, r), np.broadcast_to(np.eye(3), r.shape),
                               atol=1e-14)
    np.testing.assert_allclose(np.linalg.det(r), 1.0)
    np.testing.assert_allclose(quat_rotation(-q), r)            # q and -q are one rotation


def test_every_clearance_kind_against_hand_worked_distances():
    obstacles = [box((5.0, 0.0, 0.0), (1.0, 1.0, 1.0)), sphere((2.5, 1.0, 0.0), 0.2)]
    checker = SpatialChecker(robot(), obstacles, margin=0.0)
    d = checker.distances(IDENTITY[None], np.zeros((1, 3)), ARM[None])
    assert sorted(d) == ["obstacle", "satellite", "self", "sphere"]
    # Box face at x = 4.5: links end at 2, 3, 4, minus the capsule radius.
    np.testing.assert_allclose(d["obstacle"][0, :, 0], [2.5, 1.5, 0.5] - np.float64(RADIUS))
    # Sphere centre (2.5, 1, 0): above link 2's middle (1.0), to link 1's end (2, 0, 0) and link 3's start (3, 0, 0).
    np.testing.assert_allclose(d["sphere"][0, :, 0], np.array([math.hypot(0.5, 1), 1.0, math.hypot(0.5, 1)])
                               - 0.2 - RADIUS)
    # Links 2 and 3 (from x = 2 and 3) to the cube face x = 0.5; link 1 is mounted on it and not checked.
    np.testing.assert_allclose(d["satellite"][0, :, 0], [1.5 - RADIUS, 2.5 - RADIUS])
    # The one non-adjacent pair, links 1 and 3: from x = 2 to x = 3, both radii off.
    assert checker.pairs == [(0, 2)]
    np.testing.assert_allclose(d["self"][0], [1.0 - 2 * RADIUS])


def test_the_margin_is_strict():
    gap = 0.5 - RADIUS          # link 3 to the box face
    for margin, valid in ((gap - 1e-9, True), (gap + 1e-9, False)):
        checker = SpatialChecker(robot(), [box((5.0, 0.0, 0.0), (1.0, 1.0, 1.0))], margin)
        assert checker.valid_states(IDENTITY, np.zeros(3), ARM).tolist() == [valid]


def test_a_folded_arm_collides_with_itself_unless_the_pair_is_allowed():
    folded = np.array([[1.0, 0, 0], [2.0, 0, 0], [2.0, 0.08, 0], [1.0, 0.08, 0]])  # link 3 back over link 1
    assert not SpatialChecker(robot(), [], 0.0).valid_states(IDENTITY, np.zeros(3), folded)[0]
    for allowed in ([(0, 2)], [(2, 0)]):                     # either order names the pair
        checker = SpatialChecker(robot(), [], 0.0, allowed)
        assert checker.pairs == [] and checker.valid_states(IDENTITY, np.zeros(3), folded)[0]
        assert "self" not in checker.distances(IDENTITY[None], np.zeros((1, 3)), folded[None])


def test_the_satellite_boxes_turn_with_the_attitude():
    # A cube of half 0.2 above the satellite's top face (z = 0.5), 0.1 away; the arm is far off.
    far_arm = ARM + [0.0, 10.0, 0.0]
    cube = box((0.0, 0.0, 0.8), (0.4, 0.4, 0.4))
    checker = lambda margin: SpatialChecker(robot(), [cube], margin)  # noqa: E731
    assert checker(0.09).valid_states(IDENTITY, np.zeros(3), far_arm)[0]
    assert not checker(0.11).valid_states(IDENTITY, np.zeros(3), far_arm)[0]
    # Turned 45° about x the satellite's edge reaches z = 0.5 √2 = 0.707 > 0.6: overlap at any margin.
    tilted = np.array([math.cos(math.pi / 8), math.sin(math.pi / 8), 0.0, 0.0])
    assert not checker(0.0).valid_states(tilted, np.zeros(3), far_arm)[0]
    # A sphere the same way: centre 0.8 above, radius 0.2, so 0.1 off the face.
    ball = SpatialChecker(robot(), [sphere((0.0, 0.0, 0.8), 0.2)], 0.09)
    assert ball.valid_states(IDENTITY, np.zeros(3), far_arm)[0]
    assert not ball.valid_states(tilted, np.zeros(3), far_arm)[0]


def _penetration(c1, r1, h1, c2, r2, h2) -> float:
    """Largest t with a point x inside both boxes shrunk by t (negative: the boxes are apart), by linprog."""
    rows, bounds = [], []
    for c, r, h in ((c1, r1, h1), (c2, r2, h2)):
        for k in range(3):
            axis = r[:, k]
            rows += [axis, -axis]
            bounds += [axis @ c + h[k], -(axis @ c) + h[k]]
    a = np.column_stack([np.array(rows), np.ones(len(rows))])      # axis·x + t <= bound
    sol = linprog([0, 0, 0, -1.0], A_ub=a, b_ub=bounds, bounds=[(None, None)] * 3 + [(None, 10.0)])
    assert sol.status == 0
    return float(sol.x[3])


def test_box_box_overlap_agrees_with_a_linear_program():
    rng = np.random.default_rng(5)
    verdicts = []
    for _ in range(150):
        q = rng.normal(size=(2, 4))
        r1, r2 = quat_rotation(q / np.linalg.norm(q, axis=1, keepdims=True))
        c1, c2 = np.zeros(3), rng.uniform(-1.2, 1.2, 3)
        h1, h2 = rng.uniform(0.1, 0.6, 3), rng.uniform(0.1, 0.6, 3)
        depth = _penetration(c1, r1, h1, c2, r2, h2)
        if abs(depth) < 1e-6:
            continue                    # too close to touching for either to be sure
        verdicts.append(depth > 0)
        assert bool(_box_box_overlap(c1, r1, h1, c2, r2, h2)) is (depth > 0), (c2, h1, h2, depth)
    assert 0.2 < np.mean(verdicts) < 0.8


def test_joint_limits_are_inclusive_and_checked_only_with_q():
    checker = SpatialChecker(robot(limits=(-1.0, 1.0)), [], 0.0)
    np.testing.assert_array_equal(checker.within_limits([[1.0, -1.0, 0.0], [1.0 + 1e-12, 0.0, 0.0]]), [True, False])
    assert checker.valid_states(IDENTITY, np.zeros(3), ARM)[0]
    assert not checker.valid_states(IDENTITY, np.zeros(3), ARM, q=[0.0, 2.0, 0.0])[0]


def test_allowed_collisions_are_the_pairs_that_touch_in_nearly_every_sample():
    seen = []

    def joint_points(q):
        """Link 3 always crosses link 1; link 4 touches links 1 and 2 where q1 > 0 (half the samples)."""
        seen.append(q)
        N = len(q)
        p = np.zeros((N, 5, 3))
        p[:, 1] = [1.0, 0.0, 0.0]
        p[:, 2] = [1.0, 1.0, 0.0]
        p[:, 3] = [0.5, -1.0, 0.0]              # link 3 from (1, 1) to (0.5, -1) crosses link 1 (y = 0)
        p[:, 4] = np.where(q[:, :1] > 0, [1.0, 0.5, 0.0], [5.0, -5.0, 0.0])
        return p

    robot4 = robot(n=4, radius=0.01, limits=(-0.5, 0.5))
    assert allowed_collisions(robot4, joint_points, samples=400) == [(0, 2)]
    assert allowed_collisions(robot4, joint_points, samples=400, fraction=0.4) == [(0, 2), (0, 3), (1, 3)]
    assert all(((q >= -0.5) & (q <= 0.5)).all() and q.shape == (400, 4) for q in seen)


def test_allowed_collisions_draw_their_samples_from_the_seed():
    draws = []

    def record(q):
        draws.append(q)
        return np.zeros((len(q), 5, 3))     # every capsule on the origin: every pair touches

    for seed in (3, 3, 4):
        assert allowed_collisions(robot(n=4), record, samples=50, seed=seed) == [(0, 2), (0, 3), (1, 3)]
    assert np.array_equal(draws[0], draws[1]) and not np.array_equal(draws[0], draws[2])
