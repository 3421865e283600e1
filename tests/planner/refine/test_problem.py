"""planner.refine.problem on a short collision-free path of Scenario A whose goal is moved a few millimetres off
its end: the options from the settings, the objective's Hessian against the objective written out (mirrored second
differences), the bounds (start fixed, limits and range shrunk), the screened slab widths, a solve that ends
exactly at the goal with the start fixed, and each reason the judge gives for not delivering."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from planner.context import PlanningContext
from planner.kinematics import satellite_angles
from planner.model import load_model
from planner.refine.problem import (
    DEFAULT_SMOOTHNESS_WEIGHT,
    RefinementProblem,
    RefineOptions,
    Solution,
    objective_hessian,
)
from planner.scenario import load_scenario, with_settings

ROOT = Path(__file__).resolve().parents[3]
SHRINK = 1e-7          # rad: the bounds sit this far inside the limits and the range


@pytest.fixture(scope="module")
def setup():
    sc = load_scenario(ROOT / "params" / "scenarios" / "scenario_a.toml")
    ctx = PlanningContext.build(sc, load_model(sc.robot.path))
    q = ctx.start_q + np.linspace(0.0, 1.0, 30)[:, None] * [-0.3, -0.3, 0.2]     # away from the obstacle
    assert ctx.validator.valid_path(np.column_stack([ctx.satellite_angles(q), q]))
    return ctx, q


def _goal(ctx, q, shift=(0.003, -0.002, 0.002), sat_range=None):
    """The tip pose at the end of path q, moved by `shift` (m, m, rad)."""
    tip = ctx.model.tip_pose(ctx.satellite_angles(q)[-1], q[-1], ctx.com)
    return dataclasses.replace(ctx.goal, tip_position=(tip[0] + shift[0], tip[1] + shift[1]),
                               tip_angle=tip[2] + shift[2], sat_angle_range=sat_range or ctx.goal.sat_angle_range)


def _problem(ctx, q, goal=None, **options):
    opts = RefineOptions.from_settings(ctx.settings, **options)
    return RefinementProblem(ctx.model, goal or _goal(ctx, q), ctx.reference, q, ctx.sat0, ctx.com, opts)


class Validator:
    def __init__(self, accept=True):
        self.accept = accept

    def valid_path(self, configs):
        return self.accept


def _x(problem, q):
    """A solution vector whose waypoints are q (the satellite angles and lines do not matter to the judge)."""
    return np.concatenate([np.column_stack([q, np.zeros(len(q))]).ravel(), np.zeros(4)])


def test_options_come_from_the_settings_unless_given():
    settings = with_settings(load_scenario(ROOT / "params" / "scenarios" / "scenario_a.toml"),
                             {"refine_extra_margin": 0.004, "refine_max_points": 50}, "test").settings
    opts = RefineOptions.from_settings(settings, screen_distance=None, max_iterations=7)
    assert (opts.extra_margin, opts.screen_distance, opts.max_iterations, opts.max_points) == \
        (0.004, settings.refine_screen_distance, 7, 50)
    assert opts.smoothness == DEFAULT_SMOOTHNESS_WEIGHT == 1e-3 and opts.max_rounds == 3
    other = RefineOptions.from_settings(settings)
    other.ipopt_options["x"] = 1                         # each instance has its own dict
    assert opts.ipopt_options == {}


def test_the_objective_hessian_is_the_written_out_objective():
    K, n, stride, w = 7, 2, 3, 0.05
    nx = K * stride + 4                                   # Θ per waypoint and line variables beyond: untouched
    H = np.array(ca.densify(objective_hessian(np.zeros((K, n)), n, w, stride, nx)))
    rng = np.random.default_rng(2)
    d = rng.normal(size=(K, n))
    x = np.zeros(nx)
    x[(np.arange(K)[:, None] * stride + np.arange(n)).ravel()] = d.ravel()
    x[n::stride][:K] = rng.normal(size=K)                 # Θ entries: not in the objective
    x[K * stride:] = rng.normal(size=4)
    # (1/K) Σ_j [|d_j|² + w |(K−1)² Δ²d_j|²], second differences with d_{-1} = d_1 and d_K = d_{K−2}.
    mirrored = np.vstack([d[1], d, d[-2]])
    second = mirrored[:-2] - 2 * mirrored[1:-1] + mirrored[2:]
    expected = (np.sum(d ** 2) + w * np.sum(((K - 1) ** 2 * second) ** 2)) / K
    assert 0.5 * x @ H @ x == pytest.approx(expected, rel=1e-12)
    np.testing.assert_array_equal(H, H.T)
    assert not H[n::stride].any() and not H[K * stride:].any()


def test_bounds_fix_the_start_and_sit_inside_the_limits_and_range(setup):
    ctx, q = setup
    p = _problem(ctx, q)
    lbw, ubw = p.lbw.reshape(p.K, p.w), p.ubw.reshape(p.K, p.w)
    np.testing.assert_array_equal(lbw[0], np.r_[q[0], ctx.sat0])
    np.testing.assert_array_equal(ubw[0], lbw[0])
    np.testing.assert_allclose(lbw[1:, :p.n], np.broadcast_to(ctx.reference.joint_lower + SHRINK, (p.K - 1, p.n)))
    np.testing.assert_allclose(ubw[1:, :p.n], np.broadcast_to(ctx.reference.joint_upper - SHRINK, (p.K - 1, p.n)))
    lo, hi = ctx.goal.sat_angle_range
    assert (lbw[-1, p.n], ubw[-1, p.n]) == pytest.approx((lo + SHRINK, hi - SHRINK), abs=1e-15)
    assert np.all(np.isinf(lbw[1:-1, p.n])) and np.all(np.isinf(ubw[1:-1, p.n]))


def test_screened_triples_are_the_near_ones_and_their_slabs_are_bounded(setup):
    ctx, q = setup
    p = _problem(ctx, q, extra_margin=0.003, screen_distance=0.1)
    gaps = [gap for _, _, gap in p.clearances(p.sat_plan, p.q_plan)]
    for ks, gap, hw in zip(p.active, gaps, p.half_width):
        np.testing.assert_array_equal(ks, np.flatnonzero(gap < 0.1))
        # Half the slab: extra_margin where the planned path has that much room, its own clearance where it has
        # less, but at least 0.5 mm except on the first segment (at the fixed start).
        assert np.all(hw <= 0.0015 + 1e-18) and np.all(hw[1:] >= 0.00025 - 1e-18)
        np.testing.assert_allclose(hw[gap >= 0.003], 0.0015)
        # Less room than extra_margin (here only at the start, 1.3 mm off an obstacle): half its own clearance.
        close = gap < 0.003
        np.testing.assert_allclose(hw[close], np.maximum(gap[close], np.where(np.flatnonzero(close) == 0, 0.0,
                                                                              0.0005)) / 2, rtol=1e-12)
    assert sum(len(ks) for ks in p.active) > 0
    assert any(gap[0] < 0.003 for gap in gaps)          # the case above is met


def test_a_solve_ends_exactly_at_the_goal_with_the_start_fixed(setup):
    ctx, q = setup
    goal = _goal(ctx, q)
    p = _problem(ctx, q, goal)
    solution = p.solve()
    assert solution.info["success"] and solution.info["rounds"] >= 1 and not solution.grown
    q_new, sat_new, reason, figures = p.judge(solution, ctx.validator)
    assert reason is None
    np.testing.assert_array_equal(q_new[0], q[0])
    np.testing.assert_allclose(sat_new, satellite_angles(ctx.model, ctx.sat0, q_new), rtol=0, atol=1e-15)
    tip = ctx.model.tip_pose(sat_new[-1], q_new[-1], ctx.com)
    np.testing.assert_allclose(tip, [goal.tip_position[0], goal.tip_position[1], goal.tip_angle], atol=1e-8)
    assert p.before.tip_position_error_m == pytest.approx(np.hypot(0.003, 0.002), rel=1e-9)
    assert 0 < figures["max_joint_change_rad"] < 0.1


def test_the_judge_says_why_a_result_is_not_delivered(setup):
    ctx, q = setup
    p = _problem(ctx, q)
    failed = Solution(None, {"success": False, "status": "Infeasible_Problem_Detected"}, False)
    q_out, sat_out, reason, figures = p.judge(failed, ctx.validator)
    assert reason == "IPOPT did not converge (Infeasible_Problem_Detected)" and figures == {}
    assert q_out is p.q_in and np.array_equal(sat_out, ctx.satellite_angles(q))
    ok = {"success": True, "status": "Solve_Succeeded"}
    assert p.judge(Solution(_x(p, q), ok, True), ctx.validator)[2] == \
        "separation constraints still growing after the last round"
    assert p.judge(Solution(_x(p, q), ok, False), Validator(False))[2] == \
        "refined path collides or leaves the joint limits (dense check)"
    worse = q.copy()
    worse[-1, 0] += 0.05                                  # the end moves centimetres off
    q_out, _, reason, figures = p.judge(Solution(_x(p, worse), ok, False), Validator())
    assert reason == "refined path ends farther from the goal than the unrefined one" and q_out is p.q_in
    assert figures["max_joint_change_rad"] == pytest.approx(0.05)
    # The input path as the result: neither error worse, delivered.
    assert p.judge(Solution(_x(p, q), ok, False), Validator())[2] is None


def test_the_judge_keeps_a_final_satellite_angle_inside_its_range(setup):
    ctx, q = setup
    # An interior waypoint moved: the final joints stay, the final Θ turns by δ.  The goal is the tip pose the
    # moved path reaches, so its errors are zero (not worse); the range holds the planned Θ but not the moved one.
    moved = q.copy()
    moved[15, 0] += 0.05
    end, end_moved = ctx.satellite_angles(q)[-1], ctx.satellite_angles(moved)[-1]
    delta = end_moved - end
    assert abs(delta) > 1e-5
    tip = ctx.model.tip_pose(end_moved, q[-1], ctx.com)
    goal = dataclasses.replace(ctx.goal, tip_position=(tip[0], tip[1]), tip_angle=tip[2],
                               sat_angle_range=(end - abs(delta) / 2, end + abs(delta) / 2))
    p = _problem(ctx, q, goal)
    ok = {"success": True, "status": "Solve_Succeeded"}
    q_out, _, reason, figures = p.judge(Solution(_x(p, moved), ok, False), Validator())
    assert reason == "refined path leaves the final satellite angle range" and q_out is p.q_in
    assert figures["after"].tip_position_error_m < 1e-12


def test_a_long_path_is_optimised_at_max_points(setup):
    ctx, q = setup
    p = _problem(ctx, q, max_points=12)
    assert p.K == 12 and len(p.q_in) == 30 and p.nw == 12 * (p.n + 1)
    np.testing.assert_array_equal(p.q_plan[[0, -1]], q[[0, -1]])


def test_the_compiled_block_is_the_models_library_or_nothing(setup):
    from compiled_blocks import assert_the_compiled_block_is_the_models_library_or_nothing

    from modelgen.settings import REFINE_KINDS
    assert_the_compiled_block_is_the_models_library_or_nothing(setup[0].model, REFINE_KINDS)


def test_the_refinement_uses_the_compiled_block(setup):
    ctx, q = setup
    problem = RefinementProblem(ctx.model, _goal(ctx, q), ctx.reference, q, ctx.sat0, ctx.com,
                                RefineOptions.from_settings(ctx.settings))
    assert problem.dyn.compiled is not None


def test_the_refinement_uses_the_compiled_separation_blocks(setup):
    ctx, q = setup
    from planner.refine.problem import _separation_kind

    problem = _problem(ctx, q)
    problem.solve()
    used = [_separation_kind(ctx.model, pair.kind) for pair, ks in zip(problem.pairs, problem.active) if len(ks)]
    assert used, "no separation triple was screened in"
    assert all(kind.compiled is not None for kind in used)


def _with_constant_corners(geom, com, pair, n):
    """A pair's separation inequalities written with the system CoM (folded into geom) and the
    fixed corners as constants: the formulation the parametric blocks replaced."""
    z, hw = ca.SX.sym("z", 2 * (n + 1) + 2), ca.SX.sym("hw")
    w = n + 1
    p = ca.horzcat(*[geom(z[k * w + n], z[k * w:k * w + n], ca.DM(com))[:, pair.columns.tolist()] for k in (0, 1)])
    c, s = ca.cos(z[2 * w]), ca.sin(z[2 * w])
    near = (c * p[0, :] + s * p[1, :]).T - z[2 * w + 1] + hw
    far = z[2 * w + 1] - (c * ca.DM(pair.fixed[:, 0]) + s * ca.DM(pair.fixed[:, 1])) + hw
    return ca.Function("constant", [z, hw], [ca.vertcat(near, far)])


@pytest.mark.parametrize("scenario", ["scenario_a", "scenario_b"])
def test_the_parametric_separation_blocks_compute_the_doubles_of_constant_corners(scenario):
    """The CoM and an obstacle's corners as parameters (one compiled block per pair kind serves
    every scenario) give the same doubles, values and derivatives, as the same graph with them
    as constants, for every pair of the scenario."""
    from modelgen.nlp_blocks import block_derivatives
    from planner.refine.problem import _separation_kind

    sc = load_scenario(ROOT / "params" / "scenarios" / f"{scenario}.toml")
    ctx = PlanningContext.build(sc, load_model(sc.robot.path))
    problem = _problem(ctx, ctx.start_q + np.linspace(0.0, 1.0, 5)[:, None] * 0.1)
    n, rng = ctx.model.n, np.random.default_rng(3)
    for pair in problem.pairs:
        constant = _with_constant_corners(problem.geom, ctx.com, pair, n)
        dc = block_derivatives(constant)
        kind = _separation_kind(ctx.model, pair.kind)
        assert kind.derivatives.jacobian_pattern == dc.jacobian_pattern, pair.name
        assert kind.derivatives.hessian_pattern == dc.hessian_pattern, pair.name
        for _ in range(5):
            z = np.concatenate([rng.uniform(-2, 2, 2 * (n + 1)), [rng.uniform(-3, 3), rng.normal()]])
            hw = rng.uniform(0, 0.01)
            lam = rng.uniform(0, 1, constant.size1_out(0))
            par = np.concatenate([[hw], ctx.com, pair.parameters])
            for got, want in ((kind.fn(z, par), constant(z, hw)),
                              (kind.derivatives.jacobian(z, par), dc.jacobian(z, hw)),
                              (kind.derivatives.hessian(z, par, lam), dc.hessian(z, hw, lam)),
                              (kind.compiled[0](z, par), constant(z, hw)),
                              (kind.compiled[1](z, par), dc.jacobian(z, hw)),
                              (kind.compiled[2](z, par, lam), dc.hessian(z, hw, lam))):
                assert np.array_equal(np.asarray(got).ravel(), np.asarray(want).ravel()), pair.name
