"""Spatial scenario files: a spatial robot (a URDF arm on a 3-D satellite), its start, a 6-D tip goal
with the satellite's attitude constrained, boxes and spheres as obstacles (docs/formats.md).

Rotations follow URDF's convention, R = Rz(yaw) Ry(pitch) Rx(roll), in degrees where a key says
``_deg``; attitudes are unit quaternions (w, x, y, z), Hamilton, rotating satellite axes into
inertial axes.  Positions are inertial, with the origin at the satellite's CoM at the start.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from modelgen.spatial_spec import SpatialRobot, rpy_matrix
from modelgen.spec import SpecError, TableReader, check_name, load_robot, read_toml

from .scenario import (
    SPATIAL_PVM_ARITHMETIC,
    PlannerSettings,
    check_settings_for_robot,
    load_scenario,
    settings_from_table,
)
from .spatial.quaternion import quat_angle

__all__ = ["BoxObstacle", "SphereObstacle", "SpatialStart", "SpatialGoal", "SpatialScenario",
           "load_spatial_scenario", "load_any_scenario", "quaternion_from_matrix", "quaternion_angle"]


_SPATIAL_DEFAULTS = PlannerSettings(pvm_arithmetic=SPATIAL_PVM_ARITHMETIC)
"""A spatial scenario's settings before its [planner] table (frozen, so shared)."""


@dataclass(frozen=True)
class BoxObstacle:
    center: tuple[float, float, float]
    size: tuple[float, float, float]                # full side lengths (m), before inflation
    rotation: tuple[tuple[float, ...], ...]         # the box's axes in inertial axes (columns)


@dataclass(frozen=True)
class SphereObstacle:
    center: tuple[float, float, float]
    radius: float


@dataclass(frozen=True)
class SpatialStart:
    sat_quat: tuple[float, float, float, float]     # (w, x, y, z)
    joints: tuple[float, ...]                       # rad (m for a prismatic joint)


@dataclass(frozen=True)
class SpatialGoal:
    tip_position: tuple[float, float, float]        # m, inertial
    tip_quat: tuple[float, float, float, float]     # the tip frame's attitude
    position_tolerance: float = 0.05                # m
    angle_tolerance: float = math.radians(5.0)      # rad, geodesic angle between tip attitudes
    satellite_max_tilt: float = math.radians(15.0)  # rad, geodesic angle from the start attitude


@dataclass(frozen=True)
class SpatialScenario:
    """A loaded spatial scenario file.

    Parameters
    ----------
    name : str
        Its name (it names result folders).
    path : str
        The file it came from.
    robot : SpatialRobot
        The spatial robot file it names.
    duration : float
        Execution time of the trajectory (s).
    start : SpatialStart
        Satellite attitude and joint values at the start.
    goal : SpatialGoal
        Tip pose, tolerances and the satellite's largest tilt.
    margin : float
        Collision margin (m) around obstacles and the satellite's boxes.
    obstacles : tuple
        Boxes and spheres.
    settings : PlannerSettings
        The planner settings.
    """
    name: str
    path: str
    robot: SpatialRobot
    duration: float
    start: SpatialStart
    goal: SpatialGoal
    margin: float
    obstacles: tuple
    settings: PlannerSettings = _SPATIAL_DEFAULTS
    kind = "spatial"


