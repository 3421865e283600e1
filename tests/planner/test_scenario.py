"""planner.scenario: the shipped scenarios load to their documented values (docs/design.md); every user error in a
scenario file or a ``--set`` override is a SpecError naming the file, the key and the expectation;
the reach check never rejects a goal the arm can reach.

Bad files are edited copies of the shipped files, written into tmp_path as
tmp_path/scenarios/<file> beside tmp_path/robots/<robot file>, so the relative robot path holds.
"""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from modelgen.spec import SpecError, load_robot
from planner.registry import planner_names
from planner.scenario import PlannerSettings, apply_overrides, load_scenario

REPO = Path(__file__).resolve().parents[2]
SCENARIOS = REPO / "params/scenarios"
ROBOT = REPO / "params/robots/cbk_pan_planar_3dof.toml"


def _edit(text: str, edits) -> str:
    for old, new in edits:
        assert old in text, f"test bug: {old!r} is not in the file"
        text = text.replace(old, new, 1)
    return text


def scenario_copy(tmp_path: Path, *edits: tuple[str, str], which="scenario_a.toml", robot_edits=(),
                  text: str | None = None) -> Path:
    """Copy a shipped scenario (and the robot beside it), applying (old, new) edits to first occurrences."""
    (tmp_path / "robots").mkdir(exist_ok=True)
    (tmp_path / "scenarios").mkdir(exist_ok=True)
    (tmp_path / "robots" / ROBOT.name).write_text(_edit(ROBOT.read_text(), robot_edits))
    path = tmp_path / "scenarios" / which
    path.write_text(_edit((SCENARIOS / which).read_text() if text is None else text, edits))
    return path


def assert_spec_error(call, path, key: str, *expected: str) -> SpecError:
    with pytest.raises(SpecError) as info:
        call()
    err, message = info.value, str(info.value)
    assert err.path == str(path) and str(path) in message
    assert err.key == key and f"'{key}'" in message
    for fragment in expected:
        assert fragment in err.expected and fragment in message, message
    assert "\n" not in message
    return err


def rad(*deg):
    return tuple(math.radians(d) for d in deg)


# --- the shipped scenarios ------------------------------------------------------------------------

def test_scenario_a_has_the_design_values():
    sc = load_scenario(SCENARIOS / "scenario_a.toml")
    assert sc.name == "scenario-a" and sc.path == str(SCENARIOS / "scenario_a.toml")
    assert sc.robot.name == "cbk-pan-planar-3dof" and Path(sc.robot.path).resolve() == ROBOT
    assert sc.duration == 30.0
    assert sc.start.sat_angle == 0.0
    assert sc.start.joints == pytest.approx(rad(96.2, -136.2, -20.0), rel=1e-15)
    assert sc.goal.tip_position == (1.2, -0.15)
    assert sc.goal.tip_angle == pytest.approx(math.radians(-60.0), rel=1e-15)
    assert sc.goal.sat_angle_range == pytest.approx(rad(-20.0, 20.0), rel=1e-15)
    assert sc.goal.position_tolerance == 0.05
    assert sc.goal.angle_tolerance == pytest.approx(math.radians(5.0), rel=1e-15)
    assert sc.margin == 0.02
    assert len(sc.obstacles) == 1
    (obstacle,) = sc.obstacles
    assert obstacle.center == (1.0, -0.15) and obstacle.size == (0.17, 0.17)
    assert obstacle.angle == pytest.approx(math.radians(45.0), rel=1e-15)
    assert sc.settings == PlannerSettings()


