"""planner.plots.campaign on run reports written by hand: what each figure contains — the scatter's
points (zero errors at the log floor), labels with the proper counts, the registry's colours and the
tolerance lines; the means and min-max bars and proper shares against the iteration count; the
sweep's lines per planner and iteration count against the first swept key (numbers or categories) —
the axis labels and scales, PNG files of the figure's size, and the files written per scenario."""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from images import png_size
from matplotlib.colors import to_rgba

from planner import registry
from planner.plots import campaign

TOL = SimpleNamespace(position_m=0.05, angle_rad=math.radians(5.0))


def _run(planner, iterations, pos, ang, success, *, seconds=1.0, scenario="scenario-a", grid=None, seed=1):
    return SimpleNamespace(planner=planner, iterations=iterations, success=success, search_time_s=seconds,
                           raw=SimpleNamespace(tip_position_error_m=pos, tip_angle_error_rad=ang), tolerances=TOL,
                           scenario=scenario, seed=seed, run=SimpleNamespace(grid=grid) if grid else None)


def test_the_scatter_has_every_run_at_its_raw_errors_one_series_per_planner(figures, tmp_path):
    runs = [_run("rrt-pvm", 1000, 0.2, 0.3, False), _run("birrt-pvm", 1000, 0.01, 0.02, True),
            _run("birrt-pvm", 3000, 0.0, 0.001, True), _run("birrt-pvm", 3000, 0.07, 0.5, False),
            _run("rrt-pvm", 3000, 0.1, 0.2, False), _run("my-planner", 1000, 0.3, 0.3, True)]
    out = campaign.plot_error_scatter(runs, tmp_path / "s.png")
    assert out == tmp_path / "s.png" and png_size(out) == (704, 528)          # 6.4 x 4.8 in at 110 dpi
    (ax,) = figures[0].axes
    series = ax.collections
    # In the registry's order, a planner it does not know last.
    assert [c.get_label() for c in series] == ["BiRRT PVM (2/3 proper)", "RRT PVM (0/2 proper)",
                                               "my-planner (1/1 proper)"]
    np.testing.assert_allclose(series[0].get_offsets(), [[0.01, 0.02], [1e-6, 0.001], [0.07, 0.5]])  # 0 -> floor
    np.testing.assert_allclose(series[1].get_offsets(), [[0.2, 0.3], [0.1, 0.2]])
    assert tuple(series[0].get_facecolor()[0]) == pytest.approx(to_rgba(registry.PLANNERS["birrt-pvm"].color, 0.8))
    assert tuple(series[2].get_facecolor()[0]) == pytest.approx(to_rgba("#7f7f7f", 0.8))
    vertical = [line for line in ax.lines if line.get_xdata()[0] == line.get_xdata()[1]]
    horizontal = [line for line in ax.lines if line.get_ydata()[0] == line.get_ydata()[1]]
    assert vertical[0].get_xdata()[0] == 0.05 and horizontal[0].get_ydata()[0] == pytest.approx(TOL.angle_rad)
    assert "tolerances (5 cm, 5°)" in ax.get_legend_handles_labels()[1]
    assert ax.get_xscale() == ax.get_yscale() == "log"
    assert ax.get_xlabel() == "tip position error (m), raw trajectory"
    assert ax.get_ylabel() == "tip orientation error (rad), raw trajectory"
    assert ax.get_title() == "6 runs, iterations 1,000, 3,000"


def test_against_iterations_the_means_bars_and_proper_shares_per_planner(figures, tmp_path):
    runs = [_run("birrt-pvm", 1000, 0.1, 0.01, True, seconds=0.5), _run("birrt-pvm", 1000, 0.3, 0.03, False,
                                                                        seconds=1.5),
            _run("birrt-pvm", 3000, 0.05, 0.02, True, seconds=2.0), _run("birrt-pvm", 3000, 0.07, 0.04, True,
                                                                         seconds=4.0),
            _run("birrt-torque", 1000, 0.2, 0.2, False, seconds=9.0)]
    out = campaign.plot_against_iterations(runs, tmp_path / "i.png", "title")
    assert png_size(out) == (1100, 770)
    axes = figures[0].axes
    position, angle, seconds, proper = axes
    first = position.containers[0]                          # BiRRT PVM: its mean line and min-max bars
    np.testing.assert_allclose(first.lines[0].get_xydata(), [[1000, 0.2], [3000, 0.06]])
    bars = [seg[:, 1] for seg in first.lines[2][0].get_segments()]
    np.testing.assert_allclose(bars, [[0.1, 0.3], [0.05, 0.07]])            # min to max
    np.testing.assert_allclose(angle.containers[0].lines[0].get_xydata(), [[1000, 0.02], [3000, 0.03]])
    np.testing.assert_allclose(seconds.containers[0].lines[0].get_xydata(), [[1000, 1.0], [3000, 3.0]])
    np.testing.assert_allclose(seconds.containers[1].lines[0].get_xydata(), [[1000, 9.0]])
    assert len(position.containers) == 2                    # one series per planner
    np.testing.assert_allclose(proper.lines[0].get_xydata(), [[1000, 50.0], [3000, 100.0]])
    np.testing.assert_allclose(proper.lines[1].get_xydata(), [[1000, 0.0]])
    assert [ax.get_ylabel() for ax in axes] == ["tip position error (m), raw", "tip orientation error (rad), raw",
                                                "search time (s)", "proper trajectories (%)"]
    assert all(ax.get_xlabel() == "iterations" and ax.get_xscale() == "log" for ax in axes)
    assert [ax.get_yscale() for ax in axes] == ["log", "log", "log", "linear"] and proper.get_ylim() == (-5, 105)
    assert figures[0].get_suptitle() == "title"


