"""The BiRRT PVM's problem stated for OMPL's control planners (needs the optional ``ompl`` package).

Everything the planners call back into is ours, so a comparison measures the algorithms on the
same problem:

* **state space**: ``RealVectorStateSpace(2 + 2n)`` in the node layout X = [Θ, θ, Θ̇, θ̇], bounded
  by the BiRRT's own sampling box (:class:`planner.search.space.StateSpace`).  The bounds shape
  sampling only; like the BiRRT, nothing rejects a state for its rates.  Θ never wraps (it stays
  within the goal range's tens of degrees), so a real component, not SO(2), is the exact
  counterpart of Eq. 21 with ζ = 1;
* **controls**: ``RealVectorControlSpace(n)``, each joint torque within ±``max_torque``, held for 1
  to :data:`MAX_STEPS` steps of ``settings.dt``: one step is one call of the compiled
  ``propagate(x, u, dt)`` (the reduced free-floating dynamics, RK4 substeps), the dynamics of one
  BiRRT extension;
* **validity**: the compiled checker at the planning margin (``context.search_checker``).  OMPL
  checks only the state at the end of a step, so the propagator checks the whole edge the way
  :class:`planner.validity.EdgeValidator` does (start, substeps, interpolations no coarser than
  ``edge_resolution``) and marks an invalid edge's end state (Θ = NaN), which the validity
  checker rejects: ``propagateWhileValid`` stops at the last step whose whole edge is valid;
* **goal**: tip within the scenario's position and angle tolerances and Θ within its range.
  OMPL's planners test ``distanceGoal(s) < threshold`` (strictly) and never call a Python
  ``isSatisfied``, so the tolerances are the distance: d = max(e_pos / tol_pos, e_ang / tol_ang,
  s), s = 0 with Θ in range and 1 + excess / tol_ang outside, threshold 1.  The goal samples the
  PEPs (``GoalSampleableRegion``), the counterpart of the BiRRT's tree 2.  It does not ask for
  rest: the pipeline keeps the joint path's geometry and re-times it;
* **projection** (KPIECE1, EST, PDST): the tip position (x, y), cells of the position tolerance.

:meth:`ControlProblem.search_result` turns the solution path into a one-tree
:class:`~planner.search.result.TreeSearchResult` whose edges are re-propagated by the shared
propagator, so everything after the search runs unchanged.
"""
from __future__ import annotations

import math
import time

import numpy as np
from ompl import base as ob
from ompl import control as oc

from .result import TreeSearchResult
from .space import StateSpace
from .tree import Tree

__all__ = ["ControlProblem", "PEPGoal", "TipProjection", "MAX_STEPS", "GOAL_THRESHOLD"]

MAX_STEPS = 10          # a control is held for 1..MAX_STEPS propagation steps (settings.dt each)
GOAL_THRESHOLD = 1.0    # distanceGoal < 1: within both tolerances and the satellite-angle range


class TipProjection(ob.ProjectionEvaluator):
    """The tip position (x, y): KPIECE1's, EST's and PDST's grid, cells of the position tolerance."""

    def __init__(self, space, problem: "ControlProblem"):
        super().__init__(space)
        self.problem = problem
        # setCellSizes(dim, size) needs the cell vector sized (its vector overload is not bound):
        # bounds, inferred cells, then the chosen size.
        bounds = ob.RealVectorBounds(2)
        reach = problem.reach
        for i in range(2):
            bounds.setLow(i, float(problem.com[i] - reach))
            bounds.setHigh(i, float(problem.com[i] + reach))
        self.setBounds(bounds)
        self.inferCellSizes()
        cell = float(problem.context.goal.position_tolerance)
        for i in range(2):
            self.setCellSizes(i, cell)

    def getDimension(self):
        return 2

    def project(self, state, projection):
        p = self.problem
        tip = p.tip_pose(state[0], np.array(state[1:1 + p.n]), p.com)
        projection[0] = tip[0]
        projection[1] = tip[1]


