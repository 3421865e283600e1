"""The results campaign of ``spacerrt bench`` (paper Section 4): planners x scenarios x
iteration counts x swept settings x seeds, run in parallel worker processes or on a Dask cluster,
resumable.

Every finished run's report (the fields of :class:`planner.report.PlanReport`, with ``run``
giving the run's wall time, machine, process and backend) is written atomically to its run file
(:func:`planner.campaign.config.run_path`) by this process as soon as it arrives, whatever
computed it; a restarted campaign skips the runs whose file exists, so an interruption loses only
the runs under way.  A worker is sent the scenarios (overrides applied) and the robot files'
contents once (:class:`Runner`), so it needs no files of its own and builds a missing model once
per machine (:mod:`planner.worker_models`).

OMPL's planners run to a wall-clock budget: ``--ompl-budget`` if given, else the mean search time
of the campaign's BiRRT PVM runs of the same scenario, iteration count and swept settings (those
runs go first, and the OMPL runs whose budget they set follow), else
``PlannerSettings.ompl_budget`` (10 s).  The budget and where it came from are in each report.
"""
from __future__ import annotations

import dataclasses
import json
import os
import platform
import statistics
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

from .. import registry
from ..io.atomic import TMP_SUFFIX, write_json_atomic
from ..io.paths import display_path
from ..numerics import numerics_identity
from ..parallel import run_jobs
from ..pipeline import plan
from ..progress import ProgressBar
from ..scenario import PlannerSettings, Scenario
from ..spatial.pipeline import plan_spatial
from ..worker_models import RobotFile, model_for
from .config import CampaignConfig, RunSpec, grid_folder, load_scenarios, run_grid, run_path
from .manifest import (
    CAMPAIGN_FORMAT,
    MANIFEST,
    check_folder,
    fingerprint,
    git_commit,
    machine_info,
    merge_fingerprint,
    now,
    numerics_differences,
    read_manifest,
    with_numerics,
)

__all__ = ["CampaignSummary", "Runner", "RunTask", "run_campaign", "ompl_budget", "BUDGET_REFERENCE"]

BUDGET_REFERENCE = "birrt-pvm"      # the planner whose mean search time is an OMPL run's budget


@dataclass(frozen=True)
class RunTask:
    """One run as a worker gets it: the run, and the OMPL budget (s) with where it came from."""
    spec: RunSpec
    budget_s: float | None = None
    budget_source: str | None = None


class Runner:
    """Plans runs of a campaign; holds the scenarios and their models (loaded once per process)."""

    def __init__(self, scenarios, robots=(), *, verify: bool = True, smooth: bool = True, refine: bool = True):
        self.verify, self.smooth, self.refine = verify, smooth, refine
        self.scenarios: dict[str, Scenario] = {sc.name: sc for sc in scenarios}
        self.robots: dict[str, RobotFile] = {r.path: r for r in robots}

    def _model(self, sc: Scenario):
        robot = self.robots.get(str(Path(sc.robot.path).resolve())) or RobotFile.read(sc.robot.path)
        return model_for(robot)

    def __call__(self, task: RunTask) -> dict:
        spec = task.spec
        sc = self.scenarios[spec.scenario]
        settings = dict(spec.grid)
        if task.budget_s is not None:
            settings["ompl_budget"] = task.budget_s
        t0 = time.perf_counter()
        planner = plan_spatial if sc.kind == "spatial" else plan
        result = planner(sc, iterations=spec.iterations, seed=spec.seed, planner=spec.planner, smooth=self.smooth,
                         refine=self.refine, model=self._model(sc), verify=self.verify, settings=settings)
        report = result.report.as_dict()
        report["scenario_file"] = display_path(sc.path)
        report["run"] = {"wall_time_s": time.perf_counter() - t0, "verify": self.verify, "pid": os.getpid(),
                         "host": platform.node(), "grid": dict(spec.grid) or None,
                         "budget_source": task.budget_source, "numerics": numerics_identity()}
        return report


_WORKER: dict = {}      # the Runner of a worker process (set by its initializer only)


