"""Refinement of a spatial path: a CasADi NLP, solved by IPOPT, that moves the joint path just
enough to put the tip exactly at the goal pose with the satellite's tilt within its bound.

Decision variables: per waypoint k = 0..K-1 the joints q_k and the attitude ε_k (the start fixed
by its bounds), tied by the attitude kinematics along each straight joint segment,

    ε_{k+1} = ε_k ⊗ δ(q_k, q_{k+1}),   δ = one RK4 step of δ̇ = ½ δ ⊗ (0, J_ω(q(s)) Δq)

(J_ω the model's serialised ``sat_rate_map``; the segments are short, the pipeline's own
16-step integration agrees to far below the tolerances, and the result is judged with it; the
Jacobian IPOPT asks for, and the defects that come with it, are the model's compiled
``refine_attitude`` functions, the same doubles; IPOPT's own evaluations of the constraints stay
symbolic, since CasADi derives the multipliers from them).
Terminal constraints: the tip position and the vector part of q_goal⁻¹ ⊗ q_tip are zero (6
equalities), and |⟨ε_K, ε_0⟩| ≥ cos(max tilt / 2).  The objective is the planar refinement's
(:func:`planner.refine.problem.objective_hessian`): closeness to the planned path and smoothness of
the change, with zero slope at both ends.  Derivatives are exact and block-structured
(:mod:`planner.refine.nlp`), except that the attitude defects' curvature is left out of the
Lagrangian's Hessian: they are nearly linear over a refinement's small changes, and their second
derivatives (of J_ω) cost five times the rest of an iteration for the same iteration count
(measured: 7 iterations either way on spatial-handle seeds 3 and 10, 0.6 s against 3.2-5.5 s).

Collisions: the first solve has none but a trust region (every joint within TRUST_RADIUS of the
planned path).  If the dense check of its solution finds a collision, every (waypoint, collision
pair) whose clearance is within ``refine_screen_distance`` of the required one gets a linear
constraint, the clearance linearised at that solution (central differences over the waypoint's
joints and quaternion), with half a millimetre more clearance asked per round (the waypoints'
constraints do not see the states between them), and the problem is solved again, warm-started,
up to MAX_ROUNDS solves.  The refined path is
delivered only if IPOPT converged, it is collision-free and within the limits, and its final
errors are no worse than the input's.
"""
from __future__ import annotations

import math
import time
from dataclasses import asdict

import casadi as ca
import numpy as np

from modelgen.nlp_blocks import SPATIAL_REFINE_KINDS, spatial_attitude_residual, sx_quat_mul

from ..path.smooth import cosine_resample
from ..refine.nlp import Block, build_solver
from ..refine.problem import DEFAULT_SMOOTHNESS_WEIGHT, block_forms, objective_hessian
from .context import SpatialContext, SpatialTipErrors

__all__ = ["refine_spatial", "clearance_constraints", "TRUST_RADIUS"]

TRUST_RADIUS = 0.6      # rad: every joint stays this close to the planned path
MAX_ROUNDS = 5          # solves: the first without clearance constraints, then linearised at each solution
ROUND_SLACK = 5e-4      # m: clearance asked beyond the required one, per round
_BOUND_SHRINK = 1e-7
REFERENCE_STEPS = 16                # states per segment of the input's clearance


def _attitude_block(model, n: int):
    """The attitude defect of a segment (:func:`modelgen.nlp_blocks.spatial_attitude_residual`): its
    :class:`planner.refine.problem.BlockForms`, with the model's compiled residual and Jacobian
    where it has them (every spatial model built by this generator); built once per loaded model.
    Its curvature is left out of the Hessian (module docstring)."""
    return model.derive(("refine spatial attitude",), lambda: block_forms(
        model, spatial_attitude_residual(model.casadi("sat_rate_map"), n), SPATIAL_REFINE_KINDS, curvature=False))


def _tip_block(model, n: int, com, goal) -> ca.Function:
    """(q, ε) of the last waypoint -> (tip position − goal, vector part of q_goal⁻¹ ⊗ q_tip)."""
    z, p = ca.SX.sym("z", n + 4), ca.SX.sym("p", 0)
    pose = model.casadi("tip_pose")(z[n:], z[:n], ca.DM(com))
    g = np.asarray(goal.tip_quat, dtype=float)
    rel = sx_quat_mul(ca.DM([g[0], -g[1], -g[2], -g[3]]), pose[3:])
    return ca.Function("tip", [z, p], [ca.vertcat(pose[:3] - ca.DM(goal.tip_position), rel[1:])])


