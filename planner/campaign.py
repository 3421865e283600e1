"""The results campaign of ``spacerrt bench`` (paper Section 4): planners x scenarios x
iteration counts x seeds, run in parallel worker processes, resumable.

Every finished run's report (the ``report.json`` fields of :func:`planner.api.plan`, plus a
``bench`` entry with the run's wall time) is written atomically to
``<out>/runs/<scenario>/<planner>/<iterations>/seed-<seed>.json``; a restarted campaign skips the
runs whose file exists.  ``<out>/campaign.json`` holds what the stored runs depend on (the
fingerprint: scenario-file and robot-file hashes, setting overrides, smoothing, refinement) and
one entry per session (command line, machine, commit, date, runs computed); a campaign whose fingerprint
differs from the stored one is refused rather than mixed into the same folder.

Each worker process loads the scenarios and the compiled models once (:class:`Runner`).  No plots
or trajectories are written per run; :mod:`planner.tables` and :mod:`planner.plots_campaign`
turn the run files into the campaign's tables and figures.
"""
from __future__ import annotations

import datetime as _dt
import hashlib
import json
import os
import platform
import subprocess
import sys
import time
import traceback
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import asdict, dataclass, field
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from .scenario import PLANNERS, Scenario, apply_overrides, load_scenario

__all__ = ["CampaignConfig", "CampaignError", "CampaignSummary", "RunSpec", "Runner", "run_campaign", "run_grid",
           "load_scenarios", "run_path", "finished_runs", "read_manifest", "machine_info", "git_commit",
           "write_json_atomic", "DEFAULT_ITERATIONS", "DEFAULT_RUNS", "QUICK_ITERATIONS", "QUICK_RUNS"]

REPO = Path(__file__).resolve().parents[1]
DEFAULT_ITERATIONS = (10000, 25000, 75000)     # the paper's campaign
DEFAULT_RUNS = 20
QUICK_ITERATIONS = (1000, 3000, 10000)
QUICK_RUNS = 3
MANIFEST = "campaign.json"
# Relative cost per iteration, only to start the longest runs first (a shorter makespan); measured
# at 75,000 iterations: about 25 (BiRRT PVM), 230 (torque permutation) and 60 (RRT PVM) us/iteration.
_COST = {"birrt-pvm": 1.0, "birrt-torque": 9.0, "rrt-pvm": 2.4}


class CampaignError(ValueError):
    """A campaign that cannot be run as asked (bad grid, a folder holding a different campaign)."""


@dataclass(frozen=True)
class RunSpec:
    """One run of the grid.  ``scenario`` is the scenario's name (its folder in runs/)."""
    scenario: str
    scenario_file: str
    planner: str
    iterations: int
    seed: int


@dataclass(frozen=True)
class CampaignConfig:
    scenario_files: tuple[str, ...]
    planners: tuple[str, ...] = ("birrt-pvm", "rrt-pvm", "birrt-torque")
    iterations: tuple[int, ...] = DEFAULT_ITERATIONS
    runs: int = DEFAULT_RUNS
    seed_base: int = 1              # run r (0-based) uses seed seed_base + r
    workers: int = 1                # 1: in this process, no pool
    verify: bool = True             # the full-dynamics check of planner.verify
    smooth: bool = True
    refine: bool = True             # plan()'s refinement NLP after smoothing (where plan() has one)
    overrides: tuple[str, ...] = ()     # --set key=value planner settings, for every run

    def check(self) -> None:
        """Raise CampaignError for a grid that cannot be run."""
        if not self.scenario_files:
            raise CampaignError("at least one scenario file is needed")
        if not self.planners:
            raise CampaignError("--planners: at least one planner is needed")
        for p in self.planners:
            if p not in PLANNERS:
                raise CampaignError(f"--planners: unknown planner {p!r}; expected one of {', '.join(PLANNERS)}")
        if len(set(self.planners)) != len(self.planners):
            raise CampaignError(f"--planners: a planner is listed twice: {', '.join(self.planners)}")
        if not self.iterations:
            raise CampaignError("--iterations: at least one iteration count is needed")
        for it in self.iterations:
            if isinstance(it, bool) or not isinstance(it, int) or it <= 0:
                raise CampaignError(f"--iterations: positive integers expected, got {it!r}")
        if len(set(self.iterations)) != len(self.iterations):
            raise CampaignError(f"--iterations: an iteration count is listed twice: {self.iterations}")
        for name, value, low in (("--runs", self.runs, 1), ("--workers", self.workers, 1),
                                 ("--seed-base", self.seed_base, 0)):
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise CampaignError(f"{name}: an integer >= {low} expected, got {value!r}")


