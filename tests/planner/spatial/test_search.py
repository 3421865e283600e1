"""planner.spatial.search on spatial-hinge with roots made by hand (valid joint configurations at the
attitudes a straight joint path from the start reaches, at rest): what a search returns for a seed —
its closest cross-tree pair against a brute-force scan of Eq. 21, the accounting of every extension,
nodes that store ω = J_ω q̇ and are valid at the planning margin, branches that end at their roots,
the progress reports — and the trees' storage."""
from __future__ import annotations

import math

import numpy as np
import pytest

from planner.spatial.search import SpatialTree, grow_spatial_birrt
from planner.spatial.space import SpatialSpace

MOVES = np.array([[0.25, 0.2, -0.2, 0.25, 0.3, -0.2, 0.3],
                  [0.4, 0.1, 0.2, 0.3, -0.2, 0.1, -0.3],
                  [-0.3, 0.25, 0.1, 0.2, 0.2, 0.3, 0.5]])


@pytest.fixture(scope="module")
def roots(ctx):
    n = ctx.n
    nodes = []
    for move in MOVES:
        q = ctx.q0 + move
        e = ctx.attitudes(np.array([ctx.q0, q]))[-1]
        nodes.append(np.r_[e, q, np.zeros(3 + n)])
    nodes = np.array(nodes)
    assert np.all(ctx.valid_configs(nodes[:, :4 + n], ctx.search_checker))
    return nodes


def _metric(a, b) -> np.ndarray:
    """Eq. 21 with the geodesic attitude angle, written out (docs/design.md 11)."""
    angle = 2 * np.arccos(np.clip(np.abs(np.sum(a[..., :4] * b[..., :4], axis=-1)), 0, 1))
    return np.sqrt(angle ** 2 + np.sum((a[..., 4:] - b[..., 4:]) ** 2, axis=-1))


def _grow(ctx, roots, iterations, seed=1, **kw):
    return grow_spatial_birrt(ctx, SpatialSpace.for_scenario(ctx.scenario), roots, np.random.default_rng(seed),
                              iterations=iterations, **kw)


def test_no_iterations_leave_the_roots_and_their_closest_pair(ctx, roots):
    found = _grow(ctx, roots, 0)
    t1, t2 = found.trees
    start = np.r_[ctx.e0, ctx.q0, np.zeros(3 + ctx.n)]
    assert len(t1) == 1 and len(t2) == len(roots) and (t1.direction, t2.direction) == (1, -1)
    np.testing.assert_array_equal(t1.nodes[0], start)
    np.testing.assert_array_equal(t2.nodes[:len(t2)], roots)
    assert list(t1.parent[:1]) == [-1] and list(t2.parent[:len(t2)]) == [-1] * len(roots)
    d = _metric(roots, start)
    assert found.pair == (0, int(np.argmin(d)))
    assert found.distance == pytest.approx(d.min(), rel=1e-12)
    assert found.stats["attempts"] == 0 and found.stats["nodes"] == [1, len(roots)]


@pytest.fixture(scope="module")
def searched(ctx, roots):
    reports = []
    found = _grow(ctx, roots, 300, seed=4, progress=lambda k, d: reports.append((k, d)))
    return found, reports


def test_the_closest_pair_is_the_closest_of_all_cross_tree_pairs(searched):
    found, _ = searched
    t1, t2 = found.trees
    d = _metric(t1.nodes[:len(t1), None, :], t2.nodes[None, :len(t2), :])
    i, j = np.unravel_index(np.argmin(d), d.shape)
    assert found.distance == pytest.approx(d.min(), rel=1e-9)
    assert found.pair == (i, j)
    assert len(t1) > 50 and len(t2) > 50


