"""``spacerrt plan`` on spatial scenario files: a plan writes its result folder (its figures by a
spatial plot worker where one can be forked) and exits 0; bad
spatial input exits 2 with one message naming the file, the key and what was expected, before
anything is written; a planner without a spatial search is refused by name."""
from __future__ import annotations

import json
from pathlib import Path

import pytest
from cli_helpers import refused

from planner.cli import main

# The repository's models are built first: a fresh clone's compile message is not the output under test.
pytestmark = pytest.mark.usefixtures("repository_models")
REPO = Path(__file__).resolve().parents[3]
HANDLE = REPO / "params" / "scenarios" / "spatial_handle.toml"


def _copy(tmp_path, old: str = "", new: str = "") -> Path:
    text = HANDLE.read_text().replace('robot = "../robots/panda_servicer_7dof.toml"',
                                      f'robot = "{(REPO / "params/robots/panda_servicer_7dof.toml").as_posix()}"')
    if old:
        assert old in text, old
        text = text.replace(old, new)
    path = tmp_path / "scenario.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("old, new, key", [
    ("tip_rpy_deg = [0.0, 90.0, 0.0]", "tip_rpy_deg = [0.0, 90.0]", "goal.tip_rpy_deg"),
    ("satellite_max_tilt_deg = 10.0", "satellite_max_tilt_deg = -1.0", "goal.satellite_max_tilt_deg"),
    ("size = [0.04, 0.9, 0.36]", "size = [0.04, 0.0, 0.36]", "obstacles[0].size"),
    ("joints_deg = [0.0, -30.0, 0.0, -120.0, 0.0, 90.0, 45.0]", "joints_deg = [0.0, -30.0, 0.0, -120.0, 0.0, 90.0]",
     "start.joints_deg"),
    ("joints_deg = [0.0, -30.0, 0.0, -120.0, 0.0, 90.0, 45.0]", "joints_deg = [0.0, -30.0, 0.0, 10.0, 0.0, 90.0, 45.0]",
     "start.joints_deg[3]"),
    ("tip_position = [0.97, 0.15, 0.95]", "tip_position = [3.0, 0.15, 0.95]", "goal.tip_position"),
    ("iterations = 4000", "iterations = 4000\nfoo = 1", "planner.foo"),
    ("iterations = 4000", 'iterations = 4000\npvm_arithmetic = "lanes"', "planner.pvm_arithmetic"),
], ids=["rpy length", "negative tilt", "zero size", "joint count", "joint limit", "unreachable", "unknown key",
        "PVM in lanes"])
def test_bad_spatial_scenarios_are_refused(tmp_path, capsys, monkeypatch, old, new, key):
    monkeypatch.chdir(tmp_path)
    path = _copy(tmp_path, old, new)
    refused(capsys, ["plan", path], str(path), key)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scenario.toml"]


def test_a_start_in_collision_is_refused(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = _copy(tmp_path, "[[obstacles]]                           # the panel",
                 "[[obstacles]]\ncenter = [0.6, 0.0, 1.2]\nradius = 0.1\n\n[[obstacles]]")
    refused(capsys, ["plan", path], "start.joints_deg", "collision-free start")


def test_a_planner_without_a_spatial_search_is_refused(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    refused(capsys, ["plan", _copy(tmp_path), "--planner", "rrt-pvm"], "planner.planner", "birrt-pvm")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scenario.toml"]


def test_pvm_in_lanes_is_refused_for_a_spatial_robot(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    refused(capsys, ["plan", _copy(tmp_path), "--set", "pvm_arithmetic=lanes"], "planner.pvm_arithmetic",
            "'scalar' for a spatial robot")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scenario.toml"]


@pytest.mark.slow
def test_a_spatial_plan_writes_its_folder(tmp_path, capsys, monkeypatch):
    from planner.plots.background import PlotWorker
    monkeypatch.chdir(tmp_path)
    asked = []
    # The command asks for a spatial plot worker; none is forked here (the figures are drawn in this
    # process, as they are where no worker can be: the worker's own tests fork one).
    monkeypatch.setattr(PlotWorker, "start", classmethod(lambda cls, **options: asked.append(options)))
    code = main(["plan", str(_copy(tmp_path)), "--iterations", "1000", "--seed", "3", "--out", "out"])
    out, _ = capsys.readouterr()
    assert code in (0, 3), out
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    assert (code == 0) == (report["status"] == "proper")
    assert "final tip error" in out and "full (6+n) check" in out
    # A slow free-floating motion uses a small part of the torque limits: three significant digits,
    # not three decimals (which printed 0.000).
    assert f"largest torque {report['max_torque_fraction']:.3g} x the limit" in out
    assert asked == [{"kind": "spatial"}]
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["report.json", "scene.png", "time_histories.png",
                                                                     "trajectory.csv"]
