"""planner.search.result: what every tree search starts from (search_start: the iteration count, the scenario's
state space, the start node at rest, the states per edge of the model's propagate), and TreeSearchResult's stats,
one dict per result."""
from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from modelgen.settings import RK4_SUBSTEPS
from planner.model import load_model
from planner.scenario import load_scenario, with_settings
from planner.search.result import TreeSearchResult, search_start
from planner.search.space import StateSpace

ROOT = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="module")
def setup():
    sc = load_scenario(ROOT / "params" / "scenarios" / "scenario_b.toml")
    return sc, load_model(sc.robot.path)


def test_search_start_is_the_start_at_rest_and_the_propagators_substeps(setup):
    sc, model = setup
    iterations, space, start, substeps = search_start(model, sc, 123)
    n = model.n
    assert iterations == 123
    expected = StateSpace.for_scenario(sc)
    for name in ("scale", "q_low", "q_high", "rate_bound"):
        np.testing.assert_array_equal(getattr(space, name), getattr(expected, name))
    # [Θ0, θ0, Θ̇ = 0, θ̇ = 0]: the scenario's start, in radians, at rest.
    assert start.shape == (2 + 2 * n,)
    assert start[0] == sc.start.sat_angle
    np.testing.assert_allclose(start[1:n + 1], np.radians(_start_joints_deg(sc)))
    np.testing.assert_array_equal(start[n + 1:], 0.0)
    # One edge holds the state after each RK4 substep of propagate.
    assert substeps == RK4_SUBSTEPS == len(model.propagate(start, np.zeros(n), 0.3))


def _start_joints_deg(sc):
    """The start's joints as the scenario file writes them (joints_deg)."""
    return tomllib.loads(Path(sc.path).read_text())["start"]["joints_deg"]


def test_search_start_takes_the_settings_iterations_by_default(setup):
    sc, model = setup
    assert search_start(model, with_settings(sc, {"iterations": 77}, "test"), None)[0] == 77
    assert search_start(model, with_settings(sc, {"iterations": 77}, "test"), 0)[0] == 0


def test_each_result_has_its_own_stats():
    a, b = TreeSearchResult(trees=[], pair=(0, -1), distance=math.inf), TreeSearchResult([], (0, -1), 1.0)
    a.stats["attempts"] = 1
    assert b.stats == {} and a.stats == {"attempts": 1}