class PEPGoal(ob.GoalSampleableRegion):
    """The goal region (see the module docstring); samples the PEPs, if it has any."""

    def __init__(self, si, problem: "ControlProblem", peps: np.ndarray, rng: np.random.Generator):
        super().__init__(si)
        self.problem, self.peps, self.rng = problem, peps, rng
        self.setThreshold(GOAL_THRESHOLD)
        self.first_reached: float | None = None     # time.perf_counter() of the first state inside

    def distanceGoal(self, state):
        if state[0] != state[0]:        # an invalid edge's end state
            return math.inf
        d = self.problem.goal_distance(np.array(state[0:self.problem.dim]))
        if d < GOAL_THRESHOLD and self.first_reached is None:
            self.first_reached = time.perf_counter()
        return d

    def sampleGoal(self, state):
        pep = self.peps[self.rng.integers(len(self.peps))]
        state[0:self.problem.dim] = pep.tolist()

    def maxSampleCount(self):
        return len(self.peps)

    def couldSample(self):
        return len(self.peps) > 0


class ControlProblem:
    """A planning context as an OMPL control ``SimpleSetup`` (the shared model, checker, start and
    goal); counts the propagations and invalid edges."""

    def __init__(self, context, peps: np.ndarray, rng: np.random.Generator):
        self.context = context
        model, s, sc = context.model, context.settings, context.scenario
        self.n, self.dim, self.com = model.n, model.node_size, context.com
        self.step, self.resolution = float(s.dt), float(s.edge_resolution)
        self.propagate_fn, self.tip_pose = model.fn["propagate"], model.fn["tip_pose"]
        self.substeps = model.substeps
        self.checker = context.search_checker.bound(context.com)
        self.box = StateSpace.for_scenario(sc)
        robot = sc.robot
        self.reach = (sum(link.length for link in robot.links) + math.hypot(*robot.satellite.mount)
                      + 0.5 * max(robot.satellite.size))
        self._fractions = {m: (np.arange(1, m + 1) / m)[None, :, None] for m in range(1, 33)}
        self._edge = np.empty((self.substeps + 1, self.n + 1))
        self._last, self._last_ok = None, False
        self.propagations = self.invalid_edges = 0

        self.space = ob.RealVectorStateSpace(self.dim)
        self.space.setBounds(_bounds(np.r_[self.box.q_low, -self.box.rate_bound],
                                     np.r_[self.box.q_high, self.box.rate_bound]))
        torque = np.array([link.max_torque for link in robot.links], dtype=float)
        self.controls = oc.RealVectorControlSpace(self.space, self.n)
        self.controls.setBounds(_bounds(-torque, torque))
        self.setup = oc.SimpleSetup(self.controls)
        self.si = self.setup.getSpaceInformation()
        self.setup.setStatePropagator(self.propagate)
        self.setup.setStateValidityChecker(self.is_valid)
        self.si.setPropagationStepSize(self.step)
        self.si.setMinMaxControlDuration(1, MAX_STEPS)
        self.projection = TipProjection(self.space, self)
        self.space.registerDefaultProjection(self.projection)
        self.start = np.r_[context.sat0, context.start_q, np.zeros(self.n + 1)]
        start = self.si.allocState()
        start[0:self.dim] = self.start.tolist()
        self.setup.setStartState(start)
        self.goal = PEPGoal(self.si, self, peps, rng)
        self.setup.setGoal(self.goal)

    # -- what the planners call (hot paths)

    def propagate(self, start, control, duration, result):
        """OMPL's state propagator: our compiled propagate, the edge checked densely.  OMPL
        propagates several steps in place (``start is result``): start is read first."""
        self.propagations += 1
        x = np.array(start[0:self.dim])
        u = np.array([control[i] for i in range(self.n)])
        states = self.propagate_fn(x, u, duration)
        ok = x[0] == x[0] and self.edge_valid(x, states)
        last = states[-1].tolist()
        if not ok:
            self.invalid_edges += 1
            last[0] = math.nan
        result[0:self.dim] = last
        self._last, self._last_ok = last, ok

    def edge_valid(self, x: np.ndarray, states: np.ndarray) -> bool:
        """EdgeValidator's rule for one edge: the start, the substep states and linear
        interpolations no coarser than ``edge_resolution`` (at most 32 per substep)."""
        cfg = self._edge
        cfg[0] = x[:self.n + 1]
        cfg[1:] = states[:, :self.n + 1]
        d = cfg[1:] - cfg[:-1]
        m = min(max(math.ceil(float(np.abs(d).max()) / self.resolution), 1), 32)
        dense = cfg[:-1, None, :] + self._fractions[m] * d[:, None, :]
        return self.checker.all_valid(dense.reshape(-1, self.n + 1))

    def is_valid(self, state) -> bool:
        """OMPL's validity checker; the state the propagator has just produced (and checked with
        its edge) is answered from that check."""
        values = state[0:self.dim]
        if values == self._last:
            return self._last_ok
        if values[0] != values[0]:
            return False
        return self.checker.valid(values)

    def goal_distance(self, x: np.ndarray) -> float:
        """The goal's distance of node x: below 1 inside the goal region."""
        g = self.context.goal
        tip = self.tip_pose(x[0], x[1:1 + self.n], self.com)
        e_pos = math.hypot(tip[0] - g.tip_position[0], tip[1] - g.tip_position[1])
        e_ang = abs(math.remainder(tip[2] - g.tip_angle, 2 * math.pi))
        lo, hi = g.sat_angle_range
        out = max(lo - x[0], x[0] - hi)
        sat = 0.0 if out <= 0 else 1.0 + out / g.angle_tolerance
        return max(e_pos / g.position_tolerance, e_ang / g.angle_tolerance, sat)

    def close(self) -> None:
        """Break the reference cycles through OMPL's C++ objects (which Python's garbage collector
        cannot see: the setup holds our callbacks, the goal and the projection, and they hold this
        problem), so the setup is freed and nanobind reports no leaks at exit."""
        self.setup.setStatePropagator(_no_propagation)
        self.setup.setStateValidityChecker(_always_valid)
        self.goal.problem = self.projection.problem = None

    # -- the solution

    def solution(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(states (K, 2+2n), controls (K-1, n), durations (K-1,) in s) of the solution path, or
        the start alone if the planner has none."""
        if not self.setup.haveSolutionPath():
            return self.start[None, :], np.zeros((0, self.n)), np.zeros(0)
        path = self.setup.getSolutionPath()
        states = np.array([s[0:self.dim] for s in path.getStates()])
        controls = np.array([[c[i] for i in range(self.n)] for c in path.getControls()]).reshape(-1, self.n)
        return states, controls, np.array(path.getControlDurations(), dtype=float)

    def search_result(self, stats: dict) -> TreeSearchResult:
        """The solution path as one tree (the start, then the state after every step of dt),
        its edges the substeps of the shared propagator, re-propagated from the path's states;
        ``stats["reproduction_error"]`` is the largest deviation of a re-propagated control's
        end from the path's next state (0 when OMPL's states are our propagator's)."""
        states, controls, durations = self.solution()
        steps = np.rint(durations / self.step).astype(int)
        if not np.allclose(durations, steps * self.step, rtol=0, atol=1e-9):
            raise RuntimeError(f"OMPL returned controls of {durations} s, not whole steps of {self.step} s")
        tree = Tree(self.box, states[0], int(steps.sum()), self.substeps, +1)
        parent, deviation = 0, 0.0
        for x0, u, k, x1 in zip(states[:-1], controls, steps, states[1:]):
            x = x0
            for _ in range(k):
                sub = self.propagate_fn(x, u, self.step)
                parent = int(tree.add(sub[-1][None], np.array([parent]), sub[None], u[None])[0])
                x = sub[-1]
            deviation = max(deviation, float(np.abs(x - x1).max()))
        last = len(tree) - 1
        stats = dict(stats, reproduction_error=deviation)
        return TreeSearchResult(trees=[tree], pair=(last, -1), distance=self.goal_distance(tree.nodes[last]),
                                stats=stats)


def _no_propagation(start, control, duration, result):
    pass


def _always_valid(state):
    return True


def _bounds(low, high) -> "ob.RealVectorBounds":
    bounds = ob.RealVectorBounds(len(low))
    for i, (lo, hi) in enumerate(zip(low, high)):
        bounds.setLow(i, float(lo))
        bounds.setHigh(i, float(hi))
    return bounds
