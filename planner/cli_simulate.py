"""``spacerrt simulate SCENARIO.toml TRAJECTORY.csv``: the simulated air-bearing test bed.

Reads a planned trajectory (DESIGN.md §4), executes it ``--runs`` times on disturbed plants
(:mod:`planner.testbed`) in parallel worker processes and writes, into a folder that appears
only once complete: ``simulation.json`` (settings, per-run figures, summary), ``runs.csv``,
``table.md`` (the paper's Tables VIII-IX) and the plots of :mod:`planner.plots_testbed`.
Bad input exits 2 before anything is simulated or written.
"""
from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import math
import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

from modelgen.spec import SpecError

from .testbed import (ENCODER_16BIT, PAPER_DRIFT, PAPER_DRIFT_DIRECTION_DEG, PlannedTrajectory, SimulationOptions,
                      body_points)

__all__ = ["register", "read_trajectory_csv", "run_simulate", "TrajectoryFileError", "csv_columns"]

TIP_CHECK_TOLERANCE = 1e-3
"""m: the CSV's tip columns must match the robot's kinematics of its own joint columns this well."""
START_TOLERANCE = 1e-6
"""rad: the CSV's first row must be the scenario's start configuration this closely."""


class TrajectoryFileError(SpecError):
    """A trajectory CSV is unusable; the message names the file, where, and what was expected."""

    def __init__(self, path, where: str, expected: str):
        self.path, self.key, self.expected = str(path), where, expected
        ValueError.__init__(self, f"{path}: {where}: {expected}")


def csv_columns(n: int) -> list[str]:
    """The leading columns of trajectory.csv for n joints (further columns may follow)."""
    return ["t", "sat_angle"] + [f"q{i + 1}" for i in range(n)] + ["sat_x", "sat_y", "tip_x", "tip_y", "tip_angle"]


# --------------------------------------------------------------------------------------------
# Arguments.

def _number(kind, minimum=None, below=None, strict=False, what=""):
    def parse(text):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        if (kind is float and not math.isfinite(v)) or (minimum is not None and (v <= minimum if strict
                                                                                  else v < minimum)) \
                or (below is not None and v >= below):
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
        return v
    return parse


def _direction(text):
    if text.strip().lower() == "random":
        return None
    try:
        v = float(text)
    except ValueError:
        v = math.nan
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"expected an angle in degrees or 'random', got {text!r}")
    return v


def register(sub, repo: Path) -> None:
    p = sub.add_parser("simulate", help="execute a planned trajectory on the simulated air-bearing test bed",
                       description="Joint PID control (100 Hz, torque limits of the robot file) of the full "
                                   "(3+n)-DoF dynamics, with table-tilt drift, mass and inertia errors and "
                                   "encoder quantisation; the paper's Tables VIII-IX over --runs runs.")
    p.add_argument("scenario", help="scenario TOML file (goal, obstacles, robot)")
    p.add_argument("trajectory", help="trajectory.csv written by 'spacerrt plan'")
    p.add_argument("--runs", type=_number(int, 1, what="an integer >= 1"), default=5,
                   help="disturbed runs (default 5, as the paper's experiment)")
    p.add_argument("--seed", type=_number(int, 0, what="an integer >= 0"), default=1,
                   help="run i draws its disturbance from (seed, i)")
    p.add_argument("--workers", type=_number(int, 1, what="an integer >= 1"),
                   help="parallel processes (default: the number of cores)")
    p.add_argument("--out", help="output folder (default results/<scenario>-simulate-<seed>/)")
    p.add_argument("--no-plots", action="store_true", help="write simulation.json, runs.csv and table.md only")
    d = p.add_argument_group("disturbances (--ideal sets all four to zero unless given)")
    d.add_argument("--ideal", action="store_true", help="no drift, no parameter errors, exact encoders")
    d.add_argument("--drift", type=_number(float, 0, what="a non-negative number (m/s^2)"),
                   help=f"table-tilt drift acceleration, m/s^2 (default {PAPER_DRIFT:g}, the paper's)")
    d.add_argument("--drift-direction", type=_direction, default=PAPER_DRIFT_DIRECTION_DEG,
                   help=f"deg from +x, or 'random' (uniform per run); default {PAPER_DRIFT_DIRECTION_DEG:g} "
                        "(the paper's 'negative X and positive Y')")
    d.add_argument("--mass-error", type=_number(float, 0, below=100, what="a percentage in [0, 100)"),
                   help="percent: each body's plant mass is uniform in nominal*(1 +- p/100) (default 5)")
    d.add_argument("--inertia-error", type=_number(float, 0, below=100, what="a percentage in [0, 100)"),
                   help="percent, the same for the moments of inertia (default 10)")
    d.add_argument("--encoder-resolution", type=_number(float, 0, what="a non-negative number (rad)"),
                   help=f"rad per count (default 2*pi/2^16 = {ENCODER_16BIT:.3g}, a 16-bit encoder; 0 = exact)")
    c = p.add_argument_group("controller and integration")
    c.add_argument("--bandwidth", type=_number(float, 0, strict=True, what="a positive number (rad/s)"),
                   default=SimulationOptions.bandwidth, help="triple closed-loop pole of each joint's PID (rad/s)")
    c.add_argument("--control-rate", type=_number(float, 0, strict=True, what="a positive number (Hz)"),
                   default=SimulationOptions.control_rate, help="Hz of the joint controllers")
    c.add_argument("--feedforward", action="store_true", help="add the planned inverse-dynamics torque")
    c.add_argument("--settle", type=_number(float, 0, what="a non-negative number (s)"), default=0.0,
                   help="s of holding the final reference before the final pose is taken")
    c.add_argument("--substeps", type=_number(int, 1, below=1001, what="an integer in [1, 1000]"),
                   default=SimulationOptions.substeps, help="RK4 steps of the plant per control period")
    p.set_defaults(func=lambda args: run_simulate(args, repo))