def load_scenarios(config: CampaignConfig) -> dict[str, Scenario]:
    """{scenario name: Scenario with the overrides applied}; SpecError for a bad file or override."""
    out: dict[str, Scenario] = {}
    for f in config.scenario_files:
        sc = load_scenario(f)
        if config.overrides:
            sc = apply_overrides(sc, list(config.overrides))
        if sc.name in out:
            raise CampaignError(f"{f}: scenario name {sc.name!r} is also the name of {out[sc.name].path}; "
                                f"run folders are named after scenarios, so names must differ")
        out[sc.name] = sc
    return out


def run_grid(config: CampaignConfig, scenarios: dict[str, Scenario]) -> list[RunSpec]:
    return [RunSpec(name, str(Path(sc.path).resolve()), p, it, config.seed_base + r)
            for name, sc in scenarios.items() for p in config.planners for it in config.iterations
            for r in range(config.runs)]


def run_path(out: Path, spec: RunSpec) -> Path:
    return Path(out) / "runs" / spec.scenario / spec.planner / str(spec.iterations) / f"seed-{spec.seed}.json"


def finished_runs(out: Path) -> list[Path]:
    """Every finished run file under ``out/runs`` (temporary files of interrupted writes excluded)."""
    root = Path(out) / "runs"
    return sorted(root.glob("*/*/*/seed-*.json")) if root.is_dir() else []


# --------------------------------------------------------------------------------------------
# Running one spec: the worker side.

class Runner:
    """Plans runs of a campaign; holds the scenarios and the models, loaded once."""

    def __init__(self, scenario_files, overrides=(), *, verify: bool = True, smooth: bool = True,
                 refine: bool = True):
        from .model import load_model
        self.verify, self.smooth = verify, smooth
        # plan()'s own default unless switched off (so that a plan() without the option still works)
        self.options = {} if refine else {"refine": False}
        self.scenarios: dict[str, Scenario] = {}
        models: dict[str, object] = {}
        for f in scenario_files:
            sc = load_scenario(f)
            if overrides:
                sc = apply_overrides(sc, list(overrides))
            self.scenarios[str(Path(f).resolve())] = sc
            if sc.robot.path not in models:
                models[sc.robot.path] = load_model(sc.robot.path)
        self.models = models

    def __call__(self, spec: RunSpec) -> dict:
        from .api import plan
        sc = self.scenarios[spec.scenario_file]
        t0 = time.perf_counter()
        result = plan(sc, iterations=spec.iterations, seed=spec.seed, planner=spec.planner, smooth=self.smooth,
                      model=self.models[sc.robot.path], verify=self.verify, **self.options)
        report = dict(result.report)
        report["bench"] = {"wall_time_s": time.perf_counter() - t0, "verify": self.verify, "pid": os.getpid()}
        return report


_WORKER: dict = {}      # the Runner of a pool worker process (set by its initializer only)


def _init_worker(scenario_files, overrides, verify, smooth, refine) -> None:
    _WORKER["runner"] = Runner(scenario_files, overrides, verify=verify, smooth=smooth, refine=refine)


def _run_in_worker(spec: RunSpec) -> dict:
    return _WORKER["runner"](spec)


