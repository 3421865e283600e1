"""planner.api: every name it exports is the object of the module it comes from, load_any_scenario
tells the two kinds of scenario file apart, and the docstring's flow on a short Scenario A plan
(300 iterations, no refinement): plan a path or a loaded scenario with its model alike, read the
typed report, write the result folder (report.json reads back as the same report, trajectory.csv
holds the delivered trajectory), and an invalid start refused with InvalidStartError."""
from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

import planner.api as api
from planner.io.trajectory_csv import read_csv
from planner.report import without_timings

REPO = Path(__file__).resolve().parents[2]
SCENARIO_A = REPO / "params" / "scenarios" / "scenario_a.toml"
ARGS = dict(iterations=300, seed=1, refine=False)


def test_every_exported_name_is_the_object_of_its_home_module():
    from planner import context, model, pipeline, report, scenario, scenario_spatial
    from planner.io import plan_result
    from planner.spatial import pipeline as spatial_pipeline
    home = {"plan": pipeline.plan, "PlanResult": pipeline.PlanResult, "PlanReport": report.PlanReport,
            "PlanStatus": report.PlanStatus, "write_result": plan_result.write_plan_result,
            "load_scenario": scenario.load_scenario, "Scenario": scenario.Scenario, "load_model": model.load_model,
            "Model": model.Model, "InvalidStartError": context.InvalidStartError,
            "plan_spatial": spatial_pipeline.plan_spatial, "SpatialPlanResult": spatial_pipeline.SpatialPlanResult,
            "SpatialScenario": scenario_spatial.SpatialScenario,
            "load_spatial_scenario": scenario_spatial.load_spatial_scenario,
            "load_any_scenario": scenario_spatial.load_any_scenario}
    assert sorted(api.__all__) == sorted(home)
    assert {name: getattr(api, name) for name in api.__all__} == home


def test_load_any_scenario_tells_planar_from_spatial_files():
    planar = api.load_any_scenario(SCENARIO_A)
    spatial = api.load_any_scenario(REPO / "params" / "scenarios" / "spatial_handle.toml")
    assert isinstance(planar, api.Scenario) and planar.kind == "planar" and planar.name == "scenario-a"
    assert isinstance(spatial, api.SpatialScenario) and spatial.kind == "spatial" and spatial.name == "spatial-handle"
    assert spatial.robot.name == "panda-servicer-7dof"


@pytest.fixture(scope="module")
def result():
    return api.plan(str(SCENARIO_A), **ARGS)


def test_plan_returns_a_typed_report_whose_status_decides_success(result):
    report = result.report
    assert isinstance(result, api.PlanResult) and isinstance(report, api.PlanReport)
    assert (report.scenario, report.iterations, report.seed) == ("scenario-a", 300, 1)
    assert result.success == report.success == (report.status is api.PlanStatus.PROPER)
    assert result.trajectory.q.shape[1] == 3 and len(result.trajectory.q) == len(result.trajectory.t)


def test_a_loaded_scenario_and_model_plan_as_the_path_does(result):
    scenario = api.load_scenario(SCENARIO_A)
    again = api.plan(scenario, model=api.load_model(scenario.robot.path), **ARGS)
    assert without_timings(again.report.as_dict()) == without_timings(result.report.as_dict())


def test_write_result_folder_reads_back_as_the_same_plan(result, tmp_path):
    out = api.write_result(result, tmp_path / "my-plan", plots=False)
    assert out == tmp_path / "my-plan"
    back = api.PlanReport.from_dict(json.loads((out / "report.json").read_text()))
    # report.json names the scenario file relative to the repository.
    assert back.scenario_file == "params/scenarios/scenario_a.toml"
    assert back == dataclasses.replace(result.report, scenario_file=back.scenario_file)
    q = read_csv(out / "trajectory.csv", 3).q
    np.testing.assert_allclose(q, result.trajectory.q, rtol=1e-9, atol=1e-9)   # 10 significant digits


def test_plan_refuses_a_start_in_collision_with_invalid_start_error(tmp_path):
    text = SCENARIO_A.read_text().replace('robot = "../robots/', f'robot = "{REPO.as_posix()}/params/robots/')
    path = tmp_path / "tight.toml"
    path.write_text(text.replace("margin = 0.02", "margin = 0.05"))    # the start's link 3 is 0.021 m off
    with pytest.raises(api.InvalidStartError, match=r"tight\.toml: key 'start\.joints_deg'"):
        api.plan(path, **ARGS)


def test_importing_the_api_imports_no_scipy_matplotlib_or_casadi():
    """A library user pays for what a plan uses: a planar plan needs none of these to be
    imported up front (the refinement imports CasADi, the plots matplotlib, when they run)."""
    import subprocess
    import sys
    code = ("import sys, planner.api; "
            "print(sorted(m for m in ('scipy', 'matplotlib', 'casadi', 'sympy', 'dask') if m in sys.modules))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                          cwd=Path(__file__).resolve().parents[2])
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["[]"]
