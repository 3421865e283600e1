"""Scenario files: start, goal, obstacles and planner settings, loaded into frozen dataclasses."""
from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar

from modelgen.spec import Robot, SpecError, TableReader, check_name, is_finite_number, load_robot, read_toml, shown

from .registry import DEFAULT_PLANNER, planner_names

__all__ = ["Obstacle", "Goal", "Start", "PlannerSettings", "Scenario", "load_scenario",
           "apply_overrides", "with_settings", "setting_help", "with_plan_arguments", "SPATIAL_PVM_ARITHMETIC"]


def _setting(default, doc: str):
    return field(default=default, metadata={"doc": doc})


@dataclass(frozen=True)
class Obstacle:
    center: tuple[float, float]
    size: tuple[float, float]     # full side lengths (m), before inflation
    angle: float                  # rad


@dataclass(frozen=True)
class Start:
    sat_angle: float              # rad
    joints: tuple[float, ...]     # rad


@dataclass(frozen=True)
class Goal:
    tip_position: tuple[float, float]
    tip_angle: float              # rad
    sat_angle_range: tuple[float, float]   # rad
    position_tolerance: float = 0.05       # m
    angle_tolerance: float = math.radians(5.0)   # rad


@dataclass(frozen=True)
class PlannerSettings:
    """Every planner setting; a scenario's [planner] table and --set override the defaults.
    Each field's metadata["doc"] says what it is (``spacerrt plan --help`` lists them)."""
    planner: str = _setting(DEFAULT_PLANNER, "the planner (planner.registry): " + ", ".join(planner_names()))
    iterations: int = _setting(10000, "main-loop iterations; each extends both trees")
    seed: int = _setting(1, "random seed (>= 0); the same seed gives the same result")
    dt: float = _setting(0.3, "s of dynamics per extension (RK4 substeps inside)")
    g1: float = _setting(0.5, "pseudo-velocity gain (1/s), Eq. 22")
    gu: float = _setting(1.5, "torque gain (1/s with inertia scaling, else N m s / rad), Eq. 24")
    torque_scaling: str = _setting("inertia", "'inertia': u = Gu H* (rate error); 'none': u = Gu (rate error), Eq. 24")
    pvm_arithmetic: str = _setting("lanes", "'lanes': the PVM extension in SIMD lanes, both trees' random-seed steps "
                                            "in one call (planar robots; a spatial robot's default and only value "
                                            "is 'scalar'); 'scalar': in the generated extend_pvm (the trees differ "
                                            "by rounding)")
    connect_every: int = _setting(5, "k: every k-th iteration a tree grows toward the other's closest node")
    connect_min_progress: float = _setting(1e-3, "a connection step's node is dropped unless it gets this fraction "
                                                 "closer to its target")
    batch: int = _setting(2048, "iterations per compiled call (and progress update); seeds do not depend "
                                "on it")
    joint_rate_bound: float = _setting(0.4, "rad/s, velocity bound of random samples")
    sat_rate_bound: float = _setting(0.05, "rad/s, satellite-rate bound of random samples")
    edge_resolution: float = _setting(0.02, "rad: largest joint step between collision-checked states")
    pep_angle_step_deg: float = _setting(1.0, "deg between sampled final satellite angles of the PEPs")
    pep_starts: int = _setting(24, "Newton starts per sampled satellite angle")
    smooth_points: int = _setting(200, "n_p, cosine-spaced points of the resampled path")
    smooth_window: int = _setting(10, "z of the shortcutting step")
    smooth_sweeps: int = _setting(20, "passes of the shortcutting step")
    smooth_rounding_sweeps: int = _setting(20, "Laplacian corner-rounding sweeps after shortcutting (0: none)")
    sample_rate: float = _setting(100.0, "Hz of trajectory.csv")
    torque_permutation_level: float = _setting(1.0, "fraction of max torque used by birrt-torque")
    refine_extra_margin: float = _setting(0.003, "m: clearance the refinement keeps beyond the margin (timing "
                                                "spline)")
    refine_screen_distance: float = _setting(0.1, "m: collision pairs farther than this are left out of the NLP")
    refine_max_iterations: int = _setting(200, "IPOPT iterations per refinement round")
    refine_max_points: int = _setting(200, "waypoints the refinement optimises (longer paths are resampled)")
    ompl_budget: float = _setting(10.0, "s: wall-clock budget of an OMPL planner's search, PEPs included")
    ompl_max_propagations: int = _setting(0, "an OMPL planner's search stops after this many propagations instead "
                                             "of at the budget (deterministic); 0: at the budget")

    ABSENT_MEANS: ClassVar[dict] = {"pvm_arithmetic": "scalar"}
    """Settings whose default is not what a report or campaign run written before the setting
    existed used: such a record is read with these values (every earlier PVM ran scalar)."""

    def replace(self, **changes) -> "PlannerSettings":
        return dataclasses.replace(self, **changes)


