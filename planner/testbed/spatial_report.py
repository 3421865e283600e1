"""A spatial test bed's report: the checks of a spatial trajectory file against the scenario and
the robot, ``simulation.json``, ``runs.csv``, ``table.md`` and the printed summary — the planar
report's files (:mod:`planner.testbed.report`) with the spatial figures: tip position and
attitude errors, the satellite's tilt from its start attitude."""
from __future__ import annotations

import math

import numpy as np

from ..io.jsonable import dumps
from ..io.paths import display_path
from ..io.results_folder import SIMULATION_RESULT, ResultFolder
from ..io.trajectory_csv import TrajectoryFileError, file_line
from ..spatial.quaternion import quat_angle
from .options import SimulationOptions
from .report import START_TOLERANCE, TIP_CHECK_TOLERANCE, disturbance_text, runs_csv
from .spatial_run import decoupled_gains, obstacle_clearance, scenario_checker, spatial_bodies
from .summary import summarise

__all__ = ["check_spatial_start", "check_spatial_kinematics", "SPATIAL_RUN_COLUMNS", "build_spatial_report",
           "spatial_table_md", "spatial_summary_lines", "write_spatial_simulation"]

SPATIAL_RUN_COLUMNS = [
    ("run", ("index",)), ("sat_tilt_rad", ("final", "sat_tilt_rad")),
    ("goal_tip_position_error_m", ("goal_error", "tip_position_m")),
    ("goal_tip_dx_m", ("goal_error", "tip_dx_m")), ("goal_tip_dy_m", ("goal_error", "tip_dy_m")),
    ("goal_tip_dz_m", ("goal_error", "tip_dz_m")), ("goal_tip_angle_error_rad", ("goal_error", "tip_angle_rad")),
    ("sat_tilt_in_range", ("goal_error", "sat_tilt_in_range")),
    ("within_tolerance", ("goal_error", "within_tolerance")),
    ("reference_tip_position_error_m", ("reference_error", "tip_position_m")),
    ("reference_tip_angle_error_rad", ("reference_error", "tip_angle_rad")),
    ("reference_sat_attitude_error_rad", ("reference_error", "sat_attitude_rad")),
    ("max_tip_deviation_m", ("reference_error", "max_tip_deviation_m")),
    ("min_clearance_m", ("min_clearance_m",)), ("collision", ("collision",)), ("valid", ("valid",)),
    ("max_joint_error_rad", ("tracking", "max_joint_error_rad")),
    ("saturated_fraction", ("tracking", "saturated_fraction")),
    ("wall_time_s", ("wall_time_s",)),
]

SPATIAL_SUMMARY_FIELDS = {
    "goal_tip_position_error_m": ("goal_error", "tip_position_m"),
    "goal_tip_angle_error_rad": ("goal_error", "tip_angle_rad"),
    "reference_tip_position_error_m": ("reference_error", "tip_position_m"),
    "reference_tip_angle_error_rad": ("reference_error", "tip_angle_rad"),
    "reference_sat_attitude_error_rad": ("reference_error", "sat_attitude_rad"),
    "sat_tilt_rad": ("final", "sat_tilt_rad"),
    "min_clearance_m": ("min_clearance_m",),
    "max_joint_error_rad": ("tracking", "max_joint_error_rad"),
}
SPATIAL_SUMMARY_FLAGS = {"sat_tilt_in_range": ("goal_error", "sat_tilt_in_range"),
                         "within_tolerance": ("goal_error", "within_tolerance")}


def check_spatial_start(path, scenario, planned) -> None:
    """The trajectory must start at the scenario's start attitude and joints."""
    attitude_gap = float(quat_angle(np.asarray(scenario.start.sat_quat, float), planned.attitude[0]))
    joint_gap = float(np.abs(np.asarray(scenario.start.joints) - planned.q[0]).max())
    if max(attitude_gap, joint_gap) > START_TOLERANCE:
        raise TrajectoryFileError(path, f"line {file_line(planned, 0)}",
                                  f"the start of {scenario.path} (satellite attitude and joints "
                                  f"{np.degrees(scenario.start.joints).round(3).tolist()} deg), got "
                                  f"an attitude {math.degrees(attitude_gap):.3g} deg away and joints "
                                  f"{np.degrees(planned.q[0]).round(3).tolist()} deg: planned for "
                                  "another scenario?")


