"""planner.validity.protocols: the shipped checkers (NumPy reference, compiled) satisfy ValidityChecker and the
edge validator satisfies MotionValidator, structurally and by signature, while objects lacking a method do not;
and the seam holds in use: an EdgeValidator on either checker gives the same verdicts."""
from __future__ import annotations

import inspect
from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np
import pytest

from planner.model import load_model
from planner.scenario import load_scenario
from planner.validity import CollisionChecker, CompiledChecker, EdgeValidator
from planner.validity.protocols import MotionValidator, ValidityChecker

ROOT = Path(__file__).resolve().parents[3]


# Run-time checkable copies (the protocols themselves are static-only; marking them would change the module).
@runtime_checkable
class CheckableValidity(ValidityChecker, Protocol):
    pass


@runtime_checkable
class CheckableMotion(MotionValidator, Protocol):
    pass


@pytest.fixture(scope="module")
def setup():
    sc = load_scenario(ROOT / "params" / "scenarios" / "scenario_b.toml")
    model = load_model(sc.robot.path)
    com = model.system_com(sc.start.sat_angle, np.array(sc.start.joints))
    reference = CollisionChecker.for_scenario(sc)
    return sc, model, com, reference, CompiledChecker(model, reference)


def _parameters(fn) -> list[str]:
    return [p for p in inspect.signature(fn).parameters if p != "self"]


def test_the_shipped_checkers_are_validity_checkers_with_the_protocols_signature(setup):
    sc, model, com, reference, compiled = setup
    for checker in (reference, compiled):
        assert isinstance(checker, CheckableValidity)
        assert _parameters(type(checker).valid_config_rows) == _parameters(ValidityChecker.valid_config_rows)
    validator = EdgeValidator(model, compiled, com, sc.settings.edge_resolution)
    assert isinstance(validator, CheckableMotion) and not isinstance(validator, CheckableValidity)
    assert _parameters(EdgeValidator.__call__) == _parameters(MotionValidator.__call__) == ["start", "states"]
    assert _parameters(EdgeValidator.valid_path) == _parameters(MotionValidator.valid_path) == ["configs"]


def test_objects_missing_a_method_are_not_validators():
    class PathOnly:
        def valid_path(self, configs):
            return True

    assert not isinstance(object(), CheckableValidity)
    assert not isinstance(PathOnly(), CheckableMotion)          # no __call__ for edges
    assert not isinstance(lambda start, states: None, CheckableMotion)     # no valid_path


def test_an_edge_validator_gives_the_same_verdicts_on_either_checker(setup):
    sc, model, com, reference, compiled = setup
    rng = np.random.default_rng(11)
    n, edges = model.n, 300
    # Random edges of 4 states around random configurations within the limits: many cross an obstacle.
    start = np.zeros((edges, 2 + 2 * n))
    start[:, 0] = rng.uniform(-0.3, 0.3, edges)
    start[:, 1:n + 1] = rng.uniform(reference.joint_lower, reference.joint_upper, (edges, n))
    states = start[:, None, :] + np.cumsum(rng.normal(0.0, 0.05, (edges, 4, 2 + 2 * n)), axis=1)
    verdicts = [EdgeValidator(model, c, com, sc.settings.edge_resolution)(start, states) for c in (reference, compiled)]
    assert np.array_equal(*verdicts)
    assert 0.1 < verdicts[0].mean() < 0.9             # both outcomes represented
