"""planner.path.connect on hand-built trees of Scenario A's robot: the joined joint path (tree 1's states, then tree
2's branch reversed and shifted by the offset; the satellite angle against an independent Simpson quadrature of
J_s), the close cross-tree pairs (bounded, closest first, chases dropped, the search's pair always first), and
the choice among them (smallest final tip error in tolerances, paths ending inside the satellite-angle range
first, the closest pair when none is collision-free), with a stand-in validator and goal."""
from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from planner.model import load_model
from planner.path.connect import candidate_bound, candidate_pairs, choose_connection, connected_path
from planner.scenario import load_scenario
from planner.search.result import TreeSearchResult
from planner.search.space import StateSpace
from planner.search.tree import Tree

ROOT = Path(__file__).resolve().parents[3]
SUBSTEPS = 4


@pytest.fixture(scope="module")
def setup():
    sc = load_scenario(ROOT / "params" / "scenarios" / "scenario_a.toml")
    model = load_model(sc.robot.path)
    return sc, model, StateSpace.for_scenario(sc), model.system_com(sc.start.sat_angle, np.array(sc.start.joints))


def _node(sat, q):
    return np.r_[sat, q, np.zeros(len(q) + 1)]


def _grow(tree, parent, child):
    """Add child under parent with an edge of SUBSTEPS states on the straight line (the child last)."""
    f = np.arange(1, SUBSTEPS + 1)[:, None] / SUBSTEPS
    return int(tree.add(child[None], np.array([parent]), (tree.nodes[parent] + f * (child - tree.nodes[parent]))[None],
                        np.zeros((1, tree.space.n)))[0])


def _trees(setup):
    """Tree 1: start -> a1, start -> a2.  Tree 2: PEP p -> b1, p -> b2 with b_i = a_i + ε_i (|ε1| = 0.01,
    |ε2| = 0.02); p is far from tree 1, so the close pairs are (a1, b1) and (a2, b2)."""
    sc, model, space, _ = setup
    q0 = np.array(sc.start.joints)
    t1 = Tree(space, _node(0.05, q0), 10, SUBSTEPS, +1)
    a1 = _grow(t1, 0, _node(0.05, q0 + [0.10, -0.05, 0.02]))
    a2 = _grow(t1, 0, _node(0.05, q0 + [-0.08, 0.06, 0.04]))
    t2 = Tree(space, _node(0.0, q0 + [0.5, -0.4, 0.3]), 10, SUBSTEPS, -1)
    b1 = _grow(t2, 0, t1.nodes[a1] + [0, 0.01, 0, 0, 0, 0, 0, 0])
    b2 = _grow(t2, 0, t1.nodes[a2] + [0, 0, -0.02, 0, 0, 0, 0, 0])
    return t1, t2, (a1, b1), (a2, b2)


def _simpson_sat(model, sat0, q, sub=32):
    """Θ along the piecewise-linear joint path by composite Simpson's rule of J_s(q) dq (not Gauss-Legendre)."""
    s = np.linspace(0.0, 1.0, sub + 1)
    w = np.ones(sub + 1)
    w[1:-1:2], w[2:-1:2] = 4.0, 2.0
    dq = np.diff(q, axis=0)
    pts = q[:-1, None, :] + s[None, :, None] * dq[:, None, :]
    js = model.fn["sat_rate_map"].batch(pts.reshape(-1, model.n)).reshape(len(dq), sub + 1, model.n)
    inc = np.einsum("ksn,kn,s->k", js, dq, w) / (3 * sub)
    return sat0 + np.r_[0.0, np.cumsum(inc)]


