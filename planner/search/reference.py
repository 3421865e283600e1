"""The BiRRT and RRT main loops in plain Python: the statement of what the compiled search kernel
(``modelgen/kernels/search.c``) does, iteration by iteration, used to test it node for node.

Same random seeds (:func:`planner.search.birrt.sample_blocks`; for the RRT one per iteration,
drawn per block), same extension and edge check, nearest neighbours from the KD-forest; one
extension at a time, so it is slow.  Every swappable part can be replaced by any implementation
of its seam: ``extenders`` (:class:`planner.search.protocols.Extender`, one per tree),
``validator`` (:class:`planner.validity.MotionValidator`) and ``neighbours`` (a factory
``(dim, capacity) -> NearestNeighbours`` for each tree).  Of the connection variants
(:mod:`planner.search.variants`) it states connect until stall and the biased sampling, not the
shooting problem.
"""
from __future__ import annotations

import numpy as np

from ..validity import EdgeValidator
from .birrt import sample_blocks, start_birrt
from .extend import make_extender
from .neighbours import FirstRows
from .result import TreeSearchResult
from .rrt import RRT_XI, start_rrt
from .tree import Tree
from .variants import PAPER, ConnectVariant

__all__ = ["grow_birrt_reference", "grow_rrt_reference"]


def _with_neighbours(tree: Tree, neighbours) -> Tree:
    """The tree re-indexed by another nearest-neighbour structure (roots only, before the search)."""
    if neighbours is not None:
        tree.nn = neighbours(tree.space.dim, len(tree))
    return tree


class _BiRRTLoop:
    """The state of one reference BiRRT: trees, closest pair, counts; one extension at a time."""

    def __init__(self, space, trees, pair, best, validator, extenders, keep: float, connect_steps: int):
        self.space, self.trees, self.pair, self.best = space, trees, list(pair), best
        self.validator, self.extenders, self.keep, self.connect_steps = validator, extenders, keep, connect_steps
        self.last = [(-1, -1), (-1, -1)]     # each tree's previous connection step: (nearest node, target)
        # Each tree's distinct rows (scaled, a zero's sign not counted): a twin of an earlier node is
        # not measured against the other tree (it cannot come closer than its first; measured anyway,
        # SciPy's rounding could let it win by an ulp).  The kernel skips the twins of the torque
        # permutation's trees (its PVM trees have no table, and rows differing in a zero's sign are
        # distinct to it): measuring those gives the same doubles, so the outcome is the same.
        self.firsts = [FirstRows(), FirstRows()]
        for tree, firsts in zip(trees, self.firsts):
            for i in range(len(tree)):
                firsts.add(space.scaled(tree.nodes[i]), i)
        self.stats = {"attempts": 0, "rejected": 0, "repeated_connections": 0, "stalled_connections": 0,
                      "connect_more": 0, "biased_samples": 0, "shots": 0, "shots_accepted": 0}

    def extend(self, t: int, near: np.ndarray, seed: np.ndarray, connect: bool):
        """One extension of tree t from node `near` (an index array of one) toward `seed`: the new
        node's index, or None if its edge is invalid (or a connection step made too little progress)."""
        tree, other = self.trees[t], self.trees[1 - t]
        start = tree.nodes[near]
        states, torques = self.extenders[t](start, seed[None, :])
        self.stats["attempts"] += 1
        if not self.validator(start, states)[0]:
            self.stats["rejected"] += 1
            return None
        # A connection step must get its fraction closer to the target (else: a chase).
        if connect and self.space.distance(states[0, -1], seed) > self.keep * self.space.distance(start[0], seed):
            self.stats["stalled_connections"] += 1
            return None
        new = tree.add(states[:, -1], near, states, torques)[0]
        if self.firsts[t].add(self.space.scaled(tree.nodes[new]), int(new)) != new:
            return int(new)
        d, j = other.nearest(tree.nodes[new][None, :])
        if d[0] < self.best:
            self.best = float(d[0])
            self.pair[t], self.pair[1 - t] = int(new), int(j[0])
        return int(new)

    def connect(self, t: int) -> None:
        """Tree t's connection step toward the other tree's end of the closest pair; with
        connect_steps > 1 continued from each node added while it is valid and makes progress."""
        target = self.pair[1 - t]
        seed = self.trees[1 - t].nodes[target].copy()
        _, near = self.trees[t].nearest(seed[None, :])
        # The same step as this tree's previous connection step would repeat it exactly.
        if self.last[t] == (int(near[0]), target):
            self.stats["repeated_connections"] += 1
            return
        self.last[t] = (int(near[0]), target)
        added = self.extend(t, near, seed, True)
        for _ in range(1, self.connect_steps):
            if added is None:
                break
            self.stats["connect_more"] += 1
            added = self.extend(t, np.array([added]), seed, True)