def check_spatial_kinematics(path, model, planned) -> None:
    """The tip columns must be the robot's tip pose for the row's attitude, satellite position and
    joints (first and last row): otherwise the file was planned for another robot."""
    rows = [0, len(planned.t) - 1]
    _, tip = spatial_bodies(model, planned.attitude[rows], planned.q[rows], planned.sat_position[rows])
    for k, row in enumerate(rows):
        gap = math.hypot(*(tip[k, :3] - planned.tip[row, :3]))
        dang = float(quat_angle(tip[k, 3:], planned.tip[row, 3:]))
        if gap > TIP_CHECK_TOLERANCE or dang > TIP_CHECK_TOLERANCE:
            raise TrajectoryFileError(path, f"line {file_line(planned, row)}",
                                      f"tip columns matching {model.robot.path}'s kinematics of the row's joint, "
                                      f"attitude and satellite columns (within {TIP_CHECK_TOLERANCE:g} m / rad); "
                                      f"they are {gap:.4g} m and {dang:.4g} rad apart: planned for another robot?")


def _planned_figures(model, scenario, planned, checker) -> dict:
    """The plan's own final values and errors against the goal, and its obstacle clearance."""
    goal, tip = scenario.goal, planned.tip[-1]
    tilt = float(quat_angle(np.asarray(scenario.start.sat_quat, float), planned.attitude[-1]))
    points, _ = spatial_bodies(model, planned.attitude, planned.q, planned.sat_position)
    return {"final": {"tip_position_m": tip[:3].tolist(), "tip_quat": tip[3:].tolist(),
                      "sat_quat": planned.attitude[-1].tolist(), "sat_tilt_rad": tilt},
            "goal_error": {"tip_position_m": math.hypot(*(tip[:3] - np.asarray(goal.tip_position))),
                           "tip_angle_rad": float(quat_angle(np.asarray(goal.tip_quat, float), tip[3:])),
                           "sat_tilt_in_range": bool(tilt <= goal.satellite_max_tilt)},
            "min_clearance_m": float(obstacle_clearance(checker, planned.attitude, planned.sat_position,
                                                        points).min())}


def build_spatial_report(scenario, model, planned, options: SimulationOptions, results, *, trajectory_file: str,
                         seed: int, workers: int) -> dict:
    """simulation.json of a spatial test bed: settings, per-run figures and the summary."""
    robot, metrics = scenario.robot, [r.metrics for r in results]
    kp, ki, kd = decoupled_gains(model.n, options.bandwidth)
    duration = float(planned.t[-1] - planned.t[0]) + options.settle
    g = scenario.goal
    return {
        "format": SIMULATION_RESULT.format, "kind": "spatial",
        "scenario": scenario.name, "scenario_file": display_path(scenario.path),
        "trajectory_file": display_path(trajectory_file), "robot_file": display_path(robot.path),
        "model_hash": model.model_hash, "seed": seed, "runs": len(results), "workers": min(workers, len(results)),
        "options": options.as_dict(), "disturbance_text": disturbance_text(options),
        "controller": {"decoupling": "nominal reduced inertia H*(q)", "kp": kp.tolist(), "ki": ki.tolist(),
                       "kd": kd.tolist(), "max_torque": [link.max_torque for link in robot.links]},
        "duration_s": duration,
        "drift_displacement_at_end_m": 0.5 * options.drift * duration ** 2,
        "goal": {"tip_position": list(g.tip_position), "tip_quat": list(g.tip_quat),
                 "position_tolerance_m": g.position_tolerance, "angle_tolerance_rad": g.angle_tolerance,
                 "satellite_max_tilt_rad": g.satellite_max_tilt},
        "margin_m": scenario.margin,
        "planned": _planned_figures(model, scenario, planned, scenario_checker(model, scenario)),
        "per_run": metrics, "summary": summarise(metrics, SPATIAL_SUMMARY_FIELDS, SPATIAL_SUMMARY_FLAGS),
    }