def test_the_joined_path_is_tree_1s_states_then_tree_2s_branch_shifted(setup):
    sc, model, space, _ = setup
    t1, t2, (a1, b1), _ = _trees(setup)
    result = TreeSearchResult([t1, t2], (a1, b1), 0.01)
    path = connected_path(model, result)                     # default: the search's pair
    n = model.n
    offset = t1.nodes[a1, 1:n + 1] - t2.nodes[b1, 1:n + 1]
    np.testing.assert_allclose(offset, [-0.01, 0.0, 0.0], atol=1e-15)       # −ε1
    np.testing.assert_array_equal(path.offset, offset)
    # 1 root + 4 edge states of tree 1, then tree 2's 4 states from b1 back to p (b1 itself is the join).
    assert path.q.shape == (9, n) and path.split == 4
    np.testing.assert_array_equal(path.q[:5], t1.branch_states(a1)[:, 1:n + 1])
    np.testing.assert_allclose(path.q[4], t2.nodes[b1, 1:n + 1] + offset, atol=1e-15)
    # b1's edge holds p -> b1 (e0, e1, e2, b1): executed forward, e2, e1, e0, then p.
    shifted = np.vstack([t2.edges[b1][-2::-1], t2.nodes[:1]])[:, 1:n + 1] + offset
    np.testing.assert_allclose(path.q[5:], shifted, atol=1e-15)
    # Θ from the start's satellite angle, integrated along the joined path (not tree 2's own Θ).
    np.testing.assert_allclose(path.sat_angle, _simpson_sat(model, 0.05, path.q), atol=1e-10)
    np.testing.assert_array_equal(path.configs, np.column_stack([path.sat_angle, path.q]))


def test_a_single_tree_path_has_no_offset(setup):
    sc, model, space, _ = setup
    t1, _, (a1, _), _ = _trees(setup)
    path = connected_path(model, TreeSearchResult([t1], (a1, -1), 0.3))
    assert path.split == len(path.q) == 5
    np.testing.assert_array_equal(path.offset, np.zeros(model.n))
    np.testing.assert_array_equal(path.q, t1.branch_states(a1)[:, 1:model.n + 1])


def test_candidate_pairs_are_bounded_closest_first_without_chases():
    a = np.array([[0.0, 0.0], [10.0, 0.0]])
    b = np.array([[1.0, 0.0],          # nearest a0 at 1.0: the search's own distance again (a chase)
                  [10.0, 2.0],         # a1 at 2.0
                  [0.0, 5.0],          # a0 at 5.0: beyond 4 x the closest distance
                  [11.0, 0.0],         # a1 at 1.0: a chase too
                  [10.0, -1.5],        # a1 at 1.5
                  [10.0, 1.5 + 5e-8]])  # a1 at 1.5 + 5e-8: within 1e-7 of the pair before it

    def pairs(pair, distance, count):
        d = np.linalg.norm(b[:, None] - a[None], axis=2)
        j = np.argmin(d, axis=1)
        nearest = d[np.arange(len(b)), j]
        nearest[nearest >= candidate_bound(distance)] = np.inf
        return candidate_pairs(nearest, j, pair, distance, count)

    assert pairs((0, 0), 1.0, count=10) == [(0, 0, 1.0), (1, 4, 1.5), (1, 1, 2.0)]
    assert pairs((0, 0), 1.0, count=2) == [(0, 0, 1.0), (1, 4, 1.5)]
    # The search's pair comes first even when the trees hold a closer one.
    assert pairs((1, 1), 2.0, count=3)[:2] == [(1, 1, 2.0), (0, 0, 1.0)]


def _goal(tip, sat_range=(-1.0, 1.0)):
    return SimpleNamespace(tip_position=(float(tip[0]), float(tip[1])), tip_angle=float(tip[2]),
                           sat_angle_range=sat_range, position_tolerance=0.05, angle_tolerance=math.radians(5))


class Validator:
    """valid_path refuses the paths whose first configuration is one of ``refused`` (the join nodes)."""

    def __init__(self, refused=()):
        self.refused, self.seen = [np.asarray(r) for r in refused], []

    def valid_path(self, configs):
        self.seen.append(configs)
        return not any(np.allclose(configs[0, 1:], r) for r in self.refused)


def test_choose_connection_prefers_the_smallest_final_tip_error(setup):
    sc, model, space, com = setup
    t1, t2, first, second = _trees(setup)
    d1 = space.distance(t1.nodes[first[0]], t2.nodes[first[1]])
    result = TreeSearchResult([t1, t2], first, float(d1))
    far = connected_path(model, result, second)
    # The goal is the second pair's own final tip pose: it wins though its trees are farther apart.
    goal = _goal(model.tip_pose(far.sat_angle[-1], far.q[-1], com))
    validator = Validator()
    path, info = choose_connection(model, result, validator, com, goal)
    np.testing.assert_array_equal(path.q, far.q)
    assert info == {"candidates": 2, "checked": 1, "pair": list(second), "pair_distance": pytest.approx(0.02),
                    "pair_rank": 1, "collision_free": True}
    # Only the shifted branch is checked, from the join on.
    np.testing.assert_array_equal(validator.seen[0], far.configs[far.split:])
    # Refused, the other pair goes out, after both were checked.
    path, info = choose_connection(model, result, Validator([far.q[far.split]]), com, goal)
    assert info["pair"] == list(first) and info["checked"] == 2 and info["collision_free"]