@dataclass(frozen=True)
class Scenario:
    """A loaded scenario file (docs/formats.md): the robot, the start, the goal, the obstacles.

    Parameters
    ----------
    name : str
        Its name (it names result folders).
    path : str
        The file it came from.
    robot : Robot
        The robot file it names.
    duration : float
        Execution time of the trajectory (s).
    start : Start
        Satellite angle and joint angles at the start (rad).
    goal : Goal
        Tip pose, satellite-angle range and tolerances.
    margin : float
        Collision margin (m): obstacles are inflated by it (the satellite box is not).
    obstacles : tuple of Obstacle
        Oriented rectangles.
    settings : PlannerSettings
        The planner settings (defaults, the file's [planner] table, overrides).
    """
    kind = "planar"                 # not a field: SpatialScenario says "spatial"
    name: str
    path: str
    robot: Robot
    duration: float
    start: Start
    goal: Goal
    margin: float
    obstacles: tuple[Obstacle, ...]
    settings: PlannerSettings = field(default_factory=PlannerSettings)


def settings_from_table(path, reader: TableReader, base: PlannerSettings) -> PlannerSettings:
    changes = {}
    for f in dataclasses.fields(PlannerSettings):
        if reader.has(f.name):
            changes[f.name] = _coerce_setting(path, reader.key(f.name), f, reader.raw(f.name, ""))
        else:
            reader.raw(f.name, "", default=None)    # absent but known: listed as allowed by done()
    reader.done()
    return _checked_settings(path, base.replace(**changes))


def _coerce_setting(path, key: str, f: dataclasses.Field, value):
    kind = type(getattr(PlannerSettings(), f.name))
    if kind is int and isinstance(value, int) and not isinstance(value, bool):
        return value
    if kind is float and is_finite_number(value):
        return float(value)
    if kind is str and isinstance(value, str):
        return value
    raise SpecError(path, key, f"{'an integer' if kind is int else 'a number' if kind is float else 'a string'}, "
                               f"got {shown(value)}")


def _checked_settings(path, s: PlannerSettings) -> PlannerSettings:
    if s.planner not in planner_names():
        raise SpecError(path, "planner.planner", f"one of {', '.join(planner_names())}, got {s.planner!r}")
    if s.torque_scaling not in ("none", "inertia"):
        raise SpecError(path, "planner.torque_scaling", f"'none' or 'inertia', got {s.torque_scaling!r}")
    if s.pvm_arithmetic not in ("scalar", "lanes"):
        raise SpecError(path, "planner.pvm_arithmetic", f"'scalar' or 'lanes', got {s.pvm_arithmetic!r}")
    positive = ["iterations", "dt", "g1", "gu", "connect_every", "batch", "joint_rate_bound", "sat_rate_bound",
                "edge_resolution", "pep_angle_step_deg", "pep_starts", "smooth_window", "sample_rate",
                "torque_permutation_level", "refine_screen_distance", "refine_max_iterations", "ompl_budget"]
    for name in positive:
        if getattr(s, name) <= 0:
            raise SpecError(path, f"planner.{name}", f"a positive value, got {getattr(s, name)!r}")
    if not 0 <= s.connect_min_progress < 1:
        raise SpecError(path, "planner.connect_min_progress", f"a fraction in [0, 1), got {s.connect_min_progress!r}")
    if s.smooth_points < 3:
        raise SpecError(path, "planner.smooth_points", f"at least 3, got {s.smooth_points}")
    if s.refine_max_points < 3:
        raise SpecError(path, "planner.refine_max_points", f"at least 3, got {s.refine_max_points}")
    if s.refine_extra_margin < 0:
        raise SpecError(path, "planner.refine_extra_margin", f"0 or more, got {s.refine_extra_margin!r}")
    if s.smooth_rounding_sweeps < 0:
        raise SpecError(path, "planner.smooth_rounding_sweeps", f"0 or more, got {s.smooth_rounding_sweeps}")
    if s.smooth_sweeps < 0:
        raise SpecError(path, "planner.smooth_sweeps", f"0 or more, got {s.smooth_sweeps}")
    if s.ompl_max_propagations < 0:
        raise SpecError(path, "planner.ompl_max_propagations", f"0 or more, got {s.ompl_max_propagations}")
    if s.seed < 0:              # numpy.random.default_rng takes non-negative seeds only
        raise SpecError(path, "planner.seed", f"an integer >= 0, got {s.seed}")
    return s


