"""A campaign's run reports aggregated into the cells of the paper's Section 4 tables (III-VII).

Pure functions of :class:`planner.report.PlanReport` lists.  A cell is a group of runs with one
key (scenario, planner, iterations, grid): ``grid`` is the run's swept settings
(``report.run.grid`` as (key, value) pairs; () without a sweep).  Errors in the paper's tables are
those of the unsmoothed, connected trajectory: ``report.raw``.  Computing time is
``search_time_s`` (PEPs and tree search: "the time needed by the algorithm to reach the given
number of iterations"); ``plan_time_s`` (search + connection + smoothing) is shown beside it.
"""
from __future__ import annotations

import json
import math
import statistics
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

from .. import registry
from ..report import PlanReport, TipErrors
from ..spatial.report import SPATIAL_REPORT_FORMAT, SpatialPlanReport
from .config import CampaignError, finished_runs

__all__ = ["Stat", "stat", "mean", "median", "number", "flatten", "load_reports", "planner_rank", "groups",
           "within_tolerance", "sat_angle_in_range", "aggregate", "performance", "pipeline", "connection",
           "paper_comparison", "estimate_campaign", "PAPER_REFERENCE", "PAPER_ITERATIONS", "PAPER_RUNS",
           "PAPER_PVM_FASTER_PCT", "DEFAULT_GRID", "scenario_title", "grid_of", "swept_keys", "is_paper_planner",
           "grid_sort_key"]

# The paper's figures: Matlab, Intel i7-8550U, unsmoothed trajectories, 20 runs, 75,000 iterations.
PAPER_ITERATIONS = 75000
PAPER_RUNS = 20
PAPER_REFERENCE = {
    ("scenario-a", "birrt-pvm"): {"position_mean_m": 0.0172, "angle_mean_rad": 0.0248},
    ("scenario-a", "rrt-pvm"): {"position_mean_m": 0.0460, "angle_mean_rad": 0.0162},
    ("scenario-b", "birrt-pvm"): {"position_mean_m": 0.0215, "angle_mean_rad": 0.0326},
    ("scenario-b", "birrt-torque"): {"proper": 0},      # "not able to generate any proper trajectory"
    ("scenario-b", "rrt-pvm"): {"proper": 0},
}
PAPER_PVM_FASTER_PCT = {"scenario-a": 52.46}   # mean computing time of BiRRT PVM vs torque permutation
DEFAULT_GRID = {"iterations": (10000, 25000, 75000), "runs": 20}


def number(x) -> float:
    """A report number as float: JSON writes infinities as "inf"/"-inf" and NaN as null."""
    if x is None:
        return math.nan
    return float(x)     # numbers, and the strings "inf", "-inf" of the CSV


@dataclass(frozen=True)
class Stat:
    min: float
    mean: float
    max: float
    n: int


def stat(values) -> Stat | None:
    """min / mean / max over the finite values, None if there are none."""
    v = [number(x) for x in values]
    v = [x for x in v if math.isfinite(x)]
    if not v:
        return None
    return Stat(min(v), statistics.fmean(v), max(v), len(v))


def mean(values) -> float:
    s = stat(values)
    return math.nan if s is None else s.mean


def median(values) -> float:
    """The median of the finite values (NaN if there are none)."""
    v = [x for x in map(number, values) if math.isfinite(x)]
    return statistics.median(v) if v else math.nan


def scenario_title(name: str) -> str:
    return name.replace("scenario-", "Scenario ").replace("-", " ").title() if name.startswith("scenario-") else name


def flatten(report: dict, prefix: str = "") -> dict:
    """Nested dicts become dotted keys; lists (and tuples) become JSON strings."""
    out = {}
    for key, value in report.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            if value:
                out.update(flatten(value, name + "."))
            else:
                out[name] = "{}"
        elif isinstance(value, (list, tuple)):
            out[name] = json.dumps(value)
        else:
            out[name] = value
    return out


def load_reports(out: Path) -> list[PlanReport]:
    """Every finished run report of a campaign folder, sorted by scenario, planner, iterations, seed."""
    reports = []
    for path in finished_runs(out):
        try:
            data = json.loads(path.read_text())
            if not isinstance(data, dict):
                raise TypeError(f"a JSON object expected, got {type(data).__name__}")
            kind = SpatialPlanReport if data.get("format") == SPATIAL_REPORT_FORMAT else PlanReport
            reports.append(kind.from_dict(data))
        except (ValueError, TypeError, KeyError) as exc:
            raise CampaignError(f"{path}: not a readable run report ({exc}); delete it to recompute the run") from None
    return sorted(reports, key=_order)


def planner_rank(p: str) -> int:
    names = registry.planner_names()
    return names.index(p) if p in names else len(names)


def is_paper_planner(planner: str) -> bool:
    """One of the paper's planners (a name the registry does not know counts as one)."""
    entry = registry.PLANNERS.get(planner)
    return entry is None or entry.paper


def grid_of(r: PlanReport) -> tuple:
    """The run's swept settings as (key, value) pairs, in the order of its --grid options."""
    grid = r.run.grid if r.run is not None else None
    return tuple(grid.items()) if grid else ()


