"""planner.search.reference, the Python statement of the search loops, on short Scenario A searches: the counts add
up (random and connection iterations, attempts, rejections, stalls, repeats, nodes), the closest pair is the
closest of all cross-tree pairs (brute force), the RRT keeps the node of least Cartesian distance (Eq. 35 written
out), and the variants consume the seed stream as sample_blocks draws it."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from planner.model import load_model
from planner.scenario import load_scenario, with_settings
from planner.search.birrt import sample_blocks
from planner.search.pep import find_peps
from planner.search.reference import grow_birrt_reference, grow_rrt_reference
from planner.search.variants import ConnectVariant
from planner.validity import CollisionChecker, CompiledChecker

ROOT = Path(__file__).resolve().parents[3]
ITERATIONS, EVERY = 40, 5


@pytest.fixture(scope="module")
def setup():
    sc = load_scenario(ROOT / "params" / "scenarios" / "scenario_a.toml")
    sc = with_settings(sc, {"connect_every": EVERY, "pep_angle_step_deg": 5.0}, "test")
    model = load_model(sc.robot.path)
    com = model.system_com(sc.start.sat_angle, np.array(sc.start.joints))
    reference = CollisionChecker.for_scenario(sc)
    peps = find_peps(model, sc, reference, com, sc.settings).nodes
    return sc, model, CompiledChecker(model, reference), com, peps


def _birrt(setup, seed, variant=ConnectVariant()):
    sc, model, checker, com, peps = setup
    return grow_birrt_reference(model, sc, checker, com, peps, np.random.default_rng(seed), iterations=ITERATIONS,
                                variant=variant)


def _added(result) -> int:
    return sum(len(t) - t.roots for t in result.trees)


def test_the_counts_add_up(setup):
    result = _birrt(setup, 1)
    s = result.stats
    connections = ITERATIONS // EVERY                     # iterations 4, 9, ..., 39
    # Two random extensions per other iteration, one connection step per tree per connection iteration.
    assert s["attempts"] + s["repeated_connections"] == 2 * (ITERATIONS - connections) + 2 * connections
    assert _added(result) == s["attempts"] - s["rejected"] - s["stalled_connections"] > 0
    assert s["nodes"] == [len(t) for t in result.trees] and s["connect_more"] == s["biased_samples"] == 0


def test_the_pair_is_the_closest_of_all_cross_tree_pairs(setup):
    result = _birrt(setup, 2)
    t1, t2 = result.trees
    space = t1.space
    d = space.distance(t1.nodes[:len(t1)][:, None, :], t2.nodes[:len(t2)][None, :, :])
    a, b = result.pair
    assert result.distance == pytest.approx(d.min(), rel=1e-12)
    assert d[a, b] == pytest.approx(d.min(), rel=1e-12)


def test_connect_until_stall_continues_from_each_added_node(setup):
    steps = 4
    result = _birrt(setup, 3, ConnectVariant(connect_steps=steps))
    s = result.stats
    connections = ITERATIONS // EVERY
    started = 2 * connections - s["repeated_connections"]    # connection steps not skipped as repeats
    # Each started step makes one extension and at most steps - 1 more.
    assert s["attempts"] == 2 * (ITERATIONS - connections) + started + s["connect_more"]
    assert 0 < s["connect_more"] <= (steps - 1) * started
    assert _added(result) == s["attempts"] - s["rejected"] - s["stalled_connections"]


def test_biased_seeds_are_the_ones_sample_blocks_marks(setup):
    sc, model, checker, com, peps = setup
    bias = 0.4
    result = _birrt(setup, 4, ConnectVariant(bias=bias))
    space = result.trees[0].space
    # The same generator's stream, drawn by sample_blocks alone: a seed is biased where its extra number is >= 0.
    marked = sum(int((np.r_[s1[:, -1], s2[:, -1]] >= 0).sum())
                 for _, _, s1, s2 in sample_blocks(space, np.random.default_rng(4), ITERATIONS, sc.settings.batch,
                                                   EVERY, bias))
    assert result.stats["biased_samples"] == marked > 0


def test_the_rrt_keeps_the_node_of_least_cartesian_distance(setup):
    sc, model, checker, com, _ = setup
    result = grow_rrt_reference(model, sc, checker, com, np.random.default_rng(5), iterations=ITERATIONS)
    tree, = result.trees
    s = result.stats
    assert s["attempts"] == ITERATIONS and len(tree) == 1 + ITERATIONS - s["rejected"] > 1
    # Eq. 35 with ξ1 = ξ2 = 1: tip position error (m) plus the wrapped tip angle error (rad).
    goal = sc.goal
    d = []
    for node in tree.nodes[:len(tree)]:
        x, y, angle = model.tip_pose(node[0], node[1:model.n + 1], com)
        d.append(math.hypot(x - goal.tip_position[0], y - goal.tip_position[1])
                 + abs(math.remainder(angle - goal.tip_angle, 2 * math.pi)))
    assert result.pair == (int(np.argmin(d)), -1)
    assert result.distance == pytest.approx(min(d), rel=1e-12)
