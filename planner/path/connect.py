"""Tree connection (paper Sec. 3.4).

The closest cross-tree pair (a, b) is joined by shifting tree 2's branch (b -> PEP) by the
offset Δ = θ_a − θ_b.  The joint path is then piecewise linear through the stored states and
the satellite angle along it is the line integral of J_s, which depends on the path's geometry
only (not its timing): recomputed for the whole path from the start.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..kinematics import satellite_angles, tip_errors
from ..model import Model
from ..search import TreeSearchResult
from ..search.kernel import nearest_within

__all__ = ["JointPath", "connected_path", "choose_connection", "candidate_pairs", "candidate_bound",
           "CONNECTION_CANDIDATES"]

CONNECTION_CANDIDATES = 64     # close cross-tree pairs examined by choose_connection
CHASE_TOLERANCE = 1e-7         # pairs whose distances agree this closely count as one (see _candidate_pairs)


@dataclass(frozen=True)
class JointPath:
    q: np.ndarray            # (K, n) joint configurations
    sat_angle: np.ndarray    # (K,) satellite angle, integrated along the path
    offset: np.ndarray       # (n,) the connection offset added to tree 2's branch (zeros for RRT)
    split: int               # index of the connection node (first point of the shifted branch)

    @property
    def configs(self) -> np.ndarray:
        return np.column_stack([self.sat_angle, self.q])


def connected_path(model: Model, result: TreeSearchResult, pair: tuple[int, int] | None = None) -> JointPath:
    """The joint path through the pair (default: the search's closest pair)."""
    n = model.n
    t1 = result.trees[0]
    a, b = result.pair if pair is None else pair
    first = t1.branch_states(a)
    sat0 = float(t1.nodes[0, 0])
    if b < 0:     # single tree (RRT): no connection
        q = first[:, 1:n + 1]
        return JointPath(q=q, sat_angle=satellite_angles(model, sat0, q), offset=np.zeros(n), split=len(q))
    t2 = result.trees[1]
    second = t2.branch_states(b)[::-1]          # executed forward: from b to its PEP
    offset = t1.nodes[a, 1:n + 1] - t2.nodes[b, 1:n + 1]
    q = np.concatenate([first[:, 1:n + 1], second[1:, 1:n + 1] + offset], axis=0)
    return JointPath(q=q, sat_angle=satellite_angles(model, sat0, q), offset=offset, split=len(first) - 1)


def _candidate_pairs(model: Model, result: TreeSearchResult, count: int) -> list[tuple[int, int, float]]:
    t1, t2 = result.trees
    d, j = nearest_within(model, t1.nodes[:len(t1)], t2.nodes[:len(t2)], t1.space.scale,
                          candidate_bound(result.distance))
    return candidate_pairs(d, j, result.pair, result.distance, count)


def candidate_bound(distance: float) -> float:
    """How far a tree-2 node's nearest tree-1 node may be for their pair to be a candidate: a few
    times the closest pair's distance (farther pairs cannot compete)."""
    return max(4 * distance, 1e-9)


def candidate_pairs(d: np.ndarray, j: np.ndarray, pair, distance: float, count: int) -> list[tuple[int, int, float]]:
    """Up to `count` close pairs (tree-1 node, tree-2 node, distance), closest first, from each
    tree-2 node i's nearest tree-1 node j[i] at distance d[i] (inf where none is within
    :func:`candidate_bound`).  Late in a search both trees often grow as two chains chasing each
    other at a constant distance; pairs along such a chase give the same joined path, so of
    pairs whose distances agree to CHASE_TOLERANCE only the first is kept.  The search's own
    ``pair`` (at ``distance``) is always included."""
    found = np.nonzero(np.isfinite(d))[0]
    order = found[np.argsort(d[found], kind="stable")]
    pairs = [(pair[0], pair[1], float(distance))]
    for i in order:
        if len(pairs) >= count:
            break
        if all(abs(d[i] - p[2]) > CHASE_TOLERANCE for p in pairs[-8:]):
            pairs.append((int(j[i]), int(i), float(d[i])))
    return pairs


def choose_connection(model: Model, result: TreeSearchResult, validator, com, goal,
                      count: int = CONNECTION_CANDIDATES) -> tuple[JointPath, dict]:
    """Tree connection that looks at more than the closest pair.

    The paper joins the closest pair (a, b); but tree 2's branch, shifted by the offset, is not
    the branch that was collision-checked, and the offset's effect on the final tip pose depends
    on the branches.  So up to `count` close pairs are joined; the delivered path is the
    collision-free one (dense check of the shifted branch) with the smallest final tip error
    relative to the tolerances, preferring paths that end inside the satellite-angle range.
    If none is collision-free the closest pair's path is returned, as the paper would."""
    if result.pair[1] < 0:
        return connected_path(model, result), {"candidates": 0}
    lo, hi = goal.sat_angle_range
    scored = []
    for rank, (a, b, dist) in enumerate(_candidate_pairs(model, result, count)):
        path = connected_path(model, result, (a, b))
        err = tip_errors(model, com, path.sat_angle[-1], path.q[-1], goal)
        score = max(err.tip_position_error_m / goal.position_tolerance,
                    err.tip_angle_error_rad / goal.angle_tolerance)
        scored.append(((not lo <= path.sat_angle[-1] <= hi, score, rank), path, a, b, dist))
    info = {"candidates": len(scored)}
    # Collision checks (the costly part) in order of preference, until one passes.
    for checked, (key, path, a, b, dist) in enumerate(sorted(scored, key=lambda c: c[0]), start=1):
        if validator.valid_path(path.configs[path.split:]):
            return path, dict(info, checked=checked, pair=[a, b], pair_distance=dist, pair_rank=key[2],
                              collision_free=True)
    closest = scored[0]
    return closest[1], dict(info, checked=len(scored), pair=[closest[2], closest[3]], pair_distance=closest[4],
                            pair_rank=0, collision_free=False)
