"""What the figures of a spatial plan draw, taken from a
:class:`planner.spatial.pipeline.SpatialPlanResult` without matplotlib and without the model: plain
arrays (and the scenario and report), so that the plot worker can draw them
(:mod:`planner.plots.background`), as :mod:`planner.plots.plan_data` does for a planar plan."""
from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

__all__ = ["SpatialFigureData", "spatial_figure_data", "SPATIAL_TRAJECTORY_FIELDS"]

SPATIAL_TRAJECTORY_FIELDS = ("t", "attitude", "q", "torque", "tip", "sat_position")
"""The trajectory's arrays the spatial figures read (its spline and the rest stay behind)."""


@dataclass(frozen=True)
class SpatialFigureData:
    """The inputs of the spatial scene, time histories and animation: ``points`` (T, n+1, 3) are
    the joint origins and the tip at each trajectory sample (inertial)."""
    scenario: object
    report: object
    trajectory: SimpleNamespace
    points: np.ndarray


def spatial_figure_data(result) -> SpatialFigureData:
    """The figure inputs of ``result`` (anything with ``scenario``, ``report``, ``trajectory``,
    ``model`` and ``context``); a :class:`SpatialFigureData` is returned as it is."""
    if isinstance(result, SpatialFigureData):
        return result
    traj = result.trajectory
    points = result.model.fn["joint_positions"].batch(traj.attitude, traj.q, result.context.com)
    return SpatialFigureData(scenario=result.scenario, report=result.report,
                             trajectory=SimpleNamespace(**{k: np.asarray(getattr(traj, k))
                                                           for k in SPATIAL_TRAJECTORY_FIELDS}),
                             points=np.asarray(points))
