"""planner.search.ompl_search: the availability probe's three answers (no ompl, no such class, constructs), the
version lookup, RRT's goal bias, and a run whose wall-clock budget is already spent when it starts (it stops at
once, reports no exact solution, the budget and OMPL's seed)."""
from __future__ import annotations

import sys
import time
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("ompl", reason='the optional package ompl is not installed (pip install "spacerrt[ompl]")')

from planner import registry  # noqa: E402
from planner.context import PlanningContext  # noqa: E402
from planner.model import load_model  # noqa: E402
from planner.scenario import load_scenario, with_settings  # noqa: E402
from planner.search import ompl_search  # noqa: E402
from planner.search.ompl_search import INSTALL_HINT, OMPL_CLASSES, ompl_version, run_ompl, unavailable  # noqa: E402

ROOT = Path(__file__).resolve().parents[3]


def test_the_probe_names_the_missing_package_and_how_to_install_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "ompl", None)          # as if ompl were not installed
    try:
        import ompl  # noqa: F401
    except ImportError as exc:
        import_error = str(exc)                             # Python's own words, passed on
    assert INSTALL_HINT == 'pip install "spacerrt[ompl]"'    # the README's
    assert unavailable(registry.get("ompl-rrt")) == \
        f'the optional package ompl is not installed (pip install "spacerrt[ompl]"): {import_error}'


def test_the_probe_names_a_class_this_ompl_lacks(monkeypatch):
    monkeypatch.setitem(OMPL_CLASSES, "ompl-nothing", "NoSuchPlanner")
    reason = unavailable(SimpleNamespace(name="ompl-nothing"))
    assert reason == f"ompl {version('ompl')} has no control.NoSuchPlanner"


def test_rrt_constructs_here():
    assert unavailable(registry.get("ompl-rrt")) is None


def test_the_version_is_the_installed_distributions_or_none(monkeypatch):
    assert ompl_version() == version("ompl")

    def missing(name):
        raise PackageNotFoundError(name)

    monkeypatch.setattr(ompl_search, "version", missing)
    assert ompl_version() is None


def test_rrt_gets_the_default_goal_bias_explicitly():
    from ompl import base as ob
    from ompl import control as oc
    space = ob.RealVectorStateSpace(1)
    bounds = ob.RealVectorBounds(1)
    bounds.setLow(-1.0)
    bounds.setHigh(1.0)
    space.setBounds(bounds)
    controls = oc.RealVectorControlSpace(space, 1)
    controls.setBounds(bounds)
    planner = ompl_search._planner("ompl-rrt", oc.SpaceInformation(space, controls))
    assert planner.getGoalBias() == pytest.approx(0.05) == ompl_search.RRT_GOAL_BIAS


def test_a_run_whose_budget_is_spent_stops_at_once():
    sc = load_scenario(ROOT / "params" / "scenarios" / "scenario_b.toml")
    sc = with_settings(sc, {"seed": 6, "ompl_budget": 0.5}, "test")
    ctx = PlanningContext.build(sc, load_model(sc.robot.path))
    result = run_ompl(ctx, np.zeros((0, ctx.model.node_size)), np.random.default_rng(0),
                      entry=registry.get("ompl-kpiece1"), started=time.perf_counter() - 10.0)   # the budget is gone
    s = result.stats
    # The termination condition holds before the planner's first iteration: nothing is propagated.
    assert s["status"] == "Timeout" and s["exact"] is False and s["time_to_solution_s"] is None
    assert s["budget_s"] == 0.5 and s["max_propagations"] is None
    assert s["library"] == f"ompl {version('ompl')}" and s["library_seed"] == 7        # seed + 1
    assert s["attempts"] == s["propagations"] == 0 and s["nodes"] == [s["tree_vertices"]] == [1]      # the start
    tree, = result.trees
    assert len(tree) == 1 and result.pair == (0, -1)
    np.testing.assert_array_equal(tree.nodes[0, 1:ctx.model.n + 1], ctx.start_q)
