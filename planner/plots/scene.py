"""What the figures of a plan and of the test bed share: the scene's obstacles, margins and goal,
the view that holds everything drawn, and figures on an Agg canvas (no pyplot: no backend switch,
no global figure registry, nothing to close).  ``result`` arguments need ``scenario`` only."""
from __future__ import annotations

import io
import math

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Polygon

__all__ = ["rectangle", "draw_environment", "circle", "scene_box", "scene_figure", "apply_box", "new_figure",
           "margins_in_inches", "png_bytes", "SCENE_MARGINS", "OBSTACLE", "MARGIN", "GOAL"]

OBSTACLE, MARGIN, GOAL = "#8c8c8c", "#4d4d4d", "#2ca02c"


def rectangle(center, size, angle) -> np.ndarray:
    """The 4 corners (4, 2), counter-clockwise, of a rectangle of full side lengths ``size``."""
    hx, hy = float(size[0]) / 2.0, float(size[1]) / 2.0
    local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
    c, s = math.cos(angle), math.sin(angle)
    return np.asarray(center, dtype=float) + local @ np.array([[c, s], [-s, c]])


def draw_environment(ax, result) -> None:
    """Obstacles (filled), their inflated margins (dashed) and the goal (marker, arrow, tolerance)."""
    sc = result.scenario
    for k, ob in enumerate(sc.obstacles):
        ax.add_patch(Polygon(rectangle(ob.center, ob.size, ob.angle), closed=True, facecolor=OBSTACLE,
                             edgecolor="black", linewidth=0.8, zorder=2, label="obstacle" if k == 0 else None))
        if sc.margin > 0:
            inflated = (ob.size[0] + 2 * sc.margin, ob.size[1] + 2 * sc.margin)
            ax.add_patch(Polygon(rectangle(ob.center, inflated, ob.angle), closed=True, fill=False,
                                 edgecolor=MARGIN, linestyle="--", linewidth=0.9, zorder=2,
                                 label=f"margin {sc.margin * 100:g} cm" if k == 0 else None))
    g = sc.goal
    gx, gy = g.tip_position
    ax.add_patch(circle(gx, gy, g.position_tolerance))
    arrow = 0.6 * max(g.position_tolerance, 0.05) + 0.05
    ax.annotate("", xy=(gx + arrow * math.cos(g.tip_angle), gy + arrow * math.sin(g.tip_angle)), xytext=(gx, gy),
                arrowprops=dict(arrowstyle="-|>", color=GOAL, linewidth=1.6), zorder=6)
    ax.plot([gx], [gy], marker="*", markersize=13, color=GOAL, markeredgecolor="black", markeredgewidth=0.6,
            linestyle="none", zorder=7, label=f"goal ({math.degrees(g.tip_angle):.0f}°)")


def circle(x, y, r):
    a = np.linspace(0.0, 2 * math.pi, 73)
    return Polygon(np.column_stack([x + r * np.cos(a), y + r * np.sin(a)]), closed=True, fill=False,
                   edgecolor=GOAL, linestyle=":", linewidth=1.0, zorder=6)


def scene_box(result, points: np.ndarray, extra: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Lower-left and upper-right corners (m) of a view holding everything drawn, padded."""
    sc = result.scenario
    clouds = [points.reshape(-1, 2), np.atleast_2d(np.asarray(sc.goal.tip_position, dtype=float))]
    reach = 0.5 * math.hypot(*sc.robot.satellite.size)     # a rotated satellite box stays inside this
    clouds += [points[:, 0] + reach, points[:, 0] - reach]
    for ob in sc.obstacles:
        clouds.append(rectangle(ob.center, (ob.size[0] + 2 * sc.margin, ob.size[1] + 2 * sc.margin), ob.angle))
    clouds.extend(np.asarray(e, dtype=float).reshape(-1, 2) for e in extra)
    allp = np.concatenate(clouds)
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    pad = 0.05 * float(np.max(hi - lo)) + 0.05
    return lo - pad, hi + pad


SCENE_MARGINS = (0.8, 0.2, 0.55, 0.7)
"""Left, right, bottom and top margins (inches) around a scene's axes: tick labels and axis label
on the left and below, a two-line title above.  :func:`scene_figure` adds them to the axes' size."""


def scene_figure(box, axes_width: float, side: float, dpi: float = 100.0) -> Figure:
    """A figure whose axes (``axes_width`` inches wide, plus ``side`` inches on the right for a
    legend) fit the view ``box`` at equal aspect, so equal scaling leaves no empty bands.  The
    margins are fixed (:data:`SCENE_MARGINS`), not fitted: see :func:`margins_in_inches`."""
    lo, hi = box
    ratio = float((hi[1] - lo[1]) / (hi[0] - lo[0]))
    height = min(max(ratio * axes_width, 2.5), 9.0)
    left, right, bottom, top = SCENE_MARGINS
    fig = new_figure(axes_width + side + left + right, height + bottom + top, dpi)
    margins_in_inches(fig, left=left, right=side + right, bottom=bottom, top=top)
    return fig


def margins_in_inches(fig: Figure, *, left: float, right: float, bottom: float, top: float,
                      columns: int = 1, rows: int = 1, column_gap: float = 0.0, row_gap: float = 0.0) -> None:
    """Place the subplots of ``fig`` with margins and gaps given in inches.

    Used instead of ``tight_layout``, which measures every tick label and legend to find the
    same margins and costs more than drawing the figure (0.3 s of the time histories' 0.7 s)."""
    width, height = fig.get_size_inches()
    axes_width = (width - left - right - (columns - 1) * column_gap) / columns
    axes_height = (height - bottom - top - (rows - 1) * row_gap) / rows
    fig.subplots_adjust(left=left / width, right=1.0 - right / width, bottom=bottom / height,
                        top=1.0 - top / height, wspace=column_gap / axes_width, hspace=row_gap / axes_height)


def apply_box(ax, box) -> None:
    lo, hi = box
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal", adjustable="box")


def png_bytes(fig: Figure, dpi: float) -> bytes:
    """The PNG file of ``fig`` at ``dpi`` in memory (what ``savefig`` would write)."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi)
    return buffer.getvalue()


def new_figure(width: float, height: float, dpi: float = 100.0) -> Figure:
    fig = Figure(figsize=(width, height), dpi=dpi)
    FigureCanvasAgg(fig)
    return fig