def swept_keys(reports) -> list[str]:
    """Every swept key of the reports, in order of first appearance."""
    keys: dict[str, None] = {}
    for r in reports:
        keys.update(dict.fromkeys(k for k, _ in grid_of(r)))
    return list(keys)


def _order(r: PlanReport):
    return (r.scenario, planner_rank(r.planner), r.planner, int(r.iterations), grid_sort_key(grid_of(r)), int(r.seed))


def grid_sort_key(grid: tuple) -> tuple:
    """Swept settings in their natural order: numbers by value (2 before 10), then strings."""
    return tuple((k, (isinstance(v, str), v if not isinstance(v, str) else 0, str(v))) for k, v in grid)


def groups(reports) -> dict[tuple, list[PlanReport]]:
    """{(scenario, planner, iterations, grid): reports}."""
    g = defaultdict(list)
    for r in sorted(reports, key=_order):
        g[(r.scenario, r.planner, int(r.iterations), grid_of(r))].append(r)
    return dict(g)


def sat_angle_in_range(errors: TipErrors | None, report: PlanReport) -> bool:
    """The final satellite angle inside the goal's range (True if the report does not record it);
    for a spatial report, the satellite's final tilt within its bound."""
    tilt = getattr(errors, "satellite_tilt_rad", None)
    if tilt is not None:
        return number(tilt) <= number(report.tolerances.max_tilt_rad)
    span = getattr(report.tolerances, "sat_angle_range_rad", None)
    if errors is None or span is None:
        return errors is not None
    return number(span[0]) <= number(errors.final_satellite_angle_rad) <= number(span[1])


def within_tolerance(errors: TipErrors | None, report: PlanReport) -> bool:
    """Within tolerance (issue 13): the tip position and angle errors within the scenario's
    tolerances and the final satellite angle inside its range (where the report records it)."""
    if errors is None:
        return False
    return (number(errors.tip_position_error_m) <= number(report.tolerances.position_m)
            and number(errors.tip_angle_error_rad) <= number(report.tolerances.angle_rad)
            and sat_angle_in_range(errors, report))


def aggregate(reports) -> dict[tuple, dict]:
    """{(scenario, planner, iterations, grid): cells} for Tables III-VII (raw, unsmoothed errors)
    and the peer tables (propagations, their rate, time to a solution, budget)."""
    cells = {}
    for key, rs in groups(reports).items():
        found = [r.search for r in rs if r.search is not None]
        cells[key] = {
            "propagations_mean": mean(s.propagations for s in found),
            "propagations_per_s_mean": mean(s.propagations_per_s for s in found),
            "time_to_solution": stat(s.time_to_solution_s for s in found),
            "exact": sum(s.exact is True for s in found),
            "budget_mean": mean(s.budget_s for s in found if s.budget_s is not None),
            "runs": len(rs),
            "nodes_mean": mean(r.nodes for r in rs),
            "tree_distance_mean": mean(r.tree_distance for r in rs),
            "position": stat(r.raw.tip_position_error_m for r in rs),
            "angle": stat(r.raw.tip_angle_error_rad for r in rs),
            "search_time": stat(r.search_time_s for r in rs),
            "plan_time_mean": mean(r.plan_time_s for r in rs),
            "us_per_iteration_mean": mean(r.us_per_iteration for r in rs),
            "proper": sum(bool(r.success) for r in rs),
            "raw_within": sum(within_tolerance(r.raw, r) for r in rs),
        }
    return cells


def performance(reports) -> dict[tuple, dict]:
    """{(scenario, iterations, grid): {"us_per_iteration": {planner: mean}, "search_time_mean": {planner: mean},
    "pvm_over_torque": mean search time of birrt-pvm / birrt-torque (or None),
    "pvm_faster_pct": (1 - that ratio) x 100}}."""
    cells = aggregate(reports)
    out: dict[tuple, dict] = {}
    for (scenario, planner, iterations, grid), c in cells.items():
        if not is_paper_planner(planner):       # an OMPL run has no cost per iteration: see the peer table
            continue
        row = out.setdefault((scenario, iterations, grid), {"us_per_iteration": {}, "search_time_mean": {}})
        row["us_per_iteration"][planner] = c["us_per_iteration_mean"]
        row["search_time_mean"][planner] = c["search_time"].mean if c["search_time"] else math.nan
    for row in out.values():
        pvm, torque = row["search_time_mean"].get("birrt-pvm"), row["search_time_mean"].get("birrt-torque")
        ratio = pvm / torque if pvm is not None and torque and math.isfinite(pvm) and math.isfinite(torque) else None
        row["pvm_over_torque"] = ratio
        row["pvm_faster_pct"] = None if ratio is None else (1.0 - ratio) * 100.0
    return dict(sorted(out.items(), key=lambda kv: (kv[0][0], kv[0][1], grid_sort_key(kv[0][2]))))