def test_every_extension_is_accounted_for(searched, roots):
    found, _ = searched
    s, every = found.stats, 5                   # the hinge's connect_every is the default, 5
    added = sum(len(t) for t in found.trees) - 1 - len(roots)
    # Each iteration tries one extension per tree, except the connection steps skipped as repeats.
    assert s["attempts"] == 2 * 300 - s["repeated_connections"]
    assert s["attempts"] == added + s["rejected"] + s["stalled_connections"]
    assert s["repeated_connections"] <= 2 * (300 // every)
    assert s["connect_more"] == 0 and s["biased_samples"] == 0      # the paper's search
    assert s["nodes"] == [len(t) for t in found.trees]


def test_nodes_store_the_satellite_rate_and_are_valid_at_the_planning_margin(ctx, searched):
    found, _ = searched
    n, jw = ctx.n, ctx.model.fn["sat_rate_map"]
    for tree in found.trees:
        x = tree.nodes[:len(tree)]
        np.testing.assert_allclose(np.linalg.norm(x[:, :4], axis=1), 1.0, atol=1e-12)
        omega = np.array([jw(row[4:4 + n]) @ row[7 + n:] for row in x])
        np.testing.assert_allclose(x[:, 4 + n:7 + n], omega, atol=1e-12)
        assert np.all(ctx.valid_configs(x[:, :4 + n], ctx.search_checker))


def test_branches_lead_back_to_the_roots(searched, roots):
    found, _ = searched
    for tree, count in zip(found.trees, (1, len(roots))):
        assert np.all(tree.parent[:count] == -1)
        assert np.all((tree.parent[count:len(tree)] >= 0) & (tree.parent[count:len(tree)] < np.arange(count,
                                                                                                     len(tree))))
        branch = tree.branch(len(tree) - 1)
        assert branch[0] < count and branch[-1] == len(tree) - 1
        states = tree.branch_states(len(tree) - 1)
        np.testing.assert_array_equal(states[0], tree.nodes[branch[0]])
        np.testing.assert_array_equal(states[-1], tree.nodes[len(tree) - 1])


def test_progress_is_reported_every_256_iterations_with_the_best_distance(searched, roots, ctx):
    found, reports = searched
    assert [k for k, _ in reports] == [256]
    start = np.r_[ctx.e0, ctx.q0, np.zeros(3 + ctx.n)]
    assert found.distance <= reports[0][1] <= _metric(roots, start).min()


def test_a_root_at_the_start_keeps_the_pair_at_distance_zero(ctx, roots):
    """Only a strictly closer pair replaces the closest one: none is closer than zero."""
    start = np.r_[ctx.e0, ctx.q0, np.zeros(3 + ctx.n)]
    found = _grow(ctx, np.vstack([roots[:1], start]), 20)
    assert found.pair == (0, 1) and found.distance == 0.0
    assert found.stats["attempts"] > 0


def test_tree_storage_grows_by_doubling_and_keeps_its_contents():
    roots = np.arange(3 * 5, dtype=float).reshape(3, 5)
    tree = SpatialTree(roots, substeps=4, direction=-1)
    assert len(tree) == 3 and tree.nodes.shape == (64, 5) and tree.edges.shape == (64, 4, 5)
    np.testing.assert_array_equal(tree.edges[1], np.repeat(roots[1:2], 4, axis=0))
    for k in range(100):
        node = np.full(5, 100.0 + k)
        edge = np.linspace(tree.nodes[len(tree) - 1], node, 5)[1:]
        assert tree.add(node, len(tree) - 1, edge) == 3 + k
    assert len(tree) == 103 and len(tree.nodes) == 128
    np.testing.assert_array_equal(tree.nodes[:3], roots)
    np.testing.assert_array_equal(tree.nodes[3:103, 0], 100.0 + np.arange(100))
    assert tree.branch(102) == [2] + list(range(3, 103))
    states = tree.branch_states(4)              # root 2, then the edges into nodes 3 and 4
    assert len(states) == 1 + 2 * 4
    np.testing.assert_array_equal(states[-1], np.full(5, 101.0))
    assert math.isclose(states[4, 0], 100.0)


def test_the_registrys_spatial_search_runs_the_variant_of_the_entrys_name(ctx, roots):
    """birrt-pvm is the paper's loop (no biased seed, no extra connection step); birrt-bias draws seeds from
    the other tree, birrt-connect keeps extending a connection: each is the loop run with its variant."""
    from planner import registry
    from planner.search.variants import VARIANTS
    from planner.spatial.search import run_spatial_birrt

    space = SpatialSpace.for_scenario(ctx.scenario)
    stats = {}
    for name in ("birrt-pvm", "birrt-bias", "birrt-connect"):
        found = run_spatial_birrt(ctx, space, roots, np.random.default_rng(2), entry=registry.get(name),
                                  iterations=40)
        stats[name] = found.stats
        if name != "birrt-pvm":
            alone = _grow(ctx, roots, 40, seed=2, variant=VARIANTS[name])
            assert alone.stats == found.stats and alone.pair == found.pair
    assert stats["birrt-pvm"]["biased_samples"] == stats["birrt-pvm"]["connect_more"] == 0
    assert stats["birrt-bias"]["biased_samples"] > 0 and stats["birrt-bias"]["connect_more"] == 0
    assert stats["birrt-connect"]["connect_more"] > 0 and stats["birrt-connect"]["biased_samples"] == 0
    assert stats["birrt-pvm"] == _grow(ctx, roots, 40, seed=2).stats


def test_the_shooting_connection_is_refused():
    from planner.search.variants import VARIANTS

    with pytest.raises(ValueError, match="the spatial search has no shooting connection"):
        grow_spatial_birrt(None, None, None, None, iterations=1, variant=VARIANTS["birrt-shoot"])
