"""Spatial robot files: a TOML file that names a URDF arm and describes the satellite it flies on.

No SymPy or CasADi here (the planner imports this module too).  The URDF is parsed with
``yourdfpy`` (only for a URDF not parsed before: modelgen.urdf_parsed); meshes are never loaded.  Every
user error is a :class:`~modelgen.spec.SpecError` naming the file (the TOML or the URDF), the
key or element, and what was expected.

What the loader makes of a URDF
-------------------------------
* The system is the subtree below ``base_link`` (default: the URDF's root).  Links upstream of
  ``base_link`` (a ``world`` link, a mobile base) are not part of it.
* The moving joints (``revolute``, ``continuous``, ``prismatic``) of that subtree must form one
  chain from ``base_link`` to ``tip_link`` (default: the child of the deepest moving joint).
  A moving joint off that chain is a branch and an error; fixed side branches (tool frames,
  sensors, a massless ``world``) are fine.
* Every link is carried by the last moving joint on its path from ``base_link``: its inertia is
  merged into that body (a "body" is the child link of a moving joint plus every link fixed to
  it).  Links with no moving joint on their path ride with the satellite: their mass and inertia
  join the satellite's.
* A body frame is its joint's frame (URDF: the child link's frame).  Fixed joints between two
  moving joints are folded into the origin of the second one.
* Inertial parameters come from ``<inertial>`` (a link without one is massless; a moving body
  that ends up with no mass at all is an error, since the joint-space inertia would be singular).
  Joint limits and torque limits come from ``<limit>``, overridable per joint in the TOML
  (``[joints.NAME]``: ``limits_deg`` or, for a prismatic joint, ``limits``; ``max_torque``); a
  ``continuous`` joint needs a ``limits_deg`` override.

Rotation convention: every ``rpy`` (URDF and TOML) is R = Rz(yaw) Ry(pitch) Rx(roll).
"""
from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from .spatial_spec import (
    DEFAULT_CAPSULE_RADIUS,
    MOVING_JOINTS,
    SatelliteBox,
    SpatialBody,
    SpatialLink,
    SpatialRobot,
    SpatialSatellite,
    URDFNotice,
    inertia_problem,
    merge_inertials,
    rpy_matrix,
    tuple3,
    tuple33,
)
from .spec import TURN, SpecError, TableReader, check_name, read_toml, shown
from .urdf_parsed import UrdfInertial, UrdfJoint, UrdfLimit, UrdfLink, keep_parse, kept_parse, plain

__all__ = ["load_spatial_robot"]



# ----------------------------------------------------------------------------------------------
# The TOML side.


def _matrix33(t: TableReader, name: str, *, default: Any = ...) -> np.ndarray:
    """A 3x3 symmetric positive definite matrix, or a 3-vector meaning its diagonal."""
    v = t.raw(name, "a 3-vector (diagonal) or a 3x3 matrix", default)
    ok = isinstance(v, list) and (
        (len(v) == 3 and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)) or
        (len(v) == 3 and all(isinstance(r, list) and len(r) == 3 and all(
            isinstance(x, (int, float)) and not isinstance(x, bool) for x in r) for r in v)))
    if not ok:
        raise SpecError(t.path, t.key(name), f"a 3-vector (diagonal) or a 3x3 matrix of numbers, got {shown(v)}")
    m = np.diag(np.asarray(v, dtype=float)) if not isinstance(v[0], list) else np.asarray(v, dtype=float)
    why = inertia_problem(m)
    if why:
        raise SpecError(t.path, t.key(name), f"a physical inertia matrix ({why}), got {shown(v)}")
    return m


def _box(t: TableReader) -> SatelliteBox:
    rpy = t.vector("rpy_deg", 3, default=[0.0, 0.0, 0.0])
    box = SatelliteBox(center=t.vector("center", 3), size=t.vector("size", 3, positive=True),
                       rotation=tuple33(rpy_matrix(np.radians(rpy))), rpy_deg=tuple(float(x) for x in rpy))
    t.done()
    return box


# ----------------------------------------------------------------------------------------------
# The URDF side.