def _tilt_block(e_start, max_tilt: float) -> ca.Function:
    """ε of the last waypoint -> cos²(max tilt / 2) − ⟨ε, ε_0⟩² (<= 0)."""
    z, p = ca.SX.sym("z", 4), ca.SX.sym("p", 0)
    return ca.Function("tilt", [z, p], [math.cos(max_tilt / 2) ** 2 - ca.dot(z, ca.DM(e_start)) ** 2])


def _linear_block(w: int) -> ca.Function:
    """(z, (g, b)) -> b − g·z: a clearance linearised at a waypoint, <= 0."""
    z, p = ca.SX.sym("z", w), ca.SX.sym("p", w + 1)
    return ca.Function("clearance", [z, p], [p[w] - ca.dot(p[:w], z)])


def _clearances(ctx: SpatialContext, z: np.ndarray, n: int) -> np.ndarray:
    """(K, P) every clearance of the waypoints z (K, n + 4) = (q, ε), by pair, minus its
    requirement's base (0 for self-collision pairs, the scenario's margin for the others)."""
    q, e = np.ascontiguousarray(z[:, :n]), np.ascontiguousarray(z[:, n:])
    fn, com = ctx.model.fn, ctx.com
    d = ctx.checker.reference.distances(e, fn["sat_position"].batch(e, q, com), fn["joint_positions"].batch(e, q, com))
    parts = [(v.reshape(len(z), -1) - (0.0 if kind == "self" else ctx.scenario.margin)) for kind, v in d.items()]
    return np.concatenate(parts, axis=1) if parts else np.zeros((len(z), 0))


def clearance_constraints(ctx: SpatialContext, x: np.ndarray, n: int, need: float, screen: float):
    """Linearised clearance constraints at the waypoints of x (K, n + 4): for every (waypoint,
    pair) nearer than ``screen``, c + ∇c·(z − z₀) >= need, as rows (index k, g, b) of
    b − g·z <= 0 (the gradient by central differences over the waypoint's joints and quaternion)."""
    c0 = _clearances(ctx, x, n)
    near = np.argwhere(c0 < need + screen)
    if not len(near):
        return np.zeros(0, int), np.zeros((0, n + 5))
    ks = np.unique(near[:, 0])
    z = x[ks]
    h = 1e-6
    grad = np.empty((len(ks), c0.shape[1], n + 4))
    for j in range(n + 4):
        step = np.zeros(n + 4)
        step[j] = h
        grad[:, :, j] = (_clearances(ctx, z + step, n) - _clearances(ctx, z - step, n)) / (2 * h)
    row = {k: i for i, k in enumerate(ks)}
    g = np.array([grad[row[k], p] for k, p in near])
    b = need - c0[near[:, 0], near[:, 1]] + np.sum(g * x[near[:, 0]], axis=1)
    return near[:, 0], np.column_stack([g, b])


class _Problem:
    def __init__(self, ctx: SpatialContext, q_plan: np.ndarray, max_iterations: int):
        self.ctx, self.q_plan, self.max_iterations = ctx, q_plan, max_iterations
        self.K, self.n = q_plan.shape
        self.w = self.n + 4
        self.e_plan = ctx.attitudes(q_plan)
        self.x_plan = np.column_stack([q_plan, self.e_plan]).ravel()
        n, K, w = self.n, self.K, self.w
        seg = np.arange(K - 1)[:, None] * w + np.arange(2 * w)[None, :]
        last = np.arange((K - 1) * w, K * w)[None, :]
        # The attitude defects are nearly linear over a refinement's small changes; their curvature
        # (second derivatives of J_ω) costs most of an iteration and is left out of the Hessian.
        attitude = _attitude_block(ctx.model, n)
        self.blocks = [Block(attitude.fn, seg, np.zeros((K - 1, 0)), curvature=False, compiled=attitude.compiled,
                             derivatives=attitude.derivatives),
                       Block(_tip_block(ctx.model, n, ctx.com, ctx.goal), last, np.zeros((1, 0))),
                       Block(_tilt_block(ctx.e0, ctx.goal.satellite_max_tilt), last[:, n:], np.zeros((1, 0)))]
        self.n_eq = 4 * (K - 1) + 6
        self.hess = objective_hessian(q_plan, n, DEFAULT_SMOOTHNESS_WEIGHT, w, K * w)
        self.linear = _linear_block(w)
        ref = ctx.checker.reference
        self.lower, self.upper = ref.lower + _BOUND_SHRINK, ref.upper - _BOUND_SHRINK
        self.m = 0

    def solve(self, radius: float, x0: np.ndarray, rows=None):
        """One IPOPT solve with the clearance rows ``(waypoints, (g, b))`` as constraints."""
        K, w, n = self.K, self.w, self.n
        blocks = list(self.blocks)
        if rows is not None and len(rows[0]):
            blocks.append(Block(self.linear, rows[0][:, None] * w + np.arange(w)[None, :], rows[1], curvature=False))
        solver, self.m = build_solver(blocks, K * w, self.hess, self.x_plan, {
            "print_time": False, "ipopt": {"print_level": 0, "sb": "yes", "max_iter": self.max_iterations,
                                           "mu_init": 1e-4, "acceptable_constr_viol_tol": 1e-6}})
        lb = np.column_stack([np.maximum(self.lower, self.q_plan - radius), np.full((K, 4), -1.5)])
        ub = np.column_stack([np.minimum(self.upper, self.q_plan + radius), np.full((K, 4), 1.5)])
        lb[0], ub[0] = self.x_plan[:w], self.x_plan[:w]
        lbg = np.r_[np.zeros(self.n_eq), np.full(self.m - self.n_eq, -np.inf)]
        sol = solver(x0=np.clip(x0, lb.ravel(), ub.ravel()), lbx=lb.ravel(), ubx=ub.ravel(), lbg=lbg,
                     ubg=np.zeros(self.m))
        stats = solver.stats()
        x = np.asarray(sol["x"]).ravel()
        q = np.clip(x.reshape(K, w)[:, :n], self.lower, self.upper)
        q[0] = self.q_plan[0]
        return q, stats, x


