"""planner.plots.testbed on Scenario A, a straight joint move timed like a plan and runs written by hand
(each executed tip offset from the plan by a known amount): the tip-path figure's lines are the plan's
and every run's tip paths, its arm and satellite outlines those of the plan's first and last samples,
its zoom holds every final tip and the goal; the error figure's lines are the offsets in mm and
degrees, one per run, with a run colour bar; the PNGs' sizes; the files written."""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from figure_layout import assert_labels_inside
from images import png_size
from timed_moves import planar_move

from planner.io.trajectory_csv import PlannedTrajectory
from planner.plots import testbed
from planner.plots.scene import rectangle


@pytest.fixture(scope="module")
def setup():
    scenario, model, com, traj = planar_move([0.3, 0.3, -0.3], 6, 10.0, 10.0)
    return SimpleNamespace(scenario=scenario, model=model), PlannedTrajectory.from_trajectory(traj), com


def _runs(planned, count):
    """Run i's tip off the plan by (3i, 4i) mm and 0.01 i rad, its satellite by 0.002 i rad, for 1 s
    beyond the plan's end."""
    t = np.r_[planned.t, planned.t[-1] + np.arange(1, 11) * 0.1]
    inside = np.minimum(t, planned.t[-1])
    planned_tip = np.column_stack([np.interp(inside, planned.t, planned.tip[:, k]) for k in range(3)])
    sat = np.interp(inside, planned.t, planned.sat_angle)
    runs = []
    for i in range(1, count + 1):
        states = np.zeros((len(t), 12))
        states[:, 2] = sat + 0.002 * i
        runs.append(SimpleNamespace(t=t, planned_tip=planned_tip, tip=planned_tip + [0.003 * i, 0.004 * i, 0.01 * i],
                                    states=states))
    return runs


def test_tip_paths_show_the_plan_every_run_the_arm_and_the_zoom(setup, figures, tmp_path):
    context, planned, com = setup
    runs = _runs(planned, 3)
    out = testbed.plot_tip_paths(context, planned, runs, tmp_path / "paths.png")
    assert png_size(out)[0] == 12 * 130
    scene, zoom = figures[0].axes
    data = [line.get_xydata() for line in scene.lines]
    assert any(d.shape == planned.tip[:, :2].shape and np.allclose(d, planned.tip[:, :2]) for d in data)
    for r in runs:
        assert sum(d.shape == r.tip[:, :2].shape and np.allclose(d, r.tip[:, :2]) for d in data) == 1
        assert sum(d.shape == (1, 2) and np.allclose(d, r.tip[-1:, :2]) for d in data) == 1        # its final tip
    # The arm at the plan's start and end: its joints and tip, as the model places them.
    model = context.model
    for k in (0, -1):
        joints = model.fn["joint_positions"](planned.sat_angle[k], planned.q[k], com)[1:]
        assert sum(d.shape == joints.shape and np.allclose(d, joints, atol=1e-9) for d in data) == 1
        outline = rectangle(model.fn["joint_positions"](planned.sat_angle[k], planned.q[k], com)[0],
                            context.scenario.robot.satellite.size, planned.sat_angle[k])
        assert any(np.allclose(p.get_xy()[:4], outline, atol=1e-9) for p in scene.patches)
    labels = scene.get_legend().get_texts()
    assert "executed tip paths (3 runs)" in [t.get_text() for t in labels]
    # The zoom holds the goal and every final tip, at least 1.25 tolerances around their middle.
    finals = np.array([r.tip[-1, :2] for r in runs] + [planned.tip[-1, :2], context.scenario.goal.tip_position])
    (x0, x1), (y0, y1) = zoom.get_xlim(), zoom.get_ylim()
    assert np.all((finals[:, 0] > x0) & (finals[:, 0] < x1) & (finals[:, 1] > y0) & (finals[:, 1] < y1))
    assert x1 - x0 >= 2 * 1.25 * context.scenario.goal.position_tolerance - 1e-12
    zoom_labels = [t.get_text() for t in zoom.get_legend().get_texts()]
    assert "plan's final tip" in zoom_labels and not any(s.startswith(("obstacle", "margin")) for s in zoom_labels)
    assert scene.get_xlabel() == zoom.get_xlabel() == "x (m)" and scene.get_ylabel() == "y (m)"
    assert scene.get_title() == "scenario-a"


def test_tip_errors_are_the_offsets_from_the_plan_one_line_per_run(setup, figures, tmp_path):
    context, planned, _ = setup
    runs = _runs(planned, 3)
    out = testbed.plot_tip_errors(context, planned, runs, tmp_path / "errors.png", title="three runs")
    assert png_size(out) == (990, 935)
    position, angle, satellite = figures[0].axes[:3]
    for i, r in enumerate(runs, start=1):
        expected = np.column_stack([r.t, np.full(len(r.t), 5.0 * i)])             # hypot(3i, 4i) = 5i mm
        np.testing.assert_allclose(position.lines[i - 1].get_xydata(), expected, atol=1e-9)
        np.testing.assert_allclose(angle.lines[i - 1].get_ydata(), math.degrees(0.01 * i), atol=1e-9)
        np.testing.assert_allclose(satellite.lines[i - 1].get_ydata(), math.degrees(0.002 * i), atol=1e-9)
    # Beyond the runs, each panel marks the plan's end.
    for ax in (position, angle, satellite):
        assert len(ax.lines) == 3 + 1 and list(ax.lines[-1].get_xdata()) == [planned.t[-1]] * 2
    assert [ax.get_ylabel() for ax in (position, angle, satellite)] == [
        "tip position error (mm)", "tip angle error (deg)", "satellite angle error (deg)"]
    assert satellite.get_xlabel() == "time (s)" and figures[0].get_suptitle() == "three runs"
    bar = figures[0].axes[3]
    assert bar.get_ylabel() == "run" and list(bar.get_yticks()) == [1, 2, 3]


def test_the_run_colour_bar_ticks_at_most_about_ten_runs_and_one_run_has_none(setup, figures, tmp_path):
    context, planned, _ = setup
    testbed.plot_tip_errors(context, planned, _runs(planned, 12), tmp_path / "twelve.png", dpi=30)
    assert list(figures[0].axes[3].get_yticks()) == [1, 2, 4, 6, 8, 10, 12]      # every 2nd, the first and last
    testbed.plot_tip_errors(context, planned, _runs(planned, 1), tmp_path / "one.png", dpi=30)
    assert len(figures[1].axes) == 3


@pytest.mark.parametrize("runs", [1, 12])
def test_the_fixed_margins_keep_every_label_inside_both_figures(setup, figures, tmp_path, runs):
    context, planned, _ = setup
    testbed.write_testbed_plots(context, planned, _runs(planned, runs), tmp_path, title="runs")
    for fig in figures:
        assert_labels_inside(fig)


def test_write_testbed_plots_writes_both_figures_into_the_folder(setup, tmp_path, monkeypatch):
    context, planned, _ = setup
    calls = []
    monkeypatch.setattr(testbed, "plot_tip_paths", lambda c, p, r, path, title: calls.append(("paths", title)) or path)
    monkeypatch.setattr(testbed, "plot_tip_errors", lambda c, p, r, path, title: calls.append(("errors", title))
                        or path)
    written = testbed.write_testbed_plots(context, planned, [], tmp_path / "new" / "folder", title="t")
    assert [p.name for p in written] == ["tip_paths.png", "tip_errors.png"] and (tmp_path / "new" / "folder").is_dir()
    assert calls == [("paths", "t"), ("errors", "t")]
