"""Refinement post-step (DESIGN.md §2 step 9): a CasADi NLP, solved with IPOPT, that moves the
connected and smoothed joint path just enough to remove the connection-offset error.

The problem
-----------
Waypoints q_0..q_{K-1} of the piecewise-linear joint path and the satellite angles Θ_0..Θ_{K-1}
along it are the decision variables (q_0 and Θ_0, the start, fixed by their bounds), tied by

    Θ_{k+1} = Θ_k + sat_angle_increment(q_k, q_{k+1})            (K-1 equalities)

— the generated Gauss-Legendre line integral of J_s along the straight segment, the very
function :func:`planner.connect.satellite_angles` sums, so the NLP's satellite angle *is* the
pipeline's.  Further constraints: the terminal tip pose equals the goal (3 equalities, the angle
unwrapped to the branch nearest the planned end), the final satellite angle lies in the
scenario's range, every waypoint within the joint limits, and the path is collision-free with a
separating line per (segment, collision pair).

Collision constraints.  For segment k (waypoints k and k+1) and a collision pair of the checker
(:class:`planner.collision.CollisionChecker`: every link against every inflated obstacle, the
satellite box against every inflated obstacle, links 2..n against the satellite box, non-adjacent
links against each other), a line n(α)·x = b with n = (cos α, sin α) must have the moving body's
points *at both waypoints k and k+1* on one side and the other body's corners on the other, with a
slab of width ``extra_margin`` between.  Both bodies are convex, so the line exists exactly when
the convex hull of the body's two placements is disjoint from the other; as the body moves almost
linearly between the waypoints (joint-space interpolation differs from the chord by ~l·Δφ²/8,
under 0.2 mm with 200 points, inside the slab), the whole segment is covered, not just the
waypoints.  Each pair is
written in the frame in which one body is fixed: obstacles in the inertial frame, links against
the satellite in the satellite frame, link j against link i in link i's frame.  Variables (α, b)
per triple, initialised as the max-margin separating line of the two point sets (normal along
their closest points).  The slab is ``extra_margin`` wide, or as wide as the planned path's own
clearance where that is smaller (the fixed start may sit closer), but at least 0.5 mm: where the
planned path comes closer or collides (a straight segment cutting a corner of the tree's path),
it is pushed clear.  The hulls' distance on the planned path screens the triples: those farther
than ``screen_distance`` are left out, the solution is checked against all of them, and any that
came closer than half that join the problem, which is solved again (warm-started), so leaving
them out never hides a collision.

Objective: closeness to the planned path and smoothness of the change,
    mean ||d_k||² + w · mean ||(K-1)² Δ²d_k||²,  d_k = q_k − q_k(planned),
with mirrored ends (d_{-1} = d_1, d_K = d_{K-2}) so the correction starts and ends with zero
slope: the start and the end stay at rest.  Penalising Δ²q of the path itself instead would
re-smooth the planned path against the closeness term (the shortcutting has done that, checked
against collisions); penalising the change's curvature spreads the correction over the path.

Derivatives are exact and block-structured: each constraint family is one small SX function of
the few entries of x it touches (two waypoints, one line), mapped over its instances, its
Jacobian and Lagrangian Hessian derived once on the small function and scattered into the sparse
global matrices (passed to nlpsol as jac_g and hess_lag).  CasADi's generic derivatives of the
whole problem cost more to build (SX: seconds) or to evaluate (MX: ~30 ms per Hessian) than the
solve itself.  Typical size for K = 200 points: 800 waypoint variables, 100-400 screened triples
(2 line variables and 6-12 inequalities each), 20-35 IPOPT iterations, 0.2-0.8 s.

After the solve the path is judged independently of the NLP: satellite angles re-integrated by
:func:`planner.connect.satellite_angles`, tip errors by :func:`planner.connect.tip_errors`, and
the compiled checker along the (Θ, q) path at the scenario margin
(:meth:`planner.extend.EdgeValidator.valid_path`).  The refined path is delivered only if IPOPT
succeeded, the path is collision-free and within the joint limits, and neither tip error got
worse; otherwise the input path is delivered and the report says why.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from .collision import CollisionChecker, box_corners
from .connect import satellite_angles, tip_errors
from .extend import EdgeValidator
from .model import Model
from .smooth import cosine_resample
from .validity import CompiledChecker

__all__ = ["RefineResult", "refine_path", "DEFAULT_SMOOTHNESS_WEIGHT"]

DEFAULT_SMOOTHNESS_WEIGHT = 1e-3
"""w of the objective: weight of the change's curvature (per unit path parameter) against its size."""
_MIN_SEPARATION = 5e-4            # m: the least slab width of any separating line but the first segment's
_BOUND_SHRINK = 1e-7              # rad: bounds slightly inside the limits (IPOPT relaxes bounds by ~1e-8)
_SUCCESS = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


