"""A test bed's report: the checks of a trajectory file against the scenario and the robot,
``simulation.json`` (settings, per-run figures, summary), ``runs.csv``, ``table.md`` (the paper's
Tables VIII-IX) and the summary printed by ``spacerrt simulate``."""
from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from ..io.jsonable import dumps
from ..io.paths import display_path
from ..io.results_folder import SIMULATION_RESULT, ResultFolder
from ..io.trajectory_csv import PlannedTrajectory, TrajectoryFileError, file_line
from ..validity import CollisionChecker
from .options import SimulationOptions
from .plant import pid_gains
from .run import body_points
from .summary import summarise

__all__ = ["check_start", "check_kinematics", "check_limits", "planned_figures", "RUN_COLUMNS", "runs_csv",
           "table_md", "disturbance_text", "build_report", "write_simulation", "summary_lines",
           "TIP_CHECK_TOLERANCE", "START_TOLERANCE", "LIMIT_TOLERANCE"]

TIP_CHECK_TOLERANCE = 1e-3
"""m: the CSV's tip columns must match the robot's kinematics of its own joint columns this well."""
START_TOLERANCE = 1e-6
"""rad: the CSV's first row must be the scenario's start configuration this closely."""
LIMIT_TOLERANCE = 1e-9
"""rad: how far past a joint limit a CSV value may lie (its 10 significant digits)."""


def check_kinematics(path, model, planned: PlannedTrajectory) -> None:
    """The CSV's tip columns must be the robot's tip for its own joint columns (first and last row):
    otherwise it was planned for another robot and every error against it would be meaningless."""
    zero = np.zeros(2)
    for row in (0, len(planned.t) - 1):
        sat, q = float(planned.sat_angle[row]), planned.q[row]
        tip = model.tip_pose(sat, q, zero) - np.r_[model.sat_position(sat, q, zero), 0.0]
        tip[:2] += planned.sat_position[row]
        gap = math.hypot(*(tip[:2] - planned.tip[row, :2]))
        dang = abs(math.remainder(tip[2] - planned.tip[row, 2], 2 * math.pi))
        if gap > TIP_CHECK_TOLERANCE or dang > TIP_CHECK_TOLERANCE:
            raise TrajectoryFileError(path, f"line {file_line(planned, row)}",
                                      f"tip columns matching {model.robot.path}'s kinematics of the row's "
                                      f"joint and satellite columns (within {TIP_CHECK_TOLERANCE:g} m / rad); "
                                      f"they are {gap:.4g} m and {dang:.4g} rad apart: planned for another robot?")


def check_start(path, scenario, planned: PlannedTrajectory) -> None:
    """The trajectory must start at the scenario's start: the errors against the goal, the
    obstacles and the satellite-angle range are the scenario's."""
    want = np.r_[scenario.start.sat_angle, scenario.start.joints]
    have = np.r_[planned.sat_angle[0], planned.q[0]]
    gap = float(np.abs(want - have).max())
    if gap > START_TOLERANCE:
        raise TrajectoryFileError(path, f"line {file_line(planned, 0)}",
                                  f"the start configuration of {scenario.path} (satellite angle and "
                                  f"joints {np.degrees(want).round(3).tolist()} deg), got "
                                  f"{np.degrees(have).round(3).tolist()} deg: planned for another "
                                  "scenario?")


def check_limits(path, scenario, planned: PlannedTrajectory) -> None:
    """Every row's joints within the robot's joint limits (a trajectory of another robot, or an
    edited one, would drive the plant outside what the planner allowed)."""
    robot = scenario.robot
    lower = np.array([link.joint_limits[0] for link in robot.links])
    upper = np.array([link.joint_limits[1] for link in robot.links])
    bad = np.argwhere((planned.q < lower - LIMIT_TOLERANCE) | (planned.q > upper + LIMIT_TOLERANCE))
    if len(bad):
        row, joint = (int(v) for v in bad[0])
        raise TrajectoryFileError(path, f"line {file_line(planned, row)}, column q{joint + 1}",
                                  f"joint angles within the limits of {robot.path} "
                                  f"[{math.degrees(lower[joint]):g}, {math.degrees(upper[joint]):g}] deg; got "
                                  f"{math.degrees(planned.q[row, joint]):.4g} deg")


