"""planner.testbed.report on Scenario A and a straight joint move timed like a plan: the checks of a
trajectory file (start, kinematics of the first and last rows, joint limits: each at its tolerance and
just beyond, naming the line and column), the plan's own figures, runs.csv, table.md, the disturbance
text, simulation.json's settings and the printed summary, from run figures written by hand."""
from __future__ import annotations

import csv
import dataclasses
import json
import math
from types import SimpleNamespace

import numpy as np
import pytest
from timed_moves import SCENARIO_A, planar_move

from planner.io.results_folder import SIMULATION_RESULT, ResultFolder
from planner.io.trajectory_csv import PlannedTrajectory, TrajectoryFileError
from planner.testbed.options import SimulationOptions
from planner.testbed.report import (
    RUN_COLUMNS,
    build_report,
    check_kinematics,
    check_limits,
    check_start,
    disturbance_text,
    planned_figures,
    runs_csv,
    summary_lines,
    table_md,
    write_simulation,
)


@pytest.fixture(scope="module")
def setup():
    scenario, model, _, traj = planar_move([0.3, 0.3, -0.3], 8, 10.0, 20.0)
    return scenario, model, PlannedTrajectory.from_trajectory(traj)


def _edit(planned, name, row, column, delta):
    a = np.array(getattr(planned, name), dtype=float)
    if a.ndim == 1:
        a[row] += delta
    else:
        a[row, column] += delta
    return dataclasses.replace(planned, **{name: a})


def test_the_start_must_be_the_scenarios_within_a_microradian(setup):
    scenario, _, planned = setup
    check_start("t.csv", scenario, planned)
    check_start("t.csv", scenario, _edit(planned, "q", 0, 2, 9e-7))
    with pytest.raises(TrajectoryFileError) as info:
        check_start("t.csv", scenario, _edit(planned, "sat_angle", 0, None, 2e-6))
    assert info.value.key == "line 2" and str(SCENARIO_A) in str(info.value)
    assert "planned for another scenario?" in str(info.value)


def test_the_tip_columns_must_be_the_robots_kinematics_at_the_first_and_last_rows(setup):
    _, model, planned = setup
    last = len(planned.t) - 1
    check_kinematics("t.csv", model, planned)
    check_kinematics("t.csv", model, _edit(planned, "tip", last, 0, 9e-4))          # within 1 mm
    check_kinematics("t.csv", model, _edit(planned, "tip", last, 2, 2 * math.pi))   # the same angle
    check_kinematics("t.csv", model, _edit(planned, "tip", 5, 1, 0.5))              # only the ends are checked
    # The whole plan shifted (a drift): the tip is placed by the satellite's own position.
    shifted = dataclasses.replace(planned, sat_position=planned.sat_position + [0.3, -0.2],
                                  tip=planned.tip + [0.3, -0.2, 0.0])
    check_kinematics("t.csv", model, shifted)
    for row, line in ((0, "line 2"), (last, f"line {last + 2}")):
        with pytest.raises(TrajectoryFileError) as info:
            check_kinematics("t.csv", model, _edit(planned, "tip", row, 1, 2e-3))
        assert info.value.key == line and "0.002 m" in str(info.value) and "another robot" in str(info.value)
    with pytest.raises(TrajectoryFileError, match="0.002 rad apart"):
        check_kinematics("t.csv", model, _edit(planned, "tip", last, 2, 2e-3))


def test_every_joint_value_must_lie_within_the_limits(setup):
    scenario, _, planned = setup
    upper = scenario.robot.links[1].joint_limits[1]                        # 160 deg
    q = np.array(planned.q)
    q[5, 1] = upper + 5e-10                                                 # within the 1e-9 rad allowed
    check_limits("t.csv", scenario, dataclasses.replace(planned, q=q))
    q[5, 1] = upper + 2e-9
    with pytest.raises(TrajectoryFileError) as info:
        check_limits("t.csv", scenario, dataclasses.replace(planned, q=q))
    assert info.value.key == "line 7, column q2"
    assert "[-160, 160] deg" in str(info.value) and "got 160 deg" in str(info.value)


