"""modelgen.urdf_parsed: the spatial loader keeps what it read of a URDF in the user cache, by the
file's bytes; a robot loaded again is the same robot without importing yourdfpy; an unreadable kept
parse is parsed again, edited bytes are parsed again, a value JSON cannot hold is not kept."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from spatial_models import write_urdf_robot

from modelgen.spec import SpecError, load_robot
from modelgen.urdf_parsed import UrdfInertial, UrdfJoint, UrdfLimit, UrdfLink, cache_file, keep_parse, kept_parse

REPO = Path(__file__).resolve().parents[2]


def _cached_parses(cache):
    return sorted((Path(cache) / "spacerrt" / "urdf").glob("*.json"))


def test_a_parsed_urdf_is_kept_and_read_back_without_yourdfpy(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    toml = write_urdf_robot(tmp_path)
    first = load_robot(toml)
    kept = _cached_parses(tmp_path / "cache")
    assert len(kept) == 1
    monkeypatch.setitem(sys.modules, "yourdfpy", None)          # any import of it now fails
    assert load_robot(toml) == first
    kept[0].write_text("{not json")
    with pytest.raises(SpecError, match="yourdfpy installed"):  # parsed again: needs yourdfpy
        load_robot(toml)
    monkeypatch.delitem(sys.modules, "yourdfpy")
    assert load_robot(toml) == first and _cached_parses(tmp_path / "cache") == kept
    urdf = next(tmp_path.glob("*.urdf"))
    urdf.write_text(urdf.read_text() + "\n<!-- edited -->\n")
    again = load_robot(toml)
    assert len(_cached_parses(tmp_path / "cache")) == 2 and again.links == first.links


def test_the_reference_robots_load_the_same_from_a_kept_parse(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    for name in ("panda_servicer_7dof.toml", "ur5_servicer_6dof.toml"):
        fresh = load_robot(REPO / "params" / "robots" / name)
        assert load_robot(REPO / "params" / "robots" / name) == fresh
    assert len(_cached_parses(tmp_path / "cache")) == 2


def test_a_kept_parse_reads_back_equal_and_a_value_json_cannot_hold_is_not_kept(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    links = {"a": UrdfLink("a", UrdfInertial(1.5, np.eye(3).tolist(), None), True),
             "b": UrdfLink("b", None, False)}
    joints = [UrdfJoint("j", "revolute", "a", "b", np.eye(4), np.array([0.0, 0.0, 1.0]),
                        UrdfLimit(-1.0, 1.0, 0.1 + 0.2, None), False)]
    keep_parse(b"bytes", links, joints)
    back_links, back_joints = kept_parse(b"bytes")
    assert back_links == links and kept_parse(b"other bytes") is None
    (j,), (k,) = back_joints, joints
    assert (j.name, j.type, j.parent, j.child, j.limit, j.mimic) == (k.name, k.type, k.parent, k.child, k.limit,
                                                                      k.mimic)
    np.testing.assert_array_equal(j.origin, k.origin)
    assert j.limit.effort == 0.1 + 0.2                             # floats round-trip exactly
    odd = {"c": UrdfLink("c", UrdfInertial(object(), None, None), False)}
    keep_parse(b"odd", odd, [])
    assert kept_parse(b"odd") is None and not cache_file(b"odd").exists()
    assert not list(cache_file(b"odd").parent.glob("*.tmp"))      # nothing half written left behind


@pytest.mark.parametrize("edit", [
    lambda k: k["links"][1]["inertial"].update(mass="2.0"),
    lambda k: k["links"][1]["inertial"].update(mass=True),
    lambda k: k["links"][1]["inertial"].update(origin=np.eye(3).tolist()),
    lambda k: k["joints"][0].update(origin=[[float("nan")] * 4] * 4),
    lambda k: k["joints"][0].update(axis=[0.0, 1.0]),
    lambda k: k["joints"][0].update(mimic="false"),
    lambda k: k["joints"][0].update(parent="nosuch"),
    lambda k: next(j for j in k["joints"] if j["limit"])["limit"].update(lower="-2"),
    lambda k: k["joints"].append(dict(k["joints"][0])),
    lambda k: k.update(links="[" * 100000),          # nested too deep for the JSON reader
])
def test_an_edited_kept_parse_is_parsed_again_and_replaced(tmp_path, monkeypatch, edit):
    # What a parse keeps is checked when it is read back (names, types, shapes, finite frames,
    # the tree's rules): anything else is parsed again, and the kept file replaced.
    import json
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    toml = write_urdf_robot(tmp_path)
    first = load_robot(toml)
    (kept,) = _cached_parses(tmp_path / "cache")
    original = kept.read_text()
    content = json.loads(original)
    edit(content)
    kept.write_text(content["links"] if isinstance(content["links"], str) else json.dumps(content))
    assert kept_parse(next(tmp_path.glob("*.urdf")).read_bytes()) is None
    assert load_robot(toml) == first and kept.read_text() == original


def test_no_kept_parse_without_yourdfpys_metadata_and_nothing_left_when_it_cannot_be_written(tmp_path,
                                                                                            monkeypatch):
    import importlib.metadata
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    toml = write_urdf_robot(tmp_path)
    first = load_robot(toml)
    (kept,) = _cached_parses(tmp_path / "cache")
    kept.unlink()
    kept.mkdir()                                         # a folder where the file would go
    assert load_robot(toml) == first
    assert not list(kept.parent.glob("*.tmp"))
    real = importlib.metadata.version

    def version(name):
        if name == "yourdfpy":
            raise importlib.metadata.PackageNotFoundError(name)
        return real(name)
    monkeypatch.setattr(importlib.metadata, "version", version)
    assert load_robot(toml) == first