def pipeline(reports) -> dict[tuple, dict]:
    """{(scenario, planner, iterations, grid): mean errors raw -> smoothed -> final, counts within the
    tolerances, refinement}."""
    out = {}
    for key, rs in groups(reports).items():
        row = {"runs": len(rs)}
        for stage in ("raw", "smoothed", "final"):
            row[f"{stage}_position_mean"] = mean(getattr(r, stage).tip_position_error_m for r in rs)
            row[f"{stage}_angle_mean"] = mean(getattr(r, stage).tip_angle_error_rad for r in rs)
        row["raw_within"] = sum(within_tolerance(r.raw, r) for r in rs)
        row["proper"] = sum(bool(r.success) for r in rs)
        row["refined"] = sum(r.refined is True for r in rs)
        row["refinement_time_mean"] = mean(r.refinement.time_s for r in rs if r.refinement.time_s is not None)
        row["collision_free"] = sum(bool(r.collision_free) for r in rs)
        out[key] = row
    return out


def connection(reports) -> dict[tuple, dict]:
    """{(scenario, planner, iterations, grid): how well the trees were connected}: the runs whose raw path
    (connected, unsmoothed, unrefined) is within tolerance, whose raw final satellite angle is in
    range, and medians of the tree distance and the raw errors."""
    out = {}
    for key, rs in groups(reports).items():
        out[key] = {
            "runs": len(rs),
            "raw_within": sum(within_tolerance(r.raw, r) for r in rs),
            "raw_sat_in_range": sum(sat_angle_in_range(r.raw, r) for r in rs),
            "tree_distance_median": median(r.tree_distance for r in rs),
            "position_median": median(r.raw.tip_position_error_m for r in rs),
            "angle_median": median(r.raw.tip_angle_error_rad for r in rs),
            "position": stat(r.raw.tip_position_error_m for r in rs),
            "search_time_median": median(r.search_time_s for r in rs),
        }
    return out


def paper_comparison(reports) -> dict[str, dict]:
    """{scenario: {"iterations": N, "rows": {(planner, grid): {...ours and the paper's...}}}} at the
    paper's 75,000 iterations if the campaign has them, else at its largest iteration count."""
    cells = aggregate(reports)
    out = {}
    for scenario in sorted({k[0] for k in cells}):
        its = sorted({k[2] for k in cells if k[0] == scenario})
        n = PAPER_ITERATIONS if PAPER_ITERATIONS in its else its[-1]
        rows = {}
        for (sc, planner, it, grid), c in cells.items():
            if sc == scenario and it == n:
                rows[(planner, grid)] = {"cells": c, "paper": PAPER_REFERENCE.get((scenario, planner), {})}
        out[scenario] = {"iterations": n, "rows": rows}
    return out


def _tree_search_s(r: PlanReport) -> float:
    """Search time without the PEP generation (a cost that does not grow with the iterations)."""
    peps = r.pep_summary.seconds if r.pep_summary is not None else 0.0
    return number(r.search_time_s) - number(peps)


def estimate_campaign(reports, iterations=DEFAULT_GRID["iterations"], runs=DEFAULT_GRID["runs"],
                      workers: int = 1) -> dict:
    """A rough cost of a campaign on the measured (scenario, planner) pairs.  Per pair, the tree
    search time (search time less PEP generation; geometric mean over the runs) is extrapolated as
    c N^p from the largest measured iteration count, with p the local exponent between the two
    largest counts (p = 1 with a single count; never below 1: the per-iteration cost grows with the
    trees).  Every run adds the measured mean of everything else (run wall time - tree search: PEPs,
    connection, smoothing, verification).  Returns per-pair seconds, the total and the wall time on
    ``workers`` parallel workers."""
    by_pair = defaultdict(list)
    for r in reports:
        if not is_paper_planner(r.planner):     # an OMPL run's time is its budget, not a function of iterations
            continue
        by_pair[(r.scenario, r.planner)].append(r)
    pairs, total = {}, 0.0
    for pair, rs in sorted(by_pair.items(), key=lambda kv: (kv[0][0], planner_rank(kv[0][1]))):
        pts = [(float(r.iterations), _tree_search_s(r)) for r in rs if _tree_search_s(r) > 0]
        if not pts:
            continue
        xs = sorted({x for x, _ in pts})
        logs = {x: statistics.fmean(math.log(t) for xx, t in pts if xx == x) for x in xs}
        top = xs[-1]
        p = 1.0
        if len(xs) >= 2:        # the local exponent between the two largest counts, at least 1
            below = xs[-2]
            p = max(1.0, (logs[top] - logs[below]) / (math.log(top) - math.log(below)))
        logc = logs[top] - p * math.log(top)
        overhead = mean((r.run.wall_time_s if r.run else math.nan) - _tree_search_s(r) for r in rs)
        overhead = 0.0 if not math.isfinite(overhead) else overhead
        per_n = {n: math.exp(logc) * n ** p + overhead for n in iterations}
        seconds = runs * sum(per_n.values())
        pairs[pair] = {"exponent": p, "overhead_s": overhead, "run_s": per_n, "seconds": seconds}
        total += seconds
    return {"pairs": pairs, "cpu_seconds": total, "workers": workers, "wall_seconds": total / max(1, workers),
            "iterations": tuple(iterations), "runs": runs}
