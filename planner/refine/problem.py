"""The refinement problem (beyond the paper): a CasADi NLP, solved with IPOPT, that moves the
connected and smoothed joint path just enough to remove the connection-offset error.

The problem
-----------
Waypoints q_0..q_{K-1} of the piecewise-linear joint path and the satellite angles Θ_0..Θ_{K-1}
along it are the decision variables (q_0 and Θ_0, the start, fixed by their bounds), tied by

    Θ_{k+1} = Θ_k + sat_angle_increment(q_k, q_{k+1})            (K-1 equalities)

— the generated Gauss-Legendre line integral of J_s along the straight segment, the very
function :func:`planner.kinematics.satellite_angles` sums, so the NLP's satellite angle *is* the
pipeline's.  Further constraints: the terminal tip pose equals the goal (3 equalities, the angle
unwrapped to the branch nearest the planned end), the final satellite angle lies in the
scenario's range, every waypoint within the joint limits, and the path is collision-free with a
separating line per (segment, collision pair).

Collision constraints.  For segment k (waypoints k and k+1) and a collision pair of the checker
(:class:`planner.validity.CollisionChecker`: every link against every inflated obstacle, the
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
solve itself.  The satellite-angle block and every kind of separation block are compiled into
the model (:mod:`modelgen.nlp_blocks`) and evaluated there.  Typical size for K = 200 points:
800 waypoint variables, 100-400 screened triples (2 line variables and 6-12 inequalities each),
20-35 IPOPT iterations; the whole refinement stage took 0.15 s a plan on Scenario A and 0.3 s on
B (`spacerrt bench-plan`, 8 seeds at 10,000 iterations).

After the solve the path is judged independently of the NLP: satellite angles re-integrated by
:func:`planner.kinematics.satellite_angles`, tip errors by :func:`planner.kinematics.tip_errors`, and
the compiled checker along the (Θ, q) path at the scenario margin
(:meth:`planner.validity.EdgeValidator.valid_path`).  The refined path is delivered only if IPOPT
succeeded, the path is collision-free and within the joint limits, and neither tip error got
worse; otherwise the input path is delivered and the report says why.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from modelgen.nlp_blocks import block_derivatives, satellite_angle_residual, separation_kind_names, separation_residual
from modelgen.settings import REFINE_KINDS

from ..kinematics import TipErrors, satellite_angles, tip_errors
from ..model import Model
from ..path.smooth import cosine_resample
from ..validity import CollisionChecker
from .nlp import Block, build_solver, sparsity_from_triplets
from .separation import pair_separations, waypoint_geometry

__all__ = ["RefineOptions", "RefinementProblem", "Solution", "DEFAULT_SMOOTHNESS_WEIGHT", "objective_hessian",
           "compiled_block", "block_forms", "BlockForms"]

DEFAULT_SMOOTHNESS_WEIGHT = 1e-3
"""w of the objective: weight of the change's curvature (per unit path parameter) against its size."""
_MIN_SEPARATION = 5e-4            # m: the least slab width of any separating line but the first segment's
_BOUND_SHRINK = 1e-7              # rad: bounds slightly inside the limits (IPOPT relaxes bounds by ~1e-8)
_SUCCESS = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


@dataclass(frozen=True)
class RefineOptions:
    """The refinement's settings (defaults from the scenario's planner settings)."""
    extra_margin: float             # m: slab width kept beyond the scenario margin
    screen_distance: float          # m: triples farther than this are left out of the NLP
    max_iterations: int             # IPOPT iterations per round
    max_points: int                 # waypoints optimised (longer paths are cosine-resampled)
    smoothness: float = DEFAULT_SMOOTHNESS_WEIGHT
    max_rounds: int = 3             # solves, as left-out triples join the problem
    ipopt_options: dict = field(default_factory=dict)

    @classmethod
    def from_settings(cls, settings, **given) -> "RefineOptions":
        """The scenario's settings, overridden by the ``given`` options that are not None."""
        values = {"extra_margin": settings.refine_extra_margin, "screen_distance": settings.refine_screen_distance,
                  "max_iterations": settings.refine_max_iterations, "max_points": settings.refine_max_points}
        values.update({k: v for k, v in given.items() if v is not None})
        return cls(**values)