def test_choose_connection_prefers_a_final_satellite_angle_in_range(setup):
    sc, model, space, com = setup
    t1, t2, first, second = _trees(setup)
    result = TreeSearchResult([t1, t2], first, float(space.distance(t1.nodes[first[0]], t2.nodes[first[1]])))
    near, far = connected_path(model, result, first), connected_path(model, result, second)
    assert far.sat_angle[-1] != near.sat_angle[-1]
    # Goal at the far path's tip, but a range that holds only the near path's final Θ.
    if near.sat_angle[-1] > far.sat_angle[-1]:
        lo, hi = (near.sat_angle[-1] + far.sat_angle[-1]) / 2, near.sat_angle[-1] + 1.0
    else:
        lo, hi = near.sat_angle[-1] - 1.0, (near.sat_angle[-1] + far.sat_angle[-1]) / 2
    goal = _goal(model.tip_pose(far.sat_angle[-1], far.q[-1], com), (lo, hi))
    path, info = choose_connection(model, result, Validator(), com, goal)
    assert info["pair"] == list(first) and info["pair_rank"] == 0
    np.testing.assert_array_equal(path.q, near.q)


def test_choose_connection_falls_back_to_the_closest_pair(setup):
    sc, model, space, com = setup
    t1, t2, first, second = _trees(setup)
    result = TreeSearchResult([t1, t2], first, float(space.distance(t1.nodes[first[0]], t2.nodes[first[1]])))
    far = connected_path(model, result, second)
    joins = [connected_path(model, result, p).q[4] for p in (first, second)]
    path, info = choose_connection(model, result, Validator(joins), com,
                                   _goal(model.tip_pose(far.sat_angle[-1], far.q[-1], com)))
    np.testing.assert_array_equal(path.q, connected_path(model, result).q)
    assert info == {"candidates": 2, "checked": 2, "pair": list(first), "pair_distance": result.distance,
                    "pair_rank": 0, "collision_free": False}


def test_a_single_tree_result_has_no_candidates(setup):
    sc, model, space, com = setup
    t1, _, (a1, _), _ = _trees(setup)
    validator = Validator()
    path, info = choose_connection(model, TreeSearchResult([t1], (a1, -1), 0.3), validator, com, _goal((0, 0, 0)))
    assert info == {"candidates": 0} and not validator.seen and path.split == len(path.q)


def test_the_candidate_pairs_of_a_search_are_its_trees_pairs_in_the_metric(setup):
    """Each tree-2 node with its nearest tree-1 node in the scaled metric, against SciPy's cKDTree
    on the scaled rows (the trees not swapped, the metric's scale applied)."""
    from scipy.spatial import cKDTree

    from planner.path.connect import _candidate_pairs
    from planner.search import grow_birrt
    from planner.search.pep import find_peps
    from planner.validity import CompiledChecker
    from planner.validity.reference import CollisionChecker
    sc, model, _, com = setup
    reference = CollisionChecker(sc.robot, sc.obstacles, sc.margin)
    peps = find_peps(model, sc, reference, com, sc.settings).nodes
    result = grow_birrt(model, sc, CompiledChecker(model, reference), com, peps, np.random.default_rng(4),
                        iterations=1500)
    t1, t2 = result.trees
    # The paper's metric weighs every coordinate 1; other weights must reach the query too.
    weighted = StateSpace.for_scenario(sc, zeta=(1.0, 2.0, 3.0, 0.5))
    t1.space = t2.space = weighted
    d, j = cKDTree(weighted.scaled(t1.nodes[:len(t1)])).query(weighted.scaled(t2.nodes[:len(t2)]),
                                                              distance_upper_bound=candidate_bound(result.distance))
    expected = candidate_pairs(d, j, result.pair, result.distance, 64)
    ours = _candidate_pairs(model, result, 64)
    assert len(ours) == len(expected) > 8
    assert [p[:2] for p in ours] == [p[:2] for p in expected]
    np.testing.assert_allclose([p[2] for p in ours], [p[2] for p in expected], rtol=1e-14)
