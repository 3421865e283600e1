"""planner.testbed.runs: the jobs a test bed hands to a backend (runs 1..N, each with the scenario, the
robot file's content, the plan, the options and the seed; named by run), results sorted by run
whatever order they arrive in, and runs made here equal to each run made alone (run i draws from
(seed, i)), planar and spatial."""
from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from timed_moves import SCENARIO_A, SPATIAL_HANDLE, planar_move, spatial_move

from planner.io.spatial_csv import SpatialPlannedTrajectory
from planner.io.trajectory_csv import PlannedTrajectory
from planner.testbed.options import SimulationOptions, draw_disturbance, run_generator
from planner.testbed.run import simulate_run
from planner.testbed.runs import run_simulations
from planner.testbed.spatial_run import SpatialRunResult, simulate_spatial_run


@pytest.fixture(scope="module")
def planar():
    scenario, model, _, traj = planar_move([0.1, 0.1, -0.1], 5, 1.5, 100.0)
    return scenario, model, PlannedTrajectory.from_trajectory(traj)


class _Backend:
    """Runs nothing: records the jobs and answers them in reverse order with a stand-in result."""

    def __init__(self):
        self.jobs, self.labels = [], []

    def run(self, fn, jobs, *, on_result, on_error, initializer, initargs, label):
        self.jobs = list(jobs)
        self.labels = [label(job) for job in self.jobs]
        for job in reversed(self.jobs):
            on_result(job, SimpleNamespace(index=job[5]))


def test_the_jobs_carry_everything_a_worker_needs_and_the_results_come_back_sorted(planar):
    scenario, _, planned = planar
    backend, options = _Backend(), SimulationOptions(drift=0.0)
    results = run_simulations(str(SCENARIO_A), planned, options, runs=4, seed=11, workers=3, progress=False,
                              backend=backend)
    assert [r.index for r in results] == [1, 2, 3, 4]
    assert backend.labels == ["simulate-run1", "simulate-run2", "simulate-run3", "simulate-run4"]
    for i, (sc, robot, plan, opts, seed, index) in enumerate(backend.jobs, start=1):
        assert (index, seed, opts, plan) == (i, 11, options, planned)
        assert sc.name == scenario.name == "scenario-a"                 # loaded from the path given
        assert Path(robot.path) == Path(scenario.robot.path).resolve()
        assert robot.text == Path(scenario.robot.path).read_text()


def test_runs_made_here_equal_each_run_made_alone(planar):
    scenario, model, planned = planar
    options = SimulationOptions(mass_error_percent=5.0, inertia_error_percent=10.0, drift_direction_deg=None)
    results = run_simulations(scenario, planned, options, runs=2, seed=3, workers=1, progress=False)
    assert [r.index for r in results] == [1, 2]
    for r in results:
        alone = simulate_run(model, scenario, planned, options,
                             draw_disturbance(model.robot, options, run_generator(3, r.index)), r.index)
        np.testing.assert_array_equal(r.states, alone.states)
        assert r.metrics["disturbance"] == alone.metrics["disturbance"]
    assert results[0].metrics["disturbance"] != results[1].metrics["disturbance"]


def test_a_spatial_scenario_runs_the_spatial_test_bed():
    scenario, model, _, traj = spatial_move(SPATIAL_HANDLE, 0.05, 4, 0.5, 100.0)
    ideal = SimulationOptions(drift=0.0, mass_error_percent=0.0, inertia_error_percent=0.0, encoder_resolution=0.0)
    planned = SpatialPlannedTrajectory.from_trajectory(traj)
    (result,) = run_simulations(scenario, planned, ideal, runs=1, seed=1, workers=1, progress=False)
    assert isinstance(result, SpatialRunResult) and result.index == 1
    assert result.states.shape == (51, 13 + 2 * 7)
    alone = simulate_spatial_run(model, scenario, planned, ideal,
                                 draw_disturbance(model.robot, ideal, run_generator(1, 1)), 1)
    np.testing.assert_array_equal(result.states, alone.states)
