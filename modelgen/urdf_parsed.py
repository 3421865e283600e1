"""What the spatial robot loader (:mod:`modelgen.urdf`) reads of a URDF, and the user cache that
keeps it by the file's bytes.

Importing yourdfpy takes 0.4-1.3 s (it imports trimesh and networkx, which the loader never uses):
more than the rest of a spatial command's start.  So a successful parse is kept, as JSON, in
``$XDG_CACHE_HOME/spacerrt/urdf/<sha256>.json``: the hash of :data:`CACHE_VERSION`, yourdfpy's
version and the file's bytes.  A kept parse that cannot be read is parsed again; a cache that
cannot be written is no error.  The numbers are kept as yourdfpy gave them (JSON writes a float's
shortest round-trip form), so the loader's checks and results are the same either way.
"""
from __future__ import annotations

import dataclasses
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


def cache_file(data: bytes) -> Path:
    """Where the parse of a URDF with these bytes is kept."""
    from importlib.metadata import version

    from .build import user_cache_root
    key = hashlib.sha256(f"{CACHE_VERSION} {version('yourdfpy')}\n".encode() + data).hexdigest()
    return user_cache_root().parent / "urdf" / f"{key}.json"


def kept_parse(data: bytes):
    """(links, joints) kept for these bytes, or None (none kept, or not readable)."""
    try:
        kept = json.loads(cache_file(data).read_text())
        links = {}
        for k in kept["links"]:
            inertial = None if k["inertial"] is None else UrdfInertial(**k["inertial"])
            links[k["name"]] = UrdfLink(k["name"], inertial, bool(k["has_geometry"]))
        joints = [UrdfJoint(j["name"], j["type"], j["parent"], j["child"], np.array(j["origin"], dtype=float),
                            np.array(j["axis"], dtype=float), None if j["limit"] is None else UrdfLimit(**j["limit"]),
                            bool(j["mimic"])) for j in kept["joints"]]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return links, joints


def keep_parse(data: bytes, links: dict, joints: list) -> None:
    """Keep a successful parse (best effort: written atomically, or not at all)."""
    try:
        text = json.dumps({
            "links": [{"name": k.name, "has_geometry": k.has_geometry,
                       "inertial": None if k.inertial is None else dataclasses.asdict(k.inertial)}
                      for k in links.values()],
            "joints": [{"name": j.name, "type": j.type, "parent": j.parent, "child": j.child,
                        "origin": j.origin.tolist(), "axis": j.axis.tolist(), "mimic": j.mimic,
                        "limit": None if j.limit is None else dataclasses.asdict(j.limit)} for j in joints]})
        target = cache_file(data)
        target.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile("w", dir=target.parent, suffix=".tmp", delete=False) as fh:
            fh.write(text)
        os.replace(fh.name, target)
    except (OSError, TypeError, ValueError):
        return