@dataclass(frozen=True)
class Solution:
    """The outcome of the rounds of solves."""
    x: np.ndarray | None            # IPOPT's last solution (None if it never ran)
    info: dict                      # status, success, iterations, rounds, sizes
    grown: bool                     # left-out triples still came close after the last round


def objective_hessian(q_plan, n, smoothness, stride, nx):
    """H of  (1/K) Σ_j [ d_jᵀ d_j + w ||(K−1)² Δ² d_j||² ]  (d = q − q_plan per joint j, second
    differences with mirrored ends), as a sparse DM over x (q_k,j at index k stride + j)."""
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
    sp, order = sparsity_from_triplets(nx, nx, rr, cc)
    return ca.DM(sp, np.tile(A[r, c], n)[order])


def compiled_block(model, kinds=REFINE_KINDS):
    """The model's compiled residual and derivatives of one block (the generated ``kinds``: a
    planar model's satellite-angle block or a separation block, a spatial model's attitude
    block) as CasADi external functions of its
    library, or None: a model without them, or a library on disk whose functions no longer have
    the loaded model's sizes, or its values at a probe point (rebuilt since it was loaded; CasADi
    opens the file anew)."""
    if not all(k in model.fn for k in kinds):
        return None
    try:
        fns = tuple(ca.external(f"{model.robot.c_name}_{k}", str(model.library)) for k in kinds)
        for kind, f in zip(kinds, fns):
            loaded = model.fn[kind]
            sizes_in = [size for _, size in loaded.inputs]
            if ([f.numel_in(i) for i in range(f.n_in())] != sizes_in
                    or [f.numel_out(i) for i in range(f.n_out())] != [r * c for _, r, c in loaded.outputs]):
                return None
            args = [np.linspace(0.1, 0.9, size) for size in sizes_in]
            if not np.array_equal(np.asarray(f(*args)).ravel(), np.asarray(loaded(*args)).ravel()):
                return None
    except (RuntimeError, ValueError, TypeError):
        return None
    return fns


def _dynamics_block(model, n, seg_idx) -> Block:
    """(q_k, Θ_k, q_k+1, Θ_k+1) -> Θ_k+1 − Θ_k − sat_angle_increment(q_k, q_k+1) per segment, with
    the model's compiled residual and derivatives where it has them (every planar model built by
    this generator)."""
    forms = model.derive(("refine satellite angle",), lambda: block_forms(
        model, satellite_angle_residual(model.casadi("sat_angle_increment"), n), REFINE_KINDS))
    return Block(forms.fn, seg_idx, np.zeros((len(seg_idx), 0)), compiled=forms.compiled,
                 derivatives=forms.derivatives)


def _tip_function(model, n, com):
    """(q, Θ) of the last waypoint, target (x, y, angle) -> tip pose − target."""
    z, p = ca.SX.sym("z", n + 1), ca.SX.sym("p", 3)
    return ca.Function("tip", [z, p], [model.casadi("tip_pose")(z[n], z[:n], ca.DM(com)) - p])


@dataclass(frozen=True)
class BlockForms:
    """One block's SX function, its derivatives and its compiled form (None: the model has none)."""
    fn: object
    derivatives: object
    compiled: tuple | None


def block_forms(model, fn, kinds, curvature: bool = True) -> BlockForms:
    """``fn``, its derivatives (with its curvature or not) and the model's compiled ``kinds`` of it."""
    return BlockForms(fn, block_derivatives(fn, curvature), compiled_block(model, kinds))


