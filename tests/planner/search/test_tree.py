"""planner.search.tree: a tree's roots (parent −1, edges that stay at the root), adding nodes up to the capacity,
branches and their stored states read back through the parent links, and nearest-node queries that catch up with
nodes written straight into the arrays (as the compiled search kernel does) through any neighbour structure."""
from __future__ import annotations

import numpy as np
import pytest

from planner.search.neighbours import NeighbourForest
from planner.search.space import StateSpace
from planner.search.tree import Tree

N, SUBSTEPS = 2, 3
SPACE = StateSpace(n=N, scale=np.array([1.0, 2.0, 2.0, 0.5, 0.5, 0.5]), q_low=-np.ones(3), q_high=np.ones(3),
                   rate_bound=np.ones(3))


def edge(parent: np.ndarray, child: np.ndarray) -> np.ndarray:
    """SUBSTEPS states from parent (excluded) to child (the last)."""
    f = np.arange(1, SUBSTEPS + 1)[:, None] / SUBSTEPS
    return parent + f * (child - parent)


def test_roots_have_no_parent_and_edges_that_stay_at_the_root():
    roots = np.arange(12.0).reshape(2, 6)
    tree = Tree(SPACE, roots, capacity=5, substeps=SUBSTEPS, direction=-1)
    assert len(tree) == tree.roots == 2 and tree.direction == -1
    np.testing.assert_array_equal(tree.parent[:2], [-1, -1])
    np.testing.assert_array_equal(tree.edges[:2], np.repeat(roots[:, None], SUBSTEPS, axis=1))
    np.testing.assert_array_equal(tree.torques[:2], np.zeros((2, N)))
    # One root given as a vector is a tree of one root.
    assert len(Tree(SPACE, roots[0], 5, SUBSTEPS, +1)) == 1


def test_capacity_counts_beyond_the_roots_and_is_enforced():
    tree = Tree(SPACE, np.zeros(6), capacity=2, substeps=SUBSTEPS, direction=+1)
    nodes = np.ones((2, 6))
    idx = tree.add(nodes, np.array([0, 1]), np.stack([edge(np.zeros(6), nodes[0])] * 2), np.ones((2, N)))
    np.testing.assert_array_equal(idx, [1, 2])
    with pytest.raises(RuntimeError, match="tree capacity exceeded"):
        tree.add(nodes[:1], np.array([0]), edge(np.zeros(6), nodes[0])[None], np.zeros((1, N)))
    assert len(tree) == 3


def test_branch_and_branch_states_follow_the_parent_links():
    root = np.zeros(6)
    tree = Tree(SPACE, root, capacity=10, substeps=SUBSTEPS, direction=+1)
    # root -> a -> b, and root -> c: b's branch must not pass through c.
    a, b, c = (np.full(6, v) for v in (1.0, 2.0, -1.0))
    ia = tree.add(a[None], np.array([0]), edge(root, a)[None], np.zeros((1, N)))[0]
    ic = tree.add(c[None], np.array([0]), edge(root, c)[None], np.zeros((1, N)))[0]
    ib = tree.add(b[None], np.array([ia]), edge(a, b)[None], np.zeros((1, N)))[0]
    assert tree.branch(ib) == [0, ia, ib] and tree.branch(ic) == [0, ic] and tree.branch(0) == [0]
    states = tree.branch_states(ib)
    # The root, then each edge's SUBSTEPS states: values 0, 1/3, 2/3, 1, 4/3, 5/3, 2 in every column.
    np.testing.assert_allclose(states[:, 0], np.arange(7) / 3)
    assert states.shape == (1 + 2 * SUBSTEPS, 6)
    np.testing.assert_array_equal(tree.branch_states(0), root[None])


def test_nearest_catches_up_with_nodes_written_into_the_arrays():
    rng = np.random.default_rng(3)
    tree = Tree(SPACE, rng.normal(size=6), capacity=50, substeps=SUBSTEPS, direction=+1)
    x = rng.normal(size=(7, 6))
    tree.nearest(x)                                  # indexes the root
    # The kernel's way: rows written directly, then the count.
    new = rng.normal(size=(30, 6))
    tree.nodes[1:31], tree.parent[1:31], tree.count = new, 0, 31
    d, i = tree.nearest(x)
    brute = SPACE.distance(tree.nodes[:31][None], x[:, None])
    np.testing.assert_array_equal(i, brute.argmin(axis=1))
    np.testing.assert_allclose(d, brute.min(axis=1), rtol=1e-12)


def test_the_neighbour_structure_is_made_by_the_factory_and_fed_scaled_nodes():
    made = []

    class Recording(NeighbourForest):
        def __init__(self, dim, capacity):
            made.append((dim, capacity))
            super().__init__(dim, capacity)
            self.added = []

        def add(self, points):
            self.added.append(np.array(points))
            return super().add(points)

    roots = np.array([[1.0, 1.0, 1.0, 1.0, 1.0, 1.0], [0.0] * 6])
    tree = Tree(SPACE, roots, capacity=4, substeps=SUBSTEPS, direction=+1, neighbours=Recording)
    assert made == [(6, 2)]
    d, i = tree.nearest(np.array([[1.0, 1.0, 1.0, 1.0, 1.0, 1.2]]))
    np.testing.assert_array_equal(np.concatenate(tree.nn.added), roots * SPACE.scale)
    assert i.tolist() == [0] and d[0] == pytest.approx(0.2 * 0.5)       # the last rate's √ζ is 0.5