def test_a_numeric_sweep_has_a_line_per_planner_and_iteration_count(figures, tmp_path):
    runs = []
    for iterations in (1000, 3000):
        for dt, errors in ((0.4, (0.01, 0.2)), (0.2, (0.03, 0.04))):
            for seed, pos in enumerate(errors, start=1):
                runs.append(_run("birrt-pvm", iterations, pos, 0.01, pos < 0.1, seconds=dt * 10, grid={"dt": dt},
                                 seed=seed))
    campaign.plot_sweep(runs, tmp_path / "w.png", "sweep")
    within, proper, error, seconds = figures[0].axes
    assert [line.get_label() for line in within.lines] == ["BiRRT PVM, 1,000 it.", "BiRRT PVM, 3,000 it."]
    # dt = 0.2: both runs within tolerance; dt = 0.4: one of two (0.2 m misses 5 cm).
    np.testing.assert_allclose(within.lines[0].get_xydata(), [[0.2, 100.0], [0.4, 50.0]])
    np.testing.assert_allclose(proper.lines[1].get_xydata(), [[0.2, 100.0], [0.4, 50.0]])
    np.testing.assert_allclose(error.lines[0].get_xydata(), [[0.2, 0.035], [0.4, 0.105]])
    np.testing.assert_allclose(seconds.lines[0].get_xydata(), [[0.2, 2.0], [0.4, 4.0]])
    assert all(ax.get_xlabel() == "dt" for ax in figures[0].axes)
    assert list(within.get_xticks()) == [0.2, 0.4]
    assert within.get_ylabel() == "raw within tolerance (%)" and seconds.get_ylabel() == "search time (s), mean"


def test_a_categorical_sweep_places_its_values_in_order_and_names_the_other_keys(figures, tmp_path):
    runs = [_run("birrt-pvm", 1000, 0.01, 0.01, True, grid={"torque_scaling": value, "g1": g1})
            for value in ("none", "inertia") for g1 in (0.5, 1.0)]
    campaign.plot_sweep(runs, tmp_path / "c.png")
    ax = figures[0].axes[0]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["inertia", "none"]
    assert [line.get_label() for line in ax.lines] == ["BiRRT PVM, 1,000 it., g1=0.5", "BiRRT PVM, 1,000 it., g1=1.0"]
    np.testing.assert_allclose(ax.lines[0].get_xdata(), [0, 1])
    assert ax.get_xlabel() == "torque_scaling"


def test_write_campaign_plots_writes_each_scenarios_files(tmp_path, monkeypatch):
    """Grouped by scenario, a sweep figure only where settings were swept (the figures drawn above;
    stubbed here, recording what each is given)."""
    calls = []
    for name in ("plot_error_scatter", "plot_against_iterations", "plot_sweep"):
        monkeypatch.setattr(campaign, name, lambda rs, path, title, name=name: calls.append(
            (name, sorted(r.seed for r in rs), title)) or path)
    runs = [_run("birrt-pvm", 1000, 0.01, 0.01, True, scenario="scenario-b", seed=1),
            _run("birrt-pvm", 1000, 0.02, 0.01, True, scenario="scenario-a", grid={"dt": 0.2}, seed=2),
            _run("birrt-pvm", 1000, 0.03, 0.01, False, scenario="scenario-a", grid={"dt": 0.3}, seed=3)]
    written = campaign.write_campaign_plots(runs, tmp_path / "plots")
    assert (tmp_path / "plots").is_dir()
    assert [p.name for p in written] == ["errors-scenario-a.png", "iterations-scenario-a.png", "sweep-scenario-a.png",
                                         "errors-scenario-b.png", "iterations-scenario-b.png"]
    assert [(name, seeds) for name, seeds, _ in calls] == [
        ("plot_error_scatter", [2, 3]), ("plot_against_iterations", [2, 3]), ("plot_sweep", [2, 3]),
        ("plot_error_scatter", [1]), ("plot_against_iterations", [1])]
    assert calls[0][2] == "Scenario A: final tip errors of every run (raw), cf. paper Fig. 11"
    assert calls[2][2] == "Scenario A: the sweep of dt (2 runs)"