def _init_worker(scenarios, robots, verify, smooth, refine) -> None:
    _WORKER["runner"] = Runner(scenarios, robots, verify=verify, smooth=smooth, refine=refine)


def _run_in_worker(task: RunTask) -> dict:
    return _WORKER["runner"](task)


def _label(task: RunTask) -> str:
    s = task.spec
    return "-".join(filter(None, (s.scenario, s.planner, str(s.iterations), grid_folder(s.grid), f"seed{s.seed}")))


@dataclass
class CampaignSummary:
    out: Path
    total: int
    skipped: int
    computed: list[RunSpec] = field(default_factory=list)
    failed: list[tuple[RunSpec, str]] = field(default_factory=list)
    wall_time_s: float = 0.0


def ompl_budget(out: Path, spec: RunSpec, given: float | None) -> tuple[float, str]:
    """An OMPL run's budget (s) and where it came from (see the module docstring)."""
    if given is not None:
        return float(given), "--ompl-budget"
    folder = run_path(out, dataclasses.replace(spec, planner=BUDGET_REFERENCE)).parent
    times = [json.loads(p.read_text())["search_time_s"] for p in sorted(folder.glob("seed-*.json"))]
    if times:
        return statistics.fmean(times), (f"mean search time of {len(times)} {registry.get(BUDGET_REFERENCE).label} "
                                         f"runs ({spec.scenario}, {spec.iterations:,} iterations"
                                         + (f", {grid_folder(spec.grid)}" if spec.grid else "") + ")")
    default = PlannerSettings().ompl_budget
    return default, f"default {default:g} s (no {registry.get(BUDGET_REFERENCE).label} runs to match)"


def _needs_reference(config: CampaignConfig, spec: RunSpec) -> bool:
    return config.ompl_budget is None and registry.get(spec.planner).budgeted


def run_campaign(config: CampaignConfig, out: Path | str, *, command: str | None = None, progress: bool = True,
                 log=print) -> CampaignSummary:
    """Run every run of the grid whose file is missing under ``out``; write each report as it
    finishes.  Validation (grid, scenario files, overrides, swept values, the folder and its
    fingerprint, the Dask cluster) happens before anything is written.  A run that raises is
    reported and left missing (a restart retries it); the other runs go on."""
    config.check()
    scenarios = load_scenarios(config)
    out = Path(out)
    check_folder(out)
    manifest = read_manifest(out) or {}
    merged = merge_fingerprint(out, manifest.get("fingerprint"), fingerprint(config, scenarios))
    grid = run_grid(config, scenarios)
    todo = [s for s in grid if not run_path(out, s).is_file()]
    todo.sort(key=lambda s: -s.iterations * registry.get(s.planner).cost)      # dearest first
    summary = CampaignSummary(out=out, total=len(grid), skipped=len(grid) - len(todo))
    backend = _open_backend(config) if todo else None
    try:
        computing = (backend.numerics if backend is not None else numerics_identity()) if todo else None
        merged = with_numerics(out, manifest.get("fingerprint"), merged, computing)
        _run_sessions(config, scenarios, out, todo, summary, manifest, merged, backend, command, progress, log)
    finally:
        if backend is not None:
            backend.close()
    return summary


def _open_backend(config: CampaignConfig):
    if config.dask is None:
        return None
    from ..dask_backend import DaskBackend
    packages = ("ompl",) if any(not registry.get(p).paper for p in config.planners) else ()
    return DaskBackend.open(config.dask, packages=packages)