def _parse_urdf(path: Path):
    """(links {name: UrdfLink}, joints [UrdfJoint]); XML and reference errors as SpecError.  A file
    parsed before (the same bytes, the same yourdfpy) is read from the user cache."""
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise SpecError(path, "<file>", f"a readable URDF file ({exc})") from None
    kept = kept_parse(data)
    if kept is not None:
        return kept
    links, joints = _parse_with_yourdfpy(path)
    keep_parse(data, links, joints)
    return links, joints


def _parse_with_yourdfpy(path: Path):
    try:
        import yourdfpy
        from lxml import etree
    except ImportError as exc:      # pragma: no cover - a broken install
        raise SpecError(path, "<file>", f"the URDF parser yourdfpy installed ({exc})") from None
    try:
        root = etree.parse(str(path), etree.XMLParser(remove_blank_text=True)).getroot()
    except OSError as exc:
        raise SpecError(path, "<file>", f"a readable URDF file ({exc})") from None
    except etree.XMLSyntaxError as exc:
        raise SpecError(path, "<file>", f"well-formed XML ({exc})") from None
    if root.tag != "robot":
        raise SpecError(path, f"<{root.tag}>", "a <robot> root element")
    # Elements yourdfpy would read with a KeyError or AttributeError: check them first.
    for tag in ("link", "joint"):
        for k, el in enumerate(root.findall(tag)):
            if not el.get("name"):
                raise SpecError(path, f"{tag}[{k}]", "a 'name' attribute")
    for el in root.findall("joint"):
        for part in ("parent", "child"):
            sub = el.find(part)
            if sub is None or not sub.get("link"):
                raise SpecError(path, f"joint[{el.get('name')}]/{part}", f"a <{part} link=\"...\"/> element")
    try:
        urdf = yourdfpy.URDF.load(str(path), build_scene_graph=False, build_collision_scene_graph=False,
                                  load_meshes=False, load_collision_meshes=False)
    except (ValueError, KeyError, AttributeError, TypeError) as exc:
        raise SpecError(path, "<file>", f"a URDF that yourdfpy can read ({type(exc).__name__}: {exc})") from None
    links = {}
    for link in urdf.robot.links:
        if link.name in links:
            raise SpecError(path, f"link[{link.name}]", "a unique link name")
        inertial = link.inertial
        if inertial is not None:
            try:
                inertial = UrdfInertial(inertial.mass, plain(inertial.inertia), plain(inertial.origin))
            except (TypeError, ValueError):          # left as parsed: _inertial names the element
                inertial = UrdfInertial(inertial.mass, inertial.inertia, inertial.origin)
        links[link.name] = UrdfLink(link.name, inertial, bool(link.visuals or link.collisions))
    joints, children = [], set()
    for j in urdf.robot.joints:
        where = f"joint[{j.name}]"
        for part in (j.parent, j.child):
            if part not in links:
                raise SpecError(path, where, f"parent and child naming links of the URDF, got {part!r}")
        if j.child in children:
            raise SpecError(path, where, f"link {j.child!r} as the child of one joint only (a tree)")
        children.add(j.child)
        origin = np.eye(4) if j.origin is None else np.asarray(j.origin, dtype=float)
        if not np.all(np.isfinite(origin)):
            raise SpecError(path, f"{where}/origin", "finite xyz and rpy")
        axis = np.asarray(j.axis if j.axis is not None else [1.0, 0.0, 0.0], dtype=float)
        limit = None if j.limit is None else UrdfLimit(*(None if v is None else float(v) for v in (
            j.limit.lower, j.limit.upper, j.limit.effort, j.limit.velocity)))
        joints.append(UrdfJoint(j.name, j.type, j.parent, j.child, origin, axis, limit, j.mimic is not None))
    names = [j.name for j in joints]
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise SpecError(path, f"joint[{dup}]", "a unique joint name")
    return links, joints


