"""Exact derivatives of one small constraint function, as the refinement NLP assembles them
(``planner/refine/nlp.py``), and the blocks compiled into the models.

A constraint family of the NLP is one SX function ``(z, p) -> r`` of the few entries z of the
decision vector it touches; its Jacobian and the upper triangle of the Hessian of ``l · r`` are
derived here once, as vectors of their structural nonzeros with the (row, column) of each.  The
planner uses this for every block.  The generator uses it for the block every planar plan has,
the satellite-angle equality Θ_{k+1} − Θ_k − ∫ J_s(q) dq of one segment
(:func:`satellite_angle_residual`), and compiles it into the model: the Hessian of that
Gauss-Legendre integral costs about 6 ms per evaluation in CasADi's virtual machine over 200
segments, most of a refinement's function evaluations.  Both sides derive the same graph from
the same generated ``sat_angle_increment``, so the compiled code computes the same doubles.

Every spatial model gets the attitude block of the spatial refinement compiled the same way
(:func:`generated_spatial_refine_functions`): the defect of one RK4 step of the attitude kinematics
along a joint segment (:func:`spatial_attitude_residual`) and its Jacobian, from the generated
``sat_rate_map`` on both sides; the refinement leaves its curvature out, so it has no Hessian.

The separation blocks, one per kind of collision pair (a link or the satellite box against an
obstacle, a link against the satellite box, a link against a non-adjacent link), are compiled
too (:func:`generated_separation_functions`): after the satellite-angle block they were most of
the evaluations.  What differs from one scenario to the next (the system CoM, the half width of
the slab, an obstacle's corners) is a parameter, so a model serves every scenario; the planner
builds its SX functions with the same parameters, from the same :func:`moving_groups`, so both
compute the same doubles.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .settings import REFINE_KINDS, SEPARATION_PREFIX, SPATIAL_REFINE_KINDS

__all__ = ["BlockDerivatives", "block_derivatives", "satellite_angle_residual", "generated_refine_functions",
           "spatial_attitude_residual", "generated_spatial_refine_functions", "SPATIAL_REFINE_KINDS", "sx_quat_mul",
           "REFINE_KINDS", "MovingGroup", "moving_groups", "satellite_corners", "separation_residual",
           "separation_kinds", "separation_kind_names", "generated_separation_functions", "SEPARATION_PREFIX",
           "OBSTACLE_CORNERS", "separation_docs"]

OBSTACLE_CORNERS = 4
"""Corners of an (inflated, rectangular) obstacle: parameters of the obstacle pairs' blocks."""
_DERIVATIVE_SUFFIXES = ("", "_jacobian", "_hessian")


@dataclass(frozen=True)
class BlockDerivatives:
    jacobian: ca.Function           # (z, p) -> Jacobian nonzeros
    jacobian_pattern: tuple         # (rows, cols) of each nonzero
    hessian: ca.Function | None     # (z, p, l) -> nonzeros of the upper triangle of ∇²(l · r), None without curvature
    hessian_pattern: tuple          # (rows, cols) of each nonzero


def block_derivatives(fn: ca.Function, curvature: bool = True) -> BlockDerivatives:
    """The Jacobian of ``fn``'s residual in z and, with ``curvature``, the upper triangle of the
    Hessian of its multiplier-weighted sum, each as a function returning its nonzeros."""
    z = ca.SX.sym("z", fn.size1_in(0))
    p = ca.SX.sym("p", fn.size1_in(1))
    l = ca.SX.sym("l", fn.size1_out(0))
    out = fn(z, p)
    jac = ca.jacobian(out, z)
    jac_fn = ca.Function("block_jac", [z, p], [ca.vertcat(*jac.nonzeros())])
    hess_fn, hess_pattern = None, ([], [])
    if curvature:
        hess = ca.triu(ca.hessian(ca.dot(l, out), z)[0])
        hess_pattern = hess.sparsity().get_triplet()
        hess_fn = ca.Function("block_hess", [z, p, l], [ca.vertcat(*hess.nonzeros())])
    return BlockDerivatives(jac_fn, jac.sparsity().get_triplet(), hess_fn, hess_pattern)