def _run_sessions(config, scenarios, out, todo, summary, manifest, merged, backend, command, progress, log) -> None:
    out.mkdir(parents=True, exist_ok=True)
    for stale in [*out.glob(f".*{TMP_SUFFIX}"), *(out / "runs").glob(f"**/.seed-*{TMP_SUFFIX}")]:
        stale.unlink(missing_ok=True)           # left by a killed campaign
    config_record = dict(asdict(config), scenario_files=[display_path(f) for f in config.scenario_files])
    workers = min(config.workers, len(todo)) if todo else 0
    session = {"command": command, "started": now(), "finished": None, "status": "running",
               "config": config_record, "grid_runs": summary.total, "skipped": summary.skipped, "computed": 0,
               "failed": 0, "machine": machine_info(), "git_commit": git_commit(),
               "backend": backend.describe() if backend is not None else {"kind": "process pool",
                                                                          "workers": workers,
                                                                          "numerics": numerics_identity()}}
    sessions = manifest.get("sessions", []) + [session]

    def save_manifest():
        write_json_atomic(out / MANIFEST, {"format": CAMPAIGN_FORMAT, "fingerprint": merged, "sessions": sessions})

    save_manifest()
    where = (f" on {backend.label} ({session['backend']['workers']} workers)" if backend is not None
             else f" on {workers} worker(s)")
    log(f"bench: {summary.total} runs in the grid, {summary.skipped} already in {out}, {len(todo)} to run"
        + (where if todo else ""))
    t0 = time.perf_counter()
    try:
        if todo:
            _execute(config, scenarios, todo, out, summary, backend, progress, log, merged["numerics"])
        session["status"] = "failed runs" if summary.failed else "complete"
    except KeyboardInterrupt:
        session["status"] = "interrupted"
        raise
    except BaseException as exc:
        session["status"] = f"aborted: {type(exc).__name__}: {exc}"
        raise
    finally:
        summary.wall_time_s = time.perf_counter() - t0
        session.update(finished=now(), wall_time_s=summary.wall_time_s, computed=len(summary.computed),
                       failed=len(summary.failed))
        save_manifest()


def _execute(config: CampaignConfig, scenarios: dict, todo: list[RunSpec], out: Path, summary: CampaignSummary,
             backend, progress: bool, log, numerics: dict | None) -> None:
    """The runs in two rounds: first those that need no budget from other runs, then the OMPL
    runs whose budget the first round's BiRRT PVM runs set.  A run computed with other numerics
    than ``numerics`` (the folder's, if known: a Dask worker that joined after the check) is
    reported failed and not written."""
    robots = {str(Path(sc.robot.path).resolve()) for sc in scenarios.values()}
    robot_files = tuple(RobotFile.read(path) for path in sorted(robots))
    for robot in robot_files:      # loaded here first: a stale model is rebuilt once, before any worker starts
        model_for(robot)
    bar = ProgressBar(total=len(todo), desc="bench", unit="run", disable=None if progress else True,
                      dynamic_ncols=True, file=sys.stderr)
    note = bar.write if progress else log
    label = backend.label if backend is not None else "process pool"

    def finished(task, report):
        theirs = report["run"].get("numerics")
        if numerics is not None and theirs != numerics:
            failed(task, f"computed on {report['run'].get('host')} with other numerics than the folder's runs: "
                         f"{numerics_differences(theirs, numerics, 'the folder')}; not written "
                         f"(docs/reproducibility.md)")
            return
        report["run"]["backend"] = label
        write_json_atomic(run_path(out, task.spec), report)
        summary.computed.append(task.spec)
        tick(task.spec)

    def failed(task, error):
        s = task.spec
        summary.failed.append((s, error))
        note(f"bench: FAILED {s.scenario} {s.planner} {s.iterations} {grid_folder(s.grid)} seed {s.seed}:\n{error}")
        tick(s)

    def tick(spec):
        bar.update(1)
        bar.set_postfix_str(f"{spec.scenario} {spec.planner} {spec.iterations}", refresh=False)

    def tasks(specs):
        return [RunTask(s, *ompl_budget(out, s, config.ompl_budget)) if registry.get(s.planner).budgeted
                else RunTask(s) for s in specs]

    initargs = (tuple(scenarios.values()), robot_files, config.verify, config.smooth, config.refine)
    try:
        for round_ in ([s for s in todo if not _needs_reference(config, s)],
                       [s for s in todo if _needs_reference(config, s)]):
            run_jobs(_run_in_worker, tasks(round_), workers=config.workers, on_result=finished, on_error=failed,
                     initializer=_init_worker, initargs=initargs, backend=backend, label=_label)
    finally:
        bar.close()