def grow_birrt_reference(model, scenario, checker, com, peps, rng, *, extension: str = "pvm",
                         iterations: int | None = None, extenders=None, validator=None,
                         neighbours=None, variant: ConnectVariant = PAPER) -> TreeSearchResult:
    if variant.shoot_steps:
        raise ValueError("the shooting problem (modelgen/kernels/shoot.c) has no Python statement here")
    s = scenario.settings
    iterations, space, trees, pair, best = start_birrt(model, scenario, peps, iterations)
    trees = [_with_neighbours(t, neighbours) for t in trees]
    loop = _BiRRTLoop(space, trees, pair, best, validator or EdgeValidator(model, checker, com, s.edge_resolution),
                      extenders or [make_extender(extension, model, s, space, d) for d in (+1, -1)],
                      1.0 - s.connect_min_progress, variant.connect_steps)
    for first, count, *seeds in sample_blocks(space, rng, iterations, s.batch, s.connect_every, variant.bias):
        used = [0, 0]
        for it in range(first, first + count):
            if (it + 1) % s.connect_every == 0:
                for t in (0, 1):
                    loop.connect(t)
                continue
            counts = [len(trees[0]), len(trees[1])]       # a biased seed picks among these nodes
            for t in (0, 1):
                seed = seeds[t][used[t]][:space.dim].copy()
                bias = seeds[t][used[t]][space.dim] if variant.bias > 0 else -1.0
                used[t] += 1
                if bias >= 0.0:
                    seed = trees[1 - t].nodes[int(bias * counts[1 - t])].copy()
                    loop.stats["biased_samples"] += 1
                _, near = trees[t].nearest(seed[None, :])
                loop.extend(t, near, seed, False)
    stats = dict(loop.stats, nodes=[len(trees[0]), len(trees[1])])
    return TreeSearchResult(trees=trees, pair=(loop.pair[0], loop.pair[1]), distance=loop.best, stats=stats)


def grow_rrt_reference(model, scenario, checker, com, rng, *, iterations: int | None = None, extender=None,
                       validator=None, neighbours=None) -> TreeSearchResult:
    s = scenario.settings
    iterations, space, tree, cartesian_distance = start_rrt(model, scenario, com, iterations)
    tree = _with_neighbours(tree, neighbours)
    validator = validator or EdgeValidator(model, checker, com, s.edge_resolution)
    extender = extender or make_extender("pvm", model, s, space, +1)
    best_i, best = 0, float(cartesian_distance(tree.nodes[:1])[0])
    stats = {"attempts": 0, "rejected": 0, "repeated_connections": 0, "stalled_connections": 0}
    for first in range(0, iterations, s.batch):
        for seed in space.sample(rng, min(s.batch, iterations - first)):
            _, near = tree.nearest(seed[None, :])
            start = tree.nodes[near]
            states, torques = extender(start, seed[None, :])
            stats["attempts"] += 1
            if not validator(start, states)[0]:
                stats["rejected"] += 1
                continue
            new = tree.add(states[:, -1], near, states, torques)[0]
            d = float(cartesian_distance(tree.nodes[new][None, :], RRT_XI)[0])
            if d < best:
                best_i, best = int(new), d
    stats["nodes"] = [len(tree)]
    return TreeSearchResult(trees=[tree], pair=(best_i, -1), distance=best, stats=stats)