def satellite_angle_residual(increment: ca.Function, n: int) -> ca.Function:
    """(q_k, Θ_k, q_k+1, Θ_k+1), no parameters -> Θ_k+1 − Θ_k − increment(q_k, q_k+1)."""
    z, p = ca.SX.sym("z", 2 * (n + 1)), ca.SX.sym("p", 0)
    inc = increment(z[:n], z[n + 1:2 * n + 1])
    return ca.Function("dynamics", [z, p], [z[2 * n + 1] - z[n] - inc])


def sx_quat_mul(a, b):
    """The quaternion product a ⊗ b of two 4-vectors (SX or DM), (w, x, y, z)."""
    return ca.vertcat(a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
                      a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
                      a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
                      a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0])


def spatial_attitude_residual(rate_map: ca.Function, n: int) -> ca.Function:
    """The spatial refinement's attitude defect of one segment: (q_k, ε_k, q_k+1, ε_k+1), no
    parameters -> ε_k+1 − normalised(ε_k ⊗ δ), δ one RK4 step of δ̇ = ½ δ ⊗ (0, J_ω(q(s)) Δq)
    along the straight joint segment (``rate_map``: the model's ``sat_rate_map``, J_ω(q))."""
    z, p = ca.SX.sym("z", 2 * (n + 4)), ca.SX.sym("p", 0)
    q0, e0, q1, e1 = z[:n], z[n:n + 4], z[n + 4:2 * n + 4], z[2 * n + 4:]
    dq = q1 - q0
    w0, wm, w1 = (rate_map(q0 + s * dq) @ dq for s in (0.0, 0.5, 1.0))
    one = ca.DM([1.0, 0.0, 0.0, 0.0])

    def rate(d, w):
        return 0.5 * sx_quat_mul(d, ca.vertcat(0, w))
    k1 = rate(one, w0)
    k2 = rate(one + 0.5 * k1, wm)
    k3 = rate(one + 0.5 * k2, wm)
    k4 = rate(one + k3, w1)
    delta = one + (k1 + 2 * k2 + 2 * k3 + k4) / 6
    nxt = sx_quat_mul(e0, delta / ca.norm_2(delta))
    return ca.Function("attitude", [z, p], [e1 - nxt])


def _compiled_forms(fn: ca.Function, names, parameters: bool, curvature: bool = True) -> list[ca.Function]:
    """A block's residual, Jacobian nonzeros and (with ``curvature``) Hessian nonzeros
    (:func:`block_derivatives`) as functions ``names`` of (z[, p]) and (z[, p], l): with
    ``parameters`` p is an input, else the block has none and it is left out."""
    d = block_derivatives(fn, curvature)
    z, p, l = (ca.SX.sym(name, size) for name, size in
               (("z", fn.size1_in(0)), ("p", fn.size1_in(1)), ("l", fn.size1_out(0))))
    zp, zp_names = ([z, p], ["z", "p"]) if parameters else ([z], ["z"])
    outs = (fn(z, p), d.jacobian(z, p), d.hessian(z, p, l) if curvature else None)
    ins = ((zp, zp_names), (zp, zp_names), (zp + [l], zp_names + ["l"]))
    # cse merges repeated subexpressions only, so the values are those of the uncompressed graph.
    return [ca.Function(name, i, [ca.cse(ca.densify(o))], i_names, ["values"])
            for name, (i, i_names), o in zip(names, ins, outs)]