@dataclass(frozen=True)
class RefineResult:
    q: np.ndarray             # (K, n) the delivered joint path (refined, or the input)
    sat_angle: np.ndarray     # (K,) satellite angle along it (planner.connect.satellite_angles)
    delivered: bool           # True if q is the refined path
    report: dict              # status, success, time_s, iterations, delivered, reason, errors, sizes


# --------------------------------------------------------------------------------------------
# Collision pairs: per waypoint, the moving body's points in the frame of the pair's fixed body.

@dataclass(frozen=True)
class _Pair:
    name: str
    columns: np.ndarray       # columns of the per-waypoint point matrix (the moving body's points)
    fixed: np.ndarray         # (c, 2) the fixed body's corners in that frame


def _rot_inv(c, s, x, y):
    """R(angle)ᵀ (x, y) for cos/sin c, s."""
    return c * x + s * y, -s * x + c * y


def _waypoint_geometry(model: Model, checker: CollisionChecker, com):
    """A casadi.Function (Θ, q) -> 2 x P matrix of all moving points of one waypoint, and the
    collision pairs (mirroring CollisionChecker/the compiled kernel) as _Pair rows."""
    import casadi as ca

    n = model.n
    sat, q = ca.SX.sym("sat"), ca.SX.sym("q", n)
    pts = model.casadi("joint_positions")(sat, q, ca.DM(com))       # (n+2) x 2: sat CoM, joints, tip
    xs, ys = [pts[i, 0] for i in range(n + 2)], [pts[i, 1] for i in range(n + 2)]
    cols_x, cols_y, pairs = [], [], []

    def add(x_list, y_list):
        start = len(cols_x)
        cols_x.extend(x_list)
        cols_y.extend(y_list)
        return np.arange(start, len(cols_x))

    link_cols = [add([xs[i], xs[i + 1]], [ys[i], ys[i + 1]]) for i in range(1, n + 1)]   # links 1..n
    cs, ss = ca.cos(sat), ca.sin(sat)
    half = np.asarray(checker.satellite_half, dtype=float)
    local = box_corners(np.zeros(2), 1.0, 0.0, half)                 # (4, 2) satellite frame
    sat_cols = add([xs[0] + cs * cx - ss * cy for cx, cy in local],
                   [ys[0] + ss * cx + cs * cy for cx, cy in local])
    obstacles = box_corners(np.asarray(checker.obstacle_center), np.asarray(checker.obstacle_cos),
                            np.asarray(checker.obstacle_sin), np.asarray(checker.inflated_half))
    for m, corners in enumerate(obstacles):
        for i in range(n):
            pairs.append(_Pair(f"link{i + 1}-obstacle{m + 1}", link_cols[i], corners))
        pairs.append(_Pair(f"satellite-obstacle{m + 1}", sat_cols, corners))
    for i in range(2, n + 1):                                        # links 2..n vs the satellite box
        px, py = [], []
        for p in (i, i + 1):
            a, b = _rot_inv(cs, ss, xs[p] - xs[0], ys[p] - ys[0])
            px.append(a)
            py.append(b)
        pairs.append(_Pair(f"link{i}-satellite", add(px, py), local))
    phi = sat
    for i in range(1, n + 1):                                        # link j in link i's frame, j >= i + 2
        phi = phi + q[i - 1]
        ci, si = ca.cos(phi), ca.sin(phi)
        segment = np.array([[0.0, 0.0], [model.robot.links[i - 1].length, 0.0]])
        for j in range(i + 2, n + 1):
            px, py = [], []
            for p in (j, j + 1):
                a, b = _rot_inv(ci, si, xs[p] - xs[i], ys[p] - ys[i])
                px.append(a)
                py.append(b)
            pairs.append(_Pair(f"link{j}-link{i}", add(px, py), segment))
    fn = ca.Function("waypoint_points", [sat, q], [ca.vertcat(ca.horzcat(*cols_x), ca.horzcat(*cols_y))])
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


