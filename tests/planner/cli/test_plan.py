"""`spacerrt plan` as a user runs it (a subprocess): the files of docs/formats.md, the exit
codes (0 proper, 3 none found, 2 bad input) and no output folder after bad input."""
from __future__ import annotations

import csv
import json
import math
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from processes import as_in_a_terminal, children_of, running

from planner.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[3]
SCENARIO_A = ROOT / "params" / "scenarios" / "scenario_a.toml"
REPORT_FIELDS = ["scenario", "planner", "seed", "iterations", "success", "nodes", "tree_distance", "raw", "final",
                 "refined", "collision_free", "min_clearance_m", "plan_time_s", "model_hash"]
ERROR_FIELDS = ["tip_position_error_m", "tip_angle_error_rad", "final_satellite_angle_rad"]


def spacerrt(*args, cwd=ROOT):
    return subprocess.run([sys.executable, "-m", "planner.cli", "plan", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=300)


def read_csv(path):
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], np.array(rows[1:], dtype=float)


def scenario_copy(tmp_path, replace: dict[str, str], extra: str = "") -> Path:
    """Scenario A rewritten into tmp_path (robot path made absolute), with text replacements."""
    text = SCENARIO_A.read_text()
    robot = (SCENARIO_A.parent / "../robots/cbk_pan_planar_3dof.toml").resolve()
    text = text.replace('robot = "../robots/cbk_pan_planar_3dof.toml"', f'robot = "{robot.as_posix()}"')
    for old, new in replace.items():
        assert old in text
        text = text.replace(old, new)
    path = tmp_path / "scenario.toml"
    path.write_text(text + extra)
    return path


def assert_no_output(out: Path):
    assert not out.exists()
    leftovers = [p.name for p in out.parent.iterdir() if p.name.startswith(f".{out.name}")]
    assert not leftovers, leftovers


@pytest.fixture(scope="module")
def proper_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("cli") / "a-run"
    proc = spacerrt(SCENARIO_A, "--iterations", 2000, "--seed", 2, "--out", out, "--no-plots")
    return proc, out


def test_report_has_the_contract_fields(proper_run):
    proc, out = proper_run
    assert proc.returncode in (0, 3), proc.stderr
    report = json.loads((out / "report.json").read_text())
    for key in REPORT_FIELDS:
        assert key in report, key
    for part in ("raw", "final"):
        for key in ERROR_FIELDS:
            assert isinstance(report[part][key], float) and math.isfinite(report[part][key]), (part, key)
    sc = load_scenario(SCENARIO_A)
    assert report["scenario"] == sc.name
    assert report["planner"] == "birrt-pvm" and report["seed"] == 2 and report["iterations"] == 2000
    assert isinstance(report["success"], bool) and isinstance(report["refined"], bool)
    assert isinstance(report["collision_free"], bool)
    assert isinstance(report["nodes"], int) and report["nodes"] > 0
    assert report["tree_distance"] >= 0 and report["plan_time_s"] > 0
    assert re.fullmatch(r"[0-9a-f]{64}", report["model_hash"])
    assert sc.robot.sha256 == report["model_hash"]
    # The exit code follows the report.
    assert proc.returncode == (0 if report["success"] else 3)
    assert ("PROPER trajectory" in proc.stdout) == report["success"]


def test_trajectory_csv(proper_run):
    proc, out = proper_run
    header, data = read_csv(out / "trajectory.csv")
    assert header[:10] == ["t", "sat_angle", "q1", "q2", "q3", "sat_x", "sat_y", "tip_x", "tip_y", "tip_angle"]
    sc = load_scenario(SCENARIO_A)
    t = data[:, 0]
    assert t[0] == 0.0 and t[-1] == pytest.approx(sc.duration, abs=1e-9)
    assert np.all(np.diff(t) > 0) and np.max(np.diff(t)) <= 0.01 + 1e-9       # at least 100 Hz
    assert len(t) >= sc.duration * 100 + 1
    np.testing.assert_allclose(data[0, 2:5], sc.start.joints, atol=1e-9)
    assert data[0, 1] == pytest.approx(sc.start.sat_angle, abs=1e-12)
    # The last row is what the report's "final" errors describe.
    report = json.loads((out / "report.json").read_text())
    tip = data[-1, 7:10]
    goal = sc.goal
    pos = math.hypot(tip[0] - goal.tip_position[0], tip[1] - goal.tip_position[1])
    ang = abs((tip[2] - goal.tip_angle + math.pi) % (2 * math.pi) - math.pi)
    assert report["final"]["tip_position_error_m"] == pytest.approx(pos, abs=1e-8)
    assert report["final"]["tip_angle_error_rad"] == pytest.approx(ang, abs=1e-8)
    assert report["final"]["final_satellite_angle_rad"] == pytest.approx(data[-1, 1], abs=1e-9)


def test_tiny_run_exit_code_follows_report(tmp_path):
    out = tmp_path / "tiny"
    proc = spacerrt(SCENARIO_A, "--iterations", 30, "--seed", 2, "--out", out, "--no-plots", "--no-smooth")
    assert proc.returncode in (0, 3), proc.stderr
    report = json.loads((out / "report.json").read_text())
    assert proc.returncode == (0 if report["success"] else 3)
    assert report["iterations"] == 30 and report["smoothing"]["enabled"] is False
    assert report["smoothing"]["accepted_moves"] == 0
    assert (out / "trajectory.csv").is_file()


