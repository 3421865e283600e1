"""Figures of one planning result: the scene (paper Figs. 10, 12, 15), the time histories
(Figs. 13-14) and an optional GIF animation.

Every function takes a :class:`planner.pipeline.PlanResult` (or anything with the same attributes:
``scenario``, ``trajectory``, ``raw_path``, ``model``, ``report``), or the
:class:`planner.plots.plan_data.PlanFigureData` taken from one; ``plot_*`` and ``animate`` write
one file, ``draw_*`` return the figure they save.  Figures are built as :mod:`planner.plots.scene`
says.
"""
from __future__ import annotations

import math
import numbers
from pathlib import Path

import numpy as np
from matplotlib.artist import Artist
from matplotlib.patches import Polygon

from .plan_data import PlanFigureData, plan_figure_data
from .scene import (
    GOAL,
    apply_box,
    draw_environment,
    margins_in_inches,
    new_figure,
    png_bytes,
    rectangle,
    scene_box,
    scene_figure,
)

__all__ = ["plot_scene", "plot_time_histories", "animate", "write_plots", "draw_scene", "draw_time_histories",
           "write_figure", "figure_png", "time_histories_frame", "prepare_ticks", "FIGURES", "FRAMES", "PNG_FIGURES",
           "MAX_FRAMES"]

MAX_FRAMES = 150
"""Upper bound on the animation's frame count (keeps writing a GIF to a few seconds)."""

_SNAPSHOTS = 8                    # arm snapshots in the scene: start, end and 6 in between
_ANIMATION_SECONDS = 6.0          # playing time of the GIF at the requested fps (frames permitting)
_ARM, _SATELLITE = "#1f4e9c", "#555555"
_TIP, _RAW = "#d62728", "#ff9f1c"


def _subscript(k: int) -> str:
    """``k`` in Unicode subscript digits: plain text, so no mathtext parser to build (0.13 s)."""
    return str(k).translate(str.maketrans("0123456789", "₀₁₂₃₄₅₆₇₈₉"))


# --------------------------------------------------------------------------------------------
# Geometry shared by the scene and the animation.

def _satellite_corners(result, sat_angle: float, center) -> np.ndarray:
    return rectangle(center, result.scenario.robot.satellite.size, sat_angle)


def _snapshot_indices(count: int, snapshots: int) -> np.ndarray:
    return np.unique(np.round(np.linspace(0, count - 1, min(snapshots, count))).astype(int))


def _title(result) -> str:
    """Scenario, planner, outcome, and the final (and raw) tip errors from the report."""
    r = result.report
    status = ["proper" if r.success else "not proper", "collision-free" if r.collision_free else "IN COLLISION"]
    errors = [f"{label} tip error {e.tip_position_error_m * 1000:.1f} mm, {math.degrees(e.tip_angle_error_rad):.2f}°"
              for e, label in ((r.final, "final"), (r.raw, "raw"))]
    return f"{r.scenario} · {r.planner} · {', '.join(status)}\n" + " · ".join(errors)


# --------------------------------------------------------------------------------------------
# The scene.

_SCENE_DPI, _HISTORIES_DPI = 130, 110


def plot_scene(result, path: Path | str, *, snapshots: int = _SNAPSHOTS, dpi: int = _SCENE_DPI) -> Path:
    """Obstacles, margins, goal, satellite and arm snapshots (fading from start to end), the
    delivered tip path and the raw connected path's tip path (``result``: a plan result or its
    :class:`planner.plots.plan_data.PlanFigureData`)."""
    path = Path(path)
    draw_scene(result, snapshots=snapshots).savefig(path, dpi=dpi)
    return path