def test_scenario_b_has_the_design_values():
    sc = load_scenario(SCENARIOS / "scenario_b.toml")
    assert sc.name == "scenario-b" and sc.robot.name == "cbk-pan-planar-3dof"
    assert sc.duration == 30.0 and sc.margin == 0.02
    assert sc.start.sat_angle == 0.0
    assert sc.start.joints == pytest.approx(rad(-7.1, -91.4, 143.5), rel=1e-15)
    assert sc.goal.tip_position == (0.7, 0.28)
    assert sc.goal.tip_angle == pytest.approx(math.radians(120.0), rel=1e-15)
    assert sc.goal.sat_angle_range == pytest.approx(rad(-20.0, 20.0), rel=1e-15)
    expected = [((0.65, 0.1), (0.1, 0.15), 0.0), ((1.0, 0.4), (0.2, 0.2), 45.0),
                ((1.0, -0.6), (0.2, 0.2), 45.0), ((1.5, 0.0), (0.4, 0.2), 45.0)]
    assert len(sc.obstacles) == 4
    for obstacle, (center, size, angle) in zip(sc.obstacles, expected):
        assert obstacle.center == center and obstacle.size == size
        assert obstacle.angle == pytest.approx(math.radians(angle), abs=1e-15)


@pytest.mark.parametrize("which, tip, tip_angle_deg", [("scenario_a.toml", (0.85, -0.15), -60.0),
                                                       ("scenario_b.toml", (1.0, -0.25), 45.0)])
