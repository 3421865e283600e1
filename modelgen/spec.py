"""Robot files: load a TOML robot description into frozen, validated dataclasses.

No SymPy here: the planner imports this module too.  Every user error is a
:class:`SpecError` naming the file, the key and what was expected.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

__all__ = ["SpecError", "Satellite", "Link", "Robot", "RobotNaming", "load_robot", "TableReader", "file_sha256",
           "read_toml", "is_finite_number", "shown", "check_name", "parameters_sha256", "parameter_changes",
           "MAX_PLANAR_JOINTS", "TURN"]

MAX_PLANAR_JOINTS = 10
"""The most joints a planar robot file may have: the generator's SymPy derivation expands the mass
matrix, and its C grows fast with the joints (measured: 10 links generate and compile in about a
minute, 15 links did not compile in 8 minutes, 30 links need gigabytes to generate)."""
TURN = 2.0 * math.pi + 1e-9
"""rad: the widest a revolute joint's limits may reach either way, planar or spatial (a full turn;
1e-9 for the degrees the files give)."""


class SpecError(ValueError):
    """A parameter file is wrong; the message names the file, the key and what was expected."""

    def __init__(self, path: Path | str, key: str, expected: str):
        self.path, self.key, self.expected = str(path), key, expected
        super().__init__(f"{path}: key '{key}': {expected}")

    def __reduce__(self):       # picklable (worker processes raise it to their parent)
        return type(self), (self.path, self.key, self.expected)


def is_finite_number(v: Any) -> bool:
    """An int or float (not a bool) that is finite as a float; TOML integers may be arbitrarily large."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return False
    try:
        return math.isfinite(v)
    except OverflowError:       # an integer too large for a float
        return False


def shown(v: Any, limit: int = 60) -> str:
    """repr(v) for an error message, shortened (a TOML integer may have thousands of digits)."""
    try:
        text = repr(v)
    except ValueError:          # int too large for repr (sys.set_int_max_str_digits)
        return "<an integer too large to print>"
    return text if len(text) <= limit else text[:limit - 3] + "..."