def draw_scene(result, *, snapshots: int = _SNAPSHOTS):
    """The figure :func:`plot_scene` saves."""
    result = plan_figure_data(result)
    traj, points, raw_tip = result.trajectory, result.points, result.raw_tip     # points: (T, n+2, 2)

    box = scene_box(result, points, [raw_tip])
    fig = scene_figure(box, 6.4, 2.6)
    ax = fig.add_subplot()
    draw_environment(ax, result)

    idx = _snapshot_indices(len(traj.t), snapshots)
    for j, i in enumerate(idx):
        first, last = j == 0, j == len(idx) - 1
        alpha = 1.0 if (first or last) else 0.2 + 0.45 * j / max(1, len(idx) - 1)
        style = "--" if first else "-"
        sat = _satellite_corners(result, traj.sat_angle[i], points[i, 0])
        ax.add_patch(Polygon(sat, closed=True, fill=last, facecolor="#e8e8e8", edgecolor=_SATELLITE,
                             linestyle=style, linewidth=1.4 if (first or last) else 0.7, alpha=alpha,
                             zorder=2.5 if last else 3,
                             label=("satellite (start dashed, end filled)" if first else None)))
        arm = points[i, 1:]
        color = "#7a7a7a" if first else _ARM
        ax.plot(arm[:, 0], arm[:, 1], color=color, linewidth=3.2 if (first or last) else 2.2, alpha=alpha,
                solid_capstyle="round", zorder=4,
                label="arm at start" if first else ("arm at end" if last else
                                                    ("arm snapshots" if j == 1 else None)))
        ax.plot(arm[:-1, 0], arm[:-1, 1], "o", color="white", markeredgecolor=color, markersize=5, alpha=alpha,
                zorder=5)
        ax.plot([points[i, 0, 0]], [points[i, 0, 1]], "+", color=_SATELLITE, markersize=7, alpha=alpha, zorder=5)

    if len(raw_tip):
        # Thin and dashed on top of the delivered path: visible where the two coincide.
        ax.plot(raw_tip[:, 0], raw_tip[:, 1], color=_RAW, linewidth=1.1, linestyle=(0, (4, 2)), zorder=6.5,
                label="raw connected path (tip)")
    ax.plot(traj.tip[:, 0], traj.tip[:, 1], color=_TIP, linewidth=1.8, zorder=6, label="delivered tip path")
    ax.plot(points[:, 0, 0], points[:, 0, 1], color=_SATELLITE, linewidth=0.8, linestyle=":", zorder=5,
            label="satellite CoM path")
    com = result.com
    ax.plot([com[0]], [com[1]], marker="x", color="black", markersize=7, linestyle="none", zorder=7,
            label="system CoM")

    apply_box(ax, box)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, linewidth=0.4, alpha=0.5)
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, borderaxespad=0.0)
    ax.set_title(_title(result), fontsize=10, y=1.0)
    return fig


# --------------------------------------------------------------------------------------------
# Time histories.

def _nearest_branch(angle: float, reference: float) -> float:
    """``angle`` shifted by a multiple of 2π to lie within π of ``reference``."""
    return angle + 2 * math.pi * round((reference - angle) / (2 * math.pi))


def plot_time_histories(result, path: Path | str, *, dpi: int = _HISTORIES_DPI, frame=None) -> Path:
    """Joint angles and rates, tip position and angle, satellite angle and joint torques vs time
    (``result``: a plan result or its :class:`planner.plots.plan_data.PlanFigureData`; ``frame``:
    see :func:`draw_time_histories`)."""
    path = Path(path)
    draw_time_histories(result, frame).savefig(path, dpi=dpi)
    return path


_PREPARED_TICKS = 10    # major ticks made per axis in advance: the locator's choice rarely needs more


def time_histories_frame():
    """The time histories' figure before its data: (figure, 3 x 2 axes) placed, no artist drawn."""
    fig = new_figure(11.0, 9.5)
    axes = fig.subplots(3, 2, sharex=True)
    margins_in_inches(fig, left=0.85, right=0.15, bottom=0.55, top=0.95, columns=2, rows=3, column_gap=0.95,
                      row_gap=0.45)
    return fig, axes


def prepare_ticks(frame):
    """Make the frame's major ticks ahead of its data, one tick for each step of this generator
    (the first tick of every axis, then the second, ...): the plot worker makes them while it waits
    for a plan and stops at any step.  matplotlib makes a tick object the first time an axis draws
    that many (about 1 ms each, a fifth of the time histories' drawing); ticks made in advance are
    the same objects, and those the locator does not ask for are not drawn."""
    axes = [axis for ax in frame[1].flat for axis in (ax.xaxis, ax.yaxis)]
    for count in range(1, _PREPARED_TICKS + 1):
        for axis in axes:
            axis.get_major_ticks(count)
            yield