def refine_spatial(ctx: SpatialContext, points: np.ndarray) -> tuple[np.ndarray, bool, dict]:
    """Refine a joint path (K, n) so that it ends exactly at the goal pose; returns the delivered
    path (refined, or the input), whether it is the refined one, and the report's figures."""
    t0 = time.perf_counter()
    s = ctx.settings
    q_in = np.asarray(points, dtype=float)
    q_plan = q_in if len(q_in) <= s.refine_max_points else cosine_resample(q_in, s.refine_max_points)
    before = ctx.path_errors(q_in)
    problem = _Problem(ctx, q_plan, s.refine_max_iterations)
    # The refined path keeps refine_extra_margin beyond the margin, or what its input keeps where
    # that is less (the start may sit closer), less half a millimetre.
    clear_in = ctx.min_clearance(ctx.dense(ctx.configs(q_plan), REFERENCE_STEPS))
    need = max(0.0, min(s.refine_extra_margin, clear_in - ctx.scenario.margin - 5e-4))
    checker = ctx.checker_at(need)
    report = {"enabled": True, "points": int(problem.K), "input_points": int(len(q_in)),
              "variables": int(problem.K * problem.w), "extra_margin_m": need, "before": asdict(before),
              "iterations": 0, "rounds": 0}
    x0, x_lin, reason, delivered = problem.x_plan, problem.x_plan, "not run", q_in
    for round_ in range(MAX_ROUNDS):
        # The first solve has no clearance constraints (most refinements stay clear); later ones
        # linearise them at the last solution, a little more clearance each round (the waypoints'
        # constraints do not see the states between them).
        rows = None if round_ == 0 else clearance_constraints(
            ctx, x_lin.reshape(problem.K, problem.w), problem.n, need + ROUND_SLACK * round_,
            s.refine_screen_distance)
        q_new, stats, x0 = problem.solve(TRUST_RADIUS, x0, rows)
        status = str(stats.get("return_status", "unknown"))
        report.update(status=status, rounds=round_ + 1, trust_radius_rad=TRUST_RADIUS, constraints=int(problem.m),
                      iterations=report["iterations"] + int(stats.get("iter_count", 0)),
                      success=status in ("Solve_Succeeded", "Solved_To_Acceptable_Level"))
        if not report["success"]:
            reason = f"IPOPT did not converge ({status})"
            break
        after = ctx.path_errors(q_new)
        report.update(after=asdict(after), max_joint_change_rad=float(np.abs(q_new - q_plan).max()))
        reason = _rejection(ctx, checker, q_new, before, after)
        if reason is None:
            delivered = q_new
            break
        if "collides" not in reason:
            break
        x_lin = x0
    report.update(delivered=reason is None, time_s=time.perf_counter() - t0)
    if reason is not None:
        report["reason"] = reason
    return delivered, reason is None, report


def _rejection(ctx: SpatialContext, checker, q_new, before: SpatialTipErrors, after: SpatialTipErrors) -> str | None:
    if not ctx.valid_path(ctx.configs(q_new), checker):
        return "refined path collides or leaves the joint limits (dense check)"
    if (after.tip_position_error_m > before.tip_position_error_m
            or after.tip_angle_error_rad > before.tip_angle_error_rad):
        return "refined path ends farther from the goal than the unrefined one"
    if before.satellite_tilt_rad <= ctx.goal.satellite_max_tilt < after.satellite_tilt_rad:
        return "refined path leaves the satellite's tilt bound"
    return None