def generated_spatial_refine_functions(prefix: str, rate_map: ca.Function, n: int) -> list[ca.Function]:
    """The compiled form of a spatial model's attitude block: ``<prefix>refine_attitude(z)`` and
    ``..._jacobian(z)`` (the refinement leaves its curvature out of the Hessian: no Hessian)."""
    return _compiled_forms(spatial_attitude_residual(rate_map, n), [prefix + k for k in SPATIAL_REFINE_KINDS],
                           False, curvature=False)


def generated_refine_functions(prefix: str, increment: ca.Function, n: int) -> list[ca.Function]:
    """The compiled form of the satellite-angle block: ``<prefix>refine_sat_angle(z)``,
    ``..._jacobian(z)`` and ``..._hessian(z, l)``, the parameters (none) left out."""
    return _compiled_forms(satellite_angle_residual(increment, n), [prefix + k for k in REFINE_KINDS], False)


# --------------------------------------------------------------------------------------------
# Separation blocks.

@dataclass(frozen=True)
class MovingGroup:
    """The points of one moving body at one waypoint, in the frame of the body it is paired with."""
    kind: str                       # the pair kind: "link1_obstacle", "satellite_obstacle", "link2_satellite", ...
    x: list                         # SX (or DM) coordinates of its points
    y: list
    fixed: np.ndarray | None        # (c, 2) the fixed body's corners in that frame; None: an obstacle's (a parameter)


def satellite_corners(satellite_size) -> np.ndarray:
    """The satellite box's 4 corners (4, 2) in its own frame, counter-clockwise from (+, +)."""
    half = np.asarray(satellite_size, dtype=float) / 2.0
    return np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]]) * half


def _rot_inv(c, s, x, y):
    """R(angle)ᵀ (x, y) for cos/sin c, s."""
    return c * x + s * y, -s * x + c * y


def moving_groups(joint_positions: ca.Function, link_lengths, satellite_size, sat, q, com,
                  kinds=None) -> list[MovingGroup]:
    """The moving bodies of every collision pair kind at one waypoint (Θ, q), system CoM ``com``,
    in this order: links 1..n and the satellite's corners in the inertial frame (against the
    obstacles), links 2..n in the satellite frame (against its box), link j in link i's frame
    for j >= i + 2 (against link i's segment).  The pairs mirror the collision checker's.  With
    ``kinds``, only those groups (the same expressions: SX arithmetic from Python is slow)."""
    n = len(link_lengths)
    wanted = set(separation_kinds(n) if kinds is None else kinds)
    pts = joint_positions(sat, q, com)                               # (n+2) x 2: sat CoM, joints, tip
    xs, ys = [pts[i, 0] for i in range(n + 2)], [pts[i, 1] for i in range(n + 2)]
    groups = [MovingGroup(f"link{i}_obstacle", [xs[i], xs[i + 1]], [ys[i], ys[i + 1]], None)
              for i in range(1, n + 1) if f"link{i}_obstacle" in wanted]
    cs, ss = ca.cos(sat), ca.sin(sat)
    local = satellite_corners(satellite_size)
    if "satellite_obstacle" in wanted:
        groups.append(MovingGroup("satellite_obstacle", [xs[0] + cs * cx - ss * cy for cx, cy in local],
                                  [ys[0] + ss * cx + cs * cy for cx, cy in local], None))
    for i in range(2, n + 1):
        if f"link{i}_satellite" in wanted:
            px, py = zip(*(_rot_inv(cs, ss, xs[p] - xs[0], ys[p] - ys[0]) for p in (i, i + 1)))
            groups.append(MovingGroup(f"link{i}_satellite", list(px), list(py), local))
    phi = sat
    for i in range(1, n + 1):
        phi = phi + q[i - 1]
        ci, si = ca.cos(phi), ca.sin(phi)
        segment = np.array([[0.0, 0.0], [float(link_lengths[i - 1]), 0.0]])
        for j in range(i + 2, n + 1):
            if f"link{j}_link{i}" in wanted:
                px, py = zip(*(_rot_inv(ci, si, xs[p] - xs[i], ys[p] - ys[i]) for p in (j, j + 1)))
                groups.append(MovingGroup(f"link{j}_link{i}", list(px), list(py), segment))
    return groups


