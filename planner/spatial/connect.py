"""Tree connection of a spatial plan (as :mod:`planner.path.connect` does for a planar one).

The closest cross-tree pair (a, b) is joined by shifting tree 2's joint branch (b -> PEP) by the
offset Δ = q_a − q_b; the joint path is piecewise linear through the stored states, and the
satellite attitude along it is integrated from the start (it depends on the path's geometry
only).  Several close pairs are joined; the delivered path is the collision-free one with the
smallest final tip error relative to the tolerances, preferring paths whose final tilt is within
its bound.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..path.connect import candidate_bound, candidate_pairs
from .context import SpatialContext, SpatialTipErrors
from .nearest import close_pairs
from .search import SpatialSearchResult

__all__ = ["SpatialPath", "connected_path", "choose_connection", "CONNECTION_CANDIDATES"]

CONNECTION_CANDIDATES = 64      # close cross-tree pairs examined


@dataclass(frozen=True)
class SpatialPath:
    q: np.ndarray               # (K, n) joint configurations
    attitude: np.ndarray        # (K, 4) satellite attitude integrated along the path
    offset: np.ndarray          # (n,) the connection offset added to tree 2's branch
    split: int                  # index of the connection node

    @property
    def configs(self) -> np.ndarray:
        return np.column_stack([self.attitude, self.q])


def connected_path(ctx: SpatialContext, result: SpatialSearchResult, pair: tuple[int, int] | None = None
                   ) -> SpatialPath:
    """The joint path through the pair (default: the search's closest pair)."""
    n = ctx.n
    t1, t2 = result.trees
    a, b = result.pair if pair is None else pair
    first = t1.branch_states(a)
    second = t2.branch_states(b)[::-1]            # executed forward: from b to its PEP
    offset = t1.nodes[a, 4:4 + n] - t2.nodes[b, 4:4 + n]
    q = np.concatenate([first[:, 4:4 + n], second[1:, 4:4 + n] + offset], axis=0)
    return SpatialPath(q=q, attitude=ctx.attitudes(q), offset=offset, split=len(first) - 1)


def _embedding(nodes: np.ndarray) -> np.ndarray:
    """Rows whose Euclidean distances approximate the metric's: the quaternion on the w >= 0
    hemisphere doubled (2|ε_a − ε_b| ≈ the geodesic angle for small angles), the rest as is."""
    e = np.where(nodes[:, :1] < 0, -nodes[:, :4], nodes[:, :4])
    return np.column_stack([2.0 * e, nodes[:, 4:]])


def _candidate_pairs(model, result: SpatialSearchResult, count: int) -> list[tuple[int, int, float]]:
    t1, t2 = result.trees
    d, j = close_pairs(model, _embedding(t1.nodes[:len(t1)]), _embedding(t2.nodes[:len(t2)]),
                       candidate_bound(result.distance))
    return candidate_pairs(d, j, result.pair, result.distance, count)


def _score(ctx: SpatialContext, err: SpatialTipErrors) -> tuple[bool, float]:
    g = ctx.goal
    return (err.satellite_tilt_rad > g.satellite_max_tilt,
            max(err.tip_position_error_m / g.position_tolerance, err.tip_angle_error_rad / g.angle_tolerance))


def choose_connection(ctx: SpatialContext, result: SpatialSearchResult,
                      count: int = CONNECTION_CANDIDATES) -> tuple[SpatialPath, dict]:
    """The delivered connection of up to ``count`` close pairs, and what was examined."""
    scored = []
    for rank, (a, b, dist) in enumerate(_candidate_pairs(ctx.model, result, count)):
        path = connected_path(ctx, result, (a, b))
        err = ctx.tip_errors(path.attitude[-1], path.q[-1])
        scored.append(((*_score(ctx, err), rank), path, a, b, dist))
    info = {"candidates": len(scored)}
    for checked, (key, path, a, b, dist) in enumerate(sorted(scored, key=lambda c: c[0]), start=1):
        if ctx.valid_path(path.configs[path.split:], ctx.search_checker):
            return path, dict(info, checked=checked, pair=[a, b], pair_distance=dist, pair_rank=key[2],
                              collision_free=True)
    closest = scored[0]
    return closest[1], dict(info, checked=len(scored), pair=[closest[2], closest[3]], pair_distance=closest[4],
                            pair_rank=0, collision_free=False)
