"""planner.refine: the refinement NLP after smoothing.  The refined path is judged independently
of the NLP: satellite angle by a composite-Simpson line integral of J_s (not the Gauss-Legendre
increment the NLP uses) and by planner.kinematics.satellite_angles, the tip by the generated
kinematics and by the NumPy kinematics of tests/models.py, collisions by the compiled checker and
the NumPy reference at a finer resolution than the planner's.  Then the fallbacks: a goal out of
reach delivers the unrefined path and says why; refine=False and --no-refine skip the step."""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from models import body_states

from planner.api import plan
from planner.kinematics import satellite_angles, tip_errors
from planner.refine import refine_path
from planner.validity import CompiledChecker, EdgeValidator
from planner.validity.reference import CollisionChecker

ROOT = Path(__file__).resolve().parents[3]
SCENARIO_A = ROOT / "params" / "scenarios" / "scenario_a.toml"
SCENARIO_B = ROOT / "params" / "scenarios" / "scenario_b.toml"
POSITION_TARGET, ANGLE_TARGET = 1e-3, 1e-3      # m, rad: the targets after refinement


@pytest.fixture(scope="module")
def run_a():
    return plan(SCENARIO_A, iterations=2000, seed=2, verify=False)


@pytest.fixture(scope="module")
def run_b():
    """Scenario B (four obstacles) with few iterations and no refinement: a path that ends off
    the goal, for refine_path to fix directly."""
    result = plan(SCENARIO_B, iterations=3000, seed=2, verify=False, refine=False)
    sc, model = result.scenario, result.model
    com = model.system_com(sc.start.sat_angle, np.array(sc.start.joints))
    return result, com, refine_path(model, sc, result.delivered_q, sc.start.sat_angle, com)


def simpson_sat_angles(model, sat0, q, sub=64):
    """Θ along the piecewise-linear path q by composite Simpson (sub intervals per segment)."""
    s = np.linspace(0.0, 1.0, sub + 1)
    w = np.ones(sub + 1)
    w[1:-1:2], w[2:-1:2] = 4.0, 2.0
    w /= 3.0 * sub
    dq = np.diff(q, axis=0)
    pts = q[:-1, None, :] + s[None, :, None] * dq[:, None, :]
    js = model.fn["sat_rate_map"].batch(pts.reshape(-1, model.n)).reshape(len(dq), sub + 1, model.n)
    return sat0 + np.concatenate([[0.0], np.cumsum(np.einsum("ksn,kn,s->k", js, dq, w))])


def numpy_tip(robot, com, sat_angle, q):
    """Tip pose from the NumPy kinematics of tests/models.py, with the CoM reconstruction."""
    at_origin = body_states(robot, np.r_[0.0, 0.0, sat_angle, q])
    offset = (at_origin["mass"][:, None] * at_origin["pos"]).sum(axis=0) / at_origin["mass"].sum()
    st = body_states(robot, np.r_[np.asarray(com) - offset, sat_angle, q])
    return np.r_[st["joints"][-1], st["tip_angle"]]


def assert_meets_goal(model, sc, com, q, goal=None):
    goal = goal or sc.goal
    sat = simpson_sat_angles(model, sc.start.sat_angle, q)
    np.testing.assert_allclose(satellite_angles(model, sc.start.sat_angle, q), sat, atol=1e-9)
    for tip in (model.tip_pose(sat[-1], q[-1], com), numpy_tip(sc.robot, com, sat[-1], q[-1])):
        pos = math.hypot(tip[0] - goal.tip_position[0], tip[1] - goal.tip_position[1])
        ang = abs((tip[2] - goal.tip_angle + math.pi) % (2 * math.pi) - math.pi)
        assert pos <= POSITION_TARGET and ang <= ANGLE_TARGET, (pos, ang)
    lo, hi = goal.sat_angle_range
    assert lo <= sat[-1] <= hi
    return sat


def assert_collision_free(model, sc, com, sat, q):
    """The compiled checker along the path (the planner's validator) and the NumPy reference on
    a 4x finer linear interpolation of (Θ, q)."""
    reference = CollisionChecker(sc.robot, sc.obstacles, sc.margin)
    validator = EdgeValidator(model, CompiledChecker(model, reference), com, sc.settings.edge_resolution / 4)
    configs = np.column_stack([sat, q])
    assert validator.valid_path(configs)
    dense = validator.configurations(configs[:1], configs[None, 1:])[0]
    assert reference.within_limits(q).all() and reference.within_limits(dense[:, 1:]).all()
    assert reference.valid_configurations(model, dense[:, 0], dense[:, 1:], com).all()


def test_plan_delivers_the_refined_path(run_a):
    r = run_a.report.as_dict()
    ref = r["refinement"]
    assert ref["enabled"] and ref["success"] and ref["delivered"] and r["refined"] is True
    assert ref.get("reason") is None
    assert ref["status"] in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    assert ref["iterations"] > 0 and 0 < ref["time_s"]
    # The fixture has something to remove: the smoothed path ends millimetres off the goal or more.
    # Its input is the smoothed path, corner-rounded where that was possible.
    entered = r["smoothing"]["rounded"] or r["smoothed"]
    assert ref["before"] == entered and ref["before"]["tip_position_error_m"] > 2 * POSITION_TARGET
    assert ref["after"]["tip_position_error_m"] <= POSITION_TARGET
    assert ref["after"]["tip_angle_error_rad"] <= ANGLE_TARGET
    # The delivered (timed) trajectory: final errors within the targets, collision-free.
    assert r["final"]["tip_position_error_m"] <= POSITION_TARGET
    assert r["final"]["tip_angle_error_rad"] <= ANGLE_TARGET
    assert r["collision_free"] is True and r["success"] is True
    assert run_a.smoothed_q is not None and not np.allclose(run_a.smoothed_q, run_a.delivered_q)