def draw_time_histories(result, frame=None):
    """The figure :func:`plot_time_histories` saves, drawn into ``frame`` if given (a
    :func:`time_histories_frame` not drawn into before, its ticks made or not), else into a new one."""
    result = plan_figure_data(result)
    sc, traj = result.scenario, result.trajectory
    t, n = traj.t, traj.q.shape[1]
    links = sc.robot.links
    colors = [f"C{i}" for i in range(n)]
    fig, axes = frame if frame is not None else time_histories_frame()

    ax = axes[0, 0]
    for i in range(n):
        ax.plot(t, np.degrees(traj.q[:, i]), color=colors[i], label=f"θ{_subscript(i + 1)}")
    for limit in sorted({lim for link in links for lim in link.joint_limits}):
        ax.axhline(math.degrees(limit), color="0.4", linestyle=":", linewidth=0.9)
    ax.set_ylabel("joint angle (deg)")
    # Titles at y=1.0: matplotlib's automatic placement measures every tick label to lift a title
    # clear of any on top, and there are none (the same pixels, 7 % less drawing time).
    ax.set_title("joint angles (dotted: limits)", fontsize=10, y=1.0)

    ax = axes[0, 1]
    for i in range(n):
        ax.plot(t, np.degrees(traj.dq[:, i]), color=colors[i], label=f"dθ{_subscript(i + 1)}/dt")
    ax.set_ylabel("joint rate (deg/s)")
    ax.set_title("joint rates", fontsize=10, y=1.0)

    ax = axes[1, 0]
    g = sc.goal
    for k, (name, c) in enumerate((("x", "C0"), ("y", "C1"))):
        ax.plot(t, traj.tip[:, k], color=c, label=f"tip {name}")
        ax.axhline(g.tip_position[k], color=c, linestyle="--", linewidth=1.0, label=f"goal {name}")
    ax.set_ylabel("tip position (m)")
    ax.set_title("tip position", fontsize=10, y=1.0)

    ax = axes[1, 1]
    tip_angle = np.unwrap(traj.tip[:, 2])
    goal = _nearest_branch(g.tip_angle, float(tip_angle[-1]))
    ax.plot(t, np.degrees(tip_angle), color="C3", label="tip angle")
    ax.axhline(math.degrees(goal), color=GOAL, linestyle="--", linewidth=1.0, label="goal")
    ax.axhspan(math.degrees(goal - g.angle_tolerance), math.degrees(goal + g.angle_tolerance), color=GOAL,
               alpha=0.15, label="tolerance")
    ax.set_ylabel("tip angle (deg)")
    ax.set_title("tip angle", fontsize=10, y=1.0)

    ax = axes[2, 0]
    lo, hi = g.sat_angle_range
    ax.axhspan(math.degrees(lo), math.degrees(hi), color="C2", alpha=0.12, label="allowed final range")
    ax.plot(t, np.degrees(traj.sat_angle), color="C4", label="satellite angle")
    ax.set_ylabel("satellite angle (deg)")
    ax.set_title("satellite angle", fontsize=10, y=1.0)

    ax = axes[2, 1]
    for i in range(n):
        ax.plot(t, traj.torque[:, i], color=colors[i], label=f"u{_subscript(i + 1)}")
        ax.axhline(links[i].max_torque, color=colors[i], linestyle="--", linewidth=0.8)
        ax.axhline(-links[i].max_torque, color=colors[i], linestyle="--", linewidth=0.8)
    ax.set_ylabel("joint torque (N m)")
    ax.set_title("joint torques (dashed: limits)", fontsize=10, y=1.0)

    for ax in axes.flat:
        ax.grid(True, linewidth=0.4, alpha=0.5)
        ax.legend(loc="best", fontsize=7.5, framealpha=0.85)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    fig.suptitle(_title(result), fontsize=11)
    return fig


# --------------------------------------------------------------------------------------------
# Animation.

def _frame_indices(samples: int, fps: int) -> np.ndarray:
    frames = min(MAX_FRAMES, samples, max(2, round(fps * _ANIMATION_SECONDS)))
    return np.unique(np.round(np.linspace(0, samples - 1, frames)).astype(int))


def animate(result, path: Path | str, fps: int = 20) -> Path:
    """A GIF of the satellite and arm moving along the delivered trajectory (≤ MAX_FRAMES frames)."""
    return _write_gif(result, Path(path), fps)


class _Backdrop(Artist):
    """A pre-rendered RGBA picture of the whole figure, blitted at the figure's origin (no
    resampling: ``figimage`` would resample it on every draw, which costs more than the frame)."""

    def __init__(self, rgba: np.ndarray):
        super().__init__()
        self._rgba = np.ascontiguousarray(rgba[::-1])   # the renderer's rows run bottom-up
        self.set_zorder(-1)

    def draw(self, renderer):
        gc = renderer.new_gc()
        renderer.draw_image(gc, 0, 0, self._rgba)
        gc.restore()


