"""The spatial BiRRT PVM (paper Algorithm 1 on the spatial model): tree 1 grows forward in time from
the start, tree 2 backward in time from the PEPs; every k-th iteration a tree grows toward the
other tree's node of the closest cross-tree pair, otherwise toward a random seed.  Each extension
is one call of the compiled ``extend_pvm``; nearest nodes are exact under the geodesic metric
(the brute force's, found by :class:`planner.spatial.nearest.SpatialNearest`); an edge is kept if
its densely interpolated states are valid at the planning margin; a connection step must get
``connect_min_progress`` closer to its target, and an exact repeat of a tree's previous connection
step is skipped, as in the planar kernel.

Two of the planar connection variants (:mod:`planner.search.variants`, docs/design.md 3.13) run
here too, with the same parameters and meaning: ``connect_steps`` > 1, connect until stall (a
connection step extends again from the node it added toward the same target while each extension
is valid and makes the progress, at most ``connect_steps`` extensions), and ``bias`` > 0, each
random seed replaced with that probability by a node of the other tree drawn uniformly from the
nodes it had when the iteration began (two more uniform draws per seed, only when ``bias`` > 0,
so the paper's search draws exactly what it drew before).  The shooting variant has no spatial
counterpart yet."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..search.tree import Branches
from ..search.variants import PAPER, VARIANTS, ConnectVariant
from .context import SpatialContext
from .nearest import SpatialNearest
from .space import SpatialSpace

__all__ = ["SpatialTree", "SpatialSearchResult", "grow_spatial_birrt", "run_spatial_birrt"]


class SpatialTree(Branches):
    """Nodes, parents, the edge states into each node (in the tree's own time direction) and the
    torques that made them, in arrays grown by doubling."""

    def __init__(self, roots: np.ndarray, substeps: int, direction: int):
        roots = np.atleast_2d(roots)
        cap = max(64, 2 * len(roots))
        dim = roots.shape[1]
        self.nodes, self.parent = np.empty((cap, dim)), np.empty(cap, dtype=np.int64)
        self.edges, self.direction = np.empty((cap, substeps, dim)), direction
        self.count = 0
        for r in roots:
            self.add(r, -1, np.repeat(r[None, :], substeps, axis=0))

    def __len__(self) -> int:
        return self.count

    def add(self, node, parent: int, edge) -> int:
        if self.count == len(self.nodes):
            for name in ("nodes", "parent", "edges"):
                a = getattr(self, name)
                setattr(self, name, np.concatenate([a, np.empty_like(a)]))
        i = self.count
        self.nodes[i], self.parent[i], self.edges[i] = node, parent, edge
        self.count += 1
        return i



@dataclass
class SpatialSearchResult:
    trees: list[SpatialTree]
    pair: tuple[int, int]
    distance: float
    stats: dict = field(default_factory=dict)


def _gains(s, direction: int) -> np.ndarray:
    return np.array([s.g1, s.gu, s.dt, float(direction), s.joint_rate_bound,
                     1.0 if s.torque_scaling == "inertia" else 0.0])


def _valid_edge(ctx: SpatialContext, start: np.ndarray, states: np.ndarray) -> bool:
    """The edge's dense states after its start (a tree's node) valid at the planning margin."""
    n = ctx.n
    configs = np.concatenate([start[None, :4 + n], states[:, :4 + n]])
    return ctx.path_kernel(ctx.search_checker).valid_path(configs, skip_first=True)


def grow_spatial_birrt(ctx: SpatialContext, space: SpatialSpace, peps: np.ndarray, rng: np.random.Generator, *,
                       iterations: int, progress=None, variant: ConnectVariant = PAPER) -> SpatialSearchResult:
    """The search; ``progress(k, distance)`` is called every 256 iterations."""
    if variant.shoot_steps:
        raise ValueError("the spatial search has no shooting connection")
    s, n = ctx.scenario.settings, ctx.n
    extend = ctx.model.fn["extend_pvm"]
    substeps = extend.outputs[0][1]
    start = np.r_[ctx.e0, ctx.q0, np.zeros(3 + n)]
    trees = [SpatialTree(start, substeps, +1), SpatialTree(peps, substeps, -1)]
    gains = [_gains(s, +1), _gains(s, -1)]
    d0 = space.distance(trees[1].nodes[:len(trees[1])], start)
    pair, best = [0, int(d0.argmin())], float(d0.min())
    stats = {"attempts": 0, "rejected": 0, "repeated_connections": 0, "stalled_connections": 0,
             "connect_more": 0, "biased_samples": 0}
    keep, last = 1.0 - s.connect_min_progress, [(-1, -1), (-1, -1)]
    nearest = SpatialNearest(ctx.model, space).nearest

    def grow(t: int, near: int, seed: np.ndarray, gap: float | None = None) -> tuple[int | None, float]:
        """One extension of tree t from node ``near`` toward ``seed``: (the new node, or None if its
        edge is not valid or, a connection step with ``gap`` its distance before, it stalls; the
        new node's distance to ``seed``, for connection steps)."""
        nonlocal best
        tree, other = trees[t], trees[1 - t]
        states, _ = extend(tree.nodes[near], seed[:4 + n], gains[t])
        stats["attempts"] += 1
        if not _valid_edge(ctx, tree.nodes[near], states):
            stats["rejected"] += 1
            return None, gap
        reached = float(space.distance(states[-1], seed)) if gap is not None else gap
        if gap is not None and reached > keep * gap:
            stats["stalled_connections"] += 1
            return None, gap
        new = tree.add(states[-1], near, states)
        j, dj = nearest(other.nodes, len(other), tree.nodes[new])
        if dj < best:
            best = dj
            pair[t], pair[1 - t] = new, j
        return new, reached

    for it in range(iterations):
        connect = (it + 1) % s.connect_every == 0
        seeds = None if connect else space.sample(rng, 2)
        if seeds is not None and variant.bias > 0:
            draws, sizes = rng.random((2, 2)), (len(trees[1]), len(trees[0]))
            for t in (0, 1):
                if draws[t, 0] < variant.bias:
                    seeds[t] = trees[1 - t].nodes[min(int(draws[t, 1] * sizes[t]), sizes[t] - 1)]
                    stats["biased_samples"] += 1
        for t in (0, 1):
            tree = trees[t]
            seed = trees[1 - t].nodes[pair[1 - t]].copy() if connect else seeds[t]
            near, gap = nearest(tree.nodes, len(tree), seed)
            if not connect:
                grow(t, near, seed)
                continue
            if last[t] == (near, pair[1 - t]):
                stats["repeated_connections"] += 1
                continue
            last[t] = (near, pair[1 - t])
            for step in range(variant.connect_steps):
                stats["connect_more"] += step > 0       # extensions after the first, as the planar kernel counts
                new, gap = grow(t, near, seed, gap)
                if new is None:
                    break
                near = new
        if progress is not None and (it + 1) % 256 == 0:
            progress(256, best)
    stats["nodes"] = [len(trees[0]), len(trees[1])]
    return SpatialSearchResult(trees=trees, pair=(pair[0], pair[1]), distance=best, stats=stats)


def run_spatial_birrt(ctx: SpatialContext, space: SpatialSpace, peps: np.ndarray, rng: np.random.Generator, *,
                      entry, iterations: int, progress=None) -> SpatialSearchResult:
    """The registry's spatial search (:mod:`planner.registry`): the BiRRT PVM with the connection
    variant of the entry's name (the paper's loop for ``birrt-pvm``)."""
    return grow_spatial_birrt(ctx, space, peps, rng, iterations=iterations, progress=progress,
                              variant=VARIANTS.get(entry.name, PAPER))