def options_from_args(args) -> SimulationOptions:
    """The defaults of SimulationOptions, or no disturbance at all with --ideal; given options win."""
    base = SimulationOptions()
    if args.ideal:
        base = dataclasses.replace(base, drift=0.0, mass_error_percent=0.0, inertia_error_percent=0.0,
                                   encoder_resolution=0.0)
    given = {name: value for name, value in (("drift", args.drift), ("mass_error_percent", args.mass_error),
                                             ("inertia_error_percent", args.inertia_error),
                                             ("encoder_resolution", args.encoder_resolution))
             if value is not None}
    return dataclasses.replace(base, **given, drift_direction_deg=args.drift_direction,
                               control_rate=args.control_rate, bandwidth=args.bandwidth,
                               feedforward=args.feedforward, settle=args.settle, substeps=args.substeps)


# --------------------------------------------------------------------------------------------
# The trajectory file.

def read_trajectory_csv(path: Path | str, n: int, robot_file: str = "the robot") -> PlannedTrajectory:
    """The columns of DESIGN.md §4 for an n-joint robot; every problem is a TrajectoryFileError."""
    path = Path(path)
    expected = csv_columns(n)
    try:
        with open(path, newline="") as fh:
            rows = list(csv.reader(fh))
    except OSError as exc:
        raise TrajectoryFileError(path, "<file>", f"a readable trajectory CSV file ({exc.strerror})") from None
    except (UnicodeDecodeError, csv.Error) as exc:
        raise TrajectoryFileError(path, "<file>", f"a CSV text file ({exc})") from None
    if not rows:
        raise TrajectoryFileError(path, "line 1", f"a header {','.join(expected)}[,...]; the file is empty")
    header = [h.strip() for h in rows[0]]
    joints = 0
    while 2 + joints < len(header) and header[2 + joints] == f"q{joints + 1}":
        joints += 1
    if header[:2] == ["t", "sat_angle"] and joints != n and \
            header[2 + joints:7 + joints] == expected[2 + n:]:
        raise TrajectoryFileError(path, "header", f"{n} joint columns q1..q{n} for {robot_file} "
                                                  f"({n} links), got {joints}")
    if header[:len(expected)] != expected:
        raise TrajectoryFileError(path, "header", f"columns {','.join(expected)}[,...] (DESIGN.md section 4), "
                                                  f"got {','.join(header[:len(expected) + 1])}")
    data = []
    for line, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != len(header):
            raise TrajectoryFileError(path, f"line {line}", f"{len(header)} fields as in the header, got {len(row)}")
        try:
            values = [float(c) for c in row[:len(expected)]]
        except ValueError:
            raise TrajectoryFileError(path, f"line {line}", "numbers in the columns "
                                                            f"{','.join(expected)}") from None
        if not all(math.isfinite(v) for v in values):
            raise TrajectoryFileError(path, f"line {line}", "finite numbers (no nan or inf)")
        data.append(values)
    if len(data) < 2:
        raise TrajectoryFileError(path, "rows", f"at least 2 samples, got {len(data)}")
    a = np.array(data)
    t = a[:, 0]
    bad = np.flatnonzero(np.diff(t) <= 0)
    if len(bad):
        raise TrajectoryFileError(path, f"line {bad[0] + 3}", f"t strictly increasing, got {t[bad[0] + 1]!r} "
                                                              f"after {t[bad[0]]!r}")
    return PlannedTrajectory(t=t, sat_angle=a[:, 1], q=a[:, 2:2 + n], sat_position=a[:, 2 + n:4 + n],
                             tip=a[:, 4 + n:7 + n])