# --------------------------------------------------------------------------------------------
# Files.

def _json_default(x):
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, Path):
        return str(x)
    raise TypeError(f"not JSON serialisable: {type(x).__name__}")


def write_json_atomic(path: Path, data) -> None:
    """Write JSON to a temporary sibling, then rename: a reader never sees half a file."""
    from .output import _jsonable
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        tmp.write_text(json.dumps(_jsonable(data), indent=1, default=_json_default) + "\n")
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def read_manifest(out: Path) -> dict | None:
    path = Path(out) / MANIFEST
    if not path.is_file():
        return None
    try:
        return json.loads(path.read_text())
    except ValueError as exc:
        raise CampaignError(f"{path}: not a readable campaign manifest ({exc})") from None


def _sha256(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _fingerprint(config: CampaignConfig, scenarios: dict[str, Scenario]) -> dict:
    """What the stored runs' results depend on besides (scenario, planner, iterations, seed)."""
    return {
        "scenarios": {name: _sha256(sc.path) for name, sc in scenarios.items()},
        "robots": {sc.robot.name: sc.robot.sha256 for sc in scenarios.values()},
        "overrides": list(config.overrides),
        "smooth": config.smooth,
        "refine": config.refine,
    }


def _merge_fingerprint(out: Path, stored: dict | None, new: dict) -> dict:
    """The union of both fingerprints; CampaignError where they disagree."""
    if stored is None:
        return new
    where = f"{Path(out) / MANIFEST}"
    for key, default in (("overrides", []), ("smooth", True), ("refine", True)):
        if stored.get(key, default) != new[key]:
            raise CampaignError(f"{where}: the runs in this folder were made with {key} = "
                                f"{stored.get(key, default)!r}, this campaign asks for {new[key]!r}; use another --out")
    merged = {key: new[key] for key in ("overrides", "smooth", "refine")}
    for key, what in (("scenarios", "scenario file"), ("robots", "robot file")):
        old = stored.get(key, {})
        for name, digest in new[key].items():
            if name in old and old[name] != digest:
                raise CampaignError(f"{where}: the {what} of {name!r} changed since its runs in this folder "
                                    f"were made (sha256 {old[name][:12]} -> {digest[:12]}); use another --out "
                                    f"or delete the folder")
        merged[key] = {**old, **new[key]}
    return merged


def git_commit(repo: Path = REPO) -> str | None:
    """HEAD's hash, with '+dirty' if tracked files have changes; None outside a git checkout."""
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=repo, capture_output=True, text=True, timeout=10)
        if head.returncode != 0:
            return None
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=repo,
                               capture_output=True, text=True, timeout=10)
        return head.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return None


def machine_info() -> dict:
    return {"platform": platform.platform(), "machine": platform.machine(),
            "processor": platform.processor() or None, "cpu_count": os.cpu_count(),
            "python": platform.python_version(), "hostname": platform.node()}


def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).astimezone().isoformat(timespec="seconds")


# --------------------------------------------------------------------------------------------
# The campaign.

@dataclass
class CampaignSummary:
    out: Path
    total: int
    skipped: int
    computed: list[RunSpec] = field(default_factory=list)
    failed: list[tuple[RunSpec, str]] = field(default_factory=list)
    wall_time_s: float = 0.0


