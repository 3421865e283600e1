"""Figures of one spatial planning result: the 3-D scene at several instants with the tip path,
the time histories of attitude, joints and torques, and an optional GIF animation.

Every function takes a :class:`planner.spatial.pipeline.SpatialPlanResult` or the
:class:`planner.plots.spatial_data.SpatialFigureData` taken from one; ``plot_*`` and
``animate_spatial`` write one file, ``draw_*`` return the figure they save.  ``FIGURES``,
``FRAMES``, ``write_figure`` and ``figure_png`` are what the plot worker calls
(:mod:`planner.plots.background`), as for a planar plan's figures.
"""
from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
from matplotlib.animation import FuncAnimation, PillowWriter

from ..spatial.quaternion import quat_angle
from .scene import new_figure, png_bytes
from .spatial_data import spatial_figure_data

__all__ = ["plot_spatial_scene", "plot_spatial_time_histories", "animate_spatial", "write_spatial_plots",
           "draw_spatial_scene", "draw_spatial_time_histories", "write_figure", "figure_png", "FIGURES", "FRAMES",
           "PNG_FIGURES"]

_SNAPSHOTS = 5                      # arm snapshots: start, end and 3 between
_MAX_FRAMES = 120
_ARM, _SATELLITE, _OBSTACLE, _TIP, _GOAL = "#1f4e9c", "#555555", "#8c564b", "#d62728", "#2ca02c"


def _box_edges(center, rotation, size):
    """The 12 edges of a box as (2, 3) segments."""
    half = np.asarray(size) / 2
    corners = {s: np.asarray(center) + np.asarray(rotation) @ (np.array(s) * half)
               for s in itertools.product((-1, 1), repeat=3)}
    return [(corners[a], corners[b]) for a, b in itertools.combinations(corners, 2)
            if sum(x != y for x, y in zip(a, b)) == 1]


def _satellite_edges(result, k: int):
    """The satellite's boxes (bus, arrays) at trajectory sample k."""
    traj, sat = result.trajectory, result.scenario.robot.satellite
    w, x, y, z = traj.attitude[k]
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                  [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                  [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    c = traj.sat_position[k]
    edges = _box_edges(c, R, sat.size)
    for b in sat.boxes:
        edges += _box_edges(c + R @ np.asarray(b.center), R @ np.asarray(b.rotation), b.size)
    return edges


def _draw_obstacles(ax, result):
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 16), np.linspace(0, np.pi, 9))
    for o in result.scenario.obstacles:
        if hasattr(o, "radius"):
            c, r = np.asarray(o.center), o.radius
            ax.plot_wireframe(c[0] + r * np.cos(u) * np.sin(v), c[1] + r * np.sin(u) * np.sin(v),
                              c[2] + r * np.cos(v), color=_OBSTACLE, linewidth=0.5)
        else:
            for a, b in _box_edges(o.center, o.rotation, o.size):
                ax.plot(*np.array([a, b]).T, color=_OBSTACLE, linewidth=1.2)


def _obstacle_corners(result) -> np.ndarray:
    out = [np.zeros((0, 3))]
    for o in result.scenario.obstacles:
        if hasattr(o, "radius"):
            out.append(np.asarray(o.center) + o.radius * np.vstack([np.eye(3), -np.eye(3)]))
        else:
            out.append(np.array([p for edge in _box_edges(o.center, o.rotation, o.size) for p in edge]))
    return np.concatenate(out)


def _bus_corners(result) -> np.ndarray:
    """The satellite bus's corners at the start (its arrays reach far out: left out of the view)."""
    return np.array([p for edge in _satellite_edges(result, 0)[:12] for p in edge])


def _equal_axes(ax, points):
    lo, hi = points.min(axis=0), points.max(axis=0)
    mid, half = (lo + hi) / 2, (hi - lo).max() / 2 + 0.05
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(mid[2] - half, mid[2] + half)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")


