"""A test bed's runs 1..N, in parallel worker processes or on a Dask cluster
(:mod:`planner.parallel`).  Run i draws its disturbance from (seed, i), so each run can be
reproduced alone, whatever ran beside it or wherever it ran.  A job carries the scenario and the
robot file's content, so a worker needs no files of its own (:mod:`planner.worker_models`)."""
from __future__ import annotations

import sys
from pathlib import Path

from ..parallel import run_jobs
from ..progress import ProgressBar
from ..scenario_spatial import load_any_scenario
from ..worker_models import RobotFile, model_for
from .kinds import select_testbed
from .options import SimulationOptions, draw_disturbance, run_generator

__all__ = ["run_simulations"]


def _run_job(job):
    """One run in a worker process (module level so that it pickles)."""
    scenario, robot, planned, options, seed, index = job
    model = model_for(robot)
    disturbance = draw_disturbance(model.robot, options, run_generator(seed, index))
    return select_testbed(scenario.kind).run(model, scenario, planned, options, disturbance, index)


def run_simulations(scenario, planned, options: SimulationOptions, *, runs: int, seed: int, workers: int,
                    progress: bool = True, backend=None) -> list:
    """Runs 1..runs of ``planned`` (a planar or spatial planned trajectory, as the scenario is),
    sorted by run; a run that raises stops them all (its traceback is raised).
    ``backend``: run them there instead of in ``workers`` processes here (see run_jobs)."""
    scenario = load_any_scenario(scenario) if isinstance(scenario, (str, Path)) else scenario
    robot = RobotFile.read(scenario.robot.path)
    jobs = [(scenario, robot, planned, options, seed, i) for i in range(1, runs + 1)]
    results = []
    with ProgressBar(total=runs, desc="simulate", unit="run", disable=None if progress else True, leave=False,
                     file=sys.stderr) as bar:
        def finished(job, result):
            results.append(result)
            bar.update(1)

        run_jobs(_run_job, jobs, workers=workers, on_result=finished, backend=backend,
                 label=lambda job: f"simulate-run{job[5]}")
    return sorted(results, key=lambda r: r.index)