def planned_figures(scenario, planned: PlannedTrajectory) -> dict:
    """The Reference column: the plan's own final values and errors against the goal."""
    g = scenario.goal
    tip, sat = planned.tip[-1], float(planned.sat_angle[-1])
    return {"final": {"tip_x_m": float(tip[0]), "tip_y_m": float(tip[1]),
                      "tip_angle_rad": math.remainder(float(tip[2]), 2 * math.pi), "sat_angle_rad": sat},
            "goal_error": {"tip_position_m": float(math.hypot(tip[0] - g.tip_position[0], tip[1] - g.tip_position[1])),
                           "tip_angle_rad": math.remainder(float(tip[2]) - g.tip_angle, 2 * math.pi),
                           "sat_angle_in_range": bool(g.sat_angle_range[0] <= sat <= g.sat_angle_range[1])}}


RUN_COLUMNS = [
    ("run", ("index",)), ("tip_x_m", ("final", "tip_x_m")), ("tip_y_m", ("final", "tip_y_m")),
    ("tip_angle_rad", ("final", "tip_angle_rad")), ("sat_angle_rad", ("final", "sat_angle_rad")),
    ("goal_tip_position_error_m", ("goal_error", "tip_position_m")),
    ("goal_tip_dx_m", ("goal_error", "tip_dx_m")), ("goal_tip_dy_m", ("goal_error", "tip_dy_m")),
    ("goal_tip_angle_error_rad", ("goal_error", "tip_angle_rad")),
    ("sat_angle_in_range", ("goal_error", "sat_angle_in_range")),
    ("reference_tip_position_error_m", ("reference_error", "tip_position_m")),
    ("reference_tip_angle_error_rad", ("reference_error", "tip_angle_rad")),
    ("reference_sat_angle_error_rad", ("reference_error", "sat_angle_rad")),
    ("max_tip_deviation_m", ("reference_error", "max_tip_deviation_m")),
    ("min_clearance_m", ("min_clearance_m",)), ("collision", ("collision",)), ("valid", ("valid",)),
    ("max_joint_error_rad", ("tracking", "max_joint_error_rad")),
    ("saturated_fraction", ("tracking", "saturated_fraction")),
    ("wall_time_s", ("wall_time_s",)),
]


def _get(m, path):
    for key in path:
        m = m[key]
    return m


def runs_csv(metrics: list[dict], path: Path, run_columns=RUN_COLUMNS) -> None:
    """One row per run: ``run_columns`` (name, path into the run's figures), then the disturbance."""
    n_bodies = len(metrics[0]["disturbance"]["mass_factors"])
    drift_axes = "xyz"[:len(metrics[0]["disturbance"]["drift_m_s2"])]
    header = [name for name, _ in run_columns] + [f"drift_{a}_m_s2" for a in drift_axes] + \
        [f"mass_factor_{b}" for b in range(n_bodies)] + [f"inertia_factor_{b}" for b in range(n_bodies)]
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for m in metrics:
            d = m["disturbance"]
            values = [_get(m, p) for _, p in run_columns] + d["drift_m_s2"] + d["mass_factors"] + d["inertia_factors"]
            w.writerow([str(int(v)) if isinstance(v, bool) else (f"{v:.10g}" if isinstance(v, float) else str(v))
                        for v in values])