def test_the_plans_figures_are_its_final_row_against_the_goal(setup):
    scenario, _, _ = setup
    g = scenario.goal
    tip = np.array([[0.0, 0.0, 0.0], [g.tip_position[0] + 0.03, g.tip_position[1] - 0.04, 2 * math.pi + g.tip_angle
                                      + 0.1]])
    plan = SimpleNamespace(tip=tip, sat_angle=np.array([0.0, g.sat_angle_range[1]]))
    f = planned_figures(scenario, plan)
    assert f["final"]["tip_x_m"] == tip[1, 0] and f["final"]["tip_y_m"] == tip[1, 1]
    assert f["final"]["tip_angle_rad"] == pytest.approx(g.tip_angle + 0.1, abs=1e-12)       # wrapped
    assert f["final"]["sat_angle_rad"] == g.sat_angle_range[1]
    assert f["goal_error"]["tip_position_m"] == pytest.approx(0.05, abs=1e-12)              # 3-4-5
    assert f["goal_error"]["tip_angle_rad"] == pytest.approx(0.1, abs=1e-12)
    assert f["goal_error"]["sat_angle_in_range"] is True                                   # at the range's end
    plan.sat_angle[-1] += 1e-9
    assert planned_figures(scenario, plan)["goal_error"]["sat_angle_in_range"] is False


def _metrics(index: int, drift=(-7e-5, 7e-5)) -> dict:
    k = float(index)
    return {"index": index,
            "final": {"tip_x_m": 1.2 + 0.001 * k, "tip_y_m": -0.15, "tip_angle_rad": -1.0, "sat_angle_rad": 0.05 * k},
            "goal_error": {"tip_position_m": 0.001 * k, "tip_dx_m": 0.001 * k, "tip_dy_m": 0.0,
                           "tip_angle_rad": 0.01 * k, "sat_angle_in_range": index != 2},
            "reference_error": {"tip_position_m": 0.0005 * k, "tip_angle_rad": 0.002, "sat_angle_rad": -0.003,
                                "max_tip_deviation_m": 0.002 * k},
            "min_clearance_m": 0.1 / k, "collision": False, "margin_violated": index == 3, "valid": index != 3,
            "tracking": {"max_joint_error_rad": 1e-3 * k, "final_joint_error_rad": [0.0, 0.0, 0.0],
                         "saturated_fraction": 0.0},
            "disturbance": {"drift_m_s2": list(drift), "mass_factors": [1.0, 1.01, 0.99, 1.02],
                            "inertia_factors": [0.9, 1.1, 1.0, 1.05]},
            "wall_time_s": 0.5}


