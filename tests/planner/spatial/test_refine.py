"""planner.spatial.refine on spatial-hinge, a 30-point straight joint path whose end misses a goal placed
by hand by about a centimetre: the refined path ends at the goal (judged by the context's own
attitude integration), keeps its start, stays within the trust region and the required clearance;
the problem's size; resampling of a longer input; the input delivered with the reason when IPOPT
stops early or the refinement gains nothing; the clearance kept where the input keeps less than the
extra margin; the linearised clearance rows at a sphere placed by hand; and the model's compiled
attitude block, which refines to the doubles CasADi's virtual machine gives."""
from __future__ import annotations

import dataclasses
from dataclasses import asdict

import numpy as np
import pytest

from planner.path.smooth import cosine_resample
from planner.scenario_spatial import SpatialGoal, SphereObstacle
from planner.spatial.context import SpatialContext
from planner.spatial.refine import TRUST_RADIUS, clearance_constraints, refine_spatial

MOVE = np.array([0.25, 0.2, -0.2, 0.25, 0.3, -0.2, 0.3])
MISS = np.array([0.02, -0.01, 0.015, 0.01, -0.02, 0.01, 0.02])     # the goal's joints minus the path's end
K = 30


def _aimed(ctx, **changes):
    """The context with the goal at the tip of the start + MOVE + MISS (at the attitude a straight
    joint path from the start reaches), the path from the start to start + MOVE, and more changes."""
    qg = ctx.q0 + MOVE + MISS
    eg = ctx.attitudes(np.array([ctx.q0, qg]))[-1]
    tip = ctx.model.fn["tip_pose"](eg, qg, ctx.com)
    settings = ctx.settings.replace(**changes.pop("settings", {}))
    sc = dataclasses.replace(ctx.scenario, goal=SpatialGoal(tuple(tip[:3]), tuple(tip[3:])), settings=settings,
                             **changes)
    return SpatialContext.build(sc, ctx.model), cosine_resample(np.array([ctx.q0, ctx.q0 + MOVE]), K)


@pytest.fixture(scope="module")
def refined(ctx):
    at, q = _aimed(ctx)
    return at, q, *refine_spatial(at, q)


def test_the_refined_path_ends_at_the_goal_and_keeps_its_start(refined):
    at, q, out, delivered, report = refined
    before, after = at.path_errors(q), at.path_errors(out)
    assert before.tip_position_error_m > 5e-3 and delivered and report["delivered"] and "reason" not in report
    assert after.tip_position_error_m < 1e-9 and after.tip_angle_error_rad < 1e-9
    assert after.satellite_tilt_rad <= at.goal.satellite_max_tilt
    np.testing.assert_array_equal(out[0], q[0])
    change = np.abs(out - q).max()
    assert 1e-3 < change <= TRUST_RADIUS and report["max_joint_change_rad"] == pytest.approx(change, rel=1e-12)
    assert report["before"] == asdict(before) and report["after"] == pytest.approx(asdict(after), abs=1e-12)
    assert report["status"] in ("Solve_Succeeded", "Solved_To_Acceptable_Level") and report["success"]
    assert report["iterations"] >= 1 and report["rounds"] == 1 and report["time_s"] > 0
    lower, upper = at.checker.reference.lower, at.checker.reference.upper
    assert np.all(out >= lower) and np.all(out <= upper)
    assert at.valid_path(at.configs(out), at.checker_at(report["extra_margin_m"]))


def test_the_problems_size(refined):
    """K waypoints of (q, ε): K (n + 4) variables; 4 attitude defects per segment, 6 tip equalities
    and the tilt bound."""
    _, _, _, _, report = refined
    assert report["points"] == report["input_points"] == K
    assert report["variables"] == K * (7 + 4)
    assert report["constraints"] == 4 * (K - 1) + 6 + 1
    assert report["extra_margin_m"] == pytest.approx(0.003)            # the default refine_extra_margin
    assert TRUST_RADIUS == 0.6


def test_a_path_longer_than_refine_max_points_is_resampled_first(ctx):
    at, q = _aimed(ctx, settings={"refine_max_points": 20})
    out, delivered, report = refine_spatial(at, q)
    assert report["points"] == 20 and report["input_points"] == K and report["variables"] == 20 * 11
    assert delivered and out.shape == (20, 7)
    assert at.path_errors(out).tip_position_error_m < 1e-9


def test_ipopt_stopping_early_delivers_the_input_with_its_status(ctx):
    at, q = _aimed(ctx, settings={"refine_max_iterations": 2})
    out, delivered, report = refine_spatial(at, q)
    assert not delivered and out is q
    assert report["reason"] == "IPOPT did not converge (Maximum_Iterations_Exceeded)"
    assert report["success"] is False and report["iterations"] == 2 and "after" not in report


