"""The refinement's collision geometry: per waypoint, the moving body's points in the frame of each
collision pair's fixed body, and the max-margin separating line of two planar point sets.

The pairs mirror :class:`planner.validity.CollisionChecker` (and the compiled kernel): every link
against every inflated obstacle, the satellite box against every inflated obstacle, links 2..n
against the satellite box, non-adjacent links against each other.  Each pair is written in the
frame in which one body is fixed: obstacles in the inertial frame, links against the satellite in
the satellite frame, link j against link i in link i's frame.
"""
from __future__ import annotations

import ctypes
from dataclasses import dataclass

import casadi as ca
import numpy as np

from modelgen.nlp_blocks import moving_groups

from ..libm import arctan2
from ..model import Model
from ..validity import CollisionChecker
from ..validity.geometry import box_corners

__all__ = ["Pair", "waypoint_points", "waypoint_geometry", "separations", "pair_separations", "compiled_separations",
           "segment_points"]


@dataclass(frozen=True)
class Pair:
    name: str
    columns: np.ndarray       # columns of the per-waypoint point matrix (the moving body's points)
    fixed: np.ndarray         # (c, 2) the fixed body's corners in that frame
    kind: str = ""            # its kind of separation block (modelgen.nlp_blocks.separation_kinds)

    @property
    def parameters(self) -> np.ndarray:
        """The block's parameters after (half width, CoM): an obstacle's corners, x then y."""
        return self.fixed.T.ravel() if self.kind.endswith("_obstacle") else np.zeros(0)


def waypoint_points(model: Model):
    """A casadi.Function (Θ, q, system CoM) -> 2 x P matrix of all moving points of one waypoint
    (:func:`modelgen.nlp_blocks.moving_groups`, one group after another), and the columns of each
    pair kind's group; built once per loaded model."""
    return model.derive(("refine waypoint points",), lambda: _waypoint_points(model))


def _waypoint_points(model: Model):
    sat, q, com = ca.SX.sym("sat"), ca.SX.sym("q", model.n), ca.SX.sym("com", 2)
    groups = moving_groups(model.casadi("joint_positions"), [link.length for link in model.robot.links],
                           model.robot.satellite.size, sat, q, com)
    cols_x, cols_y, columns = [], [], {}
    for g in groups:
        columns[g.kind] = np.arange(len(cols_x), len(cols_x) + len(g.x))
        cols_x.extend(g.x)
        cols_y.extend(g.y)
    fn = ca.Function("waypoint_points", [sat, q, com], [ca.vertcat(ca.horzcat(*cols_x), ca.horzcat(*cols_y))])
    return fn, columns, {g.kind: g.fixed for g in groups if g.fixed is not None}


def waypoint_geometry(model: Model, checker: CollisionChecker):
    """:func:`waypoint_points` of the model, and the collision pairs (mirroring CollisionChecker
    and the compiled kernel) as Pair rows: for each obstacle its links and the satellite, then
    links against the satellite box, then links against links."""
    fn, columns, fixed = waypoint_points(model)
    obstacles = box_corners(np.asarray(checker.obstacle_center), np.asarray(checker.obstacle_cos),
                            np.asarray(checker.obstacle_sin), np.asarray(checker.inflated_half))
    pairs = []
    for m, corners in enumerate(obstacles):
        for i in range(1, model.n + 1):
            pairs.append(Pair(f"link{i}-obstacle{m + 1}", columns[f"link{i}_obstacle"], corners, f"link{i}_obstacle"))
        pairs.append(Pair(f"satellite-obstacle{m + 1}", columns["satellite_obstacle"], corners, "satellite_obstacle"))
    for kind, corners in fixed.items():         # links against the satellite box, links against links
        pairs.append(Pair(kind.replace("_", "-"), columns[kind], corners, kind))
    return fn, pairs


def _pair_segments(points):
    """All segments between two of the points (..., m, 2) -> (start, end) each (..., m(m-1)/2, 2):
    they include every edge of the points' convex hull."""
    i, j = np.triu_indices(points.shape[-2], 1)
    return points[..., i, :], points[..., j, :]