def apply_overrides(scenario: Scenario, assignments: list[str], source: str = "--set") -> Scenario:
    """Apply ``key=value`` planner-setting overrides (values parsed as TOML scalars)."""
    table = {}
    for item in assignments:
        key, sep, value = item.partition("=")
        key = key.strip().removeprefix("planner.")
        if not sep or not key:
            raise SpecError(source, item, "an assignment key=value, e.g. iterations=20000")
        try:
            table[key] = tomllib.loads(f"v = {value.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            table[key] = value.strip()       # a bare word: a string setting such as planner=rrt-pvm
        except ValueError:                   # an integer of more digits than Python converts
            raise SpecError(source, f"planner.{key}", "a number of at most 4300 digits") from None
    return with_settings(scenario, table, source)


def with_plan_arguments(scenario, iterations=None, seed=None, planner=None, settings=None, source="plan()"):
    """``scenario`` (planar or spatial) with plan()'s keyword overrides applied (None: keep)."""
    overrides = dict(settings or {})
    for key, value in (("iterations", iterations), ("seed", seed), ("planner", planner)):
        if value is not None:
            overrides[key] = value
    return with_settings(scenario, overrides, source) if overrides else scenario


def with_settings(scenario: Scenario, values: dict, source: str = "plan()") -> Scenario:
    """Override planner settings by name, type-checked like a scenario's [planner] table (and for
    the scenario's kind of robot, :func:`check_settings_for_robot`)."""
    reader = TableReader(source, dict(values), "planner")
    settings = settings_from_table(source, reader, scenario.settings)
    check_settings_for_robot(source, getattr(scenario, "kind", "planar"), settings)
    return dataclasses.replace(scenario, settings=settings)


SPATIAL_PVM_ARITHMETIC = "scalar"
"""A spatial robot's ``pvm_arithmetic``, its default and only value: its extension has no lane version."""


def check_settings_for_robot(path, kind: str, s: PlannerSettings) -> None:
    """SpecError for a setting the robot's kind ("planar" or "spatial") cannot honour: the PVM in
    SIMD lanes is the planar models' (modelgen/lanes.py); a spatial extension has no lane version."""
    if kind == "spatial" and s.pvm_arithmetic != SPATIAL_PVM_ARITHMETIC:
        raise SpecError(path, "planner.pvm_arithmetic", f"'scalar' for a spatial robot (its extension has no lane "
                                                        f"version); got {s.pvm_arithmetic!r}")


def load_scenario(path: Path | str) -> Scenario:
    """Load and check a scenario file.

    Parameters
    ----------
    path : str or Path
        The scenario TOML file; its ``robot`` key is a path relative to it.

    Returns
    -------
    Scenario
        The scenario with its robot, goal, obstacles and planner settings.

    Raises
    ------
    SpecError
        Anything wrong with the file, named by the file, the key and what was expected.
    """
    path = Path(path)
    root = TableReader(path, read_toml(path), "")
    name = check_name(path, "name", root.string("name"))       # it names result folders
    robot_rel = root.string("robot")
    robot_path = (path.parent / robot_rel)
    if robot_path.is_dir():
        raise SpecError(path, "robot", f"a robot file path relative to the scenario; {robot_path} is a folder")
    if not robot_path.is_file():
        raise SpecError(path, "robot", f"a robot file path relative to the scenario; {robot_path} does not exist")
    robot = load_robot(robot_path)
    duration = root.number("duration", positive=True)

    st = root.sub("start")
    start = Start(sat_angle=math.radians(st.number("satellite_angle_deg")),
                  joints=tuple(math.radians(v) for v in st.vector("joints_deg", robot.n)))
    st.done()
    for i, (qi, link) in enumerate(zip(start.joints, robot.links)):
        lo, hi = link.joint_limits
        if not lo <= qi <= hi:
            raise SpecError(path, f"start.joints_deg[{i}]",
                            f"a value inside the joint limits [{math.degrees(lo):g}, {math.degrees(hi):g}] deg "
                            f"of {robot.path}, got {math.degrees(qi):g}")

    g = root.sub("goal")
    lo, hi = g.interval("satellite_angle_range_deg")
    if lo < -180.0 or hi > 180.0:
        raise SpecError(path, "goal.satellite_angle_range_deg", f"a range within [-180, 180] deg, got {[lo, hi]}")
    goal = Goal(tip_position=g.vector("tip_position", 2), tip_angle=math.radians(g.number("tip_angle_deg")),
                sat_angle_range=(math.radians(lo), math.radians(hi)),
                position_tolerance=g.number("position_tolerance", positive=True, default=0.05),
                angle_tolerance=math.radians(g.number("angle_tolerance_deg", positive=True, default=5.0)))
    g.done()
    if goal.angle_tolerance > math.pi:
        raise SpecError(path, "goal.angle_tolerance_deg", f"at most 180 deg (an angle error is at most that), got "
                                                          f"{math.degrees(goal.angle_tolerance):g}")

    c = root.sub("collision")
    margin = c.number("margin", nonnegative=True)
    c.done()

    obstacles = []
    if root.has("obstacles"):
        for i, table in enumerate(root.table_list("obstacles")):
            t = TableReader(path, table, f"obstacles[{i}]")
            obstacles.append(Obstacle(center=t.vector("center", 2), size=t.vector("size", 2, positive=True),
                                      angle=math.radians(t.number("angle_deg", default=0.0))))
            t.done()
    else:
        root.raw("obstacles", "", default=None)

    settings = PlannerSettings()
    if root.has("planner"):
        settings = settings_from_table(path, root.sub("planner"), settings)
    else:
        root.raw("planner", "", default=None)
    root.done()

    scenario = Scenario(name=name, path=str(path), robot=robot, duration=duration, start=start, goal=goal,
                        margin=margin, obstacles=tuple(obstacles), settings=settings)
    _check_reach(path, scenario)
    return scenario


def _check_reach(path, sc: Scenario) -> None:
    """A necessary geometric condition on the goal; it never rejects a reachable goal.

    The wrist (joint n) is the tip minus the last link along the tip angle.  For every pose:
    |wrist − joint 1| <= l_1 + … + l_{n−1};  |joint 1 − r_s| = |mount|;  and, with the system
    CoM r_sys fixed, |r_s − r_sys| = |Σ m_i (r_i − r_s)| / M <= Σ m_i d_i / M =: shift, where
    d_i = |mount| + l_1 + … + l_{i−1} + |c_i| bounds |r_i − r_s| (|c_i| may exceed the rest of
    the arm, so it is not replaced by l_i).  r_s(0) = 0, so |r_sys| <= shift as well.
    """
    r = sc.robot
    mount = math.hypot(*r.satellite.mount)
    shift, to_joint = 0.0, mount
    for link in r.links:
        shift += link.mass * (to_joint + math.hypot(*link.com))
        to_joint += link.length
    shift /= r.total_mass
    reach = sum(link.length for link in r.links[:-1])
    bound = reach + mount + 2.0 * shift
    last = r.links[-1].length
    wx = sc.goal.tip_position[0] - last * math.cos(sc.goal.tip_angle)
    wy = sc.goal.tip_position[1] - last * math.sin(sc.goal.tip_angle)
    wrist = math.hypot(wx, wy)
    if wrist > bound * (1.0 + 1e-12):
        raise SpecError(path, "goal.tip_position",
                        f"a point the arm can reach with goal.tip_angle_deg: the wrist would be {wrist:.3f} m "
                        f"from the satellite's start position, beyond the arm's reach ({bound:.3f} m)")


def setting_help() -> str:
    """One line per planner setting: name, default and what it is (for ``--help``)."""
    return "\n".join(f"  {f.name} = {f.default!r}: {f.metadata['doc']}" for f in dataclasses.fields(PlannerSettings))