def test_refined_path_meets_the_goal_when_reintegrated(run_a):
    sc, model = run_a.scenario, run_a.model
    com = model.system_com(sc.start.sat_angle, np.array(sc.start.joints))
    assert_meets_goal(model, sc, com, run_a.delivered_q)


def test_refined_path_is_collision_free_and_within_limits(run_a):
    sc, model = run_a.scenario, run_a.model
    com = model.system_com(sc.start.sat_angle, np.array(sc.start.joints))
    q = run_a.delivered_q
    assert_collision_free(model, sc, com, satellite_angles(model, sc.start.sat_angle, q), q)


def test_start_is_unchanged_and_the_change_is_smooth(run_a):
    sc = run_a.scenario
    q, q0 = run_a.delivered_q, run_a.refinement_input_q
    assert np.array_equal(q[0], np.asarray(sc.start.joints)) and np.array_equal(q0[0], q[0])
    assert np.array_equal(run_a.trajectory.q[0], q[0]) and run_a.trajectory.sat_angle[0] == sc.start.sat_angle
    # The correction is spread along the path: its steps are small against its size (measured
    # against the refinement's own input, after the corner rounding, which is local).
    d = q - q0
    assert np.abs(np.diff(d, axis=0)).max() < 0.1 * np.abs(d).max()


def test_refine_path_on_scenario_b(run_b):
    """Four obstacles, a path ending millimetres off: refine_path directly, judged independently."""
    result, com, refined = run_b
    sc, model = result.scenario, result.model
    assert refined.report["before"]["tip_position_error_m"] > 2 * POSITION_TARGET
    assert refined.delivered, refined.report.get("reason")
    assert np.array_equal(refined.q[0], result.delivered_q[0])
    sat = assert_meets_goal(model, sc, com, refined.q)
    np.testing.assert_allclose(refined.sat_angle, sat, atol=1e-9)
    assert_collision_free(model, sc, com, sat, refined.q)


def test_the_compiled_blocks_refine_to_the_same_doubles(run_b):
    """The model's compiled satellite-angle and separation blocks (modelgen.nlp_blocks) against
    CasADi's own evaluation of the same SX functions (a model without the compiled kinds): the
    same path."""
    result, com, refined = run_b
    sc, model = result.scenario, result.model
    compiled = [k for k in model.fn if k.startswith("refine_")]
    assert "refine_sat_angle_hessian" in compiled and "refine_sep_link3_link1_hessian" in compiled
    symbolic = dataclasses.replace(model, fn={k: f for k, f in model.fn.items() if k not in compiled})
    # And a model with the satellite-angle block but no separation blocks (a planar model of more
    # than SEPARATION_MAX_JOINTS joints): its own SX functions where the compiled ones are missing.
    mixed = dataclasses.replace(model, fn={k: f for k, f in model.fn.items() if not k.startswith("refine_sep_")})
    for other in (symbolic, mixed):
        again = refine_path(other, sc, result.delivered_q, sc.start.sat_angle, com)
        assert refined.delivered and again.delivered
        assert np.array_equal(refined.q, again.q) and np.array_equal(refined.sat_angle, again.sat_angle)
        assert refined.report["iterations"] == again.report["iterations"]


def test_goal_out_of_reach_delivers_the_unrefined_path(run_a):
    sc, model = run_a.scenario, run_a.model
    com = model.system_com(sc.start.sat_angle, np.array(sc.start.joints))
    q = run_a.smoothed_q
    far = dataclasses.replace(sc.goal, tip_position=(3.0, 0.0))     # beyond the arm's reach
    refined = refine_path(model, sc, q, sc.start.sat_angle, com, goal=far, max_iterations=30)
    rep = refined.report
    assert not refined.delivered and rep["delivered"] is False and rep["success"] is False
    assert "IPOPT" in rep["reason"] and rep["status"] in rep["reason"]
    assert np.array_equal(refined.q, q)
    np.testing.assert_array_equal(refined.sat_angle, satellite_angles(model, sc.start.sat_angle, q))
    assert rep["before"] == dataclasses.asdict(tip_errors(model, com, refined.sat_angle[-1], q[-1], far))


def test_refine_off_skips_the_step(run_a):
    off = plan(SCENARIO_A, iterations=2000, seed=2, verify=False, refine=False)
    r = off.report.as_dict()
    assert r["refined"] is False and r["refinement"]["enabled"] is False
    np.testing.assert_array_equal(off.delivered_q, run_a.smoothed_q)
    assert r["final"]["tip_position_error_m"] > POSITION_TARGET
    assert r["smoothed"] == run_a.report.as_dict()["smoothed"]


def test_no_refine_flag(monkeypatch, tmp_path):
    """`spacerrt plan --no-refine` passes refine=False (and refinement is on by default)."""
    import planner.pipeline
    from planner import cli

    seen = []

    class Stop(Exception):
        pass

    def fake_plan(*args, **kwargs):
        seen.append(kwargs)
        raise Stop

    monkeypatch.setattr(planner.pipeline, "plan", fake_plan)
    for flags in ([], ["--no-refine"]):
        with pytest.raises(Stop):
            cli.main(["plan", str(SCENARIO_A), "--out", str(tmp_path / "x"), *flags])
    assert [k["refine"] for k in seen] == [True, False]