def quaternion_from_matrix(m) -> np.ndarray:
    """The unit quaternion (w, x, y, z), w >= 0, of a rotation matrix (Shepperd's method)."""
    m = np.asarray(m, dtype=float)
    t = np.trace(m)
    cases = [t, m[0, 0], m[1, 1], m[2, 2]]
    k = int(np.argmax(cases))
    if k == 0:
        s = math.sqrt(1.0 + t) * 2
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    else:
        i, j, l = (k - 1, k % 3, (k + 1) % 3)
        s = math.sqrt(1.0 + m[i, i] - m[j, j] - m[l, l]) * 2
        q = [0.0, 0.0, 0.0, 0.0]
        q[0] = (m[l, j] - m[j, l]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (m[j, i] + m[i, j]) / s
        q[1 + l] = (m[l, i] + m[i, l]) / s
    q = np.array(q)
    q /= math.hypot(*q)
    return q if q[0] >= 0 else -q


def quaternion_angle(a, b) -> np.ndarray:
    """Geodesic angle (rad, in [0, π]) between attitudes a and b (..., 4)."""
    return quat_angle(a, b)


def _rotation(t: TableReader, name: str):
    rpy = t.vector(name, 3, default=(0.0, 0.0, 0.0))
    return rpy_matrix(np.radians(rpy))


def _obstacles(path, root: TableReader) -> tuple:
    if not root.has("obstacles"):
        root.raw("obstacles", "", default=None)
        return ()
    out = []
    for i, table in enumerate(root.table_list("obstacles")):
        t = TableReader(path, table, f"obstacles[{i}]")
        center = t.vector("center", 3)
        if t.has("radius"):
            out.append(SphereObstacle(center=center, radius=t.number("radius", positive=True)))
        elif t.has("size"):
            rot = _rotation(t, "rpy_deg")
            out.append(BoxObstacle(center=center, size=t.vector("size", 3, positive=True),
                                   rotation=tuple(tuple(float(x) for x in row) for row in rot)))
        else:
            raise SpecError(path, f"obstacles[{i}]", "a box (size, optional rpy_deg) or a sphere (radius)")
        t.done()
    return tuple(out)


def load_spatial_scenario(path: Path | str) -> SpatialScenario:
    """Load and check a spatial scenario file (its ``robot`` must be a spatial robot file).

    Parameters
    ----------
    path : str or Path
        The scenario TOML file.

    Returns
    -------
    SpatialScenario
        The scenario.

    Raises
    ------
    SpecError
        Anything wrong with the file, named by the file, the key and what was expected.
    """
    path = Path(path)
    root = TableReader(path, read_toml(path), "")
    name = check_name(path, "name", root.string("name"))
    robot_path = path.parent / root.string("robot")
    if not robot_path.is_file():
        raise SpecError(path, "robot", f"a robot file path relative to the scenario; {robot_path} does not exist")
    robot = load_robot(robot_path)
    if robot.kind != "spatial":
        raise SpecError(path, "robot", f"a spatial robot file (one with a urdf key) for a spatial scenario; "
                                       f"{robot_path} is a {robot.kind} robot")
    duration = root.number("duration", positive=True)
    st = root.sub("start")
    start = SpatialStart(sat_quat=tuple(quaternion_from_matrix(_rotation(st, "satellite_rpy_deg"))),
                         joints=tuple(math.radians(v) if link.joint_type == "revolute" else v
                                      for v, link in zip(st.vector("joints_deg", robot.n), robot.links)))
    st.done()
    for i, (qi, link) in enumerate(zip(start.joints, robot.links)):
        lo, hi = link.joint_limits
        if not lo <= qi <= hi:
            raise SpecError(path, f"start.joints_deg[{i}]", f"a value inside the limits of {link.joint} "
                                                            f"[{math.degrees(lo):g}, {math.degrees(hi):g}] deg")
    g = root.sub("goal")
    goal = SpatialGoal(tip_position=g.vector("tip_position", 3),
                       tip_quat=tuple(quaternion_from_matrix(_rotation(g, "tip_rpy_deg"))),
                       position_tolerance=g.number("position_tolerance", positive=True, default=0.05),
                       angle_tolerance=math.radians(g.number("angle_tolerance_deg", positive=True, default=5.0)),
                       satellite_max_tilt=math.radians(g.number("satellite_max_tilt_deg", positive=True,
                                                                default=15.0)))
    g.done()
    for key, value in (("angle_tolerance_deg", goal.angle_tolerance), ("satellite_max_tilt_deg",
                                                                       goal.satellite_max_tilt)):
        if value > math.pi:
            raise SpecError(path, f"goal.{key}", f"at most 180 deg, got {math.degrees(value):g}")
    c = root.sub("collision")
    margin = c.number("margin", nonnegative=True)
    c.done()
    obstacles = _obstacles(path, root)
    settings = settings_from_table(path, root.sub("planner"), _SPATIAL_DEFAULTS) if root.has("planner") \
        else (root.raw("planner", "", default=None), _SPATIAL_DEFAULTS)[1]
    check_settings_for_robot(path, "spatial", settings)
    root.done()
    return SpatialScenario(name=name, path=str(path), robot=robot, duration=duration, start=start, goal=goal,
                           margin=margin, obstacles=obstacles, settings=settings)


def load_any_scenario(path: Path | str):
    """A scenario file of either kind: :func:`load_spatial_scenario` if its robot file is a
    spatial one (it has a ``urdf`` key), else :func:`planner.scenario.load_scenario`.

    Parameters
    ----------
    path : str or Path
        The scenario TOML file.

    Returns
    -------
    Scenario or SpatialScenario
        The loaded scenario (its ``kind``, "planar" or "spatial", says which).

    Raises
    ------
    SpecError
        Anything wrong with the file, named by the file, the key and what was expected.
    """
    path = Path(path)
    table = read_toml(path)
    robot = table.get("robot") if isinstance(table, dict) else None
    if isinstance(robot, str) and (path.parent / robot).is_file():
        robot_table = read_toml(path.parent / robot)
        if isinstance(robot_table, dict) and "urdf" in robot_table:
            return load_spatial_scenario(path)
    return load_scenario(path)