def _inertial(path: Path, link) -> tuple[float, np.ndarray, np.ndarray] | None:
    """(mass, com, inertia about the com in link axes) of a link's <inertial>, or None."""
    inertial = link.inertial
    where = f"link[{link.name}]/inertial"
    if inertial is None:
        return None
    if inertial.mass is None:
        raise SpecError(path, f"{where}/mass", "a <mass value=\"...\"/> element")
    mass = float(inertial.mass)
    if not math.isfinite(mass) or mass < 0:
        raise SpecError(path, f"{where}/mass", f"a non-negative mass in kg, got {inertial.mass!r}")
    if inertial.inertia is None:
        raise SpecError(path, f"{where}/inertia", "an <inertia ixx=... iyy=... izz=.../> element")
    try:
        inertia = np.asarray(inertial.inertia, dtype=float).reshape(3, 3)
    except ValueError:
        raise SpecError(path, f"{where}/inertia", "numbers ixx, ixy, ixz, iyy, iyz, izz") from None
    origin = np.eye(4) if inertial.origin is None else np.asarray(inertial.origin, dtype=float)
    rot = origin[:3, :3]
    inertia = rot @ inertia @ rot.T
    inertia = 0.5 * (inertia + inertia.T)
    why = inertia_problem(inertia, allow_zero=True)
    if why or (mass == 0 and np.abs(inertia).max() > 0):
        raise SpecError(path, f"{where}/inertia", f"a physical inertia ({why or 'zero for a zero mass'})")
    return mass, origin[:3, 3].copy(), inertia


def _joint_override(root: TableReader, names: set[str]) -> dict[str, TableReader]:
    out = {}
    if root.has("joints"):
        joints = root.sub("joints")
        for name in list(joints.table):
            if name not in names:
                raise SpecError(root.path, joints.key(name),
                                f"the name of a moving joint of the chain ({', '.join(sorted(names))})")
            out[name] = joints.sub(name)
        joints.done()
    return out