def _point_segment(p, a, b):
    """Closest point on segment a->b to p and its distance (broadcasting over leading axes)."""
    ab, ap = b - a, p - a
    den = np.einsum("...k,...k->...", ab, ab)
    t = np.clip(np.einsum("...k,...k->...", ap, ab) / np.where(den > 0, den, 1.0), 0.0, 1.0)
    c = a + t[..., None] * ab
    return c, np.linalg.norm(p - c, axis=-1)


def separations(moving: np.ndarray, fixed: np.ndarray):
    """The max-margin separating line of the convex hulls of the point sets moving (T, m, 2) and
    fixed (c, 2), or (T, c, 2) one per row: returns (alpha (T,), b (T,), gap (T,)) with
    n = (cos alpha, sin alpha) pointing from the moving set to the fixed one, b the line's offset
    half way between, and gap the hulls' Euclidean distance (negative, the least penetration
    along an edge normal, where they overlap).

    2D convex polygons: disjoint iff an edge normal separates them (all point-pair normals include
    the hull edges), and their distance is that of a vertex of one to an edge of the other."""
    T = len(moving)
    fixed_b = fixed if fixed.ndim == 3 else np.broadcast_to(fixed, (T,) + fixed.shape)
    # Closest vertex-edge pair, both ways.
    a0, a1 = _pair_segments(moving)                                 # (T, E, 2)
    c_on_a, d_fa = _point_segment(fixed_b[:, :, None], a0[:, None], a1[:, None])       # (T, c, E)
    f0, f1 = _pair_segments(fixed_b)
    c_on_f, d_mf = _point_segment(moving[:, :, None], f0[:, None], f1[:, None])        # (T, m, F)
    d_fa_flat = d_fa.reshape(T, d_fa.shape[1] * d_fa.shape[2])          # (explicit sizes: T may be 0)
    d_mf_flat = d_mf.reshape(T, d_mf.shape[1] * d_mf.shape[2])
    ia, im = d_fa_flat.argmin(axis=1), d_mf_flat.argmin(axis=1)
    rows = np.arange(T)
    use_a = d_fa_flat[rows, ia] <= d_mf_flat[rows, im]
    # Witness points: p on the moving hull, r on the fixed one.
    pa = c_on_a.reshape(T, d_fa_flat.shape[1], 2)[rows, ia]
    ra = np.repeat(fixed_b, d_fa.shape[2], axis=1)[rows, ia]
    pm = np.repeat(moving, d_mf.shape[2], axis=1)[rows, im]
    rm = c_on_f.reshape(T, d_mf_flat.shape[1], 2)[rows, im]
    p = np.where(use_a[:, None], pa, pm)
    r = np.where(use_a[:, None], ra, rm)
    dist = np.minimum(d_fa_flat[rows, ia], d_mf_flat[rows, im])
    # Separating-axis test over the pair normals of both sets.
    edges = np.concatenate([a1 - a0, f1 - f0], axis=1)               # (T, E+F, 2)
    normals = np.concatenate([np.stack([-edges[..., 1], edges[..., 0]], axis=-1),
                              np.stack([edges[..., 1], -edges[..., 0]], axis=-1)], axis=1)
    length = np.linalg.norm(normals, axis=-1, keepdims=True)
    normals = np.where(length > 0, normals / np.where(length > 0, length, 1.0), np.array([1.0, 0.0]))
    hi = np.einsum("tmk,tdk->tdm", moving, normals).max(axis=-1)
    lo = np.einsum("tck,tdk->tdc", fixed_b, normals).min(axis=-1)
    sat_gap = lo - hi
    best = sat_gap.argmax(axis=1)
    disjoint = sat_gap[rows, best] > 0
    w = r - p
    wn = np.linalg.norm(w, axis=-1)
    ok = disjoint & (wn > 0)
    nrm = np.where(ok[:, None], w / np.where(wn > 0, wn, 1.0)[:, None], normals[rows, best])
    gap = np.where(ok, dist, sat_gap[rows, best])
    hi_n = np.einsum("tmk,tk->tm", moving, nrm).max(axis=1)
    lo_n = np.einsum("tck,tk->tc", fixed_b, nrm).min(axis=1)
    return arctan2(nrm[:, 1], nrm[:, 0]), 0.5 * (hi_n + lo_n), gap