def _separations(moving: np.ndarray, fixed: np.ndarray):
    """The max-margin separating line of the convex hulls of the point sets moving (T, m, 2) and
    fixed (c, 2): returns (alpha (T,), b (T,), gap (T,)) with n = (cos alpha, sin alpha) pointing
    from the moving set to the fixed one, b the line's offset half way between, and gap the hulls'
    Euclidean distance (negative, the least penetration along an edge normal, where they overlap).

    2D convex polygons: disjoint iff an edge normal separates them (all point-pair normals include
    the hull edges), and their distance is that of a vertex of one to an edge of the other."""
    T = len(moving)
    fixed_b = np.broadcast_to(fixed, (T,) + fixed.shape)
    # Closest vertex-edge pair, both ways.
    a0, a1 = _pair_segments(moving)                                 # (T, E, 2)
    c_on_a, d_fa = _point_segment(fixed_b[:, :, None], a0[:, None], a1[:, None])       # (T, c, E)
    f0, f1 = _pair_segments(fixed_b)
    c_on_f, d_mf = _point_segment(moving[:, :, None], f0[:, None], f1[:, None])        # (T, m, F)
    d_fa_flat, d_mf_flat = d_fa.reshape(T, -1), d_mf.reshape(T, -1)
    ia, im = d_fa_flat.argmin(axis=1), d_mf_flat.argmin(axis=1)
    rows = np.arange(T)
    use_a = d_fa_flat[rows, ia] <= d_mf_flat[rows, im]
    # Witness points: p on the moving hull, r on the fixed one.
    pa = c_on_a.reshape(T, -1, 2)[rows, ia]
    ra = np.repeat(fixed_b, d_fa.shape[2], axis=1)[rows, ia]
    pm = np.repeat(moving, d_mf.shape[2], axis=1)[rows, im]
    rm = c_on_f.reshape(T, -1, 2)[rows, im]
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
    return np.arctan2(nrm[:, 1], nrm[:, 0]), 0.5 * (hi_n + lo_n), gap


def _segment_points(points: np.ndarray, pair: _Pair, ks: np.ndarray) -> np.ndarray:
    """(len(ks), 2m, 2): the pair's moving points at waypoints k and k+1, numeric points (K, 2, P)."""
    a = points[ks][:, :, pair.columns]
    b = points[ks + 1][:, :, pair.columns]
    return np.concatenate([a, b], axis=2).transpose(0, 2, 1)


# --------------------------------------------------------------------------------------------
# The NLP with block-structured exact derivatives (see the module docstring).

@dataclass
class _Block:
    fn: object                # casadi.Function (z, p) -> (m,) residuals
    idx: np.ndarray           # (N, nz) entries of x that are z, per instance
    par: np.ndarray           # (N, npar) parameters per instance


def _ccs(nrow, ncol, rows, cols):
    """Sparsity from unique triplets, and the order that sorts values into its nonzeros."""
    import casadi as ca

    rows, cols = np.asarray(rows, dtype=np.int64), np.asarray(cols, dtype=np.int64)
    order = np.lexsort((rows, cols))
    colind = np.concatenate([[0], np.cumsum(np.bincount(cols, minlength=ncol))])
    return ca.Sparsity(int(nrow), int(ncol), colind.tolist(), rows[order].tolist()), order