def test_start_configurations_put_the_tip_where_design_says(which, tip, tip_angle_deg):
    """The geometry was solved from the paper's start tips, to about +-2 cm (docs/design.md)."""
    sc = load_scenario(SCENARIOS / which)
    r_sys = system_com(sc.robot, sc.start.sat_angle, sc.start.joints)     # r_s(0) = 0
    position, angle = tip_pose(sc.robot, sc.start.sat_angle, sc.start.joints, r_sys)
    assert np.hypot(*(position - tip)) < 0.03
    assert math.degrees(angle) == pytest.approx(tip_angle_deg, abs=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("which, robot, links", [("scenario_c.toml", "servicer-planar-4dof", 4),
                                                  ("scenario_d.toml", "servicer-planar-5dof", 5)])
def test_the_redundant_arm_scenarios_are_reachable_and_not_trivial(which, robot, links):
    """Scenarios C and D (issue 13): a valid start, potential end positions at every sampled final
    satellite angle of the range, and no straight joint-space line from the start to any of them
    free of collision (checked at 100 points each; a line found colliding does collide)."""
    from planner.kinematics import satellite_angles
    from planner.model import load_model
    from planner.search.pep import find_peps
    from planner.validity.reference import CollisionChecker

    sc = load_scenario(SCENARIOS / which)
    assert sc.robot.name == robot and sc.robot.n == links
    assert sc.goal.sat_angle_range == pytest.approx(rad(-20.0, 20.0), rel=1e-15) and len(sc.obstacles) >= 3
    model = load_model(sc.robot.path)
    q0 = np.array(sc.start.joints)
    com = model.system_com(sc.start.sat_angle, q0)
    checker = CollisionChecker(sc.robot, sc.obstacles, sc.margin)
    assert checker.valid_configurations(model, np.array([sc.start.sat_angle]), q0[None, :], com)[0]
    found = find_peps(model, sc, checker, com, sc.settings)
    assert found.summary.angles_with_peps == found.summary.angles_sampled == 41 and len(found.nodes) > 100
    s = np.linspace(0.0, 1.0, 100)[:, None]
    for pep in found.nodes:
        q = q0 + s * (pep[1:links + 1] - q0)
        sat = satellite_angles(model, sc.start.sat_angle, q)
        assert not checker.valid_configurations(model, sat, q, com).all()


def test_scenario_is_frozen():
    sc = load_scenario(SCENARIOS / "scenario_a.toml")
    with pytest.raises(dataclasses.FrozenInstanceError):
        sc.duration = 10.0              # type: ignore[misc]


def test_planner_table_sets_settings(tmp_path):
    path = scenario_copy(tmp_path, ("[collision]", '[planner]\nplanner = "rrt-pvm"\niterations = 500\n'
                                                   'seed = 7\ndt = 1\n\n[collision]'))
    s = load_scenario(path).settings
    assert (s.planner, s.iterations, s.seed, s.dt) == ("rrt-pvm", 500, 7, 1.0)
    assert isinstance(s.dt, float)
    assert s.g1 == PlannerSettings().g1


def test_obstacles_are_optional(tmp_path):
    text = (SCENARIOS / "scenario_a.toml").read_text()
    path = scenario_copy(tmp_path, text=text[:text.index("[[obstacles]]")])
    assert load_scenario(path).obstacles == ()


# --- bad scenario files ---------------------------------------------------------------------------

CASES = {
    # unknown keys
    "unknown root key": ([("duration = 30.0", "duration = 30.0\ntimeout = 5")], "timeout",
                         ["unknown key", "allowed here: collision, duration, goal, name, obstacles, planner, "
                          "robot, start"]),
    "unknown start key": ([("joints_deg = [", "joints = [1, 2, 3]\njoints_deg = [")], "start.joints",
                          ["unknown key", "joints_deg"]),
    "unknown goal key": ([("tip_angle_deg = -60.0", "tip_angle_deg = -60.0\ntip_angle = -1.0")], "goal.tip_angle",
                         ["unknown key"]),
    "unknown collision key": ([("margin = 0.02", "margin = 0.02\nmargins = 0.02")], "collision.margins",
                              ["unknown key"]),
    "unknown obstacle key": ([("angle_deg = 45.0", "angle_deg = 45.0\nrotation = 45.0")], "obstacles[0].rotation",
                             ["unknown key", "angle_deg"]),
    # missing keys and tables
    "missing name": ([('name = "scenario-a"\n', "")], "name", ["missing"]),
    "missing robot": ([('robot = "../robots/cbk_pan_planar_3dof.toml"\n', "")], "robot", ["missing"]),
    "missing duration": ([("duration = 30.0\n", "")], "duration", ["missing", "a positive number"]),
    "missing joints": ([("joints_deg = [96.2, -136.2, -20.0]\n", "")], "start.joints_deg",
                       ["missing", "a list of 3 numbers"]),
    "missing goal position": ([("tip_position = [1.2, -0.15]\n", "")], "goal.tip_position", ["missing"]),
    "missing angle range": ([("satellite_angle_range_deg = [-20.0, 20.0]\n", "")],
                            "goal.satellite_angle_range_deg", ["missing"]),
    "missing collision table": ([("[collision]\nmargin = 0.02\n", "")], "collision", ["missing", "a table"]),
    "missing obstacle center": ([("center = [1.0, -0.15]\n", "")], "obstacles[0].center", ["missing"]),
    # wrong types
    "duration a string": ([("duration = 30.0", 'duration = "30 s"')], "duration", ["a positive number", "'30 s'"]),
    "start not a table": ([("[start]", "[[start]]")], "start", ["a table"]),
    "obstacles a table": ([("[[obstacles]]", "[obstacles]")], "obstacles", ["a non-empty array of tables"]),
    "robot not a string": ([('robot = "../robots/cbk_pan_planar_3dof.toml"', "robot = 3")], "robot",
                           ["a non-empty string"]),
    # non-positive values
    "zero duration": ([("duration = 30.0", "duration = 0.0")], "duration", ["a positive number, got 0.0"]),
    "negative duration": ([("duration = 30.0", "duration = -30.0")], "duration", ["a positive number"]),
    "negative margin": ([("margin = 0.02", "margin = -0.02")], "collision.margin", ["a non-negative number"]),
    "zero obstacle side": ([("size = [0.17, 0.17]", "size = [0.17, 0.0]")], "obstacles[0].size", ["> 0"]),
    "zero position tolerance": ([("position_tolerance = 0.05", "position_tolerance = 0.0")],
                                "goal.position_tolerance", ["a positive number"]),
    "negative angle tolerance": ([("angle_tolerance_deg = 5.0", "angle_tolerance_deg = -5.0")],
                                 "goal.angle_tolerance_deg", ["a positive number"]),
    # limits with min >= max
    "angle range reversed": ([("satellite_angle_range_deg = [-20.0, 20.0]",
                               "satellite_angle_range_deg = [20.0, -20.0]")],
                             "goal.satellite_angle_range_deg", ["min < max"]),
    "angle range empty": ([("satellite_angle_range_deg = [-20.0, 20.0]", "satellite_angle_range_deg = [5.0, 5.0]")],
                          "goal.satellite_angle_range_deg", ["min < max"]),
    # start outside the joint limits
    "start above the upper limit": ([("joints_deg = [96.2, -136.2, -20.0]", "joints_deg = [96.2, -136.2, 170.0]")],
                                    "start.joints_deg[2]", ["inside the joint limits [-160, 160] deg", "got 170"]),
    "start below the lower limit": ([("joints_deg = [96.2, -136.2, -20.0]", "joints_deg = [96.2, -160.5, -20.0]")],
                                    "start.joints_deg[1]", ["inside the joint limits", "got -160.5"]),
    # wrong vector lengths
    "two joints for three links": ([("joints_deg = [96.2, -136.2, -20.0]", "joints_deg = [96.2, -136.2]")],
                                   "start.joints_deg", ["a list of 3 numbers"]),
    "four joints for three links": ([("joints_deg = [96.2, -136.2, -20.0]", "joints_deg = [96.2, -136.2, 0, 0]")],
                                    "start.joints_deg", ["a list of 3 numbers"]),
    "goal position in 3-D": ([("tip_position = [1.2, -0.15]", "tip_position = [1.2, -0.15, 0.0]")],
                             "goal.tip_position", ["a list of 2 numbers"]),
    "obstacle center of one number": ([("center = [1.0, -0.15]", "center = [1.0]")], "obstacles[0].center",
                                      ["a list of 2 numbers"]),
    # goals out of reach
    "goal far away": ([("tip_position = [1.2, -0.15]", "tip_position = [3.0, -0.15]")], "goal.tip_position",
                      ["a point the arm can reach"]),
    "goal behind the satellite": ([("tip_position = [1.2, -0.15]", "tip_position = [-2.5, 0.0]")],
                                  "goal.tip_position", ["a point the arm can reach"]),
    # the robot file
    "robot file missing": ([('robot = "../robots/cbk_pan_planar_3dof.toml"', 'robot = "../robots/nope.toml"')],
                           "robot", ["a robot file path relative to the scenario", "nope.toml does not exist"]),
    "robot path absolute but missing": ([('robot = "../robots/cbk_pan_planar_3dof.toml"', 'robot = "/no/robot.toml"')],
                                        "robot", ["/no/robot.toml does not exist"]),
    # planner settings in the file
    "unknown setting": ([("[collision]", "[planner]\niteratons = 5\n\n[collision]")], "planner.iteratons",
                        ["unknown key", "iterations", "seed", "planner"]),
    "setting of the wrong type": ([("[collision]", "[planner]\niterations = 1.5\n\n[collision]")],
                                  "planner.iterations", ["an integer, got 1.5"]),
    "float setting given a string": ([("[collision]", '[planner]\ndt = "fast"\n\n[collision]')], "planner.dt",
                                     ["a number, got 'fast'"]),
    "boolean for an integer": ([("[collision]", "[planner]\nseed = true\n\n[collision]")], "planner.seed",
                               ["an integer"]),
    "unknown planner": ([("[collision]", '[planner]\nplanner = "rrt"\n\n[collision]')], "planner.planner",
                        ["one of " + ", ".join(planner_names()), "'rrt'"]),
    "zero iterations": ([("[collision]", "[planner]\niterations = 0\n\n[collision]")], "planner.iterations",
                        ["a positive value"]),
    "negative seed": ([("[collision]", "[planner]\nseed = -1\n\n[collision]")], "planner.seed", [">= 0"]),
    "too few smoothing points": ([("[collision]", "[planner]\nsmooth_points = 2\n\n[collision]")],
                                 "planner.smooth_points", ["at least 3"]),
    "planner not a table": ([("duration = 30.0", "duration = 30.0\nplanner = \"birrt-pvm\"")], "planner",
                            ["a table"]),
}


@pytest.mark.parametrize("case", CASES, ids=list(CASES))
def test_bad_scenario_file(tmp_path, case):
    edits, key, expected = CASES[case]
    path = scenario_copy(tmp_path, *edits)
    assert_spec_error(lambda: load_scenario(path), path, key, *expected)


def test_a_bad_robot_file_is_reported_against_the_robot_file(tmp_path):
    path = scenario_copy(tmp_path, robot_edits=[("mass = 2.5", "mass = 0.0")])
    robot_path = path.parent / "../robots" / ROBOT.name
    assert_spec_error(lambda: load_scenario(path), robot_path, "links[0].mass", "a positive number")


def test_start_limits_come_from_the_robot_file(tmp_path):
    path = scenario_copy(tmp_path, robot_edits=[("joint_limits_deg = [-160.0, 160.0]",
                                                 "joint_limits_deg = [-90.0, 90.0]")])
    assert_spec_error(lambda: load_scenario(path), path, "start.joints_deg[0]",
                      "inside the joint limits [-90, 90] deg", "got 96.2")


def test_missing_scenario_file(tmp_path):
    path = tmp_path / "scenario.toml"
    assert_spec_error(lambda: load_scenario(path), path, "<file>", "a readable TOML file")


def test_scenario_that_is_not_toml(tmp_path):
    path = tmp_path / "scenario.yaml"
    path.write_text("name: scenario-a\nstart:\n  joints_deg: [96.2, -136.2, -20.0]\n")
    assert_spec_error(lambda: load_scenario(path), path, "<file>", "valid TOML")


# --- --set overrides ------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def scenario_a():
    return load_scenario(SCENARIOS / "scenario_a.toml")


def test_overrides_apply(scenario_a):
    sc = apply_overrides(scenario_a, ["iterations=500", "planner=rrt-pvm", "planner.seed=7", "dt=1",
                                      'torque_scaling="none"'])
    s = sc.settings
    assert (s.iterations, s.planner, s.seed, s.dt, s.torque_scaling) == (500, "rrt-pvm", 7, 1.0, "none")
    assert scenario_a.settings == PlannerSettings()       # the original is unchanged
    assert dataclasses.replace(sc, settings=scenario_a.settings) == scenario_a


OVERRIDE_CASES = {
    "unknown setting": (["iteratons=5"], "planner.iteratons", ["unknown key", "iterations"]),
    "not an assignment": (["iterations"], "iterations", ["key=value"]),
    "empty key": (["=5"], "=5", ["key=value"]),
    "integer given a float": (["iterations=1e4"], "planner.iterations", ["an integer, got 10000.0"]),
    "integer given a word": (["iterations=many"], "planner.iterations", ["an integer, got 'many'"]),
    "number given a boolean": (["g1=true"], "planner.g1", ["a number, got True"]),
    "number not finite": (["dt=inf"], "planner.dt", ["a number"]),
    "unknown planner": (["planner=birrt"], "planner.planner", ["one of birrt-pvm, birrt-torque, rrt-pvm"]),
    "unknown torque scaling": (["torque_scaling=mass"], "planner.torque_scaling", ["'none' or 'inertia'"]),
    "unknown PVM arithmetic": (["pvm_arithmetic=simd"], "planner.pvm_arithmetic", ["'scalar' or 'lanes', got 'simd'"]),
    "negative value": (["g1=-1"], "planner.g1", ["a positive value"]),
    "negative seed": (["seed=-3"], "planner.seed", [">= 0"]),
    "negative sweeps": (["smooth_sweeps=-1"], "planner.smooth_sweeps", ["0 or more"]),
}


@pytest.mark.parametrize("case", OVERRIDE_CASES, ids=list(OVERRIDE_CASES))
def test_bad_override(scenario_a, case):
    assignments, key, expected = OVERRIDE_CASES[case]
    assert_spec_error(lambda: apply_overrides(scenario_a, assignments), "--set", key, *expected)


def test_override_errors_name_their_source(scenario_a):
    assert_spec_error(lambda: apply_overrides(scenario_a, ["seed=x"], source="plan()"), "plan()", "planner.seed",
                      "an integer")


# --- the reach check --------------------------------------------------------------------------------

def _rot(a):
    return np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])


