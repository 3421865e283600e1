"""The BiRRT (paper Algorithm 1) with PVM or torque-permutation extension.

One main-loop iteration extends each tree once.  The loop runs in the compiled search kernel
(``modelgen/kernels/search.c``), a block of ``settings.batch`` iterations per call, with the
block's random seeds drawn here by NumPy.  :mod:`planner.search.reference` states the same loop
in Python.
"""
from __future__ import annotations

import numpy as np

from ..model import Model
from ..scenario import Scenario
from ..validity import CompiledChecker
from .extend import PVMExtender, TorquePermutationExtender
from .kernel import SearchKernel, nearest_within
from .result import TreeSearchResult, search_start
from .space import StateSpace
from .tree import Tree
from .variants import PAPER, ConnectVariant

__all__ = ["grow_birrt", "start_birrt", "sample_blocks"]


def sample_blocks(space: StateSpace, rng: np.random.Generator, iterations: int, block: int, connect_every: int,
                  bias: float = 0.0):
    """The main loop's iterations in blocks: (first, count, seeds of tree 1, seeds of tree 2), one
    random seed per tree for each iteration that is not a connection iteration (every k-th).
    Drawn in iteration order, tree 1's seed first: the same seeds whatever the block size.

    With ``bias`` > 0 (:mod:`planner.search.variants`) each seed has one more column, the bias
    number: -1 for a random seed, else b in [0, 1), which makes the kernel take the other tree's
    node floor(b x its node count) instead (probability ``bias``)."""
    for first in range(0, iterations, block):
        it = np.arange(first, min(first + block, iterations))
        m = int(((it + 1) % connect_every != 0).sum())
        if bias > 0.0:
            seeds, u = space.sample(rng, 2 * m, extra=1)
            seeds = np.column_stack([seeds, np.where(u[:, 0] < bias, u[:, 0] / bias, -1.0)])
        else:
            seeds = space.sample(rng, 2 * m)
        seeds = seeds.reshape(m, 2, -1)
        yield first, len(it), seeds[:, 0], seeds[:, 1]


def start_birrt(model: Model, scenario: Scenario, peps, iterations: int | None):
    """Both trees and the closest pair before the first iteration."""
    iterations, space, start, substeps = search_start(model, scenario, iterations)
    trees = [Tree(space, start, iterations, substeps, +1), Tree(space, peps, iterations, substeps, -1)]
    # The kernel's own query (its k-d tree, its sums): the Python forest would import SciPy's for
    # a few hundred PEPs, and nothing else in a compiled search needs SciPy.
    d0, j0 = nearest_within(model, trees[1].nodes[:len(trees[1])], start[None, :], space.scale, np.inf)
    return iterations, space, trees, (0, int(j0[0]) if np.isfinite(d0[0]) else -1), float(d0[0])


def grow_birrt(model: Model, scenario: Scenario, checker: CompiledChecker, com: np.ndarray,
               peps: np.ndarray, rng: np.random.Generator, *, extension: str = "pvm",
               iterations: int | None = None, progress=None, variant: ConnectVariant = PAPER) -> TreeSearchResult:
    """BiRRT in the compiled search kernel, one block of iterations per call;
    :func:`planner.search.reference.grow_birrt_reference` states the same loop in Python (for the
    paper's planners: ``variant`` :data:`planner.search.variants.PAPER`)."""
    s = scenario.settings
    iterations, space, trees, pair, best = start_birrt(model, scenario, peps, iterations)
    combos = TorquePermutationExtender(model, s, space, +1).combos if extension == "torque" else None
    kernel = SearchKernel(model, checker, com, trees, scale=space.scale, resolution=s.edge_resolution,
                          connect_every=s.connect_every, min_progress=s.connect_min_progress, dt=s.dt,
                          pair=pair, best=best, combos=combos,
                          gains=[PVMExtender(model, s, d).gains for d in (+1, -1)], variant=variant,
                          lanes=s.pvm_arithmetic == "lanes")
    for first, count, seeds0, seeds1 in sample_blocks(space, rng, iterations, s.batch, s.connect_every,
                                                      variant.bias):
        kernel.run(first, count, seeds0, seeds1)
        if progress is not None:
            progress(count, kernel.best)
    stats = dict(kernel.stats, nodes=[len(trees[0]), len(trees[1])])
    return TreeSearchResult(trees=trees, pair=kernel.pair, distance=kernel.best, stats=stats)