def _title(result) -> str:
    r = result.report
    return (f"{r.scenario} · {r.planner} · seed {r.seed} · {r.status.value} · final tip "
            f"{r.final.tip_position_error_m * 1000:.3f} mm, {math.degrees(r.final.tip_angle_error_rad):.3f}° · "
            f"tilt {math.degrees(r.final.satellite_tilt_rad):.2f}°")


_SCENE_DPI, _HISTORIES_DPI = 120, 110


def plot_spatial_scene(result, path: Path | str, dpi: int = _SCENE_DPI) -> Path:
    """The scene: satellite and arm at several instants (fading), obstacles, tip path, goal."""
    draw_spatial_scene(result).savefig(path, dpi=dpi)
    return Path(path)


def draw_spatial_scene(result):
    """The figure :func:`plot_spatial_scene` saves."""
    result = spatial_figure_data(result)
    traj, points = result.trajectory, result.points
    fig = new_figure(8.0, 7.0)
    ax = fig.add_subplot(projection="3d")
    _draw_obstacles(ax, result)
    picks = np.unique(np.round(np.linspace(0, len(traj.t) - 1, _SNAPSHOTS)).astype(int))
    for rank, k in enumerate(picks):
        alpha = 0.25 + 0.75 * rank / max(1, len(picks) - 1)
        for a, b in _satellite_edges(result, k):
            ax.plot(*np.array([a, b]).T, color=_SATELLITE, linewidth=0.6, alpha=alpha)
        ax.plot(*points[k].T, color=_ARM, linewidth=3.0, alpha=alpha, solid_capstyle="round")
    ax.plot(*traj.tip[:, :3].T, color=_TIP, linewidth=1.5, label="tip path")
    goal = np.asarray(result.scenario.goal.tip_position)
    ax.scatter(*goal, color=_GOAL, s=40, label="goal")
    ax.legend(loc="upper left", fontsize=8)
    _equal_axes(ax, np.concatenate([points.reshape(-1, 3), goal[None, :], _obstacle_corners(result),
                                    _bus_corners(result)]))
    ax.set_title(_title(result), fontsize=8)
    fig.tight_layout()
    return fig


def _rpy(e) -> np.ndarray:
    """Roll, pitch, yaw (deg; R = Rz Ry Rx) of quaternions (T, 4)."""
    w, x, y, z = e.T
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1, 1))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.degrees(np.column_stack([roll, pitch, yaw]))


def plot_spatial_time_histories(result, path: Path | str, dpi: int = _HISTORIES_DPI) -> Path:
    """Satellite attitude (roll, pitch, yaw) and tilt, joint angles, joint torques, distance to the goal."""
    draw_spatial_time_histories(result).savefig(path, dpi=dpi)
    return Path(path)


def draw_spatial_time_histories(result):
    """The figure :func:`plot_spatial_time_histories` saves (it reads the trajectory, scenario and
    report only: a result or its figure data)."""
    traj, sc = result.trajectory, result.scenario
    fig = new_figure(8.0, 9.0)
    axes = fig.subplots(4, 1, sharex=True)
    rpy = _rpy(traj.attitude)
    tilt = np.degrees(quat_angle(traj.attitude, np.asarray(sc.start.sat_quat)))
    for j, name in enumerate(("roll", "pitch", "yaw")):
        axes[0].plot(traj.t, rpy[:, j], label=name)
    axes[0].plot(traj.t, tilt, "k--", linewidth=1.0, label="tilt")
    axes[0].axhline(math.degrees(sc.goal.satellite_max_tilt), color="k", linewidth=0.6, linestyle=":")
    axes[0].set_ylabel("satellite (deg)")
    axes[1].plot(traj.t, np.degrees(traj.q))
    axes[1].set_ylabel("joints (deg)")
    axes[2].plot(traj.t, traj.torque)
    axes[2].set_ylabel("torques (N m)")
    axes[3].plot(traj.t, np.linalg.norm(traj.tip[:, :3] - np.asarray(sc.goal.tip_position), axis=1), color=_TIP)
    axes[3].set_ylabel("tip to goal (m)")
    axes[3].set_xlabel("t (s)")
    axes[0].legend(fontsize=7, ncol=4)
    for ax in axes:
        ax.grid(True, linewidth=0.4, alpha=0.5)
    axes[0].set_title(_title(result), fontsize=8)
    fig.tight_layout()
    return fig


