"""planner.search.ompl_problem's pieces on Scenario A, without running a planner: the goal distance written out,
the propagator (our propagate; an invalid edge's end marked NaN and counted), the edge check against the
EdgeValidator's verdicts, the validity answers, the tip projection, the goal region's sampling, and the solution
path re-propagated into a one-tree result."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("ompl", reason='the optional package ompl is not installed (pip install "spacerrt[ompl]")')

from planner.context import PlanningContext  # noqa: E402
from planner.model import load_model  # noqa: E402
from planner.scenario import load_scenario  # noqa: E402
from planner.search.ompl_problem import GOAL_THRESHOLD, MAX_STEPS, ControlProblem  # noqa: E402
from planner.search.pep import find_peps  # noqa: E402

ROOT = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="module")
def ctx():
    sc = load_scenario(ROOT / "params" / "scenarios" / "scenario_a.toml")
    return PlanningContext.build(sc, load_model(sc.robot.path))


@pytest.fixture
def problem(ctx):
    rng = np.random.default_rng(0)
    peps = np.column_stack([np.linspace(-0.1, 0.1, 3), rng.uniform(-1, 1, (3, ctx.model.n)),
                            np.zeros((3, ctx.model.n + 1))])
    p = ControlProblem(ctx, peps, np.random.default_rng(9))
    yield p
    p.close()


def _state(problem, values):
    s = problem.si.allocState()
    s[0:problem.dim] = [float(v) for v in values]
    return s


def _control(problem, u):
    c = problem.si.allocControl()
    for i, v in enumerate(u):
        c[i] = float(v)
    return c


def test_the_goal_distance_is_the_largest_error_in_tolerances(ctx, problem):
    goal = ctx.goal
    lo, hi = goal.sat_angle_range
    for sat, excess in ((0.0, 0.0), (hi + 0.1, 0.1), (lo - 0.2, 0.2)):
        x = np.r_[sat, ctx.start_q, np.zeros(ctx.model.n + 1)]
        err = ctx.tip_errors(sat, ctx.start_q)
        expected = max(err.tip_position_error_m / goal.position_tolerance,
                       err.tip_angle_error_rad / goal.angle_tolerance,
                       1.0 + excess / goal.angle_tolerance if excess else 0.0)
        assert problem.goal_distance(x) == pytest.approx(expected, rel=1e-12)
    assert GOAL_THRESHOLD == 1.0 and MAX_STEPS == 10


def test_the_propagator_is_ours_and_marks_an_invalid_edge(ctx, problem):
    n, dt = ctx.model.n, ctx.settings.dt
    x = np.r_[0.0, ctx.start_q, np.zeros(n + 1)]
    u = np.array([-0.05, 0.0, -0.02])          # away from the obstacle the start is near
    assert ctx.search_validator(x[None], ctx.model.propagate(x, u, dt)[None])[0]      # a valid edge
    result = _state(problem, np.zeros(problem.dim))
    problem.propagate(_state(problem, x), _control(problem, u), dt, result)
    np.testing.assert_array_equal([result[i] for i in range(problem.dim)], ctx.model.propagate(x, u, dt)[-1])
    assert problem.propagations == 1 and problem.invalid_edges == 0 and problem.is_valid(result)
    # Joint 3 at its upper limit (a valid configuration), pushed further: the edge leaves the limits.
    x[3] = ctx.search_reference.joint_upper[2]
    assert ctx.search_checker.valid_nodes(ctx.model, x[None], ctx.com)[0]
    problem.propagate(_state(problem, x), _control(problem, [0.0, 0.0, 1.0]), dt, result)
    assert math.isnan(result[0]) and problem.invalid_edges == 1 and not problem.is_valid(result)
    assert problem.goal.distanceGoal(result) == math.inf
    # A NaN start (an invalid edge's end) propagates to a NaN end.
    problem.propagate(_state(problem, [math.nan] + [0.0] * (problem.dim - 1)), _control(problem, u), dt, result)
    assert math.isnan(result[0]) and problem.propagations == 3


def test_the_edge_check_gives_the_edge_validators_verdicts(ctx, problem):
    rng = np.random.default_rng(3)
    n, dt = ctx.model.n, ctx.settings.dt
    limits = np.array([link.max_torque for link in ctx.model.robot.links])
    verdicts = []
    for _ in range(200):
        x = np.r_[rng.uniform(-0.3, 0.3), ctx.start_q + rng.normal(0, 0.8, n), rng.normal(0, 0.3, n + 1)]
        states = ctx.model.propagate(x, rng.uniform(-1, 1, n) * limits, dt)
        ours = problem.edge_valid(x, states)
        assert ours == bool(ctx.search_validator(x[None], states[None])[0])
        verdicts.append(ours)
    assert 0.1 < np.mean(verdicts) < 0.9


def test_states_not_just_propagated_are_checked_by_the_search_checker(ctx, problem):
    x = np.r_[0.0, ctx.start_q, np.zeros(ctx.model.n + 1)]
    assert problem.is_valid(_state(problem, x))
    x[1] = ctx.search_reference.joint_upper[0] + 0.01                      # beyond joint 1's limit
    assert not problem.is_valid(_state(problem, x))


def test_the_tip_projection_and_its_cells(ctx, problem):
    proj = problem.projection
    robot = ctx.scenario.robot
    assert proj.getDimension() == 2
    assert list(proj.getCellSizes()) == [ctx.goal.position_tolerance] * 2
    # Bounds: the CoM ± the arm's reach (links, mount offset, half the satellite's largest side).
    reach = (sum(link.length for link in robot.links) + math.hypot(*robot.satellite.mount)
             + max(robot.satellite.size) / 2)
    bounds = proj.getBounds()
    np.testing.assert_allclose(list(bounds.low), np.asarray(ctx.com) - reach)
    np.testing.assert_allclose(list(bounds.high), np.asarray(ctx.com) + reach)
    x = np.r_[0.1, ctx.start_q, np.zeros(ctx.model.n + 1)]
    out = np.zeros(2)
    proj.project(_state(problem, x), out)
    np.testing.assert_allclose(out, ctx.model.tip_pose(0.1, ctx.start_q, ctx.com)[:2], rtol=1e-15)


def test_the_goal_samples_the_peps_with_the_runs_generator(problem):
    goal = problem.goal
    assert goal.couldSample() and goal.maxSampleCount() == 3
    expected = np.random.default_rng(9).integers(3, size=5)         # the generator given to the problem
    for k in expected:
        s = problem.si.allocState()
        goal.sampleGoal(s)
        np.testing.assert_array_equal([s[i] for i in range(problem.dim)], problem.goal.peps[k])


def test_the_goal_records_when_it_was_first_reached(ctx, problem):
    goal = problem.goal
    outside = _state(problem, np.r_[0.0, ctx.start_q, np.zeros(ctx.model.n + 1)])
    assert goal.distanceGoal(outside) >= 1.0 and goal.first_reached is None
    pep = find_peps(ctx.model, ctx.scenario, ctx.search_reference, ctx.com, ctx.settings).nodes[0]    # at the goal
    assert problem.goal_distance(pep) < 1e-6
    goal.distanceGoal(_state(problem, pep))
    first = goal.first_reached
    assert first is not None
    goal.distanceGoal(_state(problem, pep))
    assert goal.first_reached == first


def test_without_a_solution_the_path_is_the_start(ctx, problem):
    states, controls, durations = problem.solution()
    np.testing.assert_array_equal(states, [np.r_[ctx.sat0, ctx.start_q, np.zeros(ctx.model.n + 1)]])
    assert controls.shape == (0, ctx.model.n) and durations.shape == (0,)


def test_the_solution_path_becomes_one_tree_of_the_shared_propagators_steps(ctx, problem, monkeypatch):
    dt = ctx.settings.dt
    u = np.array([[0.1, 0.0, -0.05], [-0.2, 0.1, 0.0]])
    x0 = problem.start
    mid = ctx.model.propagate(ctx.model.propagate(x0, u[0], dt)[-1], u[0], dt)[-1]     # u[0] held for 2 steps
    end = ctx.model.propagate(mid, u[1], dt)[-1]
    monkeypatch.setattr(problem, "solution", lambda: (np.stack([x0, mid, end]), u, np.array([2 * dt, dt])))
    result = problem.search_result({"attempts": 5})
    tree, = result.trees
    assert len(tree) == 4 and result.pair == (3, -1)
    np.testing.assert_array_equal(tree.parent[:4], [-1, 0, 1, 2])
    np.testing.assert_array_equal(tree.torques[1:4], [u[0], u[0], u[1]])
    np.testing.assert_array_equal(tree.nodes[2], mid)
    np.testing.assert_array_equal(tree.edges[3], ctx.model.propagate(mid, u[1], dt))
    assert result.stats == {"attempts": 5, "reproduction_error": 0.0}
    assert result.distance == problem.goal_distance(end)
    # Controls must be whole steps of dt.
    monkeypatch.setattr(problem, "solution", lambda: (np.stack([x0, end]), u[:1], np.array([1.5 * dt])))
    with pytest.raises(RuntimeError, match="not whole steps"):
        problem.search_result({})


def test_close_breaks_the_cycles_through_ompl(ctx):
    p = ControlProblem(ctx, np.zeros((0, ctx.model.node_size)), np.random.default_rng(0))
    assert not p.goal.couldSample() and p.goal.maxSampleCount() == 0
    p.close()
    assert p.goal.problem is None and p.projection.problem is None