def table_md(report: dict) -> str:
    deg = math.degrees
    goal, plan, runs, s = report["goal"], report["planned"], report["per_run"], report["summary"]
    lines = [f"# Test-bed simulation: {report['scenario']}, {report['runs']} runs, seed {report['seed']}", "",
             f"Trajectory `{report['trajectory_file']}`; {report['disturbance_text']}.", "",
             "Final values (paper Table VIII) and errors, executed minus desired (Table IX); angles in degrees.",
             "", "| run | tip x (m) | tip y (m) | tip angle | satellite angle | tip error to goal (m) "
                 "| tip angle error to goal | tip error to plan (m) | tip angle error to plan "
                 "| satellite angle error to plan | min clearance (m) | valid |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|",
             f"| goal | {goal['tip_position'][0]:.4f} | {goal['tip_position'][1]:.4f} "
             f"| {deg(goal['tip_angle_rad']):.2f} "
             f"| [{deg(goal['sat_angle_range_rad'][0]):.0f}, {deg(goal['sat_angle_range_rad'][1]):.0f}] "
             "| | | | | | | |"]
    pf, pe = plan["final"], plan["goal_error"]
    lines.append(f"| plan (reference) | {pf['tip_x_m']:.4f} | {pf['tip_y_m']:.4f} | {deg(pf['tip_angle_rad']):.2f} "
                 f"| {deg(pf['sat_angle_rad']):.2f} | {pe['tip_position_m']:.4f} | {deg(pe['tip_angle_rad']):.2f} "
                 f"| | | | {report['planned_min_clearance_m']:.4f} | |")
    for m in runs:
        f, g, r = m["final"], m["goal_error"], m["reference_error"]
        lines.append(f"| {m['index']} | {f['tip_x_m']:.4f} | {f['tip_y_m']:.4f} | {deg(f['tip_angle_rad']):.2f} "
                     f"| {deg(f['sat_angle_rad']):.2f} | {g['tip_position_m']:.4f} | {deg(g['tip_angle_rad']):.2f} "
                     f"| {r['tip_position_m']:.4f} | {deg(r['tip_angle_rad']):.2f} | {deg(r['sat_angle_rad']):.2f} "
                     f"| {m['min_clearance_m']:.4f} | {'yes' if m['valid'] else 'no'} |")
    keys = [("final_sat_angle_rad", True), ("goal_tip_position_error_m", False), ("goal_tip_angle_error_rad", True),
            ("reference_tip_position_error_m", False), ("reference_tip_angle_error_rad", True),
            ("reference_sat_angle_error_rad", True), ("min_clearance_m", False)]
    for stat in ("min", "mean", "max"):
        cells = []
        for key, angle in keys:
            v = s[key][stat]
            cells.append(f"{deg(v):.2f}" if angle else f"{v:.4f}")
        lines.append(f"| **{stat}** | | | | " + " | ".join(cells) + " | |")
    lines += ["", f"Collisions with an obstacle: {s['collisions']} of {s['runs']} runs; inside the "
                  f"{report['margin_m']:g} m margin (distance): {s['margin_violations']}; not valid by the planner's "
                  f"check (obstacles inflated as boxes by the margin, satellite, self-collision, joint limits): "
                  f"{s['invalid']}; final satellite angle in "
                  f"the goal range: {s['sat_angle_in_range']}.  Drift alone moves everything by "
                  f"{report['drift_displacement_at_end_m']:.4f} m over the {report['duration_s']:g} s.", ""]
    return "\n".join(lines)


def disturbance_text(o: SimulationOptions) -> str:
    direction = "random direction per run" if o.drift_direction_deg is None else f"at {o.drift_direction_deg:g} deg"
    enc = "exact encoders" if o.encoder_resolution == 0 else f"encoder resolution {o.encoder_resolution:.3g} rad"
    return (f"drift {o.drift:g} m/s² {direction}; mass errors ±{o.mass_error_percent:g} %, inertia errors "
            f"±{o.inertia_error_percent:g} %; {enc}; PID at {o.control_rate:g} Hz, bandwidth {o.bandwidth:g} rad/s"
            + (", with feed-forward" if o.feedforward else ""))