def _write_gif(result, path: Path, fps: int, dpi: int = 80) -> Path:
    """The static scene (axes, obstacles, goal, faint tip path) is drawn once and put back as a
    backdrop behind an axes with its decorations switched off, so each frame redraws only the
    moving satellite, arm, tip trail and clock, not the ticks and labels."""
    from matplotlib.animation import FuncAnimation, PillowWriter  # here: 0.09 s of import, for --animate only
    if not (isinstance(fps, numbers.Integral) and not isinstance(fps, bool) and fps > 0):
        raise ValueError(f"fps must be a positive integer, got {fps!r}")
    result = plan_figure_data(result)
    traj, points = result.trajectory, result.points
    frames = _frame_indices(len(traj.t), fps)

    box = scene_box(result, points, [])
    fig = scene_figure(box, 5.4, 0.0, dpi)
    ax = fig.add_subplot()
    draw_environment(ax, result)
    ax.plot(traj.tip[:, 0], traj.tip[:, 1], color=_TIP, linewidth=0.8, alpha=0.3, zorder=3)
    apply_box(ax, box)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, linewidth=0.4, alpha=0.5)
    ax.set_title(f"{result.scenario.name} · {result.report.planner}", fontsize=10)
    fig.canvas.draw()
    background = np.asarray(fig.canvas.buffer_rgba()).copy()
    for artist in [*ax.patches, *ax.lines, *ax.texts]:
        artist.set_visible(False)
    ax.set_title("")
    ax.set_axis_off()                   # keeps the axes' position and limits; drops ticks, grid, frame
    fig.add_artist(_Backdrop(background))

    sat = Polygon(_satellite_corners(result, traj.sat_angle[0], points[0, 0]), closed=True, facecolor="#e8e8e8",
                  edgecolor=_SATELLITE, linewidth=1.4, zorder=3)
    ax.add_patch(sat)
    arm, = ax.plot([], [], color=_ARM, linewidth=3.0, solid_capstyle="round", zorder=4)
    joints, = ax.plot([], [], "o", color="white", markeredgecolor=_ARM, markersize=5, zorder=5)
    trail, = ax.plot([], [], color=_TIP, linewidth=1.6, zorder=6)
    clock = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", fontsize=9, zorder=7)

    def update(i):
        sat.set_xy(_satellite_corners(result, traj.sat_angle[i], points[i, 0]))
        arm.set_data(points[i, 1:, 0], points[i, 1:, 1])
        joints.set_data(points[i, 1:-1, 0], points[i, 1:-1, 1])
        trail.set_data(traj.tip[:i + 1, 0], traj.tip[:i + 1, 1])
        clock.set_text(f"t = {traj.t[i]:5.1f} s   Θ = {math.degrees(traj.sat_angle[i]):+.1f}°")
        return sat, arm, joints, trail, clock

    anim = FuncAnimation(fig, update, frames=[int(i) for i in frames], blit=False, repeat=False,
                         cache_frame_data=False)
    anim.save(str(path), writer=PillowWriter(fps=int(fps)), dpi=dpi)
    return path


# --------------------------------------------------------------------------------------------

FIGURES = {"animation.gif": animate, "time_histories.png": plot_time_histories, "scene.png": plot_scene}
"""What writes each of :data:`planner.plots.plan_data.FIGURE_FILES`."""


FRAMES = {"time_histories.png": time_histories_frame}
"""The figures that can be started before their data: what makes each one's frame."""


def write_figure(data: PlanFigureData, out_dir: Path | str, name: str, frame=None) -> Path:
    """Write the figure ``name`` (one of :data:`planner.plots.plan_data.FIGURE_FILES`) into
    ``out_dir``, drawn into ``frame`` if given (made by ``FRAMES[name]``, not drawn into before)."""
    if frame is None:
        return FIGURES[name](data, Path(out_dir) / name)
    return FIGURES[name](data, Path(out_dir) / name, frame=frame)


PNG_FIGURES = {"time_histories.png": (draw_time_histories, _HISTORIES_DPI), "scene.png": (draw_scene, _SCENE_DPI)}
"""The figures :func:`figure_png` renders: how each is drawn, at what resolution."""


def figure_png(data: PlanFigureData, name: str) -> bytes:
    """The PNG file ``name`` (a key of :data:`PNG_FIGURES`) in memory, the bytes :func:`write_figure` writes."""
    draw, dpi = PNG_FIGURES[name]
    return png_bytes(draw(data), dpi)


def write_plots(result, out_dir: Path | str, animate: bool = False) -> list[Path]:
    """Write ``scene.png``, ``time_histories.png`` (and ``animation.gif``) into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    data = plan_figure_data(result)
    written = [plot_scene(data, out / "scene.png"), plot_time_histories(data, out / "time_histories.png")]
    if animate:
        written.append(_write_gif(data, out / "animation.gif", 20))
    return written