def _check_kinematics(path, model, planned: PlannedTrajectory) -> None:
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
            raise TrajectoryFileError(path, f"line {row + 2}",
                                      f"tip columns matching {model.robot.path}'s kinematics of the row's "
                                      f"joint and satellite columns (within {TIP_CHECK_TOLERANCE:g} m / rad); "
                                      f"they are {gap:.4g} m and {dang:.4g} rad apart: planned for another robot?")


def _check_start(path, scenario, planned: PlannedTrajectory) -> None:
    """The trajectory must start at the scenario's start: the errors against the goal, the
    obstacles and the satellite-angle range are the scenario's."""
    want = np.r_[scenario.start.sat_angle, scenario.start.joints]
    have = np.r_[planned.sat_angle[0], planned.q[0]]
    gap = float(np.abs(want - have).max())
    if gap > START_TOLERANCE:
        raise TrajectoryFileError(path, "line 2", f"the start configuration of {scenario.path} (satellite angle and "
                                                  f"joints {np.degrees(want).round(3).tolist()} deg), got "
                                                  f"{np.degrees(have).round(3).tolist()} deg: planned for another "
                                                  "scenario?")


# --------------------------------------------------------------------------------------------
# Runs.

def _run_job(job):
    """One run in a worker process (module level so that it pickles)."""
    scenario_path, planned, options, seed, index = job
    from .model import load_model
    from .scenario import load_scenario
    from .testbed import draw_disturbance, run_generator, simulate_run

    scenario = load_scenario(scenario_path)
    model = load_model(scenario.robot.path)
    disturbance = draw_disturbance(model.robot, options, run_generator(seed, index))
    return simulate_run(model, scenario, planned, options, disturbance, index)


def run_campaign(scenario_path, planned: PlannedTrajectory, options: SimulationOptions, *, runs: int, seed: int,
                 workers: int, progress: bool = True) -> list:
    """Runs 1..runs, in parallel when there are several runs and workers; sorted by run."""
    from tqdm import tqdm

    jobs = [(str(scenario_path), planned, options, seed, i) for i in range(1, runs + 1)]
    results = []
    with tqdm(total=runs, desc="simulate", unit="run", disable=None if progress else True, leave=False) as bar:
        if workers <= 1 or runs == 1:
            for job in jobs:
                results.append(_run_job(job))
                bar.update(1)
        else:
            with ProcessPoolExecutor(max_workers=min(workers, runs)) as pool:
                for future in as_completed([pool.submit(_run_job, job) for job in jobs]):
                    results.append(future.result())
                    bar.update(1)
    return sorted(results, key=lambda r: r.index)


# --------------------------------------------------------------------------------------------
# Output.

def default_out_dir(repo: Path, scenario_name: str, seed: int) -> Path:
    return repo / "results" / f"{scenario_name}-simulate-{seed}"


def _planned_figures(scenario, planned: PlannedTrajectory) -> dict:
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


def _runs_csv(metrics: list[dict], path: Path) -> None:
    n_bodies = len(metrics[0]["disturbance"]["mass_factors"])
    header = [name for name, _ in RUN_COLUMNS] + ["drift_x_m_s2", "drift_y_m_s2"] + \
        [f"mass_factor_{b}" for b in range(n_bodies)] + [f"inertia_factor_{b}" for b in range(n_bodies)]
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for m in metrics:
            d = m["disturbance"]
            values = [_get(m, p) for _, p in RUN_COLUMNS] + d["drift_m_s2"] + d["mass_factors"] + d["inertia_factors"]
            w.writerow([str(int(v)) if isinstance(v, bool) else (f"{v:.10g}" if isinstance(v, float) else str(v))
                        for v in values])


