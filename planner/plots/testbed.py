"""Figures of a test-bed campaign (:mod:`planner.testbed`): the executed tip paths of all runs over
the scene (paper Fig. 21) and the tip position / angle and satellite-angle deviations from the
plan against time (Figs. 20, 22-23 as differences).

The scene drawing (obstacles, margins, goal, view box) is :mod:`planner.plots`'s; its helpers
take any object with ``scenario`` and ``model`` attributes.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.cm import ScalarMappable
from matplotlib.colors import ListedColormap, Normalize
from matplotlib.patches import Polygon

from ..testbed.run import body_points
from .scene import apply_box, draw_environment, margins_in_inches, new_figure, rectangle, scene_box

__all__ = ["plot_tip_paths", "plot_tip_errors", "write_testbed_plots"]

_PLAN, _ARM, _SATELLITE = "#d62728", "#1f4e9c", "#555555"


def _run_colors(count: int):
    cmap = colormaps["viridis"]
    return [cmap(0.1 + 0.8 * i / max(1, count - 1)) for i in range(count)]


def plot_tip_paths(context, planned, runs, path: Path | str, *, title: str = "", dpi: int = 130) -> Path:
    """Left: the scene, the arm at the start and at the plan's end, the planned tip path and every
    run's executed tip path with its final point.  Right: the same around the goal, with the
    tolerance circle, the plan's final tip and every run's."""
    path = Path(path)
    points = body_points(context.model, planned.sat_angle, planned.q, planned.sat_position)
    executed = [r.tip[:, :2] for r in runs]
    box = scene_box(context, points, executed)
    lo, hi = box
    ratio = float((hi[1] - lo[1]) / (hi[0] - lo[0]))
    fig = new_figure(12.0, min(max(ratio * 6.4, 3.5), 9.0) + 1.6)
    ax, az = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.6, 1.0]})
    # Margins in inches, not tight_layout (which measures every label for the same margins each time).
    margins_in_inches(fig, left=0.8, right=0.2, bottom=0.55, top=0.45, columns=2, column_gap=0.9)
    colors = _run_colors(len(runs))
    goal = context.scenario.goal

    draw_environment(ax, context)
    size = context.scenario.robot.satellite.size
    for i, style, label in ((0, "--", "start"), (len(points) - 1, "-", "planned end")):
        ax.add_patch(Polygon(rectangle(points[i, 0], size, planned.sat_angle[i]), closed=True, fill=False,
                             edgecolor=_SATELLITE, linestyle=style, linewidth=1.0, zorder=3))
        arm = points[i, 1:]
        ax.plot(arm[:, 0], arm[:, 1], color="#7a7a7a" if i == 0 else _ARM, linewidth=2.6, linestyle=style,
                solid_capstyle="round", zorder=4, label=f"arm at {label}")
    for target in (ax, az):
        target.plot(planned.tip[:, 0], planned.tip[:, 1], color=_PLAN, linewidth=2.0, zorder=6,
                    label="planned tip path")
        for r, color in zip(runs, colors):
            target.plot(r.tip[:, 0], r.tip[:, 1], color=color, linewidth=0.9, alpha=0.85, zorder=5)
            target.plot([r.tip[-1, 0]], [r.tip[-1, 1]], "o", color=color, markersize=3.5, markeredgecolor="black",
                        markeredgewidth=0.4, zorder=7)
    if runs:
        ax.plot([], [], color=colors[0], linewidth=0.9, label=f"executed tip paths ({len(runs)} runs)")
    apply_box(ax, box)
    ax.set_title(title or context.scenario.name, fontsize=10)
    ax.legend(loc="best", fontsize=7.5, framealpha=0.85)

    # The zoom: the goal, its tolerance, the plan's and the runs' final tips.
    draw_environment(az, context)
    az.plot([planned.tip[-1, 0]], [planned.tip[-1, 1]], "D", color=_PLAN, markersize=6, markeredgecolor="black",
            markeredgewidth=0.5, zorder=8, label="plan's final tip")
    finals = np.array([r.tip[-1, :2] for r in runs] + [planned.tip[-1, :2], goal.tip_position])
    centre = 0.5 * (finals.min(axis=0) + finals.max(axis=0))
    half = max(0.5 * float(np.max(finals.max(axis=0) - finals.min(axis=0))), goal.position_tolerance) * 1.25
    az.set_xlim(centre[0] - half, centre[0] + half)
    az.set_ylim(centre[1] - half, centre[1] + half)
    az.set_aspect("equal", adjustable="box")
    az.set_title("final tips (dotted circle: position tolerance)", fontsize=10)
    kept = [(h, lab) for h, lab in zip(*az.get_legend_handles_labels())
            if not lab.startswith(("obstacle", "margin"))]     # the obstacles are out of this view
    az.legend(*zip(*kept), loc="best", fontsize=7.5, framealpha=0.85)
    for a in (ax, az):
        a.set_xlabel("x (m)")
        a.set_ylabel("y (m)")
        a.grid(True, linewidth=0.4, alpha=0.5)
    fig.savefig(path, dpi=dpi)
    return path


def plot_tip_errors(context, planned, runs, path: Path | str, *, title: str = "", dpi: int = 110) -> Path:
    """Executed minus planned at the same time, every run: tip position distance, tip angle and
    satellite angle."""
    path = Path(path)
    fig = new_figure(9.0, 8.5)
    axes = fig.subplots(3, 1, sharex=True)
    margins_in_inches(fig, left=0.85, right=0.25, bottom=0.55, top=0.8, rows=3, row_gap=0.3)
    colors = _run_colors(len(runs))
    for r, color in zip(runs, colors):
        t = r.t
        sat_plan = np.interp(np.minimum(t, planned.t[-1]), planned.t, planned.sat_angle)
        axes[0].plot(t, 1000 * np.hypot(*(r.tip[:, :2] - r.planned_tip[:, :2]).T), color=color, linewidth=0.9)
        axes[1].plot(t, np.degrees(r.tip[:, 2] - r.planned_tip[:, 2]), color=color, linewidth=0.9)
        axes[2].plot(t, np.degrees(r.states[:, 2] - sat_plan), color=color, linewidth=0.9)
    labels = ("tip position error (mm)", "tip angle error (deg)", "satellite angle error (deg)")
    for ax, label in zip(axes, labels):
        ax.set_ylabel(label)
        ax.grid(True, linewidth=0.4, alpha=0.5)
        ax.axvline(planned.t[-1], color="0.4", linestyle=":", linewidth=0.9)
    axes[0].set_title("executed minus planned, at the same time (dotted: end of the plan)", fontsize=10)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(title or context.scenario.name, fontsize=11)
    if len(runs) > 1:
        mappable = ScalarMappable(Normalize(0.5, len(runs) + 0.5), ListedColormap(colors))
        fig.subplots_adjust(right=0.89)
        bar = fig.colorbar(mappable, cax=fig.add_axes([0.915, 0.2, 0.015, 0.6]), ticks=_run_ticks(len(runs)))
        bar.set_label("run")
    fig.savefig(path, dpi=dpi)
    return path


def _run_ticks(count: int) -> list[int]:
    step = max(1, math.ceil(count / 10))
    return sorted({1, count, *range(step, count + 1, step)})


def write_testbed_plots(context, planned, runs, out_dir: Path | str, *, title: str = "") -> list[Path]:
    """``tip_paths.png`` and ``tip_errors.png`` in ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return [plot_tip_paths(context, planned, runs, out / "tip_paths.png", title=title),
            plot_tip_errors(context, planned, runs, out / "tip_errors.png", title=title)]