def separation_kinds(n: int) -> list[str]:
    """The pair kinds of an n-joint planar model, in :func:`moving_groups`' order."""
    return ([f"link{i}_obstacle" for i in range(1, n + 1)] + ["satellite_obstacle"]
            + [f"link{i}_satellite" for i in range(2, n + 1)]
            + [f"link{j}_link{i}" for i in range(1, n + 1) for j in range(i + 2, n + 1)])


def separation_kind_names(kind: str) -> tuple[str, str, str]:
    """The generated kinds of one pair kind's block: its residual, Jacobian and Hessian."""
    return tuple(SEPARATION_PREFIX + kind + suffix for suffix in _DERIVATIVE_SUFFIXES)


def separation_residual(joint_positions: ca.Function, link_lengths, satellite_size, kind: str) -> ca.Function:
    """(z, p) -> the 2m + c inequalities (<= 0) of one (segment, pair, line) triple of this pair
    kind, z = (q_k, Θ_k, q_k+1, Θ_k+1, α, b), p = (half width, system CoM x, y[, the obstacle's
    corners' x, then y]): the moving points at both waypoints on the near side of the line
    n(α)·x = b, the fixed corners on the far side, a slab of twice the half width between."""
    n = len(link_lengths)
    w = n + 1
    if kind not in separation_kinds(n):
        raise ValueError(f"no separation kind {kind!r} for {n} joints")
    obstacle = kind.endswith("_obstacle")
    z = ca.SX.sym("z", 2 * w + 2)
    p = ca.SX.sym("p", 3 + (2 * OBSTACLE_CORNERS if obstacle else 0))
    hw, com = p[0], p[1:3]
    at = [moving_groups(joint_positions, link_lengths, satellite_size, z[k * w + n], z[k * w:k * w + n], com,
                        [kind])[0] for k in (0, 1)]
    px, py = ca.vertcat(*at[0].x, *at[1].x), ca.vertcat(*at[0].y, *at[1].y)
    if obstacle:
        fx, fy = p[3:3 + OBSTACLE_CORNERS], p[3 + OBSTACLE_CORNERS:]
    else:
        fx, fy = ca.DM(at[0].fixed[:, 0]), ca.DM(at[0].fixed[:, 1])
    a, b = z[2 * w], z[2 * w + 1]
    c, s = ca.cos(a), ca.sin(a)
    near = c * px + s * py - b + hw
    far = b - (c * fx + s * fy) + hw
    return ca.Function("separation", [z, p], [ca.vertcat(near, far)], ["z", "p"], ["r"])


def generated_separation_functions(prefix: str, joint_positions: ca.Function, link_lengths,
                                   satellite_size) -> list[ca.Function]:
    """The compiled separation blocks: per pair kind, ``<prefix>refine_sep_<kind>(z, p)``,
    ``..._jacobian(z, p)`` and ``..._hessian(z, p, l)``."""
    return [f for kind in separation_kinds(len(link_lengths))
            for f in _compiled_forms(separation_residual(joint_positions, link_lengths, satellite_size, kind),
                                     [prefix + name for name in separation_kind_names(kind)], True)]


def separation_docs(n: int) -> dict[str, str]:
    """The manifest's line per generated separation function of an n-joint model."""
    docs = {}
    for kind in separation_kinds(n):
        residual, jacobian, hessian = separation_kind_names(kind)
        docs[residual] = (f"refinement NLP: the separation inequalities of one {kind.replace('_', '-')} triple "
                          "(modelgen.nlp_blocks.separation_residual)")
        docs[jacobian] = "refinement NLP: the nonzeros of that residual's Jacobian in z"
        docs[hessian] = ("refinement NLP: the nonzeros of the upper triangle of the Hessian of l times that "
                         "residual in z")
    return docs
