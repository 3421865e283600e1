"""planner.io.plan_result: the default folder name of a plan (every input that changes the result, other
settings as a short hash), the result kind of a plan or scenario, and what write_plan_result writes
(report.json with the scenario file as results name it, trajectory.csv of the right layout)."""
from __future__ import annotations

import csv
import json
import re
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from planner.io.plan_result import default_plan_folder, result_kind, write_plan_result
from planner.io.results_folder import PLAN_RESULT, SPATIAL_PLAN_RESULT, OutputFolderError
from planner.io.spatial_csv import spatial_columns
from planner.io.trajectory_csv import columns, read_csv
from planner.scenario import apply_overrides, load_scenario

REPO = Path(__file__).resolve().parents[3]
SCENARIO_A = REPO / "params" / "scenarios" / "scenario_a.toml"


@pytest.fixture(scope="module")
def scenario():
    return load_scenario(SCENARIO_A)


def name(scenario, overrides=(), base=True, **kwargs):
    changed = apply_overrides(scenario, list(overrides)) if overrides else scenario
    return default_plan_folder(changed, base=scenario.settings if base else None, **kwargs).name


def test_the_default_folder_names_scenario_planner_iterations_and_seed(scenario, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    s = scenario.settings
    folder = default_plan_folder(scenario)
    assert folder == Path.cwd() / "results" / f"scenario-a-{s.planner}-{s.iterations}-seed{s.seed}"
    assert name(scenario, ["planner=rrt-pvm", "iterations=300", "seed=4"]) == "scenario-a-rrt-pvm-300-seed4"


def test_switched_off_stages_are_named(scenario):
    plain = name(scenario)
    assert name(scenario, smooth=False) == plain + "-nosmooth"
    assert name(scenario, refine=False) == plain + "-norefine"
    assert name(scenario, smooth=False, refine=False) == plain + "-nosmooth-norefine"


def test_other_changed_settings_add_a_short_hash_of_them(scenario):
    plain = name(scenario)
    dt = name(scenario, ["dt=0.4"])
    assert re.fullmatch(re.escape(plain) + r"-set[0-9a-f]{8}", dt), dt
    assert name(scenario, ["dt=0.4"]) == dt                          # the same change, the same folder
    assert name(scenario, ["dt=0.5"]) != dt and name(scenario, ["gu=2.0"]) != dt
    both = name(scenario, ["dt=0.4", "gu=2.0"])
    assert both == name(scenario, ["gu=2.0", "dt=0.4"]) and both not in (dt, name(scenario, ["gu=2.0"]))
    assert name(scenario, ["dt=0.4"], refine=False) == dt + "-norefine"


def test_a_setting_given_its_base_value_or_without_a_base_adds_no_hash(scenario):
    plain = name(scenario)
    assert name(scenario, [f"dt={scenario.settings.dt!r}"]) == plain
    assert name(scenario, ["dt=0.4"], base=False) == plain             # nothing to compare with


def test_result_kind_is_spatial_only_for_a_spatial_plan(scenario):
    assert result_kind(scenario) is PLAN_RESULT
    assert result_kind(SimpleNamespace(kind="planar")) is PLAN_RESULT
    assert result_kind(SimpleNamespace(kind="spatial")) is SPATIAL_PLAN_RESULT


def planar_result(n=3, samples=4):
    rng = np.random.default_rng(1)
    traj = SimpleNamespace(t=np.linspace(0, 3, samples), sat_angle=rng.normal(size=samples),
                           q=rng.normal(size=(samples, n)), sat_position=rng.normal(size=(samples, 2)),
                           tip=rng.normal(size=(samples, 3)), sat_rate=rng.normal(size=samples),
                           dq=rng.normal(size=(samples, n)), torque=rng.normal(size=(samples, n)))
    report = {"format": PLAN_RESULT.format, "scenario_file": str(SCENARIO_A), "nodes": 7}
    return SimpleNamespace(report=SimpleNamespace(as_dict=lambda: dict(report)), trajectory=traj)


def test_write_plan_result_writes_the_report_and_the_trajectory(tmp_path):
    result = planar_result()
    out = write_plan_result(result, tmp_path / "plan", plots=False)
    assert out == tmp_path / "plan" and sorted(p.name for p in out.iterdir()) == ["report.json", "trajectory.csv"]
    report = json.loads((out / "report.json").read_text())
    assert report == {"format": PLAN_RESULT.format, "scenario_file": "params/scenarios/scenario_a.toml", "nodes": 7}
    with open(out / "trajectory.csv", newline="") as fh:
        assert next(csv.reader(fh)) == columns(3)
    np.testing.assert_allclose(read_csv(out / "trajectory.csv", 3).q, result.trajectory.q, rtol=1e-9)


def test_write_plan_result_replaces_its_own_earlier_result_but_not_a_users_folder(tmp_path):
    write_plan_result(planar_result(samples=4), tmp_path / "plan", plots=False)
    write_plan_result(planar_result(samples=6), tmp_path / "plan", plots=False)
    assert len(read_csv(tmp_path / "plan" / "trajectory.csv", 3).t) == 6
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("keep")
    with pytest.raises(OutputFolderError, match="left as they are"):
        write_plan_result(planar_result(), tmp_path / "mine", plots=False)
    assert [p.name for p in (tmp_path / "mine").iterdir()] == ["notes.txt"]


def test_a_spatial_result_gets_the_spatial_trajectory_layout(tmp_path):
    samples, n = 3, 2
    traj = SimpleNamespace(t=np.arange(samples, dtype=float), attitude=np.tile([1.0, 0, 0, 0], (samples, 1)),
                           sat_position=np.zeros((samples, 3)), q=np.ones((samples, n)),
                           tip=np.tile([0.5, 0, 0, 1.0, 0, 0, 0], (samples, 1)))
    report = {"format": SPATIAL_PLAN_RESULT.format, "scenario_file": "/elsewhere/s.toml"}
    result = SimpleNamespace(kind="spatial", report=SimpleNamespace(as_dict=lambda: dict(report)), trajectory=traj)
    out = write_plan_result(result, tmp_path / "spatial", plots=False)
    with open(out / "trajectory.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == spatial_columns(n) and len(rows) == 1 + samples
    assert json.loads((out / "report.json").read_text())["scenario_file"] == "/elsewhere/s.toml"   # outside: absolute


class _Worker:
    """Stands in for planner.plots.background.PlotWorker: records the calls; ``fail`` makes wait raise."""

    def __init__(self, fail=None):
        self.calls, self.fail, self.folder = [], fail, None

    def submit(self, result, folder, names):
        self.folder = folder
        self.calls.append(("submit", folder.name, list(names), sorted(p.name for p in folder.iterdir())))

    def wait(self):
        self.calls.append(("wait",))
        if self.fail:
            raise self.fail
        return []

    def close(self):
        self.calls.append(("close", self.folder.exists()))


def test_the_plot_worker_gets_the_temporary_folder_before_the_report_and_is_waited_for(tmp_path):
    worker = _Worker()
    out = write_plan_result(planar_result(), tmp_path / "plan", plots=True, animate=True, plot_worker=worker)
    (submit, folder, names, present), wait = worker.calls
    assert submit == "submit" and folder != "plan" and present == [] and wait == ("wait",)
    assert names == ["animation.gif", "time_histories.png", "scene.png"]
    assert sorted(p.name for p in out.iterdir()) == ["report.json", "trajectory.csv"]   # the fake drew nothing


def test_a_failed_plot_worker_leaves_no_result_folder_and_is_closed_first(tmp_path):
    worker = _Worker(fail=RuntimeError("the plot failed"))
    with pytest.raises(RuntimeError, match="the plot failed"):
        write_plan_result(planar_result(), tmp_path / "plan", plots=True, plot_worker=worker)
    assert [c[0] for c in worker.calls] == ["submit", "wait", "close"]
    assert worker.calls[-1] == ("close", True)         # closed while its temporary folder still existed
    assert list(tmp_path.iterdir()) == []


def test_a_spatial_plan_has_its_figures_drawn_by_the_worker_too(tmp_path, monkeypatch):
    import planner.plots.spatial as spatial_plots
    monkeypatch.setattr(spatial_plots, "write_spatial_plots", lambda *a, **k: pytest.fail("drawn in-process"))
    n, samples = 7, 4
    traj = SimpleNamespace(**{k: np.zeros((samples, w)) for k, w in (("attitude", 4), ("q", n), ("dq", n),
                                                                      ("omega", 3), ("sat_position", 3), ("tip", 7),
                                                                      ("torque", n))}, t=np.arange(samples) * 0.5)
    report = {"format": SPATIAL_PLAN_RESULT.format, "scenario_file": "s.toml"}
    result = SimpleNamespace(kind="spatial", report=SimpleNamespace(as_dict=lambda: dict(report)), trajectory=traj)
    worker = _Worker()
    out = write_plan_result(result, tmp_path / "spatial", plots=True, plot_worker=worker)
    assert [c[0] for c in worker.calls] == ["submit", "wait"] and worker.calls[0][2] == ["time_histories.png",
                                                                                            "scene.png"]
    assert sorted(p.name for p in out.iterdir()) == ["report.json", "trajectory.csv"]


def test_the_plot_worker_is_not_used_without_plots(tmp_path):
    worker = _Worker()
    write_plan_result(planar_result(), tmp_path / "plan", plots=False, plot_worker=worker)
    assert worker.calls == []