def write_simulation(folder: ResultFolder, report: dict, context, planned, results, plots: bool) -> Path:
    """Everything into a temporary sibling of the claimed folder, moved into place when complete."""
    with folder.writing() as tmp:
        (tmp / "simulation.json").write_text(dumps(report))
        runs_csv(report["per_run"], tmp / "runs.csv")
        (tmp / "table.md").write_text(table_md(report))
        if plots:
            from ..plots.testbed import write_testbed_plots  # matplotlib only when plots are written
            write_testbed_plots(context, planned, results, tmp, title=f"{report['scenario']} · "
                                f"{report['runs']} test-bed runs · seed {report['seed']}")
    return folder.path


def build_report(scenario, model, planned: PlannedTrajectory, options: SimulationOptions, results, *,
                 trajectory_file: str, seed: int, workers: int) -> dict:
    """simulation.json: settings, per-run figures and the summary."""
    robot, metrics = scenario.robot, [r.metrics for r in results]
    kp, ki, kd = pid_gains(model, planned.q[0], options.bandwidth)
    planned_points = body_points(model, planned.sat_angle, planned.q, planned.sat_position)
    checker = CollisionChecker(robot, scenario.obstacles, scenario.margin)
    planned_clearance = float(checker.clearance(planned.sat_angle, planned_points).min()) if scenario.obstacles \
        else math.inf
    duration = float(planned.t[-1] - planned.t[0]) + options.settle
    g = scenario.goal
    return {
        "format": SIMULATION_RESULT.format,
        "scenario": scenario.name, "scenario_file": display_path(scenario.path),
        "trajectory_file": display_path(trajectory_file), "robot_file": display_path(robot.path),
        "model_hash": model.model_hash, "seed": seed, "runs": len(results), "workers": min(workers, len(results)),
        "options": options.as_dict(), "disturbance_text": disturbance_text(options),
        "controller": {"kp": kp.tolist(), "ki": ki.tolist(), "kd": kd.tolist(),
                       "max_torque": [link.max_torque for link in robot.links]},
        "duration_s": duration,
        "drift_displacement_at_end_m": 0.5 * options.drift * duration ** 2,
        "goal": {"tip_position": list(g.tip_position), "tip_angle_rad": g.tip_angle,
                 "sat_angle_range_rad": list(g.sat_angle_range)},
        "margin_m": scenario.margin,
        "planned": planned_figures(scenario, planned), "planned_min_clearance_m": planned_clearance,
        "per_run": metrics, "summary": summarise(metrics),
    }


def summary_lines(report: dict) -> list[str]:
    s, deg = report["summary"], math.degrees

    def stats(key, scale, fmt):
        return "/".join(format(s[key][k] * scale, fmt) for k in ("min", "mean", "max"))

    runs = report["runs"]
    return [f"{report['scenario']}: {runs} test-bed run{'s' if runs != 1 else ''}, seed {report['seed']} "
            f"({report['disturbance_text']})",
            f"  tip error to goal  {stats('goal_tip_position_error_m', 1000, '.2f')} mm, tip angle error "
            f"{stats('goal_tip_angle_error_rad', deg(1), '.2f')} deg (min/mean/max)",
            f"  tip error to plan  {stats('reference_tip_position_error_m', 1000, '.2f')} mm, tip angle error "
            f"{stats('reference_tip_angle_error_rad', deg(1), '.2f')} deg",
            f"  satellite angle    {stats('final_sat_angle_rad', deg(1), '.2f')} deg (plan "
            f"{deg(report['planned']['final']['sat_angle_rad']):.2f} deg)",
            f"  min clearance      {s['min_clearance_m']['min']:.4f} m; collisions {s['collisions']}, "
            f"inside the margin {s['margin_violations']}, invalid {s['invalid']}; "
            f"wall time {report['wall_time_s']:.1f} s"]