def test_start_in_collision_exits_2_without_output(tmp_path):
    from planner.model import load_model
    sc = load_scenario(SCENARIO_A)
    model = load_model(sc.robot.path)
    q0 = np.array(sc.start.joints)
    com = model.system_com(sc.start.sat_angle, q0)
    points = model.joint_positions(sc.start.sat_angle, q0, com)
    mid = 0.5 * (points[2] + points[3])          # the middle of link 2 at the start pose
    extra = f"\n[[obstacles]]\ncenter = [{float(mid[0])!r}, {float(mid[1])!r}]\nsize = [0.05, 0.05]\nangle_deg = 0.0\n"
    path = scenario_copy(tmp_path, {}, extra)
    out = tmp_path / "out"
    proc = spacerrt(path, "--iterations", 100, "--out", out, "--no-plots")
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "start.joints_deg" in proc.stderr
    assert str(path) in proc.stderr
    assert_no_output(out)


def test_unreachable_goal_exits_2_without_output(tmp_path):
    path = scenario_copy(tmp_path, {"tip_position = [1.2, -0.15]": "tip_position = [1.6, -0.15]"})
    load_scenario(path)                           # passes the loader's geometric reach check ...
    out = tmp_path / "out"
    proc = spacerrt(path, "--iterations", 100, "--out", out, "--no-plots")
    assert proc.returncode == 2, proc.stdout + proc.stderr     # ... but has no PEP
    assert "goal.tip_position" in proc.stderr
    assert_no_output(out)


def test_unknown_setting_exits_2(tmp_path):
    out = tmp_path / "out"
    proc = spacerrt(SCENARIO_A, "--iterations", 100, "--set", "no_such_setting=3", "--out", out, "--no-plots")
    assert proc.returncode == 2
    assert "no_such_setting" in proc.stderr
    assert_no_output(out)
    # A known key with a wrong value is bad input too.
    proc = spacerrt(SCENARIO_A, "--set", "dt=-1", "--out", out, "--no-plots")
    assert proc.returncode == 2 and "dt" in proc.stderr
    assert_no_output(out)


_PLAN_THEN_LIST_CHILDREN = """
import multiprocessing, sys, time
if sys.argv[1] == "slow-figures":        # 60 s of drawing: a signal then comes while the figures are drawn
    import planner.plots.plan as figures
    for name in ("write_figure", "figure_png"):
        real = getattr(figures, name)
        setattr(figures, name, lambda *a, _real=real: (time.sleep(60), _real(*a))[1])
from planner.cli.main import main
code = main(sys.argv[2:])
print("children", len(multiprocessing.active_children()))
sys.exit(code)
"""


def _plot_worker_of(pid: int) -> int | None:
    """The command's plot worker: the child leading a process group of its own (a compiler the
    command runs, say, is in the command's)."""
    for child in children_of(pid):
        try:
            if os.getpgid(child) == child:
                return child
        except ProcessLookupError:
            pass
    return None


def test_plots_are_drawn_by_workers_that_are_gone_when_the_command_ends(tmp_path):
    out = tmp_path / "plotted"
    proc = subprocess.run([sys.executable, "-c", _PLAN_THEN_LIST_CHILDREN, "-", "plan", str(SCENARIO_A),
                           "--iterations", "300", "--seed", "2", "--no-refine", "--out", str(out)], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode in (0, 3), proc.stderr
    assert sorted(p.name for p in out.iterdir()) == ["report.json", "scene.png", "time_histories.png",
                                                     "trajectory.csv"]
    assert all((out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for name in ("scene.png", "time_histories.png"))
    assert proc.stdout.splitlines()[-1] == "children 0"


@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="finds the plot worker in /proc")
@pytest.mark.parametrize("phase, stop", [("planning", signal.SIGTERM), ("drawing", signal.SIGTERM),
                                         ("planning", signal.SIGHUP)])
def test_a_terminated_plan_leaves_no_output_and_no_plot_worker(tmp_path, phase, stop):
    out = tmp_path / "stopped"
    iterations, mode = ("400000", "-") if phase == "planning" else ("300", "slow-figures")
    proc = subprocess.Popen([sys.executable, "-u", "-c", _PLAN_THEN_LIST_CHILDREN, mode, "plan", str(SCENARIO_A),
                             "--iterations", iterations, "--seed", "2", "--no-refine", "--out", str(out)], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=as_in_a_terminal)
    try:
        deadline = time.monotonic() + 60
        while _plot_worker_of(proc.pid) is None:         # the plot worker, forked before the plan
            assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read()
            time.sleep(0.01)
        worker = _plot_worker_of(proc.pid)
        if phase == "drawing":                           # the worker's helper: the figures are being drawn
            while not children_of(worker):
                assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read()
                time.sleep(0.01)
        proc.send_signal(stop)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 130, stderr
    assert stdout.splitlines()[-1] == "children 0"
    assert not running(worker)
    assert_no_output(out)