def _bodies(robot, sat_angle, q, r_s):
    """Tip, tip angle and link CoMs for the satellite CoM at r_s (docs/design.md)."""
    joint, phi, coms = r_s + _rot(sat_angle) @ np.array(robot.satellite.mount), sat_angle, []
    for qi, link in zip(q, robot.links):
        phi += qi
        coms.append(joint + _rot(phi) @ np.array(link.com))
        joint = joint + _rot(phi) @ np.array([link.length, 0.0])
    return joint, phi, coms


def system_com(robot, sat_angle, q):
    """The system CoM when the satellite CoM is at the origin (the start pose)."""
    _, _, coms = _bodies(robot, sat_angle, q, np.zeros(2))
    return sum(link.mass * c for link, c in zip(robot.links, coms)) / robot.total_mass


def tip_pose(robot, sat_angle, q, r_sys):
    """Tip position and angle with the satellite placed by the CoM reconstruction (Eq. 15)."""
    r_s = r_sys - system_com(robot, sat_angle, q)     # system_com at r_s = 0 is Σ m_i (r_i − r_s) / M
    position, angle, _ = _bodies(robot, sat_angle, q, r_s)
    return position, angle


# A legal but extreme robot: a 1 kg satellite holding a 50 kg payload whose CoM lies beyond the
# last link's end and off its axis (|c_3| = 0.47 m > l_3 = 0.349 m; robot files reject a CoM more
# than a link length from the link's midpoint), so the satellite swings far.  A bound that assumed
# |c_i| <= l_i would reject reachable goals of this robot.
HEAVY_PAYLOAD = [("mass = 58.0", "mass = 1.0"), ("mass = 1.5", "mass = 50.0"), ("com = [0.17, 0.0]",
                                                                                "com = [0.45, 0.15]")]