def _summed(nrow, ncol, rows, cols, values):
    """The sparse matrix sum of triplets (rows, cols, MX values) with repeats, as an MX."""
    import casadi as ca

    key = np.asarray(cols, dtype=np.int64) * nrow + np.asarray(rows, dtype=np.int64)
    unique, where = np.unique(key, return_inverse=True)
    sp, order = _ccs(nrow, ncol, unique % nrow, unique // nrow)
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    scatter = ca.DM(ca.Sparsity.triplet(len(unique), len(key), rank[where].tolist(), list(range(len(key)))),
                    1.0)
    return ca.sparsity_cast(ca.mtimes(scatter, values), sp)


def _build_solver(blocks, nx, hess_obj, x_ref, opts):
    """nlpsol for  min ½ (x − x_ref)ᵀ H (x − x_ref)  s.t. the blocks' residuals, with grad_f,
    jac_g and hess_lag assembled from the blocks."""
    import casadi as ca

    x, p = ca.MX.sym("x", nx), ca.MX.sym("p", 0)
    lam_f = ca.MX.sym("lam_f")
    m_total = sum(b.fn.size1_out(0) * len(b.idx) for b in blocks)
    lam_g = ca.MX.sym("lam_g", m_total)
    g_parts, j_rows, j_cols, j_vals, h_rows, h_cols, h_vals = [], [], [], [], [], [], []
    row0 = 0
    for b in blocks:
        fn, N, nz = b.fn, len(b.idx), b.idx.shape[1]
        m = fn.size1_out(0)
        z_sym = ca.SX.sym("z", nz)
        p_sym = ca.SX.sym("p", fn.size1_in(1))
        l_sym = ca.SX.sym("l", m)
        out = fn(z_sym, p_sym)
        jac = ca.jacobian(out, z_sym)
        hess = ca.triu(ca.hessian(ca.dot(l_sym, out), z_sym)[0])
        jr, jc = jac.sparsity().get_triplet()
        hr, hc = hess.sparsity().get_triplet()
        jac_fn = ca.Function("block_jac", [z_sym, p_sym], [ca.vertcat(*jac.nonzeros())])
        hess_fn = ca.Function("block_hess", [z_sym, p_sym, l_sym], [ca.vertcat(*hess.nonzeros())])
        Z = ca.reshape(x[b.idx.ravel().tolist()], nz, N)
        Pm = ca.DM(b.par.T)
        L = ca.reshape(lam_g[row0:row0 + m * N], m, N)
        g_parts.append(ca.vec(fn.map(N)(Z, Pm)))
        rows = row0 + np.arange(N)[:, None] * m + np.asarray(jr)[None, :]
        j_rows.append(rows.ravel())
        j_cols.append(b.idx[:, jc].ravel())
        j_vals.append(ca.vec(jac_fn.map(N)(Z, Pm)))
        if hr:
            ga, gb = b.idx[:, hr], b.idx[:, hc]
            h_rows.append(np.minimum(ga, gb).ravel())
            h_cols.append(np.maximum(ga, gb).ravel())
            h_vals.append(ca.vec(hess_fn.map(N)(Z, Pm, L)))
        row0 += m * N
    g = ca.vertcat(*g_parts)
    jsp, jorder = _ccs(m_total, nx, np.concatenate(j_rows), np.concatenate(j_cols))
    jac_nz = ca.vertcat(*j_vals)[jorder.tolist()]
    hu = ca.triu(ca.DM(hess_obj))
    hr, hc = hu.sparsity().get_triplet()
    h_rows.append(np.asarray(hr))
    h_cols.append(np.asarray(hc))
    h_vals.append(lam_f * ca.DM(hu.nonzeros()))
    H = _summed(nx, nx, np.concatenate(h_rows), np.concatenate(h_cols), ca.vertcat(*h_vals))
    dx = x - ca.DM(x_ref)
    grad = ca.densify(ca.mtimes(ca.DM(hess_obj), dx))     # IPOPT takes the gradient dense
    f = 0.5 * ca.dot(dx, grad)
    fns = {"grad_f": ca.Function("grad_f", [x, p], [f, grad], ["x", "p"], ["f", "grad_f_x"]),
           "jac_g": ca.Function("jac_g", [x, p], [g, ca.sparsity_cast(jac_nz, jsp)],
                                ["x", "p"], ["g", "jac_g_x"]),
           "hess_lag": ca.Function("hess_lag", [x, p, lam_f, lam_g], [H],
                                   ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])}
    return ca.nlpsol("refine", "ipopt", {"x": x, "f": f, "g": g}, {**opts, **fns}), m_total


def _objective_hessian(q_plan, n, smoothness, stride, nx):
    """H of  (1/K) Σ_j [ d_jᵀ d_j + w ||(K−1)² Δ² d_j||² ]  (d = q − q_plan per joint j, second
    differences with mirrored ends), as a sparse DM over x (q_k,j at index k stride + j)."""
    import casadi as ca

    K = len(q_plan)
    rows = np.arange(K)
    # Second differences with d_{-1} = d_1 and d_K = d_{K-2}: the correction has zero slope at both ends.
    L = np.zeros((K, K))
    L[rows, rows] = -2.0
    L[rows[1:], rows[:-1]] = 1.0
    L[rows[:-1], rows[1:]] = 1.0
    L[0, 1] = L[K - 1, K - 2] = 2.0
    A = 2.0 / K * (np.eye(K) + smoothness * (K - 1) ** 4 * (L.T @ L))   # Hessian per joint (pentadiagonal)
    r, c = np.nonzero(A)
    rr = np.concatenate([r * stride + j for j in range(n)])
    cc = np.concatenate([c * stride + j for j in range(n)])
    sp, order = _ccs(nx, nx, rr, cc)
    return ca.DM(sp, np.tile(A[r, c], n)[order])


