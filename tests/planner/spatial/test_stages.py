"""The spatial pipeline's stages on their own, on spatial-hinge: attitude-consistent PEPs (each
root's attitude is the one the straight joint path from the start reaches), the connected path
(continuous joints, attitude integrated along it), the shortcut's incremental attitudes against a
full re-integration, and the refinement's linearised clearances against the clearances themselves."""
from __future__ import annotations

import numpy as np
import pytest

from planner.search.pep_spatial import find_spatial_peps
from planner.spatial.quaternion import quat_angle, quat_mul
from planner.spatial.refine import clearance_constraints

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def peps(ctx):
    return find_spatial_peps(ctx.model, ctx.scenario, ctx.search_checker.reference, ctx.com)


def test_roots_are_attitude_consistent_and_at_the_goal(ctx, peps):
    assert peps.consistent and len(peps.nodes) >= 5
    n, goal = ctx.n, ctx.scenario.goal
    for node in peps.nodes:
        e, q = node[:4], node[4:4 + n]
        reached = quat_mul(ctx.e0, ctx.model.fn["attitude_increment"](ctx.q0, q))
        assert quat_angle(reached, e) < 1e-5
        tip = ctx.model.fn["tip_pose"](e, q, ctx.com)
        assert np.linalg.norm(tip[:3] - np.asarray(goal.tip_position)) < 1e-9
        assert quat_angle(tip[3:], goal.tip_quat) < 1e-6
    # Without the fixed point the roots sit at the sampled attitudes, degrees from any reachable one.
    sampled = find_spatial_peps(ctx.model, ctx.scenario, ctx.search_checker.reference, ctx.com, consistent=False)
    gaps = [quat_angle(quat_mul(ctx.e0, ctx.model.fn["attitude_increment"](ctx.q0, node[4:4 + n])), node[:4])
            for node in sampled.nodes]
    assert not sampled.consistent and np.median(gaps) > np.radians(1.0)


def test_connected_path_and_its_attitude(ctx, peps):
    from planner.spatial.connect import choose_connection
    from planner.spatial.search import grow_spatial_birrt
    from planner.spatial.space import SpatialSpace
    found = grow_spatial_birrt(ctx, SpatialSpace.for_scenario(ctx.scenario), peps.nodes, np.random.default_rng(3),
                               iterations=400)
    path, info = choose_connection(ctx, found)
    assert info["candidates"] >= 1 and info["collision_free"]
    assert np.abs(np.diff(path.q, axis=0)).max() < 0.5                    # the offset makes the joints continuous
    np.testing.assert_allclose(path.q[0], ctx.q0)
    assert quat_angle(path.attitude, ctx.attitudes(path.q)).max() < 1e-12
    a, b = info["pair"]
    np.testing.assert_allclose(path.offset, found.trees[0].nodes[a, 4:4 + ctx.n] - found.trees[1].nodes[b, 4:4 + ctx.n])


def test_shortcut_attitudes_match_a_full_integration(ctx, peps):
    from planner.path.smooth import cosine_resample
    from planner.spatial import smooth
    q = cosine_resample(np.array([ctx.q0, peps.nodes[0, 4:4 + ctx.n]]), 60)
    q[1:-1] += np.random.default_rng(2).normal(scale=0.01, size=q[1:-1].shape)     # kinks to shortcut
    seen = []
    original = ctx.valid_path

    class Spy:
        def __getattr__(self, name):
            return getattr(ctx, name)

        def valid_path(self, configs, checker=None):
            seen.append(configs.copy())
            return original(configs, checker)
    spy = Spy()
    # The Python statement (the compiled shortcut makes its moves: test_path_kernel.py).
    points, moves = smooth.shortcut_reference(spy, q)
    assert seen, "no move was tried"
    final = ctx.attitudes(points)
    assert np.abs(np.linalg.norm(final, axis=1) - 1).max() < 1e-12
    # Each checked stretch holds the attitudes the whole path's integration gives for its joints.
    for configs in seen[-20:]:
        head = configs[0, :4]
        again = ctx.attitudes(configs[:, 4:], head)
        assert quat_angle(again, configs[:, :4]).max() < 1e-9


def test_linearised_clearances_predict_the_clearances(ctx, peps):
    from planner.spatial import refine
    n = ctx.n
    q = np.linspace(ctx.q0, peps.nodes[0, 4:4 + n], 30)
    x = np.column_stack([q, ctx.attitudes(q)])
    rows, gb = clearance_constraints(ctx, x, n, 0.0, 10.0)            # every pair
    assert len(rows)
    rng = np.random.default_rng(0)
    step = rng.normal(size=x.shape) * np.r_[np.full(n, 1e-3), np.full(4, 1e-4)]
    moved = x + step
    c0 = refine._clearances(ctx, x, n)
    c1 = refine._clearances(ctx, moved, n)
    g, b = gb[:, :-1], gb[:, -1]
    # b - g.z = need - c(z0) - g.(z - z0), need = 0: the predicted clearance is g.(z - z0) + c(z0).
    predicted = np.sum(g * moved[rows], axis=1) - b
    actual = c1.ravel()[np.ravel_multi_index((rows, np.tile(np.arange(c0.shape[1]), len(x))), c0.shape)]
    change = np.abs(actual - c0.ravel()[np.ravel_multi_index((rows, np.tile(np.arange(c0.shape[1]), len(x))),
                                                              c0.shape)])
    assert np.abs(predicted - actual).max() < 0.05 * change.max() + 1e-7


@pytest.mark.parametrize("name", ["birrt-connect", "birrt-bias"])
def test_spatial_connection_variants(ctx, peps, name):
    """Connect until stall adds nodes past a connection step's first, the biased sampling replaces
    about its share of the random seeds; every node is the end of its stored, valid edge from its
    parent, and the search is reproducible from its seed."""
    from planner.search.variants import VARIANTS
    from planner.spatial.search import _valid_edge, grow_spatial_birrt
    from planner.spatial.space import SpatialSpace

    def grow():
        return grow_spatial_birrt(ctx, SpatialSpace.for_scenario(ctx.scenario), peps.nodes,
                                  np.random.default_rng(5), iterations=300, variant=VARIANTS[name])

    found = grow()
    stats, every = found.stats, ctx.scenario.settings.connect_every
    if name == "birrt-connect":
        assert stats["connect_more"] > 0 and stats["biased_samples"] == 0
    else:
        random_seeds = 2 * (300 - 300 // every)
        assert stats["connect_more"] == 0 and 0.05 < stats["biased_samples"] / random_seeds < 0.15
    for tree in found.trees:
        for i in range(len(tree)):
            if tree.parent[i] < 0:
                continue
            np.testing.assert_array_equal(tree.edges[i][-1], tree.nodes[i])
            assert _valid_edge(ctx, tree.nodes[tree.parent[i]], tree.edges[i])
    again = grow()
    for a, b in zip(found.trees, again.trees):
        np.testing.assert_array_equal(a.nodes[:len(a)], b.nodes[:len(b)])
    assert again.distance == found.distance


def test_the_shooting_variant_is_refused_by_the_spatial_search(ctx, peps):
    from planner.search.variants import VARIANTS
    from planner.spatial.search import grow_spatial_birrt
    from planner.spatial.space import SpatialSpace
    with pytest.raises(ValueError, match="shooting"):
        grow_spatial_birrt(ctx, SpatialSpace.for_scenario(ctx.scenario), peps.nodes, np.random.default_rng(5),
                           iterations=10, variant=VARIANTS["birrt-shoot"])
