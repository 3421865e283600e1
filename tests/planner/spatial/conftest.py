"""Fixtures of the spatial tests: ``handle_plan``, one spatial plan of the reference scenario
spatial-handle, shared by the spatial pipeline tests (a plan takes tens of seconds: PEPs, search,
smoothing, refinement, verification); ``ctx``, the SpatialContext of spatial-hinge, built once per
test module (test_smooth.py builds its own, with other smoothing settings)."""
from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[3]
HANDLE = REPO / "params" / "scenarios" / "spatial_handle.toml"
HINGE = REPO / "params" / "scenarios" / "spatial_hinge.toml"


@pytest.fixture(scope="session")
def handle_plan():
    from planner.spatial.pipeline import plan_spatial
    return plan_spatial(HANDLE, iterations=1500, seed=2)


@pytest.fixture(scope="module")
def ctx():
    from planner.model import load_model
    from planner.scenario_spatial import load_spatial_scenario
    from planner.spatial.context import SpatialContext

    sc = load_spatial_scenario(HINGE)
    return SpatialContext.build(sc, load_model(sc.robot.path))