def compiled_separations(model: Model | None):
    """The model's compiled :func:`separations` (``modelgen/kernels/separation.c``, the same
    doubles: the kernel computes the normal, NumPy its angle), as a function of (moving (T, m, 2),
    fixed (T, c, 2)), or None (a model without it).  Rows it does not take (more than 16 points,
    or numbers that are not finite, where C's comparisons and NumPy's minima treat NaN
    differently) go to NumPy's."""
    if model is None or model.lib is None:
        return None
    return model.derive(("refine separations kernel",), lambda: _bound_separations(model))


def _bound_separations(model: Model):
    try:
        fn = model.lib[f"{model.robot.c_name}_separations"]
    except AttributeError:
        return None
    fn.argtypes = [ctypes.c_longlong] * 3 + [ctypes.c_void_p] * 6
    fn.restype = ctypes.c_int

    def run(moving, fixed):
        moving, fixed = np.ascontiguousarray(moving, dtype=float), np.ascontiguousarray(fixed, dtype=float)
        if moving.ndim != 3 or fixed.ndim != 3 or moving.shape[2] != 2 or fixed.shape[2] != 2 \
                or fixed.shape[0] != moving.shape[0]:
            raise ValueError(f"separations: moving {moving.shape} and fixed {fixed.shape} are not (T, m, 2), (T, c, 2)")
        T, m, c = moving.shape[0], moving.shape[1], fixed.shape[1]
        if not (np.isfinite(moving).all() and np.isfinite(fixed).all()):
            return separations(moving, fixed)
        out = np.empty((4, T))
        if fn(T, m, c, moving.ctypes.data, fixed.ctypes.data, *(out[k].ctypes.data for k in range(4))) != 0:
            return separations(moving, fixed)           # sizes the kernel does not take
        return arctan2(out[1], out[0]), out[2], out[3]

    return run


def pair_separations(points: np.ndarray, pairs: list[Pair], ks: np.ndarray, model: Model | None = None) -> list[tuple]:
    """Per pair, :func:`separations` of its moving points at waypoints k and k+1 (k in ks) from its
    fixed corners; the pairs of one shape in one call, compiled where the model has the kernel.
    Each row is computed on its own (two-term sums, per-row minima), so the numbers are those of
    one call per pair; the fixed corners are stacked rather than broadcast, so a NumPy whose einsum
    fused multiply-adds for contiguous operands only could differ in the last bit
    (tests/planner/refine/test_separation.py checks the identity, and the kernel's)."""
    groups: dict = {}
    for i, pr in enumerate(pairs):
        groups.setdefault((len(pr.columns), len(pr.fixed)), []).append(i)
    out: list = [None] * len(pairs)
    T = len(ks)
    separate = compiled_separations(model) or separations
    for members in groups.values():
        moving = np.concatenate([segment_points(points, pairs[i], ks) for i in members])
        fixed = np.concatenate([np.broadcast_to(pairs[i].fixed, (T,) + pairs[i].fixed.shape) for i in members])
        alpha, b, gap = separate(moving, fixed)
        for j, i in enumerate(members):
            rows = slice(j * T, (j + 1) * T)
            out[i] = (alpha[rows], b[rows], gap[rows])
    return out


def segment_points(points: np.ndarray, pair: Pair, ks: np.ndarray) -> np.ndarray:
    """(len(ks), 2m, 2): the pair's moving points at waypoints k and k+1, numeric points (K, 2, P)."""
    a = points[ks][:, :, pair.columns]
    b = points[ks + 1][:, :, pair.columns]
    return np.concatenate([a, b], axis=2).transpose(0, 2, 1)