def _dynamics_function(model, n):
    """(q_k, Θ_k, q_k+1, Θ_k+1) -> Θ_k+1 − Θ_k − sat_angle_increment(q_k, q_k+1)."""
    import casadi as ca

    z, p = ca.SX.sym("z", 2 * (n + 1)), ca.SX.sym("p", 0)
    inc = model.casadi("sat_angle_increment")(z[:n], z[n + 1:2 * n + 1])
    return ca.Function("dynamics", [z, p], [z[2 * n + 1] - z[n] - inc])


def _tip_function(model, n, com):
    """(q, Θ) of the last waypoint, target (x, y, angle) -> tip pose − target."""
    import casadi as ca

    z, p = ca.SX.sym("z", n + 1), ca.SX.sym("p", 3)
    return ca.Function("tip", [z, p], [model.casadi("tip_pose")(z[n], z[:n], ca.DM(com)) - p])


def _separation_function(geom, pair: _Pair, n):
    """(q_k, Θ_k, q_k+1, Θ_k+1, α, b), half width -> the 2m + c inequalities (<= 0) of one triple:
    the moving points at both waypoints on the near side of the line, the fixed corners on the far
    side, a slab of 2 half_width between."""
    import casadi as ca

    z, hw = ca.SX.sym("z", 2 * (n + 1) + 2), ca.SX.sym("hw")
    w = n + 1
    pts = [geom(z[k * w + n], z[k * w:k * w + n])[:, pair.columns.tolist()] for k in (0, 1)]
    p = ca.horzcat(*pts)
    a, b = z[2 * w], z[2 * w + 1]
    c, s = ca.cos(a), ca.sin(a)
    near = (c * p[0, :] + s * p[1, :]).T - b + hw
    far = b - (c * ca.DM(pair.fixed[:, 0]) + s * ca.DM(pair.fixed[:, 1])) + hw
    return ca.Function("separation", [z, hw], [ca.vertcat(near, far)])


