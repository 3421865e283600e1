"""The compiled BiRRT main loop (modelgen/templates/search.c) against its Python statement
(planner.search_reference): from the same random seeds they must grow the same trees, node for
node, edge for edge, and end on the same closest pair.  The Python loop takes its nearest
neighbours from the SciPy KD-forest, so this also checks the kernel's own k-d tree (bucketed,
rebuilt as the tree grows, a brute-force scan of the newest nodes) against SciPy's."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from planner.birrt import grow_birrt, grow_rrt
from planner.collision import CollisionChecker
from planner.model import load_model
from planner.pep import find_peps
from planner.scenario import load_scenario
from planner.search_reference import grow_birrt_reference, grow_rrt_reference
from planner.validity import CompiledChecker

ROOT = Path(__file__).resolve().parents[1]
CASES = [("scenario_a", "pvm", 1500), ("scenario_b", "pvm", 1500), ("scenario_b", "torque", 300)]


def _setup(name):
    sc = load_scenario(ROOT / "params" / "scenarios" / f"{name}.toml")
    model = load_model(sc.robot.path)
    reference = CollisionChecker(sc.robot, sc.obstacles, sc.margin)
    com = model.system_com(sc.start.sat_angle, np.array(sc.start.joints))
    peps = find_peps(model, sc, reference, com, sc.settings).nodes
    return sc, model, CompiledChecker(model, reference), com, peps


@pytest.mark.parametrize("name,extension,iterations", CASES)
def test_kernel_grows_the_reference_trees(name, extension, iterations):
    sc, model, checker, com, peps = _setup(name)
    fast = grow_birrt(model, sc, checker, com, peps, np.random.default_rng(11), extension=extension,
                      iterations=iterations)
    slow = grow_birrt_reference(model, sc, checker, com, peps, np.random.default_rng(11), extension=extension,
                                iterations=iterations)
    assert fast.pair == slow.pair and fast.distance == pytest.approx(slow.distance, rel=1e-12, abs=0)
    for key in ("attempts", "rejected", "repeated_connections", "nodes"):
        assert fast.stats[key] == slow.stats[key], key
    assert fast.stats["attempts"] > 0.5 * iterations
    for a, b in zip(fast.trees, slow.trees):
        k = len(a)
        assert k == len(b) and k > a.roots
        assert np.array_equal(a.nodes[:k], b.nodes[:k])
        assert np.array_equal(a.edges[:k], b.edges[:k])
        assert np.array_equal(a.torques[:k], b.torques[:k])
        # Parents may differ only between identical nodes (a torque permutation that keeps a
        # node at rest reproduces it; the nearest-neighbour structures break such ties differently).
        assert np.array_equal(a.nodes[a.parent[a.roots:k]], b.nodes[b.parent[b.roots:k]])


def test_no_node_is_added_twice_by_repeated_connection_steps():
    sc, model, checker, com, peps = _setup("scenario_a")
    result = grow_birrt(model, sc, checker, com, peps, np.random.default_rng(5), iterations=3000)
    assert result.stats["repeated_connections"] > 0
    for tree in result.trees:
        nodes = tree.nodes[:len(tree)]
        assert len(np.unique(nodes, axis=0)) == len(nodes)


@pytest.mark.parametrize("name", ["scenario_a", "scenario_b"])
def test_rrt_kernel_grows_the_reference_tree(name):
    sc, model, checker, com, _ = _setup(name)
    fast = grow_rrt(model, sc, checker, com, np.random.default_rng(4), iterations=1500)
    slow = grow_rrt_reference(model, sc, checker, com, np.random.default_rng(4), iterations=1500)
    assert fast.pair == slow.pair and fast.distance == pytest.approx(slow.distance, rel=1e-12, abs=0)
    for key in ("attempts", "rejected", "nodes"):
        assert fast.stats[key] == slow.stats[key], key
    a, b = fast.trees[0], slow.trees[0]
    k = len(a)
    assert k == len(b) > 1
    for name_ in ("nodes", "parent", "edges", "torques"):
        assert np.array_equal(getattr(a, name_)[:k], getattr(b, name_)[:k]), name_
