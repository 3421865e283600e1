"""planner.spatial.context on spatial-hinge: the margins a context is built with (the planning margin's
extra reduced to 90 % of what a close start allows), the refusal of an invalid start naming the key
and the contact, clearances against a sphere placed by hand, dense interpolation, segment validity,
the attitude along a joint path against an ODE integration of the zero-momentum rate, and the tip
errors against a goal at a known pose."""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from planner.context import SEARCH_EXTRA_MARGIN, SMOOTHING_EXTRA_MARGIN, InvalidStartError
from planner.scenario_spatial import SpatialGoal, SpatialStart, SphereObstacle
from planner.spatial.context import SpatialContext, SpatialTipErrors, start_allowed_collisions
from planner.spatial.quaternion import quat_angle, quat_mul, quat_rate
from planner.validity.spatial import SpatialChecker
from planner.validity.spatial_compiled import CompiledSpatialChecker

HINGE = Path(__file__).resolve().parents[3] / "params" / "scenarios" / "spatial_hinge.toml"
MOVE = np.array([0.25, 0.2, -0.2, 0.25, 0.3, -0.2, 0.3])        # every joint, about 15 deg


def _rot(axis, angle) -> np.ndarray:
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    return np.r_[math.cos(angle / 2), math.sin(angle / 2) * axis]


def _beyond_the_tip(ctx, distance: float, radius: float):
    """A sphere on the last link's axis, ``distance`` beyond the tip point at the start: its
    clearance to the last capsule is distance - radius - the capsule's radius."""
    pts = ctx.model.fn["joint_positions"](ctx.e0, ctx.q0, ctx.com)
    axis = (pts[-1] - pts[-2]) / np.linalg.norm(pts[-1] - pts[-2])
    return SphereObstacle(center=tuple(pts[-1] + distance * axis), radius=radius)


def test_build_sets_the_three_margins_and_the_start(ctx):
    sc = ctx.scenario
    assert ctx.checker.margin == sc.margin == 0.02
    # The start is far from everything: the full 3 mm extra of each margin.
    assert ctx.search_checker.margin == pytest.approx(sc.margin + SEARCH_EXTRA_MARGIN, abs=1e-15)
    assert ctx.smoothing_checker.margin == pytest.approx(sc.margin + SMOOTHING_EXTRA_MARGIN, abs=1e-15)
    assert SEARCH_EXTRA_MARGIN == SMOOTHING_EXTRA_MARGIN == 0.003
    np.testing.assert_array_equal(ctx.q0, sc.start.joints)
    np.testing.assert_array_equal(ctx.e0, sc.start.sat_quat)
    np.testing.assert_array_equal(ctx.com, ctx.model.fn["system_com"](ctx.e0, ctx.q0))
    assert ctx.n == 7 and ctx.resolution == sc.settings.edge_resolution == 0.02
    assert ctx.goal is sc.goal and ctx.settings is sc.settings
    assert ctx.allowed == start_allowed_collisions(sc, ctx.model)
    # The allowed pairs are left out of the checkers' self-collision pairs, the others kept.
    assert ctx.allowed and not set(ctx.allowed) & set(ctx.checker.reference.pairs)
    assert len(ctx.checker.reference.pairs) + len(ctx.allowed) == (7 - 2) * (7 - 1) // 2


def test_the_allowed_pairs_overlap_in_nearly_every_configuration(ctx):
    """What the allowed list means: non-adjacent link capsules that overlap wherever the joints are
    (checked on configurations of a generator of its own)."""
    everything = SpatialChecker(ctx.scenario.robot, (), 0.0)          # no pair left out
    q = np.random.default_rng(99).uniform(everything.lower, everything.upper, (300, 7))
    e = np.tile(ctx.e0, (300, 1))
    d = everything.distances(e, ctx.model.fn["sat_position"].batch(e, q, ctx.com),
                             ctx.model.fn["joint_positions"].batch(e, q, ctx.com))["self"]
    for pair in ctx.allowed:
        assert pair[1] - pair[0] >= 2
        column = everything.pairs.index(tuple(pair))
        assert np.mean(d[:, column] <= 0.0) >= 0.98, pair


