"""planner.search.neighbours: the KD-forest returns exactly the brute-force nearest neighbour, whatever
the insertion pattern (single points, batches larger than the buffer, many tree merges)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from planner.scenario import load_scenario
from planner.search.neighbours import FirstRows, NeighbourForest
from planner.search.space import StateSpace
from planner.search.tree import Tree

SCENARIO_A = Path(__file__).resolve().parents[3] / "params" / "scenarios" / "scenario_a.toml"


def brute_force(points: np.ndarray, x: np.ndarray):
    d = np.sqrt(((x[:, None, :] - points[None, :, :]) ** 2).sum(axis=2))
    i = d.argmin(axis=1)
    return d[np.arange(len(x)), i], i


def check_against_brute_force(forest: NeighbourForest, stored: np.ndarray, x: np.ndarray):
    d, i = forest.query(x)
    bd, bi = brute_force(stored, x)
    assert d.shape == (len(x),) and i.shape == (len(x),)
    assert i.dtype.kind == "i"
    assert np.all((i >= 0) & (i < len(stored)))
    # The returned index really is the point at the returned distance ...
    np.testing.assert_allclose(d, np.linalg.norm(stored[i] - x, axis=1), rtol=1e-12, atol=1e-15)
    # ... and that distance is the smallest (random data: ties have probability zero).
    np.testing.assert_allclose(d, bd, rtol=1e-12, atol=1e-15)
    assert np.array_equal(i, bi)


@pytest.mark.parametrize("buffer_size", [1, 2, 3, 7, 16, 128])
@pytest.mark.parametrize("dim", [2, 8])
def test_random_insert_query_sequences(buffer_size, dim):
    rng = np.random.default_rng(1000 * buffer_size + dim)
    capacity = 50                    # deliberately small: the forest must grow past it
    forest = NeighbourForest(dim, capacity, buffer_size=buffer_size)
    stored = np.zeros((0, dim))
    merges_seen = set()
    for step in range(120):
        k = int(rng.choice([1, 1, 2, 5, buffer_size, buffer_size + 1, 3 * buffer_size + 2]))
        pts = rng.normal(size=(k, dim)) * rng.uniform(0.1, 3.0)
        idx = forest.add(pts)
        assert np.array_equal(idx, np.arange(len(stored), len(stored) + k))
        stored = np.concatenate([stored, pts])
        assert len(forest) == len(stored)
        merges_seen.add(len(forest._trees))
        # Queries near stored points, far away, and exactly on stored points.
        x = np.concatenate([rng.normal(size=(7, dim)),
                            stored[rng.integers(0, len(stored), 3)] + 1e-7 * rng.normal(size=(3, dim)),
                            10.0 * rng.normal(size=(2, dim))])
        check_against_brute_force(forest, stored, x)
        on = rng.integers(0, len(stored), 4)
        d, i = forest.query(stored[on])
        assert np.all(d == 0.0)
        assert np.array_equal(i, on)
    # The sequence exercised the buffer, several trees and merges of trees.
    assert len(stored) > 2 * buffer_size
    if buffer_size < 128:
        assert max(merges_seen) >= 2


@pytest.mark.parametrize("buffer_size", [1, 4, 128])
def test_twins_answer_their_lowest_index(buffer_size):
    """Points repeated bit for bit (the torque permutation's trees are mostly such twins): a query
    gets the lowest index of the nearest point's twins, in the buffer, in a KD-tree or across
    both, as the search kernel's k-d tree answers; points that differ only in a zero's sign are
    equal points too (at the same distance from every query)."""
    rng = np.random.default_rng(buffer_size)
    base = rng.normal(size=(30, 8))
    base[:10, :3] = 0.0
    forest = NeighbourForest(8, 10, buffer_size=buffer_size)
    stored = base[rng.integers(0, len(base), 600)]
    stored = np.where((stored == 0.0) & (rng.random(stored.shape) < 0.5), -0.0, stored)
    for k in range(0, len(stored), 37):
        forest.add(stored[k:k + 37])
    queries = np.vstack([base, base + 1e-6 * rng.normal(size=base.shape), rng.normal(size=(20, 8))])
    _, i = forest.query(queries)
    d2 = ((queries[:, None, :] - stored[None, :, :]) ** 2).sum(axis=2)
    np.testing.assert_array_equal(i, d2.argmin(axis=1))      # argmin: the first of the nearest


def test_single_query_row_and_empty_buffer():
    rng = np.random.default_rng(5)
    forest = NeighbourForest(3, 10, buffer_size=4)
    pts = rng.normal(size=(8, 3))          # exactly two full buffers: no points left in the buffer
    forest.add(pts)
    assert forest.count == forest._buffer_start
    x = rng.normal(size=3)
    d, i = forest.query(x)                 # a single point is a batch of one
    bd, bi = brute_force(pts, x[None])
    assert d.shape == (1,) and i[0] == bi[0] and d[0] == pytest.approx(bd[0], rel=1e-12)


def test_tree_merges_across_binary_carries():
    """One point at a time through 2^k boundaries: each carry merges a chain of trees, and the
    answers (indices into the original insertion order) stay exact throughout."""
    rng = np.random.default_rng(11)
    forest = NeighbourForest(4, 4, buffer_size=2)
    stored = rng.uniform(-1, 1, (300, 4))
    queries = rng.uniform(-1.2, 1.2, (25, 4))
    for k in range(len(stored)):
        forest.add(stored[k])
        check_against_brute_force(forest, stored[:k + 1], queries)
    # Sizes of the trees cover the stored points without overlap, in insertion order.
    firsts = [first for _, first, _ in forest._trees]
    sizes = [size for _, _, size in forest._trees]
    assert firsts[0] == 0
    assert all(f + s == g for f, s, g in zip(firsts, sizes, firsts[1:]))
    assert firsts[-1] + sizes[-1] == forest._buffer_start
    assert len(forest._trees) <= int(np.log2(len(stored))) + 1


def test_tree_nearest_matches_metric():
    """Tree.nearest (scaled storage) equals the brute-force Eq. 21 metric of StateSpace."""
    sc = load_scenario(SCENARIO_A)
    space = StateSpace.for_scenario(sc, zeta=(0.3, 2.0, 5.0, 1.5))
    rng = np.random.default_rng(3)
    roots = space.sample(rng, 3)
    tree = Tree(space, roots, 500, 4, +1)
    for _ in range(30):
        k = int(rng.integers(1, 20))
        nodes = space.sample(rng, k)
        tree.add(nodes, rng.integers(0, len(tree), k), np.repeat(nodes[:, None], 4, axis=1), np.zeros((k, space.n)))
        x = space.sample(rng, 9)
        d, i = tree.nearest(x)
        full = space.distance(tree.nodes[:len(tree)][None, :, :], x[:, None, :])
        assert np.array_equal(i, full.argmin(axis=1))
        np.testing.assert_allclose(d, full.min(axis=1), rtol=1e-12)


def test_first_rows_are_the_lowest_index_of_equal_rows():
    firsts = FirstRows()
    rows = [np.array([1.0, 0.0]), np.array([2.0, 3.0]), np.array([1.0, -0.0]), np.array([2.0, 3.0]),
            np.array([1.0, np.nextafter(0.0, 1.0)])]
    assert [firsts.add(r, i) for i, r in enumerate(rows)] == [0, 1, 0, 1, 4]