def spatial_table_md(report: dict) -> str:
    deg = math.degrees
    goal, plan, s = report["goal"], report["planned"], report["summary"]
    lines = [f"# Test-bed simulation: {report['scenario']}, {report['runs']} runs, seed {report['seed']}", "",
             f"Trajectory `{report['trajectory_file']}`; {report['disturbance_text']}; joint loops inertia-decoupled "
             "with the nominal H*(q).", "",
             "Final errors, executed minus desired; angles in degrees (geodesic).", "",
             "| run | tip error to goal (m) | tip angle error to goal | satellite tilt | tip error to plan (m) "
             "| tip angle error to plan | satellite attitude error to plan | max tip deviation (m) "
             "| min clearance (m) | within tolerance | valid |",
             "|---|---|---|---|---|---|---|---|---|---|---|",
             f"| goal | {goal['position_tolerance_m']:.4f} (tolerance) | {deg(goal['angle_tolerance_rad']):.2f} "
             f"(tolerance) | ≤ {deg(goal['satellite_max_tilt_rad']):.1f} | | | | | | | |"]
    pe = plan["goal_error"]
    lines.append(f"| plan (reference) | {pe['tip_position_m']:.4f} | {deg(pe['tip_angle_rad']):.3f} "
                 f"| {deg(plan['final']['sat_tilt_rad']):.2f} | | | | | {plan['min_clearance_m']:.4f} | | |")
    for m in report["per_run"]:
        g, r = m["goal_error"], m["reference_error"]
        lines.append(f"| {m['index']} | {g['tip_position_m']:.4f} | {deg(g['tip_angle_rad']):.3f} "
                     f"| {deg(m['final']['sat_tilt_rad']):.2f} | {r['tip_position_m']:.4f} "
                     f"| {deg(r['tip_angle_rad']):.3f} | {deg(r['sat_attitude_rad']):.3f} "
                     f"| {r['max_tip_deviation_m']:.4f} | {m['min_clearance_m']:.4f} "
                     f"| {'yes' if g['within_tolerance'] else 'no'} | {'yes' if m['valid'] else 'no'} |")
    keys = [("goal_tip_position_error_m", False), ("goal_tip_angle_error_rad", True), ("sat_tilt_rad", True),
            ("reference_tip_position_error_m", False), ("reference_tip_angle_error_rad", True),
            ("reference_sat_attitude_error_rad", True)]
    for stat in ("min", "mean", "max"):
        cells = [f"{deg(s[k][stat]):.3f}" if angle else f"{s[k][stat]:.4f}" for k, angle in keys]
        lines.append(f"| **{stat}** | " + " | ".join(cells) + f" | | {s['min_clearance_m'][stat]:.4f} | | |")
    lines += ["", f"Within the goal's tolerances (position, tip angle, satellite tilt): {s['within_tolerance']} of "
                  f"{s['runs']} runs; collisions with an obstacle: {s['collisions']}; inside the "
                  f"{report['margin_m']:g} m margin: {s['margin_violations']}; not valid by the planner's check: "
                  f"{s['invalid']}.  Drift alone moves everything by "
                  f"{report['drift_displacement_at_end_m']:.4f} m over the {report['duration_s']:g} s.", ""]
    return "\n".join(lines)


def spatial_summary_lines(report: dict) -> list[str]:
    s, deg = report["summary"], math.degrees

    def stats(key, scale, fmt):
        return "/".join(format(s[key][k] * scale, fmt) for k in ("min", "mean", "max"))

    runs = report["runs"]
    return [f"{report['scenario']}: {runs} spatial test-bed run{'s' if runs != 1 else ''}, seed {report['seed']} "
            f"({report['disturbance_text']})",
            f"  tip error to goal  {stats('goal_tip_position_error_m', 1000, '.2f')} mm, tip angle error "
            f"{stats('goal_tip_angle_error_rad', deg(1), '.3f')} deg (min/mean/max)",
            f"  tip error to plan  {stats('reference_tip_position_error_m', 1000, '.2f')} mm, tip angle error "
            f"{stats('reference_tip_angle_error_rad', deg(1), '.3f')} deg",
            f"  satellite tilt     {stats('sat_tilt_rad', deg(1), '.2f')} deg (plan "
            f"{deg(report['planned']['final']['sat_tilt_rad']):.2f} deg); within tolerance {s['within_tolerance']} "
            f"of {runs}",
            f"  min clearance      {s['min_clearance_m']['min']:.4f} m; collisions {s['collisions']}, "
            f"inside the margin {s['margin_violations']}, invalid {s['invalid']}; "
            f"wall time {report['wall_time_s']:.1f} s"]


def write_spatial_simulation(folder: ResultFolder, report: dict, context, planned, results, plots: bool):
    """Everything into a temporary sibling of the claimed folder, moved into place when complete
    (``context`` as :func:`planner.testbed.report.write_simulation` takes it; the spatial files
    need only the report, the plan and the runs)."""
    with folder.writing() as tmp:
        (tmp / "simulation.json").write_text(dumps(report))
        runs_csv(report["per_run"], tmp / "runs.csv", SPATIAL_RUN_COLUMNS)
        (tmp / "table.md").write_text(spatial_table_md(report))
        if plots:
            from ..plots.testbed_spatial import write_spatial_testbed_plots  # matplotlib only for plots
            write_spatial_testbed_plots(planned, results, tmp, title=f"{report['scenario']} · "
                                        f"{report['runs']} test-bed runs · seed {report['seed']}")
    return folder.path