def run_campaign(config: CampaignConfig, out: Path | str, *, command: str | None = None, progress: bool = True,
                 log=print) -> CampaignSummary:
    """Run every run of the grid whose file is missing under ``out``; write each report as it
    finishes.  Validation (grid, scenario files, overrides, the folder's fingerprint) happens
    before anything is written.  A run that raises is reported and left missing (a restart
    retries it); the other runs go on."""
    config.check()
    scenarios = load_scenarios(config)
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise CampaignError(f"--out {out}: exists and is not a folder")
    manifest = read_manifest(out) or {}
    fingerprint = _merge_fingerprint(out, manifest.get("fingerprint"), _fingerprint(config, scenarios))
    grid = run_grid(config, scenarios)
    todo = [s for s in grid if not run_path(out, s).is_file()]
    todo.sort(key=lambda s: -s.iterations * _COST.get(s.planner, 1.0))      # longest first
    summary = CampaignSummary(out=out, total=len(grid), skipped=len(grid) - len(todo))

    out.mkdir(parents=True, exist_ok=True)
    for stale in [*out.glob(".*.tmp"), *(out / "runs").glob("*/*/*/.seed-*.tmp")]:   # left by a killed campaign
        stale.unlink(missing_ok=True)
    session = {"command": command, "argv": list(sys.argv), "started": _now(), "finished": None,
               "status": "running", "config": asdict(config), "grid_runs": len(grid), "skipped": summary.skipped,
               "computed": 0, "failed": 0, "machine": machine_info(), "git_commit": git_commit()}
    sessions = manifest.get("sessions", []) + [session]
    write_json_atomic(out / MANIFEST, {"fingerprint": fingerprint, "sessions": sessions})
    log(f"bench: {len(grid)} runs in the grid, {summary.skipped} already in {out}, {len(todo)} to run"
        + (f" on {min(config.workers, len(todo))} worker(s)" if todo else ""))

    t0 = time.perf_counter()
    try:
        if todo:
            # Loaded here first: a stale model is rebuilt once, before any worker starts.
            runner = Runner(config.scenario_files, config.overrides, verify=config.verify, smooth=config.smooth,
                            refine=config.refine)
            _execute(config, runner, todo, out, summary, progress, log)
        session["status"] = "failed runs" if summary.failed else "complete"
    except KeyboardInterrupt:
        session["status"] = "interrupted"
        raise
    except BaseException as exc:
        session["status"] = f"aborted: {type(exc).__name__}: {exc}"
        raise
    finally:
        summary.wall_time_s = time.perf_counter() - t0
        session.update(finished=_now(), wall_time_s=summary.wall_time_s, computed=len(summary.computed),
                       failed=len(summary.failed))
        write_json_atomic(out / MANIFEST, {"fingerprint": fingerprint, "sessions": sessions})
    return summary


def _execute(config, runner, todo, out, summary, progress, log) -> None:
    from tqdm import tqdm
    bar = tqdm(total=len(todo), desc="bench", unit="run", disable=None if progress else True, dynamic_ncols=True)
    note = bar.write if progress else log

    def finished(spec, report=None, error=None):
        if error is None:
            write_json_atomic(run_path(out, spec), report)
            summary.computed.append(spec)
        else:
            summary.failed.append((spec, error))
            note(f"bench: FAILED {spec.scenario} {spec.planner} {spec.iterations} seed {spec.seed}:\n{error}")
        bar.update(1)
        bar.set_postfix_str(f"{spec.scenario} {spec.planner} {spec.iterations}", refresh=False)

    try:
        workers = min(config.workers, len(todo))
        if workers == 1:
            for spec in todo:
                try:
                    report = runner(spec)
                except Exception:       # reported, and the run stays missing for a restart
                    finished(spec, error=traceback.format_exc())
                else:
                    finished(spec, report)
            return
        # "spawn": workers start clean (no copy of this process's threads or tqdm state).
        with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn"), initializer=_init_worker,
                                 initargs=(config.scenario_files, config.overrides, config.verify,
                                           config.smooth, config.refine)) as pool:
            futures = {pool.submit(_run_in_worker, spec): spec for spec in todo}
            try:
                for fut in as_completed(futures):
                    spec = futures[fut]
                    try:
                        report = fut.result()
                    except BrokenProcessPool:
                        raise
                    except Exception:
                        finished(spec, error=traceback.format_exc())
                    else:
                        finished(spec, report)
            except BaseException:
                pool.shutdown(wait=False, cancel_futures=True)
                raise
    finally:
        bar.close()