@pytest.mark.parametrize("robot_edits", [(), HEAVY_PAYLOAD], ids=["shipped robot", "heavy payload"])
def test_reach_check_accepts_every_reachable_goal(tmp_path, robot_edits):
    """Goals computed from random configurations, and from the stretched arm, all load."""
    rng = np.random.default_rng(11)
    path = scenario_copy(tmp_path, robot_edits=robot_edits)
    robot = load_robot(tmp_path / "robots" / ROBOT.name)
    start = np.radians([96.2, -136.2, -20.0])
    r_sys = system_com(robot, 0.0, start)
    limit = math.radians(160.0)
    configs = [(math.radians(49.3), np.radians([-73.7, -146.9, -154.7]))]
    configs += [(a, np.zeros(3)) for a in np.linspace(-math.pi, math.pi, 13)]          # arm stretched
    configs += [(rng.uniform(-math.pi, math.pi), rng.uniform(-limit, limit, 3)) for _ in range(30)]
    text = path.read_text()
    for sat_angle, q in configs:
        position, angle = tip_pose(robot, sat_angle, q, r_sys)
        x, y, angle_deg = float(position[0]), float(position[1]), math.degrees(angle)
        path.write_text(_edit(text, [("tip_position = [1.2, -0.15]", f"tip_position = [{x!r}, {y!r}]"),
                                     ("tip_angle_deg = -60.0", f"tip_angle_deg = {angle_deg!r}")]))
        sc = load_scenario(path)        # must not raise
        assert sc.goal.tip_position == pytest.approx(tuple(position), rel=1e-15)


def test_reach_check_rejects_a_goal_just_beyond_the_bound(tmp_path):
    """The bound is wrist distance <= l1 + l2 + |mount| + 2 * shift, about 1.465 m for the shipped
    robot (the arm's true reach is shorter): a wrist 1.5 m out along x is rejected."""
    l3 = 0.349
    path = scenario_copy(tmp_path, ("tip_position = [1.2, -0.15]", f"tip_position = [{1.5 + l3!r}, 0.0]"),
                         ("tip_angle_deg = -60.0", "tip_angle_deg = 0.0"))
    assert_spec_error(lambda: load_scenario(path), path, "goal.tip_position", "a point the arm can reach",
                      "wrist would be 1.500 m")
