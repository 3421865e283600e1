"""planner.search.protocols: the shipped extenders (PVM, torque permutation) satisfy Extender and the KD-forest
satisfies NearestNeighbours, structurally, by signature and by the documented shapes and indices, while objects
lacking a method do not."""
from __future__ import annotations

import inspect
from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np
import pytest

from planner.model import load_model
from planner.scenario import load_scenario
from planner.search.extend import PVMExtender, TorquePermutationExtender
from planner.search.neighbours import NeighbourForest
from planner.search.protocols import Extender, NearestNeighbours
from planner.search.space import StateSpace

ROOT = Path(__file__).resolve().parents[3]


# Run-time checkable copies (the protocols themselves are static-only; marking them would change the module).
@runtime_checkable
class CheckableExtender(Extender, Protocol):
    pass


@runtime_checkable
class CheckableNeighbours(NearestNeighbours, Protocol):
    pass


@pytest.fixture(scope="module")
def extenders():
    sc = load_scenario(ROOT / "params" / "scenarios" / "scenario_a.toml")
    model = load_model(sc.robot.path)
    space = StateSpace.for_scenario(sc)
    return model, space, [PVMExtender(model, sc.settings, +1), TorquePermutationExtender(model, sc.settings, space, -1)]


def _parameters(fn) -> list[str]:
    return [p for p in inspect.signature(fn).parameters if p != "self"]


def test_the_shipped_extenders_are_extenders_with_the_documented_shapes(extenders):
    model, space, shipped = extenders
    near = space.sample(np.random.default_rng(0), 3)
    seeds = space.sample(np.random.default_rng(1), 3)
    for ext in shipped:
        assert isinstance(ext, CheckableExtender)
        assert _parameters(type(ext).__call__) == _parameters(Extender.__call__) == ["near", "seeds"]
        states, torques = ext(near, seeds)
        # (B, K, dim) edge states and the (B, n) constant torques that made them.
        assert states.shape == (3, 4, space.dim) and torques.shape == (3, model.n)
    assert not isinstance(object(), CheckableExtender)


def test_the_kd_forest_is_a_nearest_neighbour_structure():
    forest = NeighbourForest(dim=3, capacity=2)
    assert isinstance(forest, CheckableNeighbours)
    for name in ("add", "query"):
        assert _parameters(getattr(NeighbourForest, name)) == _parameters(getattr(NearestNeighbours, name))
    # add returns the new points' indices, in insertion order; query the nearest stored point and its distance.
    pts = np.random.default_rng(2).normal(size=(5, 3))
    np.testing.assert_array_equal(forest.add(pts[:2]), [0, 1])
    np.testing.assert_array_equal(forest.add(pts[2:]), [2, 3, 4])
    assert len(forest) == 5
    d, i = forest.query(pts[[4, 0]] + 1e-3)
    np.testing.assert_array_equal(i, [4, 0])
    np.testing.assert_allclose(d, np.sqrt(3) * 1e-3)


def test_objects_lacking_a_method_are_not_neighbour_structures():
    assert not isinstance([], CheckableNeighbours)           # a length, but no add or query
    assert not isinstance(set(), CheckableNeighbours)        # add and a length, but no query
