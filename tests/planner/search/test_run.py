"""planner.search.run, the registry's search functions: each hands the planning context's model, scenario, search
checker and CoM (and the PEPs, the generator, the progress callback) to its search with the entry's extension or
connection variant, and counts the propagations (3^n per attempt for torque permutation, one otherwise)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from planner import registry
from planner.context import PlanningContext
from planner.model import load_model
from planner.scenario import load_scenario, with_settings
from planner.search import run
from planner.search.result import TreeSearchResult
from planner.search.space import StateSpace
from planner.search.variants import VARIANTS

ROOT = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="module")
def ctx():
    sc = load_scenario(ROOT / "params" / "scenarios" / "scenario_a.toml")
    return PlanningContext.build(with_settings(sc, {"iterations": 60}, "test"), load_model(sc.robot.path))


class FakeSearch:
    """Stands in for grow_birrt / grow_rrt: records its call, returns a result of 7 attempts."""

    def __init__(self, space):
        self.space, self.calls = space, []

    def __call__(self, *args, **kwargs):
        self.calls.append((args, kwargs))
        tree = type("T", (), {"space": self.space})()
        return TreeSearchResult(trees=[tree, tree], pair=(0, 0), distance=1.0, stats={"attempts": 7})


@pytest.mark.parametrize("name,per_attempt", [("birrt-pvm", 1), ("birrt-torque", 27)])   # 3^3 for three joints
def test_run_birrt_passes_the_context_and_counts_propagations(ctx, monkeypatch, name, per_attempt):
    fake = FakeSearch(StateSpace.for_scenario(ctx.scenario))
    monkeypatch.setattr(run, "grow_birrt", fake)
    peps, rng, progress = np.zeros((2, ctx.model.node_size)), np.random.default_rng(0), lambda *a: None
    result = run.run_birrt(ctx, peps, rng, entry=registry.get(name), progress=progress)
    (args, kwargs), = fake.calls
    assert args[0] is ctx.model and args[1] is ctx.scenario and args[2] is ctx.search_checker
    assert args[3] is ctx.com and args[4] is peps and args[5] is rng
    assert kwargs == {"progress": progress, "extension": registry.get(name).extension}
    assert result.stats["propagations"] == 7 * per_attempt


@pytest.mark.parametrize("name", sorted(VARIANTS))
def test_run_birrt_variant_uses_the_variant_of_the_entrys_name(ctx, monkeypatch, name):
    fake = FakeSearch(StateSpace.for_scenario(ctx.scenario))
    monkeypatch.setattr(run, "grow_birrt", fake)
    result = run.run_birrt_variant(ctx, np.zeros((1, ctx.model.node_size)), np.random.default_rng(0),
                                   entry=registry.get(name))
    (_, kwargs), = fake.calls
    assert kwargs["variant"] is VARIANTS[name] and kwargs["extension"] == "pvm"
    assert result.stats["propagations"] == 7


def test_run_rrt_grows_one_tree_from_the_start_without_the_peps(ctx):
    rng = np.random.default_rng(4)
    steps = []
    result = run.run_rrt(ctx, np.full((3, ctx.model.node_size), np.nan), rng, entry=registry.get("rrt-pvm"),
                         progress=lambda count, best: steps.append(count))
    tree = result.trees[0]
    assert len(result.trees) == 1 and result.pair[1] == -1 and len(tree) > 1
    assert np.array_equal(tree.nodes[0, 1:ctx.model.n + 1], ctx.start_q)
    # Every attempt is one propagation; the 60 iterations ran (one progress call per block).
    assert result.stats["propagations"] == result.stats["attempts"] == 60 and steps == [60]