def test_a_close_start_reduces_the_planning_margin_to_90_percent_of_its_slack(ctx):
    sphere = _beyond_the_tip(ctx, 0.1, 0.02)         # clearance 0.1 - 0.02 - 0.05 = 0.03 m
    sc = dataclasses.replace(ctx.scenario, obstacles=(sphere,), margin=0.029)
    close = SpatialContext.build(sc, ctx.model)
    # 1 mm of slack: 0.9 mm extra (bisection over 3 mm in 12 steps: 0.7 µm resolution).
    assert close.search_checker.margin - sc.margin == pytest.approx(0.9e-3, abs=1e-6)
    assert close.smoothing_checker.margin == pytest.approx(0.029 + SMOOTHING_EXTRA_MARGIN)


def test_an_invalid_start_is_refused_naming_the_key_and_the_contact(ctx):
    sphere = _beyond_the_tip(ctx, 0.1, 0.02)
    sc = dataclasses.replace(ctx.scenario, obstacles=(sphere,), margin=0.031)
    with pytest.raises(InvalidStartError) as info:
        SpatialContext.build(sc, ctx.model)
    assert info.value.key == "start.joints_deg" and info.value.path == str(HINGE)
    assert "margin (0.031 m)" in str(info.value) and "sphere clearance 0.03 m" in str(info.value)
    # A joint beyond its limit (joint 4's upper limit is -4 deg).
    q = np.array(ctx.q0)
    q[3] = 0.0
    outside = dataclasses.replace(ctx.scenario, start=SpatialStart(ctx.scenario.start.sat_quat, tuple(q)))
    with pytest.raises(InvalidStartError, match="a joint is outside its limits"):
        SpatialContext.build(outside, ctx.model)


def test_clearances_and_min_clearance_against_a_sphere_placed_by_hand(ctx):
    sphere = _beyond_the_tip(ctx, 0.1, 0.02)
    sc = dataclasses.replace(ctx.scenario, obstacles=(sphere,))
    near = SpatialContext.build(sc, ctx.model)
    start = np.r_[ctx.e0, ctx.q0][None, :]
    d = near.clearances(start)
    assert d["sphere"].shape == (1, 7, 1)
    assert d["sphere"][0, -1, 0] == pytest.approx(0.1 - 0.02 - 0.05, abs=1e-12)
    assert near.min_clearance(start) == pytest.approx(0.03, abs=1e-12)
    # Along a path: the least clearance of its configurations.  A sphere centred on the tip point
    # is inside the last capsule (clearance -0.02 - 0.05, the least a point-segment distance allows).
    inside = dataclasses.replace(near, checker=_checker(ctx, _beyond_the_tip(ctx, 0.0, 0.02)))
    path = np.vstack([np.r_[ctx.e0, ctx.q0 + 0.01][None, :], start])
    assert inside.min_clearance(path) == pytest.approx(-0.07, abs=1e-12)
    assert inside.min_clearance(path[:1]) > -0.07 + 1e-4


def _checker(ctx, *obstacles):
    return CompiledSpatialChecker(ctx.model, SpatialChecker(ctx.scenario.robot, obstacles, ctx.scenario.margin,
                                                            ctx.allowed))


def test_checker_at_adds_its_extra_to_the_scenario_margin(ctx):
    far = ctx.checker_at(0.5)
    assert far.margin == pytest.approx(0.52)
    start = np.r_[ctx.e0, ctx.q0][None, :]
    # 0.27 m from the satellite's boxes: valid at the scenario's margin, not half a metre off.
    assert ctx.valid_configs(start)[0] and not ctx.valid_configs(start, far)[0]


def test_dense_steps_no_joint_or_attitude_farther_than_the_resolution(ctx):
    a = np.r_[ctx.e0, ctx.q0]
    b = a.copy()
    b[4] += 0.09                                  # 0.09 / 0.02 = 4.5: five steps
    dense = ctx.dense(np.array([a, b]))
    assert dense.shape == (6, 11)
    np.testing.assert_allclose(dense[:, 4], ctx.q0[0] + np.linspace(0, 0.09, 6), atol=1e-15)
    np.testing.assert_array_equal(dense[0], a)
    np.testing.assert_allclose(dense[-1], b, atol=1e-15)
    # The attitude counts as a coordinate too: a 0.09 rad turn alone also takes five steps.
    c = a.copy()
    c[:4] = quat_mul(ctx.e0, _rot([0, 1, 0], 0.09))
    turned = ctx.dense(np.array([a, c]))
    assert turned.shape == (6, 11)
    steps = quat_angle(turned[:-1, :4], turned[1:, :4])
    assert steps.max() <= 0.02 and steps.sum() == pytest.approx(0.09, rel=1e-6)
    np.testing.assert_allclose(np.linalg.norm(turned[:, :4], axis=1), 1.0, atol=1e-15)
    # At most 64 steps per segment, ``steps`` overrides, a single configuration is returned as is.
    far = a.copy()
    far[4] += 2.0
    assert len(ctx.dense(np.array([a, far]))) == 1 + 64
    assert len(ctx.dense(np.array([a, b, far]), steps=3)) == 1 + 2 * 3
    np.testing.assert_array_equal(ctx.dense(a[None, :]), a[None, :])


