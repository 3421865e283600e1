"""Bad input found by trying the commands as a new user would: each gets exit 2 and one message
naming the option or file, the key and what was expected, decided before anything big is
allocated, started or written; and physically absurd input is refused or found out."""
from __future__ import annotations

import math
import pickle
from pathlib import Path

import numpy as np
import pytest
from cli_helpers import refused

from modelgen.spec import SpecError
from planner.cli import main
from planner.errors import UserError
from planner.search.pep import NoPEPError

# The repository's models are built first: a fresh clone's compile message is not the output under test.
pytestmark = pytest.mark.usefixtures("repository_models")
REPO = Path(__file__).resolve().parents[3]
SCENARIO_A = REPO / "params" / "scenarios" / "scenario_a.toml"
ROBOT = REPO / "params" / "robots" / "cbk_pan_planar_3dof.toml"


def scenario_copy(tmp_path, old="", new="", robot_text=None) -> Path:
    text = SCENARIO_A.read_text()
    robot = ROBOT
    if robot_text is not None:
        robot = tmp_path / "robot.toml"
        robot.write_text(robot_text)
    text = text.replace('robot = "../robots/cbk_pan_planar_3dof.toml"', f'robot = "{robot.as_posix()}"')
    if old:
        assert old in text, old
        text = text.replace(old, new)
    path = tmp_path / "scenario.toml"
    path.write_text(text)
    return path


# ---- resources: refused before anything big is allocated ------------------------------------

@pytest.mark.parametrize("argv, fragments", [
    (["--iterations", "1000000000000"], ["planner.iterations", "memory"]),
    (["--set", "pep_starts=100000000"], ["planner.pep_starts", "at most"]),
    (["--set", "sample_rate=1e6"], ["duration", "memory"]),
    (["--set", "smooth_points=10000000"], ["planner.smooth_points", "at most"]),
    (["--set", "refine_max_points=1000000"], ["planner.refine_max_points", "at most"]),
], ids=["iterations 1e12", "pep_starts 1e8", "sample_rate 1e6", "smooth_points 1e7", "refine_max_points 1e6"])
def test_plan_settings_beyond_the_memory_are_refused(tmp_path, capsys, monkeypatch, argv, fragments):
    monkeypatch.chdir(tmp_path)
    refused(capsys, ["plan", SCENARIO_A, *argv], *fragments)
    assert list(tmp_path.iterdir()) == []


