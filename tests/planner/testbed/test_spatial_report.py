"""planner.testbed.spatial_report on spatial-handle and a straight joint move of the Panda timed like a
plan: the checks of a spatial trajectory file (start attitude and joints, the tip pose of the first and
last rows, each at its tolerance and just beyond), simulation.json's settings and the plan's figures,
table.md, the printed summary and the files written, from run figures written by hand."""
from __future__ import annotations

import csv
import dataclasses
import json
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from timed_moves import spatial_move

from planner.io.results_folder import SIMULATION_RESULT, ResultFolder
from planner.io.spatial_csv import SpatialPlannedTrajectory
from planner.io.trajectory_csv import TrajectoryFileError
from planner.spatial.context import SpatialContext
from planner.spatial.quaternion import quat_angle, quat_mul
from planner.testbed.options import SimulationOptions
from planner.testbed.spatial_report import (
    SPATIAL_RUN_COLUMNS,
    build_spatial_report,
    check_spatial_kinematics,
    check_spatial_start,
    spatial_summary_lines,
    spatial_table_md,
    write_spatial_simulation,
)

HANDLE = Path(__file__).resolve().parents[3] / "params" / "scenarios" / "spatial_handle.toml"


@pytest.fixture(scope="module")
def setup():
    move = np.array([0.25, 0.2, -0.2, 0.25, 0.3, -0.2, 0.3])
    scenario, model, _, traj = spatial_move(HANDLE, move, 6, 10.0, 10.0)
    return scenario, model, traj, SpatialPlannedTrajectory.from_trajectory(traj)


def _turn(angle):
    """A rotation by ``angle`` about the body x axis."""
    return np.array([math.cos(angle / 2), math.sin(angle / 2), 0.0, 0.0])


def test_the_start_attitude_and_joints_must_be_the_scenarios(setup):
    scenario, _, _, planned = setup
    check_spatial_start("t.csv", scenario, planned)
    attitude = np.array(planned.attitude)
    attitude[0] = quat_mul(attitude[0], _turn(5e-7))
    check_spatial_start("t.csv", scenario, dataclasses.replace(planned, attitude=attitude))
    attitude[0] = quat_mul(planned.attitude[0], _turn(2e-6))
    with pytest.raises(TrajectoryFileError) as info:
        check_spatial_start("t.csv", scenario, dataclasses.replace(planned, attitude=attitude))
    assert info.value.key == "line 2" and str(HANDLE) in str(info.value) and "another scenario?" in str(info.value)
    q = np.array(planned.q)
    q[0, 6] += 2e-6
    with pytest.raises(TrajectoryFileError, match="line 2"):
        check_spatial_start("t.csv", scenario, dataclasses.replace(planned, q=q))


def test_the_tip_columns_must_be_the_robots_pose_at_the_first_and_last_rows(setup):
    _, model, _, planned = setup
    last = len(planned.t) - 1
    check_spatial_kinematics("t.csv", model, planned)
    tip = np.array(planned.tip)
    tip[last, 3:] *= -1                                     # −q: the same attitude
    tip[last, 2] += 9e-4                                    # within a millimetre
    check_spatial_kinematics("t.csv", model, dataclasses.replace(planned, tip=tip))
    # The whole plan shifted by a drift: the tip is placed by the satellite's own position.
    shift = np.array([0.2, -0.1, 0.05])
    check_spatial_kinematics("t.csv", model, dataclasses.replace(
        planned, sat_position=planned.sat_position + shift, tip=np.column_stack([planned.tip[:, :3] + shift,
                                                                               planned.tip[:, 3:]])))
    for row in (0, last):
        tip = np.array(planned.tip)
        tip[row, 0] += 2e-3
        with pytest.raises(TrajectoryFileError) as info:
            check_spatial_kinematics("t.csv", model, dataclasses.replace(planned, tip=tip))
        assert info.value.key == f"line {row + 2}" and "0.002 m" in str(info.value)
    tip = np.array(planned.tip)
    tip[last, 3:] = quat_mul(tip[last, 3:], _turn(2e-3))
    with pytest.raises(TrajectoryFileError, match="0.002 rad apart"):
        check_spatial_kinematics("t.csv", model, dataclasses.replace(planned, tip=tip))


def _metrics(index: int) -> dict:
    k = float(index)
    return {"index": index,
            "final": {"sat_tilt_rad": 0.01 * k},
            "goal_error": {"tip_position_m": 0.002 * k, "tip_dx_m": 0.001, "tip_dy_m": -0.001, "tip_dz_m": 0.0005,
                           "tip_angle_rad": 0.001 * k, "sat_tilt_in_range": True, "within_tolerance": index != 2},
            "reference_error": {"tip_position_m": 0.0001 * k, "tip_angle_rad": 0.0002 * k,
                                "sat_attitude_rad": 0.0003 * k, "max_tip_deviation_m": 0.0004 * k},
            "min_clearance_m": 0.05 + 0.01 * k, "collision": False, "margin_violated": False, "valid": index != 3,
            "tracking": {"max_joint_error_rad": 1e-4 * k, "final_joint_error_rad": [0.0] * 7,
                         "saturated_fraction": 0.0},
            "disturbance": {"drift_m_s2": [-7e-5, 7e-5, 0.0], "mass_factors": [1.0] * 8, "inertia_factors": [1.0] * 8},
            "wall_time_s": 2.0}