def test_runs_csv_has_a_row_per_run_with_the_disturbance(tmp_path):
    runs_csv([_metrics(1), _metrics(2)], tmp_path / "runs.csv")
    with open(tmp_path / "runs.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    header = rows[0]
    assert header[:len(RUN_COLUMNS)] == [name for name, _ in RUN_COLUMNS]
    assert header[len(RUN_COLUMNS):] == ["drift_x_m_s2", "drift_y_m_s2", *(f"mass_factor_{b}" for b in range(4)),
                                         *(f"inertia_factor_{b}" for b in range(4))]
    row = dict(zip(header, rows[2]))
    assert len(rows) == 3 and row["run"] == "2" and row["sat_angle_in_range"] == "0" and row["valid"] == "1"
    assert row["goal_tip_position_error_m"] == "0.002" and row["drift_x_m_s2"] == "-7e-05"
    assert row["inertia_factor_3"] == "1.05" and float(row["min_clearance_m"]) == 0.05
    runs_csv([_metrics(1, drift=(1e-4, 0.0, 0.0))], tmp_path / "three.csv")
    assert "drift_z_m_s2" in (tmp_path / "three.csv").read_text().splitlines()[0]


def test_the_disturbance_text_says_what_the_runs_met():
    assert disturbance_text(SimulationOptions()) == (
        "drift 0.0001 m/s² at 135 deg; mass errors ±5 %, inertia errors ±10 %; encoder resolution 9.59e-05 rad; "
        "PID at 100 Hz, bandwidth 10 rad/s")
    text = disturbance_text(SimulationOptions(drift_direction_deg=None, encoder_resolution=0.0, feedforward=True,
                                              control_rate=250.0))
    assert "random direction per run" in text and "exact encoders" in text and "PID at 250 Hz" in text
    assert text.endswith(", with feed-forward")


@pytest.fixture(scope="module")
def report(setup):
    scenario, model, planned = setup
    results = [SimpleNamespace(metrics=_metrics(i)) for i in (1, 2, 3)]
    options = SimulationOptions(settle=2.0, bandwidth=8.0)
    return build_report(scenario, model, planned, options, results, trajectory_file="plan/trajectory.csv", seed=5,
                        workers=8)


def test_simulation_json_holds_the_settings_gains_and_figures(setup, report):
    scenario, model, planned = setup
    assert report["format"] == SIMULATION_RESULT.format and report["scenario"] == "scenario-a"
    assert (report["runs"], report["workers"], report["seed"]) == (3, 3, 5)
    assert report["duration_s"] == pytest.approx(10.0 + 2.0)
    assert report["drift_displacement_at_end_m"] == pytest.approx(0.5 * 1e-4 * 12.0 ** 2)
    # Gains from the nominal H*'s diagonal at the plan's start: 3 J ω², J ω³, 3 J ω with ω = 8.
    j = np.diag(model.reduced_inertia(planned.q[0]))
    np.testing.assert_allclose(report["controller"]["kp"], 3 * j * 64, rtol=1e-12)
    np.testing.assert_allclose(report["controller"]["ki"], j * 512, rtol=1e-12)
    np.testing.assert_allclose(report["controller"]["kd"], 3 * j * 8, rtol=1e-12)
    assert report["controller"]["max_torque"] == [1.0, 1.0, 0.5]
    assert report["goal"]["tip_position"] == [1.2, -0.15] and report["margin_m"] == 0.02
    assert report["per_run"][1] == _metrics(2) and report["summary"]["runs"] == 3
    assert report["summary"]["margin_violations"] == 1 and report["summary"]["sat_angle_in_range"] == 2
    assert scenario.margin < report["planned_min_clearance_m"] < math.inf
    json.dumps(report)                                  # JSON-ready as it is
    empty = build_report(dataclasses.replace(scenario, obstacles=()), model, planned, SimulationOptions(),
                         [SimpleNamespace(metrics=_metrics(1))], trajectory_file="t.csv", seed=1, workers=1)
    assert empty["planned_min_clearance_m"] == math.inf


def test_table_md_lists_the_goal_the_plan_every_run_and_the_statistics(report):
    table = table_md(report)
    lines = table.splitlines()
    assert lines[0] == "# Test-bed simulation: scenario-a, 3 runs, seed 5"
    run2 = next(line for line in lines if line.startswith("| 2 |"))
    # Run 2: tip x 1.202, satellite angle 0.1 rad = 5.73 deg, tip angle error 0.02 rad = 1.15 deg.
    assert run2.startswith("| 2 | 1.2020 | -0.1500 | -57.30 | 5.73 | 0.0020 | 1.15 | 0.0010 |")
    assert run2.endswith("| 0.0500 | yes |")
    assert next(line for line in lines if line.startswith("| 3 |")).endswith("| no |")
    assert "| **max** | | | | 8.59 | 0.0030 |" in table                # max satellite angle 0.15 rad
    assert "inside the 0.02 m margin (distance): 1" in table and "Drift alone moves everything by 0.0072 m" in table


def test_summary_lines_print_millimetres_and_degrees(report):
    lines = summary_lines(dict(report, wall_time_s=3.25))
    assert lines[0].startswith("scenario-a: 3 test-bed runs, seed 5 (drift 0.0001 m/s²")
    assert lines[1] == "  tip error to goal  1.00/2.00/3.00 mm, tip angle error 0.57/1.15/1.72 deg (min/mean/max)"
    assert lines[4].endswith("collisions 0, inside the margin 1, invalid 1; wall time 3.2 s")
    one = dict(report, runs=1, wall_time_s=1.0)
    assert summary_lines(one)[0].startswith("scenario-a: 1 test-bed run, seed 5")


def test_write_simulation_writes_the_three_files_and_nothing_else(setup, report, tmp_path):
    scenario, model, planned = setup
    folder = ResultFolder.claim(tmp_path / "sim", SIMULATION_RESULT)
    out = write_simulation(folder, report, SimpleNamespace(scenario=scenario, model=model), planned, [], plots=False)
    assert out == tmp_path / "sim"
    assert sorted(p.name for p in out.iterdir()) == ["runs.csv", "simulation.json", "table.md"]
    assert json.loads((out / "simulation.json").read_text())["per_run"][2]["index"] == 3
    assert (out / "table.md").read_text() == table_md(report)
    assert len((out / "runs.csv").read_text().splitlines()) == 4
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sim"]       # no temporary folder left