def _separation_kind(model, kind: str) -> BlockForms:
    """The block of a pair kind, built once per loaded model (about 8 ms each) and kept with it:
    its parameters carry everything that differs between scenarios."""
    return model.derive(("refine separation", kind), lambda: block_forms(
        model, separation_residual(model.casadi("joint_positions"), [link.length for link in model.robot.links],
                                   model.robot.satellite.size, kind), separation_kind_names(kind)))


class RefinementProblem:
    """The NLP of one path, built once (functions, bounds, the screened triples); :meth:`solve`
    runs the rounds, :meth:`judge` decides independently whether the result is delivered.
    Decision variables x: (q_k, Θ_k) for k = 0..K-1, then (α, b) per screened triple."""

    def __init__(self, model: Model, goal, reference: CollisionChecker, q_in: np.ndarray, sat0: float, com,
                 options: RefineOptions):
        self.model, self.goal, self.reference, self.options = model, goal, reference, options
        self.com, self.sat0 = np.asarray(com, dtype=float), float(sat0)
        self.q_in = np.array(q_in, dtype=float)
        self.sat_in = satellite_angles(model, sat0, self.q_in)
        self.before = tip_errors(model, self.com, self.sat_in[-1], self.q_in[-1], goal)
        # A longer path (the resampling doubles its points where the straight segments cut corners) is
        # optimised at max_points: the NLP's collision constraints push the cut corners clear.
        mp = options.max_points
        self.q_plan = self.q_in if len(self.q_in) <= mp else cosine_resample(self.q_in, mp)
        self.K, self.n = self.q_plan.shape
        self.w = self.n + 1
        self.nw = self.w * self.K
        self.sat_plan = satellite_angles(model, sat0, self.q_plan)
        self.geom, self.pairs = waypoint_geometry(model, reference)
        self.geom_k = self.geom.map(self.K)
        self.segs = np.arange(self.K - 1)
        self.seg_idx = self.segs[:, None] * self.w + np.arange(2 * self.w)[None, :]   # waypoints k, k+1
        self._build_fixed_blocks()
        self._screen()
        self._bounds()

    def _build_fixed_blocks(self) -> None:
        model, n, nw, w = self.model, self.n, self.nw, self.w
        tip0 = model.tip_pose(float(self.sat_plan[-1]), self.q_plan[-1], self.com)
        g = self.goal
        target = np.array([g.tip_position[0], g.tip_position[1],
                           g.tip_angle + 2 * math.pi * round((tip0[2] - g.tip_angle) / (2 * math.pi))])
        self.dyn = _dynamics_block(model, n, self.seg_idx)
        tip = _tip_function(model, n, self.com)
        self.tip = Block(tip, np.arange(nw - w, nw)[None, :], target[None, :], derivatives=block_derivatives(tip))

    def clearances(self, sat: np.ndarray, q: np.ndarray):
        """Per pair: (alpha, b, gap) of every segment's max-margin separating line."""
        P = self.geom.size2_out(0)
        num = np.asarray(self.geom_k(sat[None, :], q.T, self.com)).reshape(2, self.K, P).transpose(1, 0, 2)  # (K, 2, P)
        return pair_separations(num, self.pairs, self.segs, self.model)

    def _screen(self) -> None:
        """The initial active set (triples nearer than screen_distance), their lines, slab widths."""
        extra, screen = self.options.extra_margin, self.options.screen_distance
        sep = self.clearances(self.sat_plan, self.q_plan)
        self.active = [np.flatnonzero(gap < screen) for _, _, gap in sep]
        self.lines = [(alpha[ks], b[ks]) for (alpha, b, _), ks in zip(sep, self.active)]
        # Required slab width per triple: extra_margin, or the planned path's own clearance where that
        # is smaller (the fixed start may sit closer than extra_margin to an obstacle), but never less
        # than _MIN_SEPARATION: where the planned path comes closer, or collides, it is pushed out.
        # Segment 0 starts at the fixed start and keeps what it has.
        floor = np.full(self.K - 1, min(extra, _MIN_SEPARATION))
        floor[0] = 0.0
        self.half_width = [np.minimum(extra, np.maximum(gap, floor)) / 2 for _, _, gap in sep]

    def _bounds(self) -> None:
        K, n, w = self.K, self.n, self.w
        self.w_plan = np.column_stack([self.q_plan, self.sat_plan]).ravel()
        lb_q = np.asarray(self.reference.joint_lower) + _BOUND_SHRINK
        ub_q = np.asarray(self.reference.joint_upper) - _BOUND_SHRINK
        lo_sat, hi_sat = self.goal.sat_angle_range
        lbw = np.column_stack([np.tile(lb_q, (K, 1)), np.full(K, -np.inf)])
        ubw = np.column_stack([np.tile(ub_q, (K, 1)), np.full(K, np.inf)])
        lbw[0], ubw[0] = self.w_plan[:w], self.w_plan[:w]                # the start is fixed
        lbw[-1, n], ubw[-1, n] = lo_sat + _BOUND_SHRINK, hi_sat - _BOUND_SHRINK
        self.lbw, self.ubw = lbw.ravel(), ubw.ravel()

    def _ipopt_options(self) -> dict:
        return {"print_time": False,
                "ipopt": {"print_level": 0, "sb": "yes", "max_iter": self.options.max_iterations,
                          # The planned path is close to the solution: a small initial barrier keeps
                          # IPOPT from first pushing it away from every obstacle.
                          "mu_init": 1e-4,
                          # "Acceptable" must still mean the terminal equalities hold (metres, radians).
                          "acceptable_constr_viol_tol": 1e-6,
                          **self.options.ipopt_options}}

    def _solve_once(self, w_start: np.ndarray):
        """One IPOPT solve on the current active set; returns (x, stats, sizes)."""
        counts = [len(ks) for ks in self.active]
        nw = self.nw
        nx = nw + 2 * sum(counts)
        blocks, off = [self.dyn, self.tip], nw
        for pair, ks, cnt, hw in zip(self.pairs, self.active, counts, self.half_width):
            if cnt:
                lines_idx = off + 2 * np.arange(cnt)[:, None] + np.arange(2)[None, :]
                sk = _separation_kind(self.model, pair.kind)
                par = np.column_stack([hw[ks], np.tile(np.concatenate([self.com, pair.parameters]), (cnt, 1))])
                blocks.append(Block(sk.fn, np.hstack([self.seg_idx[ks], lines_idx]), par,
                                    compiled=sk.compiled, derivatives=sk.derivatives))
                off += 2 * cnt
        hess_obj = objective_hessian(self.q_plan, self.n, self.options.smoothness, self.w, nx)
        x_ref = np.concatenate([self.w_plan, np.zeros(nx - nw)])
        solver, m_total = build_solver(blocks, nx, hess_obj, x_ref, self._ipopt_options())
        n_eq = self.K - 1 + 3
        lbx = np.concatenate([self.lbw, np.full(nx - nw, -np.inf)])
        ubx = np.concatenate([self.ubw, np.full(nx - nw, np.inf)])
        lbg = np.concatenate([np.zeros(n_eq), np.full(m_total - n_eq, -np.inf)])
        x0 = np.concatenate([w_start] + [np.column_stack(ln).ravel() for ln, cnt in zip(self.lines, counts) if cnt])
        sol = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=np.zeros(m_total))
        sizes = {"variables": int(nx), "constraints": int(m_total), "triples": int(sum(counts)),
                 "triples_total": int(len(self.pairs) * (self.K - 1))}
        return np.asarray(sol["x"]).ravel(), solver.stats(), sizes

    def _grow_active(self, x_opt: np.ndarray) -> bool:
        """Take the solved lines; triples left out must stay clear, and any that came near join
        the problem (new lines from the geometry, the others keep their solved values).  True if
        one came nearer than half the screening distance (then the problem is solved again)."""
        wk = x_opt[:self.nw].reshape(self.K, self.w)
        off = self.nw
        for i, ks in enumerate(self.active):                            # the solved lines, per pair
            ab = x_opt[off:off + 2 * len(ks)].reshape(len(ks), 2)
            self.lines[i] = (ab[:, 0], ab[:, 1])
            off += 2 * len(ks)
        grown, screen = False, self.options.screen_distance
        for i, (alpha, b, gap) in enumerate(self.clearances(wk[:, self.n], wk[:, :self.n])):
            missing = np.setdiff1d(np.flatnonzero(gap < screen), self.active[i])
            if not len(missing):
                continue
            grown = grown or bool(gap[missing].min() < screen / 2)
            merged = np.union1d(self.active[i], missing)
            alpha_new, b_new = alpha[merged], b[merged]
            pos = np.searchsorted(merged, self.active[i])
            alpha_new[pos], b_new[pos] = self.lines[i]
            self.active[i], self.lines[i] = merged, (alpha_new, b_new)
        return grown

    def solve(self) -> Solution:
        """Solve, grow the active set, solve again (warm-started), up to ``max_rounds`` times."""
        info = {"rounds": 0, "iterations": 0, "status": "not run", "success": False}
        x_opt, grown = None, False
        w_start = np.clip(self.w_plan, self.lbw, self.ubw)
        for round_ in range(self.options.max_rounds):
            x_opt, stats, sizes = self._solve_once(w_start)
            status = str(stats.get("return_status", "unknown"))
            info.update(rounds=round_ + 1, iterations=info["iterations"] + int(stats.get("iter_count", 0)),
                        status=status, success=bool(stats.get("success", False)) and status in _SUCCESS, **sizes)
            if not info["success"]:
                break
            grown = self._grow_active(x_opt)
            if not grown:
                break
            w_start = x_opt[:self.nw]
        return Solution(x_opt, info, grown)

    def judge(self, solution: Solution, validator) -> tuple[np.ndarray, np.ndarray, str | None, dict]:
        """The path to deliver (refined, or the input), its satellite angles, the reason it is not
        the refined one (None if it is), and the report figures of the refined path."""
        figures: dict = {}
        if not solution.info["success"]:
            return self.q_in, self.sat_in, f"IPOPT did not converge ({solution.info['status']})", figures
        ref = self.reference
        q_new = np.clip(solution.x[:self.nw].reshape(self.K, self.w)[:, :self.n], ref.joint_lower, ref.joint_upper)
        q_new[0] = self.q_plan[0]
        sat_new = satellite_angles(self.model, self.sat0, q_new)
        after = tip_errors(self.model, self.com, sat_new[-1], q_new[-1], self.goal)
        figures = {"after": after, "max_joint_change_rad": float(np.abs(q_new - self.q_plan).max())}
        reason = self._rejection(solution, validator, q_new, sat_new, after)
        if reason is not None:
            return self.q_in, self.sat_in, reason, figures
        return q_new, sat_new, None, figures

    def _rejection(self, solution, validator, q_new, sat_new, after: TipErrors) -> str | None:
        lo_sat, hi_sat = self.goal.sat_angle_range
        before = self.before
        if solution.grown:
            return "separation constraints still growing after the last round"
        if not validator.valid_path(np.column_stack([sat_new, q_new])):
            return "refined path collides or leaves the joint limits (dense check)"
        if (after.tip_position_error_m > before.tip_position_error_m
                or after.tip_angle_error_rad > before.tip_angle_error_rad):
            return "refined path ends farther from the goal than the unrefined one"
        if (lo_sat <= self.sat_in[-1] <= hi_sat) and not lo_sat <= sat_new[-1] <= hi_sat:
            return "refined path leaves the final satellite angle range"
        return None