def test_a_duration_of_1e7_s_is_refused(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = scenario_copy(tmp_path, "duration = 30.0", "duration = 1e7")
    refused(capsys, ["plan", path], "duration", "samples")


@pytest.fixture(scope="module")
def trajectory(tmp_path_factory):
    out = tmp_path_factory.mktemp("plan") / "plan"
    assert main(["plan", str(SCENARIO_A), "--iterations", "300", "--no-plots", "--no-refine", "--out", str(out),
                 "--set", "smooth_sweeps=1"]) in (0, 3)
    return out / "trajectory.csv"


@pytest.mark.parametrize("argv, fragment", [(["--control-rate", "1e9"], "--control-rate"),
                                            (["--settle", "1e9"], "plant steps")], ids=["control rate", "settle"])
def test_simulate_sizes_beyond_the_limits_are_refused(tmp_path, capsys, trajectory, argv, fragment):
    refused(capsys, ["simulate", SCENARIO_A, trajectory, "--out", tmp_path / "sim", *argv], fragment)
    assert not (tmp_path / "sim").exists()


def test_simulate_refuses_a_last_time_of_1e9(tmp_path, capsys, trajectory):
    rows = trajectory.read_text().splitlines()
    last = rows[-1].split(",")
    last[0] = "1e9"
    path = tmp_path / "trajectory.csv"
    path.write_text("\n".join(rows[:-1] + [",".join(last)]) + "\n")
    refused(capsys, ["simulate", SCENARIO_A, path, "--out", tmp_path / "sim"], "plant steps")


def test_simulate_refuses_joints_outside_their_limits(tmp_path, capsys, trajectory):
    rows = trajectory.read_text().splitlines()
    cells = rows[5].split(",")
    cells[2] = "3.1"                                  # q1 = 177.6 deg against the +-160 deg limits
    path = tmp_path / "trajectory.csv"
    path.write_text("\n".join(rows[:5] + [",".join(cells)] + rows[6:]) + "\n")
    refused(capsys, ["simulate", SCENARIO_A, path, "--out", tmp_path / "sim"], "line 6, column q1",
            "joint angles within the limits", "177.6")


# ---- errors raised in worker processes, and options checked in the parent -------------------

@pytest.mark.parametrize("argv, fragment", [
    (["--iterations", "-1"], "planner.iterations"), (["--first-seed", "-3"], "planner.seed"),
    (["--set", "dt=-1"], "planner.dt"), (["--set", "foo=1"], "planner.foo"), (["--seeds", "0"], "--seeds"),
    (["--workers", "0"], "--workers")],
    ids=["iterations -1", "first seed -3", "dt -1", "unknown setting", "seeds 0", "workers 0"])
def test_bench_plan_validates_in_the_parent(capsys, argv, fragment):
    refused(capsys, ["bench-plan", SCENARIO_A, "--iterations", "100", *argv], fragment)


@pytest.mark.parametrize("argv, fragment", [(["--batch", "0"], "--batch"), (["--batch", "-5"], "--batch"),
                                            (["--repeat", "0"], "--repeat")])
def test_bench_model_validates_its_options(capsys, argv, fragment):
    refused(capsys, ["bench-model", ROBOT, *argv], fragment)


@pytest.mark.parametrize("argv, fragment", [(["--iterations", "1000,,3000"], "--iterations"),
                                            (["--workers", "0"], "--workers")])
def test_bench_validates_its_lists(tmp_path, capsys, argv, fragment):
    refused(capsys, ["bench", SCENARIO_A, "--out", tmp_path / "c", *argv], fragment)
    assert not (tmp_path / "c").exists()


def _every_error():
    """One instance of every error type the project raises (errors cross worker processes)."""
    from modelgen.errors import BuildError, FolderInUse
    from planner.campaign.config import CampaignError
    from planner.context import InvalidStartError
    from planner.io.results_folder import OutputFolderError
    from planner.io.trajectory_csv import TrajectoryFileError
    from planner.parallel import JobFailed
    from planner.plots.background import PlotWorkerError
    from planner.resources import ResourceError
    return [SpecError("f.toml", "planner.dt", "a positive value"), UserError("--x: bad"),
            NoPEPError("f.toml", "goal.tip_position", "reachable", "unreachable"),
            TrajectoryFileError("t.csv", "line 3", "finite numbers"), ResourceError("f.toml", "planner.x", "at most 1"),
            InvalidStartError("f.toml", "start.joints_deg", "a collision-free start"),
            OutputFolderError("--out", "/x", "a new folder"), JobFailed(("job", 1), "Traceback ..."),
            CampaignError("a grid"), BuildError("a build"), FolderInUse("a folder"),
            PlotWorkerError("Traceback ...")]


def test_every_error_type_pickles():
    """Every exception class defined in planner/ and modelgen/ is in the list below, and each
    survives a round trip with its type, message and fields."""
    import ast

    defined = set()
    for path in list((REPO / "planner").rglob("*.py")) + list((REPO / "modelgen").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ClassDef) and any(
                    getattr(b, "id", getattr(b, "attr", "")).endswith(("Error", "Exception", "Failed", "InUse"))
                    for b in node.bases):
                defined.add(node.name)
    errors = _every_error()
    assert defined <= {type(e).__name__ for e in errors}, defined - {type(e).__name__ for e in errors}
    for error in errors:
        back = pickle.loads(pickle.dumps(error))
        assert type(back) is type(error) and str(back) == str(error)
        assert vars(back) == vars(error)


# ---- physically absurd input ------------------------------------------------------------------

@pytest.mark.parametrize("old, new, key", [
    ("com = [0.221, 0.0]", "com = [1e200, 0.0]", "links[0].com"),
    ("mass = 58.0", "mass = 1e300", "satellite.mass"),
    ("inertia = 0.06", "inertia = 1e9", "links[0].inertia"),
    ("joint_limits_deg = [-160.0, 160.0]", "joint_limits_deg = [-400.0, 160.0]", "links[0].joint_limits_deg"),
], ids=["CoM far off its link", "satellite mass 1e300", "link inertia 1e9", "limits beyond 360 deg"])
def test_absurd_robot_parameters_are_refused(tmp_path, capsys, old, new, key):
    text = ROBOT.read_text()
    assert old in text
    path = scenario_copy(tmp_path, robot_text=text.replace(old, new, 1))
    refused(capsys, ["plan", path, "--out", tmp_path / "out"], key)


@pytest.mark.parametrize("old, new, key", [
    ("satellite_angle_range_deg = [-20.0, 20.0]", "satellite_angle_range_deg = [-200.0, 20.0]",
     "goal.satellite_angle_range_deg"),
    ("angle_tolerance_deg = 5.0", "angle_tolerance_deg = 270.0", "goal.angle_tolerance_deg")])
def test_absurd_ranges_and_tolerances_are_refused(tmp_path, capsys, old, new, key):
    refused(capsys, ["plan", scenario_copy(tmp_path, old, new), "--out", tmp_path / "out"], key)


# ---- messages -----------------------------------------------------------------------------------

def test_a_robot_path_that_is_a_folder_is_called_a_folder(tmp_path, capsys):
    path = scenario_copy(tmp_path)
    path.write_text(path.read_text().replace(ROBOT.as_posix(), tmp_path.as_posix()))
    refused(capsys, ["plan", path], "key 'robot'", "is a folder")


def test_an_obstacle_over_the_start_names_the_body_and_the_obstacle(tmp_path, capsys):
    path = scenario_copy(tmp_path)
    path.write_text(path.read_text() + "\n[[obstacles]]\ncenter = [0.45, 0.3]\nsize = [0.1, 0.1]\n")
    err = refused(capsys, ["plan", path, "--out", tmp_path / "out"], "start.joints_deg", "obstacles[1]")
    assert "link" in err


def test_numbers_in_messages_are_plain(tmp_path, capsys, trajectory):
    rows = trajectory.read_text().splitlines()
    rows[3] = ",".join(["0.005"] + rows[3].split(",")[1:])          # t goes back
    path = tmp_path / "trajectory.csv"
    path.write_text("\n".join(rows) + "\n")
    err = refused(capsys, ["simulate", SCENARIO_A, path, "--out", tmp_path / "sim"], "t strictly increasing")
    assert "np.float64" not in err and "got 0.005 after 0.01" in err


def test_iterations_0_names_the_option(capsys):
    refused(capsys, ["plan", SCENARIO_A, "--iterations", "0"], "--iterations", "planner.iterations")


def test_a_5000_digit_integer_gets_a_plain_message(tmp_path, capsys):
    refused(capsys, ["plan", scenario_copy(tmp_path, "duration = 30.0", "duration = " + "9" * 5000)],
            "4300 digits")
    err = refused(capsys, ["plan", SCENARIO_A, "--set", "iterations=" + "9" * 5000], "planner.iterations")
    assert "set_int_max_str_digits" not in err


def test_verification_decides_properness(monkeypatch):
    """A trajectory that the full equations do not reproduce is not proper, with the reason."""
    from planner import pipeline
    from planner.cli.plan import exit_code
    from planner.report import PlanStatus

    def bad_verification(model, com, traj):
        return {"success": True, "rhs_evaluations": 1, "max_joint_deviation_rad": 4.55,
                "max_sat_angle_deviation_rad": 0.3, "max_sat_position_deviation_m": 0.01,
                "final_tip_deviation_m": 0.27, "max_linear_momentum": 1e-12, "max_angular_momentum": 1e-12,
                "momentum_scale": 1.0, "linear_momentum_scale": 1.0, "max_com_drift_m": 1e-12,
                "final_tip": [0.0, 0.0, 0.0]}

    monkeypatch.setattr(pipeline, "simulate_full", bad_verification)
    result = pipeline.plan(SCENARIO_A, iterations=300, seed=1, refine=False, settings={"smooth_sweeps": 1})
    report = result.report
    assert report.status is PlanStatus.VERIFICATION_FAILED and report.success is False and exit_code(report) == 3
    assert any("final_tip_deviation_m" in f for f in report.verification.failures)
    assert any("max_joint_deviation_rad" in f for f in report.verification.failures)
    assert report.verification.passed is False


def test_a_two_link_arm_reaches_a_goal_taken_from_its_own_kinematics(tmp_path, models, robot_files):
    """Two joints match a planar tip pose only at particular satellite angles: the PEPs solve for
    the satellite angle too, within the goal's range."""
    from planner.scenario import load_scenario
    from planner.search.pep import find_peps
    from planner.validity import CollisionChecker

    model = models[2]
    q_goal, sat_goal = np.radians([40.0, -70.0]), math.radians(7.0)
    com = model.system_com(0.0, np.radians([10.0, 20.0]))
    tip = model.tip_pose(sat_goal, q_goal, com)
    path = tmp_path / "two.toml"
    path.write_text(f"""name = "two-link"
robot = "{robot_files[2].as_posix()}"
duration = 30.0
[start]
satellite_angle_deg = 0.0
joints_deg = [10.0, 20.0]
[goal]
tip_position = [{float(tip[0])!r}, {float(tip[1])!r}]
tip_angle_deg = {math.degrees(float(tip[2]))!r}
satellite_angle_range_deg = [-15.0, 15.0]
[collision]
margin = 0.0
""")
    sc = load_scenario(path)
    found = find_peps(model, sc, CollisionChecker.for_scenario(sc), com)
    assert found.nodes.shape[0] >= 1
    for node in found.nodes:
        assert -math.radians(15) <= node[0] <= math.radians(15)
        np.testing.assert_allclose(model.tip_pose(node[0], node[1:3], com)[:2], tip[:2], atol=1e-9)
    assert np.min(np.abs(found.nodes[:, 0] - sat_goal)) < 1e-6 or len(found.nodes) > 1
