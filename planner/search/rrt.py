"""The single-tree RRT PVM baseline: one tree from the start; the delivered node minimises the
Cartesian D = ξ1 ‖Δd_tip‖ + ξ2 |Δθ_tip| (paper Eq. 35).  It cannot constrain the final satellite
angle.  Runs in the compiled search kernel; :func:`planner.search.reference.grow_rrt_reference`
is the same loop in Python."""
from __future__ import annotations

import numpy as np

from ..libm import arctan2
from ..model import Model
from ..scenario import Scenario
from ..validity import CompiledChecker
from .extend import PVMExtender
from .kernel import SearchKernel
from .result import TreeSearchResult, search_start
from .tree import Tree

__all__ = ["grow_rrt", "start_rrt", "RRT_XI"]

RRT_XI = (1.0, 1.0)     # ξ1, ξ2 of the RRT's Cartesian distance (paper Eq. 35)


def start_rrt(model: Model, scenario: Scenario, com, iterations: int | None):
    """The RRT's tree and the Cartesian distance D (paper Eq. 35) of nodes to the goal pose."""
    iterations, space, start, substeps = search_start(model, scenario, iterations)
    tree = Tree(space, start, iterations, substeps, +1)
    goal_xy, goal_angle = np.asarray(scenario.goal.tip_position), scenario.goal.tip_angle

    def cartesian_distance(nodes, xi=RRT_XI):
        tip = model.fn["tip_pose"].batch(nodes[:, 0], nodes[:, 1:model.n + 1], com)
        turn = np.exp(1j * (tip[:, 2] - goal_angle))
        dang = arctan2(turn.imag, turn.real)            # np.angle, by libm's atan2 on every CPU
        return xi[0] * np.linalg.norm(tip[:, :2] - goal_xy, axis=1) + xi[1] * np.abs(dang)

    return iterations, space, tree, cartesian_distance


def grow_rrt(model: Model, scenario: Scenario, checker: CompiledChecker, com: np.ndarray,
             rng: np.random.Generator, *, iterations: int | None = None, progress=None) -> TreeSearchResult:
    """RRT PVM in the compiled search kernel, one block of ``settings.batch`` iterations per call."""
    s = scenario.settings
    iterations, space, tree, cartesian_distance = start_rrt(model, scenario, com, iterations)
    best = float(cartesian_distance(tree.nodes[:1])[0])
    kernel = SearchKernel(model, checker, com, [tree], scale=space.scale, resolution=s.edge_resolution,
                          connect_every=s.connect_every, min_progress=0.0, dt=s.dt, pair=(0, -1), best=best,
                          combos=None, gains=[PVMExtender(model, s, +1).gains], lanes=s.pvm_arithmetic == "lanes")
    goal = np.r_[scenario.goal.tip_position, scenario.goal.tip_angle, RRT_XI]
    for first in range(0, iterations, s.batch):
        count = min(s.batch, iterations - first)
        kernel.run_rrt(space.sample(rng, count), goal)
        if progress is not None:
            progress(count, kernel.best)
    stats = dict(kernel.stats, nodes=[len(tree)])
    return TreeSearchResult(trees=[tree], pair=(kernel.pair[0], -1), distance=kernel.best, stats=stats)