def _table_md(report: dict) -> str:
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


def _disturbance_text(o: SimulationOptions) -> str:
    direction = "random direction per run" if o.drift_direction_deg is None else f"at {o.drift_direction_deg:g} deg"
    enc = "exact encoders" if o.encoder_resolution == 0 else f"encoder resolution {o.encoder_resolution:.3g} rad"
    return (f"drift {o.drift:g} m/s² {direction}; mass errors ±{o.mass_error_percent:g} %, inertia errors "
            f"±{o.inertia_error_percent:g} %; {enc}; PID at {o.control_rate:g} Hz, bandwidth {o.bandwidth:g} rad/s"
            + (", with feed-forward" if o.feedforward else ""))


def write_simulation(out_dir: Path, report: dict, context, planned, results, plots: bool) -> Path:
    """Everything into a temporary sibling of ``out_dir``, renamed into place when complete."""
    from .output import _jsonable, atomic_folder

    with atomic_folder(out_dir) as tmp:
        (tmp / "simulation.json").write_text(json.dumps(_jsonable(report), indent=2) + "\n")
        _runs_csv(report["per_run"], tmp / "runs.csv")
        (tmp / "table.md").write_text(_table_md(report))
        if plots:
            from .plots_testbed import write_testbed_plots
            write_testbed_plots(context, planned, results, tmp, title=f"{report['scenario']} · "
                                f"{report['runs']} test-bed runs · seed {report['seed']}")
    return Path(out_dir)


def run_simulate(args, repo: Path) -> int:
    from types import SimpleNamespace

    from .collision import CollisionChecker
    from .model import load_model
    from .scenario import load_scenario
    from .testbed import pid_gains, summarise

    t0 = time.perf_counter()
    scenario = load_scenario(args.scenario)
    robot = scenario.robot
    planned = read_trajectory_csv(args.trajectory, robot.n, robot.path)
    options = options_from_args(args)
    model = load_model(robot.path)
    _check_start(args.trajectory, scenario, planned)
    _check_kinematics(args.trajectory, model, planned)
    workers = args.workers or os.cpu_count() or 1
    out = Path(args.out) if args.out else default_out_dir(repo, scenario.name, args.seed)

    results = run_campaign(scenario.path, planned, options, runs=args.runs, seed=args.seed, workers=workers)
    metrics = [r.metrics for r in results]
    kp, ki, kd = pid_gains(model, planned.q[0], options.bandwidth)
    planned_points = body_points(model, planned.sat_angle, planned.q, planned.sat_position)
    checker = CollisionChecker(robot, scenario.obstacles, scenario.margin)
    planned_clearance = float(checker.clearance(planned.sat_angle, planned_points).min()) if scenario.obstacles \
        else math.inf
    duration = float(planned.t[-1] - planned.t[0]) + options.settle
    g = scenario.goal
    report = {
        "scenario": scenario.name, "scenario_file": scenario.path, "trajectory_file": str(args.trajectory),
        "robot_file": robot.path, "model_hash": model.model_hash, "seed": args.seed, "runs": args.runs,
        "workers": min(workers, args.runs),
        "options": options.as_dict(), "disturbance_text": _disturbance_text(options),
        "controller": {"kp": kp.tolist(), "ki": ki.tolist(), "kd": kd.tolist(),
                       "max_torque": [link.max_torque for link in robot.links]},
        "duration_s": duration,
        "drift_displacement_at_end_m": 0.5 * options.drift * duration ** 2,
        "goal": {"tip_position": list(g.tip_position), "tip_angle_rad": g.tip_angle,
                 "sat_angle_range_rad": list(g.sat_angle_range)},
        "margin_m": scenario.margin,
        "planned": _planned_figures(scenario, planned), "planned_min_clearance_m": planned_clearance,
        "per_run": metrics, "summary": summarise(metrics),
    }
    report["wall_time_s"] = time.perf_counter() - t0
    context = SimpleNamespace(scenario=scenario, model=model)
    write_simulation(out, report, context, planned, results, plots=not args.no_plots)
    for line in summary_lines(report):
        print(line)
    print(f"  results in {out}")
    return 0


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
