"""What the spatial robot loader (:mod:`modelgen.urdf`) reads of a URDF, and the user cache that
keeps it by the file's bytes.

Importing yourdfpy takes 0.4-1.3 s (it imports trimesh and networkx, which the loader never uses):
more than the rest of a spatial command's start.  So a successful parse is kept, as JSON, in
``$XDG_CACHE_HOME/spacerrt/urdf/<sha256>.json``: the hash of :data:`CACHE_VERSION`, yourdfpy's
version, this parse code's and the file's bytes.  A kept parse that cannot be read, or is not what
a parse keeps (an edited file), is parsed again and replaced; a cache that cannot be written is
no error.  The numbers are kept as yourdfpy gave them (JSON writes a float's
shortest round-trip form), so the loader's checks and results are the same either way.
"""
from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["CACHE_VERSION", "UrdfLimit", "UrdfInertial", "UrdfLink", "UrdfJoint", "kept_parse", "keep_parse",
           "plain"]

CACHE_VERSION = 1           # the layout of a kept parse; part of its file name


@dataclass(frozen=True)
class UrdfLimit:
    lower: float | None
    upper: float | None
    effort: float | None
    velocity: float | None


@dataclass(frozen=True)
class UrdfInertial:
    mass: Any                   # as yourdfpy parsed them; the loader checks them
    inertia: Any                # 3x3
    origin: Any                 # 4x4 or None


@dataclass(frozen=True)
class UrdfLink:
    name: str
    inertial: UrdfInertial | None
    has_geometry: bool          # <visual> or <collision> elements (ignored, with a notice)


@dataclass
class UrdfJoint:
    name: str
    type: str
    parent: str
    child: str
    origin: np.ndarray          # 4x4
    axis: np.ndarray
    limit: UrdfLimit | None
    mimic: bool                 # a <mimic> element


def plain(value):
    """yourdfpy's numbers (floats, arrays) as a float or nested lists; None stays."""
    if value is None:
        return None
    array = np.asarray(value, dtype=float)
    return array.tolist() if array.ndim else float(array)


@functools.lru_cache(maxsize=1)
def _code_key() -> str:
    """The parse's own code (this module and the loader, which converts yourdfpy's objects): a
    kept parse is only read by the code that kept it."""
    here = Path(__file__).resolve().parent
    return hashlib.sha256(b"".join((here / name).read_bytes() for name in ("urdf.py", "urdf_parsed.py"))).hexdigest()


def cache_file(data: bytes) -> Path | None:
    """Where the parse of a URDF with these bytes is kept (None without yourdfpy's metadata)."""
    from importlib.metadata import PackageNotFoundError, version

    from .build import user_cache_root
    try:
        parser = version("yourdfpy")
    except PackageNotFoundError:
        return None
    key = hashlib.sha256(f"{CACHE_VERSION} {parser} {_code_key()}\n".encode() + data).hexdigest()
    return user_cache_root().parent / "urdf" / f"{key}.json"


def _number(x) -> bool:
    return type(x) in (int, float)


def _numbers(x, shape) -> bool:
    """A nested list of numbers of this shape (a tuple of lengths)."""
    if not shape:
        return _number(x)
    return type(x) is list and len(x) == shape[0] and all(_numbers(v, shape[1:]) for v in x)


def _link(k) -> UrdfLink:
    inertial = k["inertial"]
    if inertial is not None:
        mass = inertial.get("mass")
        if set(inertial) != {"mass", "inertia", "origin"} or not (mass is None or _number(mass)):
            raise ValueError("inertial")
        if not (inertial["inertia"] is None or _numbers(inertial["inertia"], (3, 3))):
            raise ValueError("inertia")
        if not (inertial["origin"] is None or _numbers(inertial["origin"], (4, 4))):
            raise ValueError("inertial origin")
        inertial = UrdfInertial(**inertial)
    if set(k) != {"name", "inertial", "has_geometry"} or type(k["name"]) is not str \
            or type(k["has_geometry"]) is not bool:
        raise ValueError("link")
    return UrdfLink(k["name"], inertial, k["has_geometry"])


def _joint(j) -> UrdfJoint:
    keys = {"name", "type", "parent", "child", "origin", "axis", "limit", "mimic"}
    if set(j) != keys or any(type(j[k]) is not str for k in ("name", "type", "parent", "child")) \
            or type(j["mimic"]) is not bool or not _numbers(j["origin"], (4, 4)) or not _numbers(j["axis"], (3,)):
        raise ValueError("joint")
    limit = j["limit"]
    if limit is not None and (set(limit) != {"lower", "upper", "effort", "velocity"}
                              or not all(v is None or _number(v) for v in limit.values())):
        raise ValueError("limit")
    origin = np.array(j["origin"], dtype=float)
    if not np.all(np.isfinite(origin)):
        raise ValueError("origin")
    return UrdfJoint(j["name"], j["type"], j["parent"], j["child"], origin, np.array(j["axis"], dtype=float),
                     None if limit is None else UrdfLimit(**limit), j["mimic"])


def kept_parse(data: bytes):
    """(links, joints) kept for these bytes, or None: none kept, or one that is not what a parse
    keeps (unreadable, edited: names, types, shapes and the tree's rules are checked), which is
    then parsed again and replaced."""
    target = cache_file(data)
    if target is None:
        return None
    try:
        kept = json.loads(target.read_text())
        links = {}
        for k in kept["links"]:
            link = _link(k)
            if link.name in links:
                raise ValueError("link name")
            links[link.name] = link
        joints = [_joint(j) for j in kept["joints"]]
        children = [j.child for j in joints]
        if set(kept) != {"links", "joints"} or len(set(children)) != len(children) \
                or len({j.name for j in joints}) != len(joints) \
                or any(j.parent not in links or j.child not in links for j in joints):
            raise ValueError("tree")
    except (OSError, ValueError, KeyError, TypeError, AttributeError, RecursionError):
        return None
    return links, joints


def keep_parse(data: bytes, links: dict, joints: list) -> None:
    """Keep a successful parse (best effort: written atomically, or not at all, leaving nothing)."""
    target, partial = cache_file(data), None
    if target is None:
        return
    try:
        text = json.dumps({
            "links": [{"name": k.name, "has_geometry": k.has_geometry,
                       "inertial": None if k.inertial is None else dataclasses.asdict(k.inertial)}
                      for k in links.values()],
            "joints": [{"name": j.name, "type": j.type, "parent": j.parent, "child": j.child,
                        "origin": j.origin.tolist(), "axis": j.axis.tolist(), "mimic": j.mimic,
                        "limit": None if j.limit is None else dataclasses.asdict(j.limit)} for j in joints]})
        target.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile("w", dir=target.parent, suffix=".tmp", delete=False) as fh:
            partial = fh.name
            fh.write(text)
        os.replace(partial, target)
        partial = None
    except (OSError, TypeError, ValueError):
        pass
    finally:
        if partial is not None:
            try:
                os.unlink(partial)
            except OSError:
                pass