def file_sha256(path: Path | str) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def parameters_sha256(parameters: dict) -> str:
    """The hash of a robot's parameters (canonical JSON): the generated code's cache key, the same
    for two files that differ only in comments or layout."""
    text = json.dumps(parameters, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()


def read_toml(path: Path | str) -> dict[str, Any]:
    path = Path(path)
    if path.is_dir():
        raise SpecError(path, "<file>", "a TOML file; this is a folder")
    try:
        text = path.read_bytes()
    except OSError as exc:
        raise SpecError(path, "<file>", f"a readable TOML file ({exc.strerror})") from None
    try:
        return tomllib.loads(text.decode("utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(path, "<file>", f"valid TOML ({exc})") from None
    except UnicodeDecodeError as exc:
        raise SpecError(path, "<file>", f"a UTF-8 text file ({exc.reason} at byte {exc.start})") from None
    except ValueError:          # an integer of more digits than Python converts to int
        raise SpecError(path, "<file>", "valid TOML with numbers of at most 4300 digits") from None


class TableReader:
    """Reads one TOML table, type-checking each key and rejecting unknown ones.

    ``prefix`` is the dotted path of the table (``links[2]``), used in messages.
    Call :meth:`done` after the last read so that unknown keys are reported.
    """

    def __init__(self, path: Path | str, table: Any, prefix: str):
        self.path, self.prefix = path, prefix
        if not isinstance(table, dict):
            raise SpecError(path, prefix or "<root>", "a table")
        self.table, self.used = table, set()

    def key(self, name: str) -> str:
        return f"{self.prefix}.{name}" if self.prefix else name

    def has(self, name: str) -> bool:
        return name in self.table

    def raw(self, name: str, expected: str, default: Any = ...) -> Any:
        self.used.add(name)
        if name not in self.table:
            if default is ...:
                raise SpecError(self.path, self.key(name), f"missing; expected {expected}")
            return default
        return self.table[name]

    def number(self, name: str, *, positive=False, nonnegative=False, default: Any = ...) -> float:
        what = "a positive number" if positive else "a non-negative number" if nonnegative else "a number"
        v = self.raw(name, what, default)
        if v is None:
            return v
        if not is_finite_number(v):
            raise SpecError(self.path, self.key(name), f"{what}, got {shown(v)}")
        if (positive and v <= 0) or (nonnegative and v < 0):
            raise SpecError(self.path, self.key(name), f"{what}, got {shown(v)}")
        return float(v)

    def integer(self, name: str, *, minimum: int | None = None, default: Any = ...) -> int:
        what = "an integer" + (f" >= {minimum}" if minimum is not None else "")
        v = self.raw(name, what, default)
        if isinstance(v, bool) or not isinstance(v, int) or (minimum is not None and v < minimum):
            raise SpecError(self.path, self.key(name), f"{what}, got {shown(v)}")
        return v

    def string(self, name: str, default: Any = ...) -> str:
        v = self.raw(name, "a string", default)
        if not isinstance(v, str) or not v:
            raise SpecError(self.path, self.key(name), f"a non-empty string, got {shown(v)}")
        return v

    def vector(self, name: str, length: int | None = None, *, positive=False, default: Any = ...) -> tuple:
        what = (f"a list of {length} numbers" if length else "a non-empty list of numbers") + (
            " > 0" if positive else "")
        v = self.raw(name, what, default)
        if v is None:
            return v
        ok = isinstance(v, (list, tuple)) and (len(v) == length if length else len(v) > 0) and all(
            is_finite_number(x) for x in v)
        if not ok or (positive and any(x <= 0 for x in v)):
            raise SpecError(self.path, self.key(name), f"{what}, got {shown(v)}")
        return tuple(float(x) for x in v)

    def interval(self, name: str, default: Any = ...) -> tuple[float, float]:
        lo_hi = self.vector(name, 2, default=default)
        if lo_hi is not None and not lo_hi[0] < lo_hi[1]:
            raise SpecError(self.path, self.key(name), f"[min, max] with min < max, got {list(lo_hi)}")
        return lo_hi

    def table_list(self, name: str) -> list:
        v = self.raw(name, "an array of tables")
        if not isinstance(v, list) or not v or not all(isinstance(t, dict) for t in v):
            raise SpecError(self.path, self.key(name), "a non-empty array of tables ([[...]])")
        return v

    def sub(self, name: str, default: Any = ...) -> "TableReader":
        return TableReader(self.path, self.raw(name, "a table", default), self.key(name))

    def done(self) -> None:
        unknown = sorted(set(self.table) - self.used)
        if unknown:
            allowed = ", ".join(sorted(self.used))
            raise SpecError(self.path, self.key(unknown[0]), f"unknown key; allowed here: {allowed}")


@dataclass(frozen=True)
class Satellite:
    mass: float
    inertia: float          # about the plane normal, through the satellite CoM (kg m^2)
    size: tuple[float, float]   # collision box, centred on the CoM (m)
    mount: tuple[float, float]  # joint 1 in the satellite frame (m)


@dataclass(frozen=True)
class Link:
    mass: float
    inertia: float          # about the link CoM (kg m^2)
    length: float           # joint i to joint i+1 (or to the tip)
    com: tuple[float, float]    # CoM in the link frame (x along the link)
    joint_limits: tuple[float, float]   # rad
    max_torque: float       # N m


class RobotNaming:
    """What every robot kind derives from its name and links (shared by the planar and spatial ones)."""

    @property
    def n(self) -> int:
        return len(self.links)

    @property
    def c_name(self) -> str:
        """The robot's name as a C identifier prefix."""
        return "".join(c if c.isalnum() else "_" for c in self.name)


@dataclass(frozen=True)
class Robot(RobotNaming):
    """A planar robot file: the satellite and its serial chain of revolute joints."""
    kind: ClassVar[str] = "planar"
    name: str
    satellite: Satellite
    links: tuple[Link, ...]
    path: str               # the file it came from
    sha256: str             # of its parameters (parameters_sha256): the generated code's cache key

    @property
    def total_mass(self) -> float:
        return self.satellite.mass + sum(link.mass for link in self.links)

    def parameters(self) -> dict:
        """Every number the generator folds in, flat (the manifest stores it, so a rebuild can say
        which parameter changed): ``satellite.mass``, ``links[1].com``, ..."""
        out = {"name": self.name, "kind": self.kind}
        out.update({f"satellite.{k}": _plain(v) for k, v in dataclasses.asdict(self.satellite).items()})
        for i, link in enumerate(self.links):
            out.update({f"links[{i}].{k}": _plain(v) for k, v in dataclasses.asdict(link).items()})
        return out


def parameter_changes(old: dict[str, Any], new: dict[str, Any]) -> list[str]:
    """What differs between two robots' ``parameters()`` dicts (planar or spatial), one line per
    key, e.g. ``links[link3].mass 2.5 -> 2.6`` (the rebuild message of a re-identified robot)."""
    lines = []
    for key in sorted(set(old) | set(new)):
        a, b = old.get(key, "(none)"), new.get(key, "(none)")
        if a != b:
            lines.append(f"{key} {_short(a)} -> {_short(b)}")
    return lines


def _short(v) -> str:
    if isinstance(v, float):
        return f"{v:.10g}"
    if isinstance(v, list):
        return "[" + ", ".join(_short(x) for x in v) + "]"
    return str(v)


def _plain(v):
    return list(v) if isinstance(v, tuple) else v


def check_name(path, key: str, name: str) -> str:
    """A name that becomes a folder (generated/, results/) and, for robots, the prefix of C
    identifiers: ASCII letters, digits, '-' and '_', starting with a letter (so no path separator,
    no leading dot)."""
    if not (name[0].isascii() and name[0].isalpha()) or not all(
            c.isascii() and (c.isalnum() or c in "-_") for c in name) or len(name) > 100:
        raise SpecError(path, key, f"at most 100 ASCII letters, digits, '-' and '_', starting with a letter, "
                                   f"got {shown(name)}")
    return name


def load_robot(path: Path | str):
    """Load and check a robot file (see docs/formats.md); every problem is a SpecError.

    A planar :class:`Robot`, or a :class:`modelgen.spatial_spec.SpatialRobot` if the file has a ``urdf`` key.
    """
    path = Path(path)
    table = read_toml(path)
    if isinstance(table, dict) and "urdf" in table:
        from .urdf import load_spatial_robot  # yourdfpy only for spatial robot files
        return load_spatial_robot(path, table)
    root = TableReader(path, table, "")
    name = check_name(path, "name", root.string("name"))
    s = root.sub("satellite")
    sat = Satellite(mass=s.number("mass", positive=True), inertia=s.number("inertia", positive=True),
                    size=s.vector("size", 2, positive=True), mount=s.vector("mount", 2))
    s.done()
    links = []
    for i, table in enumerate(root.table_list("links")):
        t = TableReader(path, table, f"links[{i}]")
        lo, hi = t.interval("joint_limits_deg")
        links.append(Link(mass=t.number("mass", positive=True), inertia=t.number("inertia", positive=True),
                          length=t.number("length", positive=True), com=t.vector("com", 2),
                          joint_limits=(math.radians(lo), math.radians(hi)),
                          max_torque=t.number("max_torque", positive=True)))
        t.done()
    root.done()
    if len(links) > MAX_PLANAR_JOINTS:
        raise SpecError(path, "links", f"at most {MAX_PLANAR_JOINTS} links (the generator's limit for planar "
                                       f"robots, docs/design.md), got {len(links)}")
    _check_physical(path, sat, links)
    robot = Robot(name=name, satellite=sat, links=tuple(links), path=str(path), sha256="")
    return dataclasses.replace(robot, sha256=parameters_sha256(robot.parameters()))


MASS_RATIO = 1e6
"""How many times heavier than the others a body (satellite or the whole arm) may be."""


RANGES = {"mass": (1e-6, 1e9), "length": (1e-6, 1e3), "size": (1e-6, 1e3), "inertia": (1e-18, 1e15),
          "max_torque": (1e-9, 1e9)}
"""Absolute ranges (SI units) of robot-file quantities; positions (mount, CoM) within ±1e3 m."""


def _check_ranges(path, sat: Satellite, links: list[Link]) -> None:
    items = [("satellite", sat)] + [(f"links[{i}]", link) for i, link in enumerate(links)]
    for prefix, body in items:
        for name, (lo, hi) in RANGES.items():
            values = getattr(body, name, None)
            for v in (values if isinstance(values, tuple) else () if values is None else (values,)):
                if not lo <= v <= hi:
                    raise SpecError(path, f"{prefix}.{name}", f"a value in [{lo:g}, {hi:g}], got {v:g}")
        for name in ("mount", "com"):
            for v in getattr(body, name, ()):
                if abs(v) > 1e3:
                    raise SpecError(path, f"{prefix}.{name}", f"coordinates within ±1000 m, got {v:g}")


def _check_physical(path, sat: Satellite, links: list[Link]) -> None:
    """Parameters inside physically sensible ranges relative to each other (not limits of the
    physics, limits of what such a file can mean; far outside them the model's numbers are
    dominated by rounding)."""
    _check_ranges(path, sat, links)
    arm = sum(link.mass for link in links)
    if not arm / MASS_RATIO <= sat.mass <= arm * MASS_RATIO:
        raise SpecError(path, "satellite.mass", f"a mass within {MASS_RATIO:g} times the arm's ({arm:g} kg), "
                                                f"got {sat.mass:g}")
    diagonal2 = sat.size[0] ** 2 + sat.size[1] ** 2
    if not 1e-9 <= sat.inertia / (sat.mass * diagonal2) <= 1e3:
        raise SpecError(path, "satellite.inertia", f"an inertia between 1e-9 and 1000 times mass x (box diagonal)^2 "
                                                   f"= {sat.mass * diagonal2:.4g} kg m^2, got {sat.inertia:g}")
    if math.hypot(*sat.mount) > 10 * math.sqrt(diagonal2):
        raise SpecError(path, "satellite.mount", f"a mount within 10 box diagonals of the satellite CoM, got "
                                                 f"{list(sat.mount)}")
    for i, link in enumerate(links):
        if not sat.mass / MASS_RATIO <= link.mass:
            raise SpecError(path, f"links[{i}].mass", f"a mass at least the satellite's / {MASS_RATIO:g}, got "
                                                      f"{link.mass:g}")
        if not 1e-9 <= link.inertia / (link.mass * link.length ** 2) <= 1e3:
            raise SpecError(path, f"links[{i}].inertia", f"an inertia between 1e-9 and 1000 times mass x length^2 = "
                                                         f"{link.mass * link.length ** 2:.4g} kg m^2, got "
                                                         f"{link.inertia:g}")
        if math.hypot(link.com[0] - link.length / 2, link.com[1]) > link.length:
            raise SpecError(path, f"links[{i}].com", f"a CoM within one link length ({link.length:g} m) of the "
                                                     f"link's midpoint, got {list(link.com)}")
        lo, hi = link.joint_limits
        if lo < -TURN or hi > TURN:
            raise SpecError(path, f"links[{i}].joint_limits_deg", f"limits within [-360, 360] deg, got "
                                                                  f"[{math.degrees(lo):g}, {math.degrees(hi):g}]")
