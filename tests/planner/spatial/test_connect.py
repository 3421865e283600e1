"""planner.spatial.connect on trees built by hand (spatial-hinge's start, one tree-1 edge, a PEP with
two tree-2 edges whose ends are 0.05 and 0.08 from tree 1's node, the PEP itself far away): the
joined path point by point, which pair is delivered (best score, the tilt bound first, the first
collision-free one, the closest pair flagged if none is), how many pairs are examined, and that an
attitude stored as −ε is still the same attitude."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from planner.scenario_spatial import SpatialGoal
from planner.spatial.connect import CONNECTION_CANDIDATES, choose_connection, connected_path
from planner.spatial.search import SpatialSearchResult, SpatialTree

SUBSTEPS = 4


def _node(ctx, q, sign=1.0):
    return np.r_[sign * ctx.e0, q, np.zeros(3 + ctx.n)]


def _edge(ctx, qa, qb):
    """The stored states of an edge qa -> qb: a quarter, a half, three quarters, the end."""
    return np.array([_node(ctx, qa + f * (qb - qa)) for f in (0.25, 0.5, 0.75, 1.0)])


@pytest.fixture(scope="module")
def trees(ctx):
    """(result, q0, qa, qp, qb1, qb2): tree 1 = start -> a; tree 2 = PEP p -> b1, p -> b2."""
    q0 = ctx.q0
    qa = q0 + 0.05 * np.array([1, 1, 0, 1, 0, 1, 0])
    qp = q0 + np.array([0.25, 0.2, -0.2, 0.25, 0.3, -0.2, 0.3])
    qb1, qb2 = qa + 0.05 * np.eye(7)[0], qa + 0.08 * np.eye(7)[2]     # 0.05 and 0.08 from a
    t1 = SpatialTree(_node(ctx, q0), SUBSTEPS, 1)
    t1.add(_node(ctx, qa), 0, _edge(ctx, q0, qa))
    t2 = SpatialTree(_node(ctx, qp), SUBSTEPS, -1)
    t2.add(_node(ctx, qb1), 0, _edge(ctx, qp, qb1))
    t2.add(_node(ctx, qb2), 0, _edge(ctx, qp, qb2))
    return SpatialSearchResult(trees=[t1, t2], pair=(1, 1), distance=0.05), q0, qa, qp, qb1, qb2


def _with_goal(ctx, e, q, **tolerances):
    """The context with the goal at the tip pose of (ε, q)."""
    tip = ctx.model.fn["tip_pose"](e, q, ctx.com)
    goal = SpatialGoal(tuple(tip[:3]), tuple(tip[3:]), **tolerances)
    return dataclasses.replace(ctx, scenario=dataclasses.replace(ctx.scenario, goal=goal))


def test_connected_path_is_tree_1s_branch_then_tree_2s_branch_reversed_and_shifted(ctx, trees):
    result, q0, qa, qp, qb1, _ = trees
    path = connected_path(ctx, result)                  # the search's pair, (a, b1)
    offset = qa - qb1
    f = np.array([0.25, 0.5, 0.75, 1.0])[:, None]
    expected = np.vstack([q0, q0 + f * (qa - q0),                       # start, then the edge into a
                          qp + f[::-1][1:] * (qb1 - qp) + offset,       # b1's edge backward, shifted
                          qp + offset])                                 # ... to the PEP, shifted
    np.testing.assert_allclose(path.q, expected, atol=1e-15)
    np.testing.assert_allclose(path.offset, offset, atol=1e-15)
    assert path.split == 4 and np.array_equal(path.q[path.split], qa)
    np.testing.assert_array_equal(path.attitude, ctx.attitudes(path.q))
    np.testing.assert_array_equal(path.attitude[0], ctx.e0)
    np.testing.assert_array_equal(path.configs, np.column_stack([path.attitude, path.q]))
    other = connected_path(ctx, result, (1, 2))
    np.testing.assert_allclose(other.q[-1], qp + qa - trees[5], atol=1e-15)


def test_the_pair_whose_path_ends_at_the_goal_is_delivered(ctx, trees):
    result = trees[0]
    for b, rank, distance in ((1, 0, 0.05), (2, 1, 0.08)):
        end = connected_path(ctx, result, (1, b))
        path, info = choose_connection(_with_goal(ctx, end.attitude[-1], end.q[-1]), result)
        assert info == {"candidates": 2, "checked": 1, "pair": [1, b], "pair_distance": pytest.approx(distance),
                        "pair_rank": rank, "collision_free": True}
        np.testing.assert_array_equal(path.q, end.q)


def test_a_path_within_the_tilt_bound_goes_before_a_better_one_beyond_it(ctx, trees):
    result = trees[0]
    first, second = (connected_path(ctx, result, (1, b)) for b in (1, 2))
    tilts = [ctx.path_errors(p.q).satellite_tilt_rad for p in (first, second)]
    assert tilts[0] < tilts[1]                          # the two paths turn the satellite differently
    bound = 0.5 * (tilts[0] + tilts[1])
    # The goal at the second path's end: it scores zero, but it tilts the satellite too far.
    at = _with_goal(ctx, second.attitude[-1], second.q[-1], satellite_max_tilt=bound)
    path, info = choose_connection(at, result)
    assert info["pair"] == [1, 1] and info["checked"] == 1
    np.testing.assert_array_equal(path.q, first.q)


def test_when_no_pair_is_collision_free_the_closest_pair_goes_on_flagged(ctx, trees):
    result = trees[0]
    end = connected_path(ctx, result, (1, 2))
    # Every configuration is within half a metre of the satellite's boxes: nothing is valid.
    blocked = dataclasses.replace(_with_goal(ctx, end.attitude[-1], end.q[-1]), search_checker=ctx.checker_at(0.5))
    path, info = choose_connection(blocked, result)
    assert info == {"candidates": 2, "checked": 2, "pair": [1, 1], "pair_distance": pytest.approx(0.05),
                    "pair_rank": 0, "collision_free": False}
    np.testing.assert_array_equal(path.q, connected_path(ctx, result).q)


def test_count_limits_the_pairs_examined_to_the_searchs_own_first(ctx, trees):
    result = trees[0]
    end = connected_path(ctx, result, (1, 2))
    path, info = choose_connection(_with_goal(ctx, end.attitude[-1], end.q[-1]), result, count=1)
    assert info["candidates"] == 1 and info["pair"] == [1, 1]
    assert CONNECTION_CANDIDATES == 64


def test_an_attitude_stored_as_its_negative_is_the_same_attitude(ctx, trees):
    """−ε and ε are one attitude: a tree-2 node stored with −ε is as close as with ε."""
    result, _, _, qp, _, qb2 = trees
    t2 = result.trees[1]
    flipped = SpatialTree(t2.nodes[0], SUBSTEPS, -1)
    flipped.add(t2.nodes[1], 0, t2.edges[1])
    flipped.add(_node(ctx, qb2, sign=-1.0), 0, _edge(ctx, qp, qb2))
    again = dataclasses.replace(result, trees=[result.trees[0], flipped])
    # With the goal at the end of the path through it, that pair is chosen at its distance of 0.08: were −ε
    # four units away in the pairs' embedding (|2ε − (−2ε)|), it would not even be a candidate.
    end = connected_path(ctx, again, (1, 2))
    _, info = choose_connection(_with_goal(ctx, end.attitude[-1], end.q[-1]), again)
    assert info["candidates"] == 2 and info["pair"] == [1, 2]
    assert info["pair_distance"] == pytest.approx(0.08)
