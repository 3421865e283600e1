"""What the figures of a planar plan draw, taken from a :class:`planner.pipeline.PlanResult`
without matplotlib and without the model: plain arrays, so that another process can draw them
(:mod:`planner.plots.background`)."""
from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

__all__ = ["PlanFigureData", "plan_figure_data", "figure_names", "FIGURE_FILES", "TRAJECTORY_FIELDS"]

FIGURE_FILES = ("animation.gif", "time_histories.png", "scene.png")
"""A plan's figure files, slowest to draw first (the animation is written only if asked for)."""

TRAJECTORY_FIELDS = ("t", "sat_angle", "q", "dq", "tip", "torque")
"""The trajectory's arrays the figures read (its spline and the rest stay behind)."""


def figure_names(animate: bool) -> list[str]:
    """The figure files of a plan: the two plots, and the animation if asked for."""
    return [name for name in FIGURE_FILES if animate or name != "animation.gif"]


@dataclass(frozen=True)
class PlanFigureData:
    """The inputs of the scene, the time histories and the animation.

    ``points`` (T, n+2, 2) are the satellite CoM, joints 1..n and the tip at each trajectory
    sample; ``raw_tip`` (R, 2) the raw connected path's tip; ``com`` (2,) the system CoM."""
    scenario: object
    report: object
    trajectory: SimpleNamespace
    points: np.ndarray
    raw_tip: np.ndarray
    com: np.ndarray


def plan_figure_data(result) -> PlanFigureData:
    """The figure inputs of ``result`` (anything with ``scenario``, ``trajectory``, ``raw_path``,
    ``model`` and ``report``); a :class:`PlanFigureData` is returned as it is."""
    if isinstance(result, PlanFigureData):
        return result
    sc, traj, raw = result.scenario, result.trajectory, result.raw_path
    com = np.asarray(result.model.system_com(sc.start.sat_angle, np.asarray(sc.start.joints, dtype=float)))

    def points(sat_angle, q) -> np.ndarray:
        sat_angle = np.atleast_1d(np.asarray(sat_angle, dtype=float))
        q = np.atleast_2d(np.asarray(q, dtype=float))
        return result.model.fn["joint_positions"].batch(sat_angle, q, com)

    raw_tip = points(raw.sat_angle, raw.q)[:, -1] if len(raw.q) else np.zeros((0, 2))
    return PlanFigureData(scenario=sc, report=result.report,
                          trajectory=SimpleNamespace(**{k: np.asarray(getattr(traj, k)) for k in TRAJECTORY_FIELDS}),
                          points=points(traj.sat_angle, traj.q), raw_tip=raw_tip, com=com)