def test_valid_segments_fail_next_to_an_invalid_configuration(ctx):
    q = np.array([ctx.q0, ctx.q0 + 0.01, ctx.q0 + 0.01, ctx.q0 + 0.02])
    q[2, 3] = 0.0                                 # joint 4 beyond its upper limit (-4 deg)
    configs = np.column_stack([np.tile(ctx.e0, (4, 1)), q])
    np.testing.assert_array_equal(ctx.valid_segments(configs), [True, False, False])
    assert not ctx.valid_path(configs) and ctx.valid_path(configs[:2])


def test_attitudes_integrate_the_zero_momentum_rate_along_the_joint_path(ctx):
    """ε̇ = ½ ε ⊗ (0, J_ω(q(s)) Δq) along each straight segment, integrated by DOP853."""
    q = np.array([ctx.q0, ctx.q0 + MOVE, ctx.q0 + np.array([0.5, -0.3, 0.1, 0.2, 0.1, 0.2, -0.4])])
    jw = ctx.model.fn["sat_rate_map"]
    e, expected = np.array(ctx.e0), [np.array(ctx.e0)]
    for k in range(2):
        dq = q[k + 1] - q[k]
        sol = solve_ivp(lambda s, y: quat_rate(y, jw(q[k] + s * dq) @ dq), (0.0, 1.0), e, method="DOP853",
                        rtol=1e-12, atol=1e-13)
        e = sol.y[:, -1]
        expected.append(e / np.linalg.norm(e))
    got = ctx.attitudes(q)
    assert quat_angle(got, np.array(expected)).max() < 1e-9
    assert quat_angle(got[0], got[-1]) > 0.01          # the satellite did turn
    # From another start attitude: the same turn in satellite axes (the identity is the hinge's start).
    other = _rot([1, 1, 0], 0.4)
    assert quat_angle(ctx.attitudes(q, other), quat_mul(other, got)).max() < 1e-12
    np.testing.assert_array_equal(ctx.attitudes(q[:1], other), other[None, :])
    np.testing.assert_array_equal(ctx.configs(q), np.column_stack([got, q]))


def test_tip_errors_against_a_goal_at_the_start_pose(ctx):
    tip = ctx.model.fn["tip_pose"](ctx.e0, ctx.q0, ctx.com)
    goal = SpatialGoal(tip_position=tuple(tip[:3]), tip_quat=tuple(tip[3:]), position_tolerance=0.01,
                       angle_tolerance=0.02, satellite_max_tilt=0.15)
    at = dataclasses.replace(ctx, scenario=dataclasses.replace(ctx.scenario, goal=goal))
    zero = at.tip_errors(ctx.e0, ctx.q0)
    assert max(zero.tip_position_error_m, zero.tip_angle_error_rad, zero.satellite_tilt_rad) < 1e-7
    assert at.path_errors(ctx.q0[None, :]) == zero
    # The whole system turned by 0.1 rad about the inertial z axis through its fixed CoM: the tip's
    # attitude and the satellite's turn by 0.1 rad, the tip moves on a circle about the CoM.
    turned = quat_mul(_rot([0, 0, 1], 0.1), ctx.e0)
    err = at.tip_errors(turned, ctx.q0)
    arm = np.hypot(*(tip[:2] - ctx.com[:2]))
    assert err.satellite_tilt_rad == pytest.approx(0.1, abs=1e-12)
    assert err.tip_angle_error_rad == pytest.approx(0.1, abs=1e-9)
    assert err.tip_position_error_m == pytest.approx(2 * arm * math.sin(0.05), rel=1e-9)
    # Within tolerance means each figure at most its bound.
    assert at.within_tolerance(SpatialTipErrors(0.01, 0.02, 0.15))
    for worse in (SpatialTipErrors(0.0100001, 0.0, 0.0), SpatialTipErrors(0.0, 0.0200001, 0.0),
                  SpatialTipErrors(0.0, 0.0, 0.1500001)):
        assert not at.within_tolerance(worse)
