"""A small smoothing case on spatial-hinge's Panda, shared by the spatial smoothing tests
(tests/planner/spatial/test_smooth.py, test_path_kernel.py): its context with 60 resampled points
and 5 shortcut sweeps (for speed), a kinked joint path from the start, and the goal moved to that
path's end within a tolerance."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

HINGE = Path(__file__).resolve().parents[1] / "params" / "scenarios" / "spatial_hinge.toml"
POINTS = 60


def smoothing_context():
    from planner.model import load_model
    from planner.scenario_spatial import load_spatial_scenario
    from planner.spatial.context import SpatialContext
    sc = load_spatial_scenario(HINGE)
    sc = dataclasses.replace(sc, settings=sc.settings.replace(smooth_points=POINTS, smooth_sweeps=5))
    return SpatialContext.build(sc, load_model(sc.robot.path))


def kinked_path(ctx) -> np.ndarray:
    """A joint path from the start with a detour: 11 points on two straight legs."""
    q1 = ctx.q0 + np.array([0.25, 0.2, -0.2, 0.25, 0.3, -0.2, 0.3])
    mid = 0.5 * (ctx.q0 + q1) + np.array([0.15, -0.1, 0.1, 0.1, -0.1, 0.1, 0.1])
    return np.vstack([np.linspace(ctx.q0, mid, 6), np.linspace(mid, q1, 6)[1:]])


def goal_at_the_end(ctx, q, tolerance, angle_tolerance=None, max_tilt=None):
    """The context with its goal at the tip pose that q's end reaches, within ``tolerance`` (m, and
    rad unless ``angle_tolerance`` is given), the tilt bound ``max_tilt`` (default the goal's)."""
    from planner.scenario_spatial import SpatialGoal
    e = ctx.attitudes(q)[-1]
    tip = ctx.model.fn["tip_pose"](e, q[-1], ctx.com)
    goal = SpatialGoal(tuple(tip[:3]), tuple(tip[3:]), position_tolerance=tolerance,
                       angle_tolerance=tolerance if angle_tolerance is None else angle_tolerance)
    if max_tilt is not None:
        goal = dataclasses.replace(goal, satellite_max_tilt=max_tilt)
    return dataclasses.replace(ctx, scenario=dataclasses.replace(ctx.scenario, goal=goal))