def refine_path(model: Model, scenario, points: np.ndarray, sat0: float, com, *, goal=None,
                extra_margin: float | None = None, screen_distance: float | None = None,
                max_iterations: int | None = None, max_points: int | None = None,
                smoothness: float = DEFAULT_SMOOTHNESS_WEIGHT, max_rounds: int = 3,
                ipopt_options: dict | None = None) -> RefineResult:
    """Refine the joint path ``points`` (K, n) starting at satellite angle ``sat0`` so that it
    ends exactly at ``goal`` (default: the scenario's); see the module docstring.  Settings not
    given come from ``scenario.settings`` (refine_extra_margin, refine_screen_distance,
    refine_max_iterations, refine_max_points); ``ipopt_options`` go to IPOPT on top of the
    defaults.  The input path is returned unchanged (``delivered`` False) unless the refined one
    passes the independent checks."""
    t0 = time.perf_counter()
    s = scenario.settings
    goal = scenario.goal if goal is None else goal
    extra_margin = s.refine_extra_margin if extra_margin is None else float(extra_margin)
    screen_distance = s.refine_screen_distance if screen_distance is None else float(screen_distance)
    max_iterations = s.refine_max_iterations if max_iterations is None else int(max_iterations)
    max_points = s.refine_max_points if max_points is None else int(max_points)
    q_in = np.array(points, dtype=float)
    com = np.asarray(com, dtype=float)
    sat_in = satellite_angles(model, sat0, q_in)
    before = tip_errors(model, com, sat_in[-1], q_in[-1], goal)
    # A longer path (the resampling doubles its points where the straight segments cut corners) is
    # optimised at max_points: the NLP's collision constraints push the cut corners clear.
    q_plan = q_in if len(q_in) <= max_points else cosine_resample(q_in, max_points)
    K, n = q_plan.shape
    w = n + 1                                                       # x: (q_k, Θ_k) for k = 0..K-1, then lines
    nw = w * K
    sat_plan = satellite_angles(model, sat0, q_plan)
    checker = CollisionChecker.for_scenario(scenario)
    validator = EdgeValidator(model, CompiledChecker(model, checker), com, s.edge_resolution)
    geom, pairs = _waypoint_geometry(model, checker, com)
    P = geom.size2_out(0)
    geom_k = geom.map(K)
    tip0 = model.tip_pose(float(sat_plan[-1]), q_plan[-1], com)
    target = np.array([goal.tip_position[0], goal.tip_position[1],
                       goal.tip_angle + 2 * math.pi * round((tip0[2] - goal.tip_angle) / (2 * math.pi))])
    segs = np.arange(K - 1)
    seg_idx = segs[:, None] * w + np.arange(2 * w)[None, :]         # (K-1, 2w): waypoints k, k+1
    dyn = _Block(_dynamics_function(model, n), seg_idx, np.zeros((K - 1, 0)))
    tip = _Block(_tip_function(model, n, com), np.arange(nw - w, nw)[None, :], target[None, :])
    sep_fns = [_separation_function(geom, pr, n) for pr in pairs]

    # ---- numeric geometry: initial lines, screening, and the check of left-out triples
    def clearances(sat, q):
        num = np.asarray(geom_k(sat[None, :], q.T)).reshape(2, K, P).transpose(1, 0, 2)   # (K, 2, P)
        return [_separations(_segment_points(num, pr, segs), pr.fixed) for pr in pairs]

    sep = clearances(sat_plan, q_plan)
    active = [np.flatnonzero(gap < screen_distance) for _, _, gap in sep]
    lines = [(alpha[ks], b[ks]) for (alpha, b, _), ks in zip(sep, active)]
    # Required slab width per triple: extra_margin, or the planned path's own clearance where that
    # is smaller (the fixed start may sit closer than extra_margin to an obstacle), but never less
    # than _MIN_SEPARATION: where the planned path comes closer, or collides, it is pushed out.
    # Segment 0 starts at the fixed start and keeps what it has.
    floor = np.full(K - 1, min(extra_margin, _MIN_SEPARATION))
    floor[0] = 0.0
    half_width = [np.minimum(extra_margin, np.maximum(gap, floor)) / 2 for _, _, gap in sep]

    w_plan = np.column_stack([q_plan, sat_plan]).ravel()
    lb_q = np.asarray(checker.joint_lower) + _BOUND_SHRINK
    ub_q = np.asarray(checker.joint_upper) - _BOUND_SHRINK
    lo_sat, hi_sat = goal.sat_angle_range
    lbw = np.column_stack([np.tile(lb_q, (K, 1)), np.full(K, -np.inf)])
    ubw = np.column_stack([np.tile(ub_q, (K, 1)), np.full(K, np.inf)])
    lbw[0], ubw[0] = w_plan[:w], w_plan[:w]                          # the start is fixed
    lbw[-1, n], ubw[-1, n] = lo_sat + _BOUND_SHRINK, hi_sat - _BOUND_SHRINK
    lbw, ubw = lbw.ravel(), ubw.ravel()
    w_start = np.clip(w_plan, lbw, ubw)
    opts = {"print_time": False,
            "ipopt": {"print_level": 0, "sb": "yes", "max_iter": max_iterations,
                      # The planned path is close to the solution: a small initial barrier keeps
                      # IPOPT from first pushing it away from every obstacle.
                      "mu_init": 1e-4,
                      # "Acceptable" must still mean the terminal equalities hold (metres, radians).
                      "acceptable_constr_viol_tol": 1e-6,
                      **(ipopt_options or {})}}
    info = {"rounds": 0, "iterations": 0, "status": "not run", "success": False}
    x_opt, grown = None, False
    for round_ in range(max_rounds):
        counts = [len(ks) for ks in active]
        nx = nw + 2 * sum(counts)
        blocks, off = [dyn, tip], nw
        for fn, ks, cnt, hw in zip(sep_fns, active, counts, half_width):
            if cnt:
                lines_idx = off + 2 * np.arange(cnt)[:, None] + np.arange(2)[None, :]
                blocks.append(_Block(fn, np.hstack([seg_idx[ks], lines_idx]), hw[ks][:, None]))
                off += 2 * cnt
        hess_obj = _objective_hessian(q_plan, n, smoothness, w, nx)
        x_ref = np.concatenate([w_plan, np.zeros(nx - nw)])
        solver, m_total = _build_solver(blocks, nx, hess_obj, x_ref, opts)
        n_eq = K - 1 + 3
        lbx = np.concatenate([lbw, np.full(nx - nw, -np.inf)])
        ubx = np.concatenate([ubw, np.full(nx - nw, np.inf)])
        lbg = np.concatenate([np.zeros(n_eq), np.full(m_total - n_eq, -np.inf)])
        x0 = np.concatenate([w_start] + [np.column_stack(ln).ravel() for ln, cnt in zip(lines, counts) if cnt])
        sol = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=np.zeros(m_total))
        stats = solver.stats()
        status = str(stats.get("return_status", "unknown"))
        info.update(rounds=round_ + 1, iterations=info["iterations"] + int(stats.get("iter_count", 0)),
                    status=status, success=bool(stats.get("success", False)) and status in _SUCCESS,
                    variables=int(nx), constraints=int(m_total), triples=int(sum(counts)),
                    triples_total=int(len(pairs) * (K - 1)))
        x_opt = np.asarray(sol["x"]).ravel()
        if not info["success"]:
            break
        wk = x_opt[:nw].reshape(K, w)
        q_new, sat_new = wk[:, :n], wk[:, n]
        off = nw
        for i, cnt in enumerate(counts):                            # the solved lines, per pair
            ab = x_opt[off:off + 2 * cnt].reshape(cnt, 2)
            lines[i] = (ab[:, 0], ab[:, 1])
            off += 2 * cnt
        # Triples left out must stay clear; any that came near join the problem (new lines from
        # the geometry, the others keep their solved values).
        grown = False
        for i, (alpha, b, gap) in enumerate(clearances(sat_new, q_new)):
            missing = np.setdiff1d(np.flatnonzero(gap < screen_distance), active[i])
            if not len(missing):
                continue
            grown = grown or bool(gap[missing].min() < screen_distance / 2)
            merged = np.union1d(active[i], missing)
            alpha_new, b_new = alpha[merged], b[merged]
            pos = np.searchsorted(merged, active[i])
            alpha_new[pos], b_new[pos] = lines[i]
            active[i], lines[i] = merged, (alpha_new, b_new)
        if not grown:
            break
        w_start = x_opt[:nw]
    report = {"status": info["status"], "success": info["success"], "iterations": info["iterations"],
              "rounds": info["rounds"]}
    for key in ("variables", "constraints", "triples", "triples_total"):
        if key in info:
            report[key] = info[key]
    report.update(points=int(K), input_points=int(len(q_in)), extra_margin_m=extra_margin,
                  screen_distance_m=screen_distance, before=before)

    reason, q_new, sat_new = None, q_in, sat_in
    if not info["success"]:
        reason = f"IPOPT did not converge ({info['status']})"
    else:
        q_new = np.clip(x_opt[:nw].reshape(K, w)[:, :n], checker.joint_lower, checker.joint_upper)
        q_new[0] = q_plan[0]
        sat_new = satellite_angles(model, sat0, q_new)
        report["after"] = after = tip_errors(model, com, sat_new[-1], q_new[-1], goal)
        report["max_joint_change_rad"] = float(np.abs(q_new - q_plan).max())
        if grown:
            reason = "separation constraints still growing after the last round"
        elif not validator.valid_path(np.column_stack([sat_new, q_new])):
            reason = "refined path collides or leaves the joint limits (dense check)"
        elif (after["tip_position_error_m"] > before["tip_position_error_m"]
              or after["tip_angle_error_rad"] > before["tip_angle_error_rad"]):
            reason = "refined path ends farther from the goal than the unrefined one"
        elif (lo_sat <= sat_in[-1] <= hi_sat) and not lo_sat <= sat_new[-1] <= hi_sat:
            reason = "refined path leaves the final satellite angle range"
    report["delivered"] = delivered = reason is None
    if not delivered:
        report["reason"] = reason
        q_new, sat_new = q_in, sat_in
    report["time_s"] = time.perf_counter() - t0
    return RefineResult(q=q_new, sat_angle=sat_new, delivered=delivered, report=report)