def load_spatial_robot(path: Path | str, table: dict | None = None) -> SpatialRobot:
    """Load a spatial robot file (a TOML with a ``urdf`` key) and the URDF it names."""
    path = Path(path)
    root = TableReader(path, read_toml(path) if table is None else table, "")
    name = check_name(path, "name", root.string("name"))
    urdf_rel = root.string("urdf")
    urdf_path = (path.parent / urdf_rel)
    if not urdf_path.is_file():
        raise SpecError(path, "urdf", f"a URDF file (relative to the robot file), not found: {urdf_path}")
    links, joints = _parse_urdf(urdf_path)
    notices = []
    if any(link.has_geometry for link in links.values()):
        notices.append(f"{urdf_path}: <visual> and <collision> geometry (meshes) ignored; "
                       f"collision capsules come from the robot file")

    by_child = {j.child: j for j in joints}
    kids: dict[str, list[UrdfJoint]] = {name_: [] for name_ in links}
    for j in joints:
        kids[j.parent].append(j)
    roots = [n_ for n_ in links if n_ not in by_child]
    if len(roots) != 1:
        raise SpecError(urdf_path, "<robot>", f"one root link (a tree), found {len(roots)}: {roots[:5]}")
    base_link = root.string("base_link", default=roots[0])
    if base_link not in links:
        raise SpecError(path, "base_link", f"a link of {urdf_path.name}, got {shown(base_link)}")

    # Moving joints of the subtree below base_link, and every link's path to it.
    parent_path: dict[str, list[UrdfJoint]] = {base_link: []}
    order = [base_link]
    for link_name in order:
        for j in kids[link_name]:
            parent_path[j.child] = parent_path[link_name] + [j]
            order.append(j.child)
    for j in joints:
        if j.child in parent_path:
            where = f"joint[{j.name}]"
            if j.type not in MOVING_JOINTS + ("fixed",):
                raise SpecError(urdf_path, where, f"type revolute, continuous, prismatic or fixed, got {j.type!r}")
            if j.type != "fixed" and j.mimic:
                raise SpecError(urdf_path, f"{where}/mimic", "no <mimic> (coupled joints are not supported)")
    moving = [j for link_name in order[1:] for j in [by_child[link_name]] if j.type in MOVING_JOINTS]
    if root.has("tip_link"):
        tip_link = root.string("tip_link")
        if tip_link not in parent_path:
            raise SpecError(path, "tip_link", f"a link below base_link {base_link!r} in {urdf_path.name}, "
                                              f"got {shown(tip_link)}")
        chain = [j for j in parent_path[tip_link] if j.type in MOVING_JOINTS]
    else:
        if not moving:
            raise SpecError(urdf_path, "<robot>", f"a moving joint below base_link {base_link!r}")
        deepest = max(moving, key=lambda j: len(parent_path[j.child]))
        chain = [j for j in parent_path[deepest.child] if j.type in MOVING_JOINTS]
        tip_link = deepest.child
    chain_names = {j.name for j in chain}
    for j in moving:
        if j.name not in chain_names:
            raise SpecError(urdf_path, f"joint[{j.name}]",
                            f"no moving joint off the chain {base_link} -> {tip_link} (a branch); "
                            f"make it fixed or choose base_link / tip_link")
    if not chain:
        raise SpecError(path, "tip_link", f"a link with a moving joint between base_link {base_link!r} and it")

    overrides = _joint_override(root, chain_names)
    default_radius = root.number("capsule_radius", positive=True, default=DEFAULT_CAPSULE_RADIUS)
    capsules = {}
    if root.has("capsules"):
        ct = root.sub("capsules")
        body_names = {j.child for j in chain}
        for link_name in list(ct.table):
            if link_name not in body_names:
                raise SpecError(path, ct.key(link_name),
                                f"the name of a link moved by a joint of the chain ({', '.join(sorted(body_names))})")
            capsules[link_name] = ct.number(link_name, positive=True)
        ct.done()
    tip_offset = root.vector("tip_offset", 3, default=[0.0, 0.0, 0.0])

    # Satellite.
    s = root.sub("satellite")
    sat_mass = s.number("mass", positive=True)
    sat_inertia = _matrix33(s, "inertia")
    size = s.vector("size", 3, positive=True)
    mount_pos = s.vector("mount_position", 3)
    mount_rpy = s.vector("mount_rpy_deg", 3, default=[0.0, 0.0, 0.0])
    boxes = []
    if s.has("boxes"):
        boxes = [_box(TableReader(path, t, f"satellite.boxes[{k}]")) for k, t in enumerate(s.table_list("boxes"))]
    s.done()

    # Which body carries each link, and the link frame in that body's frame.
    owner: dict[str, int] = {}
    in_owner: dict[str, np.ndarray] = {}
    chain_index = {j.name: k for k, j in enumerate(chain)}
    for link_name in order:
        owner_k, pose = 0, np.eye(4)
        for j in parent_path[link_name]:
            if j.type in MOVING_JOINTS:
                owner_k, pose = chain_index[j.name] + 1, np.eye(4)
            else:
                pose = pose @ j.origin
        owner[link_name], in_owner[link_name] = owner_k, pose
    parts: list[list] = [[] for _ in range(len(chain) + 1)]
    merged: list[list[str]] = [[] for _ in range(len(chain) + 1)]
    for link_name in order:
        got = _inertial(urdf_path, links[link_name])
        if got is None:
            continue
        mass, com, inertia = got
        pose = in_owner[link_name]
        rot = pose[:3, :3]
        parts[owner[link_name]].append((mass, pose[:3, :3] @ com + pose[:3, 3], rot @ inertia @ rot.T))
        merged[owner[link_name]].append(link_name)

    def body(k):
        m, c, i = merge_inertials(parts[k])
        return SpatialBody(mass=float(m), com=tuple3(c), inertia=tuple33(i), merged=tuple(merged[k]))

    out_links = []
    for k, j in enumerate(chain):
        where = f"joint[{j.name}]"
        b = body(k + 1)
        if b.mass <= 0:
            raise SpecError(urdf_path, f"link[{j.child}]/inertial",
                            f"an <inertial> with mass > 0 on {j.child} or a link fixed to it: the body moved "
                            f"by {j.name} has no mass, which makes the joint-space inertia singular")
        norm = float(np.linalg.norm(j.axis))
        if not math.isfinite(norm) or norm < 1e-9:
            raise SpecError(urdf_path, f"{where}/axis", f"a non-zero axis xyz, got {list(j.axis)}")
        axis = j.axis / norm
        # The joint frame in the parent body's frame: fixed joints since the previous moving one.
        parent_pose = in_owner[j.parent]
        origin = parent_pose @ j.origin
        ov = overrides.get(j.name)
        kind = "prismatic" if j.type == "prismatic" else "revolute"
        limits, source = None, None
        if ov is not None:
            key = "limits" if kind == "prismatic" else "limits_deg"
            other = "limits_deg" if kind == "prismatic" else "limits"
            if ov.has(other):
                raise SpecError(path, ov.key(other), f"'{key}' for a {j.type} joint")
            lim = ov.interval(key, default=None)
            if lim is not None:
                limits = lim if kind == "prismatic" else (math.radians(lim[0]), math.radians(lim[1]))
                source = (path, ov.key(key))
            max_torque = ov.number("max_torque", positive=True, default=None)
            ov.done()
        else:
            max_torque = None
        lim_el = j.limit
        if limits is None:
            if j.type == "continuous":
                raise SpecError(path, f"joints.{j.name}.limits_deg",
                                f"joint limits for continuous joint {j.name} of {urdf_path.name} "
                                f"(a [joints.{j.name}] table with limits_deg = [min, max])")
            lo = None if lim_el is None else lim_el.lower
            hi = None if lim_el is None else lim_el.upper
            if lo is None or hi is None or not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise SpecError(urdf_path, f"{where}/limit",
                                f"<limit lower=... upper=...> with lower < upper (or limits in the robot "
                                f"file's [joints.{j.name}]), got lower={lo}, upper={hi}")
            limits, source = (float(lo), float(hi)), (urdf_path, f"{where}/limit")
        if kind == "revolute" and not -TURN <= limits[0] < limits[1] <= TURN:
            raise SpecError(*source, f"revolute joint limits within [-360, 360] deg, got "
                                     f"[{math.degrees(limits[0]):g}, {math.degrees(limits[1]):g}] deg")
        if max_torque is None:
            effort = None if lim_el is None else lim_el.effort
            if effort is None or not math.isfinite(effort) or effort <= 0:
                raise SpecError(urdf_path, f"{where}/limit",
                                f"<limit effort=...> > 0 (or max_torque in the robot file's "
                                f"[joints.{j.name}]), got effort={effort}")
            max_torque = float(effort)
        out_links.append(SpatialLink(
            name=j.child, joint=j.name, joint_type=kind, axis=tuple3(axis),
            origin_position=tuple3(origin[:3, 3]), origin_rotation=tuple33(origin[:3, :3]), body=b,
            joint_limits=(float(limits[0]), float(limits[1])), max_torque=float(max_torque),
            capsule_radius=float(capsules.get(j.child, default_radius))))

    tip_pose = in_owner[tip_link]
    if owner[tip_link] != len(chain):
        raise SpecError(path, "tip_link", f"a link at or after the last moving joint {chain[-1].name}")
    tip_position = tip_pose[:3, :3] @ np.asarray(tip_offset) + tip_pose[:3, 3]
    satellite = SpatialSatellite(
        mass=sat_mass, inertia=tuple33(sat_inertia), size=size, mount_position=mount_pos,
        mount_rotation=tuple33(rpy_matrix(np.radians(mount_rpy))), mount_rpy_deg=mount_rpy,
        boxes=tuple(boxes), base=body(0))
    root.done()
    for note in notices:
        warnings.warn(note, URDFNotice, stacklevel=2)
    return SpatialRobot(name=name, path=str(path), urdf_path=str(urdf_path), base_link=base_link,
                        tip_link=tip_link, satellite=satellite, links=tuple(out_links),
                        tip_position=tuple3(tip_position), tip_rotation=tuple33(tip_pose[:3, :3]),
                        tip_offset=tuple(float(x) for x in tip_offset), notices=tuple(notices))