@pytest.fixture(scope="module")
def report(setup):
    scenario, model, _, planned = setup
    results = [SimpleNamespace(metrics=_metrics(i)) for i in (1, 2, 3)]
    return build_spatial_report(scenario, model, planned, SimulationOptions(settle=1.0), results,
                                trajectory_file="plan/trajectory.csv", seed=9, workers=2)


def test_simulation_json_holds_the_decoupled_gains_and_the_plans_figures(setup, report):
    scenario, model, traj, planned = setup
    assert report["kind"] == "spatial" and report["format"] == SIMULATION_RESULT.format
    assert (report["runs"], report["workers"], report["seed"]) == (3, 2, 9)
    # Unit-inertia loops with a triple pole at -10 rad/s: 3 ω², ω³, 3 ω.
    c = report["controller"]
    assert (c["kp"], c["ki"], c["kd"]) == ([300.0] * 7, [1000.0] * 7, [30.0] * 7)
    assert report["duration_s"] == pytest.approx(11.0)
    assert report["drift_displacement_at_end_m"] == pytest.approx(0.5 * 1e-4 * 11.0 ** 2)
    g, p = scenario.goal, report["planned"]
    assert p["final"]["sat_tilt_rad"] == pytest.approx(float(quat_angle(scenario.start.sat_quat, traj.attitude[-1])))
    assert p["final"]["sat_tilt_rad"] > 1e-4
    assert p["goal_error"]["tip_position_m"] == pytest.approx(np.linalg.norm(traj.tip[-1, :3] - g.tip_position))
    assert p["goal_error"]["sat_tilt_in_range"] is True
    # The plan's clearance to the obstacles, as the planner's context measures it along the plan.
    ctx = SpatialContext.build(scenario, model)
    d = ctx.clearances(traj.configs)
    assert p["min_clearance_m"] == pytest.approx(min(v.min() for k, v in d.items() if k in ("obstacle", "sphere")),
                                                 abs=1e-9)
    s = report["summary"]
    assert s["within_tolerance"] == 2 and s["sat_tilt_in_range"] == 3 and s["invalid"] == 1
    assert s["sat_tilt_rad"] == {"min": 0.01, "mean": pytest.approx(0.02), "max": 0.03}
    json.dumps(report)


def test_table_md_has_the_goals_tolerances_the_plan_and_every_run(report):
    table = spatial_table_md(report)
    lines = table.splitlines()
    assert lines[0] == "# Test-bed simulation: spatial-handle, 3 runs, seed 9"
    assert "| goal | 0.0500 (tolerance) | 5.00 (tolerance) | ≤ 10.0 |" in table
    run2 = next(line for line in lines if line.startswith("| 2 |"))
    # Run 2: 4 mm to the goal, 0.002 rad = 0.115 deg, tilt 0.02 rad = 1.15 deg; not within tolerance.
    assert run2 == ("| 2 | 0.0040 | 0.115 | 1.15 | 0.0002 | 0.023 | 0.034 | 0.0008 | 0.0700 | no | yes |")
    assert "Within the goal's tolerances (position, tip angle, satellite tilt): 2 of 3 runs" in table
    assert "| **mean** | 0.0040 |" in table


def test_summary_lines_print_millimetres_and_degrees(report):
    lines = spatial_summary_lines(dict(report, wall_time_s=7.0))
    assert lines[0].startswith("spatial-handle: 3 spatial test-bed runs, seed 9")
    assert lines[1].startswith("  tip error to goal  2.00/4.00/6.00 mm, tip angle error 0.057/0.115/0.172 deg")
    assert "within tolerance 2 of 3" in lines[3]
    assert lines[4].endswith("invalid 1; wall time 7.0 s")
    assert spatial_summary_lines(dict(report, runs=1, wall_time_s=1.0))[0].startswith(
        "spatial-handle: 1 spatial test-bed run, seed 9")


def test_write_spatial_simulation_writes_the_report_runs_and_table(setup, report, tmp_path):
    _, _, _, planned = setup
    folder = ResultFolder.claim(tmp_path / "sim", SIMULATION_RESULT)
    out = write_spatial_simulation(folder, report, None, planned, [], plots=False)
    assert sorted(p.name for p in out.iterdir()) == ["runs.csv", "simulation.json", "table.md"]
    with open(out / "runs.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0])[:len(SPATIAL_RUN_COLUMNS)] == [name for name, _ in SPATIAL_RUN_COLUMNS]
    assert [r["run"] for r in rows] == ["1", "2", "3"] and rows[1]["within_tolerance"] == "0"
    assert rows[0]["drift_z_m_s2"] == "0" and rows[2]["goal_tip_position_error_m"] == "0.006"
    assert (out / "table.md").read_text() == spatial_table_md(report)
    assert json.loads((out / "simulation.json").read_text())["kind"] == "spatial"