def test_a_path_already_at_the_goal_is_not_replaced(ctx):
    q = cosine_resample(np.array([ctx.q0, ctx.q0 + MOVE]), K)
    e = ctx.attitudes(q)[-1]
    tip = ctx.model.fn["tip_pose"](e, q[-1], ctx.com)
    at = dataclasses.replace(ctx, scenario=dataclasses.replace(
        ctx.scenario, goal=SpatialGoal(tuple(tip[:3]), tuple(tip[3:]))))
    out, delivered, report = refine_spatial(at, q)
    assert at.path_errors(q).tip_position_error_m < 1e-12
    assert not delivered and out is q
    assert report["reason"] == "refined path ends farther from the goal than the unrefined one"


def _near_sphere(ctx, clearance):
    """A sphere (radius 0.02) on the last link's axis beyond the tip at the start, ``clearance`` from
    the last capsule (radius 0.05)."""
    pts = ctx.model.fn["joint_positions"](ctx.e0, ctx.q0, ctx.com)
    axis = (pts[-1] - pts[-2]) / np.linalg.norm(pts[-1] - pts[-2])
    return SphereObstacle(center=tuple(pts[-1] + (clearance + 0.02 + 0.05) * axis), radius=0.02)


def test_where_the_input_keeps_less_the_refinement_keeps_that_less_half_a_millimetre(ctx):
    at, q = _aimed(ctx, obstacles=(_near_sphere(ctx, 0.022),))
    kept = at.min_clearance(at.dense(at.configs(q), 16))
    assert kept == pytest.approx(0.022, abs=1e-9)                     # at the start
    out, delivered, report = refine_spatial(at, q)
    assert report["extra_margin_m"] == pytest.approx(0.022 - 0.02 - 5e-4, abs=1e-9)
    assert delivered
    assert at.min_clearance(at.dense(at.configs(out), 16)) >= 0.02 + report["extra_margin_m"] - 1e-9


def test_clearance_constraints_linearise_the_pairs_within_the_screen(ctx):
    near = SpatialContext.build(dataclasses.replace(ctx.scenario, obstacles=(_near_sphere(ctx, 0.022),)), ctx.model)
    x = np.r_[ctx.q0, ctx.e0][None, :]
    # The sphere's clearance beyond the margin is 0.002 m: within a 5 mm screen, the only pair that is.
    rows, gb = clearance_constraints(near, x, 7, 0.0, 0.005)
    assert rows.tolist() == [0] and gb.shape == (1, 7 + 4 + 1)
    # b - g.z at the linearisation point is need - c(z0).
    assert gb[0, -1] - gb[0, :-1] @ x[0] == pytest.approx(0.0 - 0.002, abs=1e-9)
    more, more_gb = clearance_constraints(near, x, 7, 0.01, 0.005)   # asking 1 cm: the same pair, b shifted
    assert more.tolist() == [0]
    np.testing.assert_array_equal(more_gb[0, :-1], gb[0, :-1])
    assert more_gb[0, -1] - gb[0, -1] == pytest.approx(0.01, abs=1e-12)
    # The row is the clearance to first order: g.z - b (need 0) against the context's own clearance (its
    # compiled checker, less the margin) at joints moved by 0.1 mrad.
    dq = 1e-4 * np.random.default_rng(0).uniform(-1, 1, 7)
    moved = np.r_[ctx.e0, ctx.q0 + dq][None, :]
    linear = gb[0, :-1] @ np.r_[ctx.q0 + dq, ctx.e0] - gb[0, -1]
    assert abs(linear - 0.002) > 5e-6                                 # the move changes the clearance
    assert linear == pytest.approx(near.clearances(moved)["sphere"].min() - near.scenario.margin, abs=1e-8)
    none, empty = clearance_constraints(near, x, 7, -1.0, 0.0)
    assert none.shape == (0,) and empty.shape == (0, 12)


def test_the_compiled_attitude_block_refines_to_the_doubles_of_the_virtual_machine(refined, monkeypatch):
    import planner.refine.problem as refine_problem
    at, q, out, delivered, report = refined
    key = ("refine spatial attitude",)
    assert at.model.derived[key].compiled is not None            # the model's compiled residual and Jacobian
    monkeypatch.setattr(refine_problem, "compiled_block", lambda model, kinds: None)
    monkeypatch.delitem(at.model.derived, key)
    vm, vm_delivered, vm_report = refine_spatial(at, q)
    assert at.model.derived[key].compiled is None
    assert vm.tobytes() == out.tobytes() and vm_delivered == delivered
    assert vm_report["iterations"] == report["iterations"] and vm_report["after"] == report["after"]


def test_the_compiled_attitude_block_is_the_models_library_or_nothing(ctx):
    from compiled_blocks import assert_the_compiled_block_is_the_models_library_or_nothing

    from modelgen.settings import SPATIAL_REFINE_KINDS
    assert_the_compiled_block_is_the_models_library_or_nothing(ctx.model, SPATIAL_REFINE_KINDS)