def animate_spatial(result, path: Path | str, fps: int = 15, dpi: int = 70) -> Path:
    """A GIF of the satellite and arm moving along the delivered trajectory (at most 120 frames)."""
    result = spatial_figure_data(result)
    traj, points = result.trajectory, result.points
    frames = np.unique(np.round(np.linspace(0, len(traj.t) - 1, min(_MAX_FRAMES, len(traj.t)))).astype(int))
    fig = new_figure(6.0, 5.5)
    ax = fig.add_subplot(projection="3d")
    _draw_obstacles(ax, result)
    goal = np.asarray(result.scenario.goal.tip_position)
    ax.scatter(*goal, color=_GOAL, s=30)
    _equal_axes(ax, np.concatenate([points.reshape(-1, 3), goal[None, :], _obstacle_corners(result),
                                    _bus_corners(result)]))
    sat_lines = [ax.plot([], [], [], color=_SATELLITE, linewidth=0.8)[0] for _ in _satellite_edges(result, 0)]
    arm, = ax.plot([], [], [], color=_ARM, linewidth=3.0)
    trail, = ax.plot([], [], [], color=_TIP, linewidth=1.2)
    title = ax.set_title("", fontsize=9)

    def update(k):
        for line, (a, b) in zip(sat_lines, _satellite_edges(result, k)):
            line.set_data_3d(*np.array([a, b]).T)
        arm.set_data_3d(*points[k].T)
        trail.set_data_3d(*traj.tip[:k + 1, :3].T)
        title.set_text(f"{result.scenario.name}  t = {traj.t[k]:5.1f} s")
        return [*sat_lines, arm, trail, title]

    anim = FuncAnimation(fig, update, frames=[int(k) for k in frames], blit=False, repeat=False,
                         cache_frame_data=False)
    anim.save(str(path), writer=PillowWriter(fps=fps), dpi=dpi)
    return Path(path)


def write_spatial_plots(result, out_dir: Path | str, animate: bool = False) -> list[Path]:
    """Write ``scene.png``, ``time_histories.png`` (and ``animation.gif``) into ``out_dir``."""
    out, data = Path(out_dir), spatial_figure_data(result)
    written = [plot_spatial_scene(data, out / "scene.png"), plot_spatial_time_histories(data,
                                                                                        out / "time_histories.png")]
    if animate:
        written.append(animate_spatial(data, out / "animation.gif"))
    return written


FIGURES = {"animation.gif": animate_spatial, "time_histories.png": plot_spatial_time_histories,
           "scene.png": plot_spatial_scene}
"""What writes each of :data:`planner.plots.plan_data.FIGURE_FILES` for a spatial plan."""

FRAMES: dict = {}
"""Figures started before their data: none (the scene's axes depend on the plan's extent, and the
time histories' layout is measured by ``tight_layout``)."""

PNG_FIGURES = {"time_histories.png": (draw_spatial_time_histories, _HISTORIES_DPI),
               "scene.png": (draw_spatial_scene, _SCENE_DPI)}
"""The figures :func:`figure_png` renders: how each is drawn, at what resolution."""


def write_figure(data, out_dir: Path | str, name: str, frame=None) -> Path:
    """Write the figure ``name`` (one of :data:`planner.plots.plan_data.FIGURE_FILES`) into ``out_dir``
    (``frame``: none is ever made, see :data:`FRAMES`)."""
    return FIGURES[name](data, Path(out_dir) / name)


def figure_png(data, name: str) -> bytes:
    """The PNG file ``name`` (a key of :data:`PNG_FIGURES`) in memory, the bytes :func:`write_figure` writes."""
    draw, dpi = PNG_FIGURES[name]
    return png_bytes(draw(data), dpi)
