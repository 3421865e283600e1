"""The tree planners: BiRRT (PVM or torque permutation) and the single-tree RRT PVM baseline.

One main-loop iteration extends each tree once (paper Algorithm 1).  The BiRRT runs in the
compiled search kernel (modelgen/templates/search.c), a block of `settings.batch` iterations per
call, with the block's random seeds drawn here by NumPy; so does the RRT baseline.
planner.search_reference states both loops in Python.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .extend import PVMExtender, TorquePermutationExtender
from .model import Model
from .scenario import Scenario
from .space import StateSpace
from .tree import Tree
from .validity import CompiledChecker

__all__ = ["TreeSearchResult", "grow_birrt", "grow_rrt", "RRT_XI"]

RRT_XI = (1.0, 1.0)     # ξ1, ξ2 of the RRT's Cartesian distance (paper Eq. 35)


@dataclass
class TreeSearchResult:
    trees: list[Tree]
    pair: tuple[int, int]          # (node in tree 1, node in tree 2), or (best node, -1) for RRT
    distance: float                # Eq. 21 between the pair; the Cartesian D (Eq. 35) for RRT
    stats: dict = field(default_factory=dict)


def _make_extender(kind: str, model: Model, scenario: Scenario, space: StateSpace, direction: int):
    if kind == "torque":
        return TorquePermutationExtender(model, scenario.settings, space, direction)
    return PVMExtender(model, scenario.settings, direction)


def _setup(model: Model, scenario: Scenario, iterations: int | None):
    """What every tree planner starts from: iteration count, space, start node, substeps."""
    s = scenario.settings
    iterations = s.iterations if iterations is None else iterations
    start = np.r_[scenario.start.sat_angle, scenario.start.joints, np.zeros(model.n + 1)]
    substeps = model.fn["propagate"].outputs[0][1]
    return iterations, StateSpace.for_scenario(scenario), start, substeps


def sample_blocks(space: StateSpace, rng: np.random.Generator, iterations: int, block: int, connect_every: int):
    """The main loop's iterations in blocks: (first, count, seeds of tree 1, seeds of tree 2), one
    random seed per tree for each iteration that is not a connection iteration (every k-th).
    Drawn in iteration order, tree 1's seed first: the same seeds whatever the block size."""
    for first in range(0, iterations, block):
        it = np.arange(first, min(first + block, iterations))
        m = int(((it + 1) % connect_every != 0).sum())
        seeds = space.sample(rng, 2 * m).reshape(m, 2, space.dim)
        yield first, len(it), seeds[:, 0], seeds[:, 1]


def start_birrt(model: Model, scenario: Scenario, peps, iterations: int | None):
    """Both trees and the closest pair before the first iteration."""
    iterations, space, start, substeps = _setup(model, scenario, iterations)
    trees = [Tree(space, start, iterations, substeps, +1), Tree(space, peps, iterations, substeps, -1)]
    d0, j0 = trees[1].nearest(start[None, :])
    return iterations, space, trees, (0, int(j0[0])), float(d0[0])


def grow_birrt(model: Model, scenario: Scenario, checker: CompiledChecker, com: np.ndarray,
               peps: np.ndarray, rng: np.random.Generator, *, extension: str = "pvm",
               iterations: int | None = None, progress=None) -> TreeSearchResult:
    """BiRRT (paper Algorithm 1) in the compiled search kernel, one block of iterations per call;
    planner.search_reference.grow_birrt_reference states the same loop in Python."""
    from .search_kernel import SearchKernel

    s = scenario.settings
    iterations, space, trees, pair, best = start_birrt(model, scenario, peps, iterations)
    combos = TorquePermutationExtender(model, s, space, +1).combos if extension == "torque" else None
    kernel = SearchKernel(model, checker, com, trees, scale=space.scale, resolution=s.edge_resolution,
                          connect_every=s.connect_every, min_progress=s.connect_min_progress, dt=s.dt,
                          pair=pair, best=best, combos=combos,
                          gains=[PVMExtender(model, s, d).gains for d in (+1, -1)])
    for first, count, seeds0, seeds1 in sample_blocks(space, rng, iterations, s.batch, s.connect_every):
        kernel.run(first, count, seeds0, seeds1)
        if progress is not None:
            progress(count, kernel.best)
    stats = dict(kernel.stats, nodes=[len(trees[0]), len(trees[1])])
    return TreeSearchResult(trees=trees, pair=kernel.pair, distance=kernel.best, stats=stats)


def start_rrt(model: Model, scenario: Scenario, com, iterations: int | None):
    """The RRT's tree and the Cartesian distance D (paper Eq. 35) of nodes to the goal pose."""
    iterations, space, start, substeps = _setup(model, scenario, iterations)
    tree = Tree(space, start, iterations, substeps, +1)
    goal_xy, goal_angle = np.asarray(scenario.goal.tip_position), scenario.goal.tip_angle

    def cartesian_distance(nodes, xi=RRT_XI):
        tip = model.fn["tip_pose"].batch(nodes[:, 0], nodes[:, 1:model.n + 1], com)
        dang = np.angle(np.exp(1j * (tip[:, 2] - goal_angle)))
        return xi[0] * np.linalg.norm(tip[:, :2] - goal_xy, axis=1) + xi[1] * np.abs(dang)

    return iterations, space, tree, cartesian_distance


def grow_rrt(model: Model, scenario: Scenario, checker: CompiledChecker, com: np.ndarray,
             rng: np.random.Generator, *, iterations: int | None = None, progress=None) -> TreeSearchResult:
    """RRT PVM: one tree from the start; the delivered node minimises the Cartesian
    D = ξ1 ‖Δd_tip‖ + ξ2 |Δθ_tip| (paper Eq. 35).  The final satellite angle is not constrained.
    Runs in the compiled search kernel; planner.search_reference.grow_rrt_reference is the same
    loop in Python."""
    from .search_kernel import SearchKernel

    s = scenario.settings
    iterations, space, tree, cartesian_distance = start_rrt(model, scenario, com, iterations)
    best = float(cartesian_distance(tree.nodes[:1])[0])
    kernel = SearchKernel(model, checker, com, [tree], scale=space.scale, resolution=s.edge_resolution,
                          connect_every=s.connect_every, min_progress=0.0, dt=s.dt, pair=(0, -1), best=best,
                          combos=None,
                          gains=[PVMExtender(model, s, +1).gains])
    goal = np.r_[scenario.goal.tip_position, scenario.goal.tip_angle, RRT_XI]
    for first in range(0, iterations, s.batch):
        count = min(s.batch, iterations - first)
        kernel.run_rrt(space.sample(rng, count), goal)
        if progress is not None:
            progress(count, kernel.best)
    stats = dict(kernel.stats, nodes=[len(tree)])
    return TreeSearchResult(trees=[tree], pair=(kernel.pair[0], -1), distance=kernel.best, stats=stats)
