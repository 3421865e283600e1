"""The campaign's run reports as the paper's Section 4 tables (III-VII), results.csv and tables.md.

Pure functions first (:func:`flatten`, :func:`aggregate`, :func:`performance`, :func:`pipeline`,
:func:`estimate_campaign`, :func:`render_markdown`), file writing last (:func:`write_tables`).
Errors in the paper's tables are those of the unsmoothed, connected trajectory: ``report["raw"]``.
Computing time is ``search_time_s`` (PEPs and tree search: "the time needed by the algorithm to
reach the given number of iterations"); ``plan_time_s`` (search + connection + smoothing) is
shown beside it as a mean.
"""
from __future__ import annotations

import csv
import json
import math
import os
import shlex
import statistics
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

__all__ = ["Stat", "stat", "flatten", "load_reports", "aggregate", "performance", "pipeline", "paper_comparison",
           "estimate_campaign", "render_markdown", "write_results_csv", "write_tables", "PAPER_REFERENCE",
           "PAPER_ITERATIONS", "PAPER_PVM_FASTER_PCT", "PLANNER_LABEL"]

PLANNER_ORDER = ("birrt-pvm", "birrt-torque", "rrt-pvm")        # the paper's Tables III, IV, V
PLANNER_LABEL = {"birrt-pvm": "BiRRT PVM", "birrt-torque": "BiRRT torque permutation", "rrt-pvm": "RRT PVM"}
PAPER_TABLE = {("scenario-a", "birrt-pvm"): "III", ("scenario-a", "birrt-torque"): "IV",
               ("scenario-a", "rrt-pvm"): "V", ("scenario-b", "birrt-pvm"): "VII"}
PAPER_SUMMARY_TABLE = {"scenario-a": "VI"}
# DESIGN.md section 3: Matlab, Intel i7-8550U, unsmoothed trajectories, 20 runs, 75,000 iterations.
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


# --------------------------------------------------------------------------------------------
# Reading reports.

def _num(x) -> float:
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
    v = [_num(x) for x in values]
    v = [x for x in v if math.isfinite(x)]
    if not v:
        return None
    return Stat(min(v), statistics.fmean(v), max(v), len(v))


def _mean(values) -> float:
    s = stat(values)
    return math.nan if s is None else s.mean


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


def load_reports(out: Path) -> list[dict]:
    """Every finished run report of a campaign folder, sorted by scenario, planner, iterations, seed."""
    from .campaign import finished_runs
    reports = []
    for path in finished_runs(out):
        try:
            reports.append(json.loads(path.read_text()))
        except ValueError as exc:
            from .campaign import CampaignError
            raise CampaignError(f"{path}: not a readable run report ({exc}); delete it to recompute the run") from None
    return sorted(reports, key=_order)


def _planner_rank(p: str) -> int:
    return PLANNER_ORDER.index(p) if p in PLANNER_ORDER else len(PLANNER_ORDER)


def _order(r: dict):
    return (r["scenario"], _planner_rank(r["planner"]), r["planner"], int(r["iterations"]), int(r["seed"]))


def _groups(reports) -> dict[tuple, list[dict]]:
    g = defaultdict(list)
    for r in sorted(reports, key=_order):
        g[(r["scenario"], r["planner"], int(r["iterations"]))].append(r)
    return dict(g)


def _within_tolerance(errors: dict, report: dict) -> bool:
    tol = report.get("tolerances") or {}
    if not errors or "position_m" not in tol:
        return False
    return (_num(errors["tip_position_error_m"]) <= _num(tol["position_m"])
            and _num(errors["tip_angle_error_rad"]) <= _num(tol["angle_rad"]))


# --------------------------------------------------------------------------------------------
# Aggregation into table cells.

def aggregate(reports) -> dict[tuple, dict]:
    """{(scenario, planner, iterations): cells} for Tables III-VII; raw (unsmoothed) errors."""
    cells = {}
    for key, rs in _groups(reports).items():
        cells[key] = {
            "runs": len(rs),
            "nodes_mean": _mean(r["nodes"] for r in rs),
            "tree_distance_mean": _mean(r["tree_distance"] for r in rs),
            "position": stat(r["raw"]["tip_position_error_m"] for r in rs),
            "angle": stat(r["raw"]["tip_angle_error_rad"] for r in rs),
            "search_time": stat(r["search_time_s"] for r in rs),
            "plan_time_mean": _mean(r["plan_time_s"] for r in rs),
            "us_per_iteration_mean": _mean(r["us_per_iteration"] for r in rs),
            "proper": sum(bool(r["success"]) for r in rs),
            "raw_within": sum(_within_tolerance(r.get("raw"), r) for r in rs),
        }
    return cells


def performance(reports) -> dict[tuple, dict]:
    """{(scenario, iterations): {"us_per_iteration": {planner: mean}, "search_time_mean": {planner: mean},
    "pvm_over_torque": mean search time of birrt-pvm / birrt-torque (or None),
    "pvm_faster_pct": (1 - that ratio) x 100}}."""
    cells = aggregate(reports)
    out: dict[tuple, dict] = {}
    for (scenario, planner, iterations), c in cells.items():
        row = out.setdefault((scenario, iterations), {"us_per_iteration": {}, "search_time_mean": {}})
        row["us_per_iteration"][planner] = c["us_per_iteration_mean"]
        row["search_time_mean"][planner] = c["search_time"].mean if c["search_time"] else math.nan
    for row in out.values():
        pvm, torque = row["search_time_mean"].get("birrt-pvm"), row["search_time_mean"].get("birrt-torque")
        ratio = pvm / torque if pvm is not None and torque and math.isfinite(pvm) and math.isfinite(torque) else None
        row["pvm_over_torque"] = ratio
        row["pvm_faster_pct"] = None if ratio is None else (1.0 - ratio) * 100.0
    return dict(sorted(out.items()))


def pipeline(reports) -> dict[tuple, dict]:
    """{(scenario, planner, iterations): mean errors raw -> smoothed -> final, counts within the
    tolerances, refinement (keys read defensively: a report may have no refinement step)."""
    out = {}
    for key, rs in _groups(reports).items():
        row = {"runs": len(rs)}
        for stage in ("raw", "smoothed", "final"):
            row[f"{stage}_position_mean"] = _mean((r.get(stage) or {}).get("tip_position_error_m") for r in rs)
            row[f"{stage}_angle_mean"] = _mean((r.get(stage) or {}).get("tip_angle_error_rad") for r in rs)
        row["raw_within"] = sum(_within_tolerance(r.get("raw"), r) for r in rs)
        row["proper"] = sum(bool(r["success"]) for r in rs)
        row["refined"] = sum(r.get("refined") is True for r in rs)
        times = [(r.get("refinement") or {}).get("time_s") for r in rs]
        row["refinement_time_mean"] = _mean(t for t in times if t is not None)
        row["collision_free"] = sum(bool(r.get("collision_free")) for r in rs)
        out[key] = row
    return out


def paper_comparison(reports) -> dict[str, dict]:
    """{scenario: {"iterations": N, "rows": {planner: {...ours and the paper's...}}}} at the paper's
    75,000 iterations if the campaign has them, else at its largest iteration count."""
    cells = aggregate(reports)
    out = {}
    for scenario in sorted({k[0] for k in cells}):
        its = sorted({k[2] for k in cells if k[0] == scenario})
        n = PAPER_ITERATIONS if PAPER_ITERATIONS in its else its[-1]
        rows = {}
        for planner in sorted({k[1] for k in cells if k[0] == scenario}, key=_planner_rank):
            c = cells.get((scenario, planner, n))
            if c is None:
                continue
            ref = PAPER_REFERENCE.get((scenario, planner), {})
            rows[planner] = {"cells": c, "paper": ref}
        out[scenario] = {"iterations": n, "rows": rows}
    return out


def _tree_search_s(r: dict) -> float:
    """Search time without the PEP generation (a cost that does not grow with the iterations)."""
    return _num(r["search_time_s"]) - _num((r.get("pep_summary") or {}).get("seconds", 0.0) or 0.0)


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
        by_pair[(r["scenario"], r["planner"])].append(r)
    pairs, total = {}, 0.0
    for pair, rs in sorted(by_pair.items(), key=lambda kv: (kv[0][0], _planner_rank(kv[0][1]))):
        pts = [(float(r["iterations"]), _tree_search_s(r)) for r in rs if _tree_search_s(r) > 0]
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
        overhead = _mean(_num((r.get("bench") or {}).get("wall_time_s", math.nan)) - _tree_search_s(r) for r in rs)
        overhead = 0.0 if not math.isfinite(overhead) else overhead
        per_n = {n: math.exp(logc) * n ** p + overhead for n in iterations}
        seconds = runs * sum(per_n.values())
        pairs[pair] = {"exponent": p, "overhead_s": overhead, "run_s": per_n, "seconds": seconds}
        total += seconds
    return {"pairs": pairs, "cpu_seconds": total, "workers": workers, "wall_seconds": total / max(1, workers),
            "iterations": tuple(iterations), "runs": runs}


# --------------------------------------------------------------------------------------------
# Markdown.

def _f(x, digits=4) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    return f"{x:.{digits}f}"


def _s(s: Stat | None, digits=4) -> list[str]:
    return ["–"] * 3 if s is None else [_f(s.min, digits), _f(s.mean, digits), _f(s.max, digits)]


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---:" if i else "---" for i in range(len(header))) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return lines


def _scenario_title(name: str) -> str:
    return name.replace("scenario-", "Scenario ").replace("-", " ").title() if name.startswith("scenario-") else name


def _provenance_lines(provenance: dict) -> list[str]:
    lines = []
    for i, s in enumerate(provenance.get("sessions", []), 1):
        m = s.get("machine") or {}
        lines.append(f"- Campaign session {i}: `{s.get('command') or shlex.join(s.get('argv', []))}`")
        lines.append(f"  - started {s.get('started')}, finished {s.get('finished')}, status {s.get('status')}; "
                     f"{s.get('computed', 0)} runs computed, {s.get('skipped', 0)} already present, "
                     f"{s.get('failed', 0)} failed; wall time {_f(s.get('wall_time_s'), 1)} s on "
                     f"{(s.get('config') or {}).get('workers')} worker(s)")
        lines.append(f"  - machine: {m.get('platform')}, {m.get('cpu_count')} CPUs, Python {m.get('python')}, "
                     f"host {m.get('hostname')}; git commit {s.get('git_commit') or 'unknown'}")
    now = provenance.get("tables")
    if now:
        lines.append(f"- Tables written {now.get('date')} by `{now.get('command')}` "
                     f"(git commit {now.get('git_commit') or 'unknown'}, {now.get('machine', {}).get('platform')}, "
                     f"{now.get('machine', {}).get('cpu_count')} CPUs)")
    fp = provenance.get("fingerprint") or {}
    if fp:
        lines.append(f"- Robot files (sha256): " + ", ".join(f"{k} {v[:12]}" for k, v in fp.get("robots", {}).items())
                     + "; scenario files: " + ", ".join(f"{k} {v[:12]}" for k, v in fp.get("scenarios", {}).items())
                     + f"; setting overrides: {fp.get('overrides') or 'none'}; smoothing "
                     f"{'on' if fp.get('smooth', True) else 'off'}")
    return lines


def render_markdown(reports, provenance: dict | None = None) -> str:
    provenance = provenance or {}
    cells = aggregate(reports)
    scenarios = sorted({k[0] for k in cells})
    n_runs = len(reports)
    lines = ["# spacerrt bench: results campaign (paper Section 4)", ""]
    lines += _provenance_lines(provenance)
    lines += ["", f"{n_runs} run reports. Errors are those of the raw trajectory (connected, unsmoothed: "
              "`report.raw`), as in the paper's tables. *Search time* is `search_time_s` (PEPs + tree search, "
              "the paper's computing time); *plan time* is `plan_time_s` (+ connection and smoothing). "
              "*Raw within tol.* counts runs whose raw errors are within the scenario's tolerances (the paper's "
              "proper trajectories were unsmoothed; the raw path's collision status is not in the report); "
              "*Proper* counts `report.success` (the delivered trajectory - smoothed, and refined where a "
              "refinement step ran - collision-free with final tip errors within the tolerances). For RRT PVM "
              "the distance column is the Cartesian D of Eq. 35 (m + rad), for the BiRRT planners the Eq. 21 "
              "distance between the trees.", ""]

    for scenario in scenarios:
        lines += [f"## {_scenario_title(scenario)}", ""]
        for planner in sorted({k[1] for k in cells if k[0] == scenario}, key=_planner_rank):
            table = PAPER_TABLE.get((scenario, planner))
            lines += [f"### {PLANNER_LABEL.get(planner, planner)}" + (f" (paper Table {table})" if table else ""), ""]
            header = ["Iterations", "Nodes (mean)", "Distance between trees (mean)",
                      "Tip pos. err. min (m)", "mean", "max",
                      "Tip orient. err. min (rad)", "mean", "max",
                      "Search time min (s)", "mean", "max", "Plan time mean (s)", "Raw within tol.", "Proper"]
            rows = []
            for (sc, p, it), c in cells.items():
                if sc == scenario and p == planner:
                    rows.append([f"{it:,}", _f(c["nodes_mean"], 0), _f(c["tree_distance_mean"]),
                                 *_s(c["position"]), *_s(c["angle"]), *_s(c["search_time"], 2),
                                 _f(c["plan_time_mean"], 2), f"{c['raw_within']}/{c['runs']}",
                                 f"{c['proper']}/{c['runs']}"])
            lines += _table(header, rows) + [""]

        comp = paper_comparison(reports)[scenario]
        table = PAPER_SUMMARY_TABLE.get(scenario)
        lines += [f"### All planners at {comp['iterations']:,} iterations"
                  + (f" (paper Table {table})" if table else "") + ", with the paper's figures", ""]
        if comp["iterations"] != PAPER_ITERATIONS:
            lines += [f"(The campaign has no {PAPER_ITERATIONS:,}-iteration runs; the paper's figures are for "
                      f"{PAPER_ITERATIONS:,}.)", ""]
        header = ["Planner", "Nodes (mean)", "Tip pos. err. mean (m)", "paper", "Tip orient. err. mean (rad)",
                  "paper", "Search time mean (s)", "Raw within tol.", "paper (proper)", "Proper"]
        rows = []
        for planner, row in comp["rows"].items():
            c, ref = row["cells"], row["paper"]
            rows.append([PLANNER_LABEL.get(planner, planner), _f(c["nodes_mean"], 0),
                         _f(c["position"].mean if c["position"] else None), _f(ref.get("position_mean_m")),
                         _f(c["angle"].mean if c["angle"] else None), _f(ref.get("angle_mean_rad")),
                         _f(c["search_time"].mean if c["search_time"] else None, 2),
                         f"{c['raw_within']}/{c['runs']}",
                         f"{ref['proper']}/{PAPER_RUNS}" if "proper" in ref else "–", f"{c['proper']}/{c['runs']}"])
        lines += _table(header, rows) + [""]

    lines += ["## Planner performance", "",
              "Mean `us_per_iteration` (search time / iterations, PEPs included) of each planner in this campaign, "
              "and the ratio of the mean search times BiRRT PVM / BiRRT torque permutation. The paper: BiRRT PVM "
              f"52.46 % faster than torque permutation (Scenario A, {PAPER_ITERATIONS:,} iterations, Matlab).", ""]
    perf = performance(reports)
    planners = sorted({p for row in perf.values() for p in row["us_per_iteration"]}, key=_planner_rank)
    header = ["Scenario", "Iterations"] + [f"{PLANNER_LABEL.get(p, p)} (us/it)" for p in planners] + [
        "PVM / torque time", "PVM faster by", "paper"]
    rows = []
    for (scenario, it), row in perf.items():
        paper = PAPER_PVM_FASTER_PCT.get(scenario) if it == PAPER_ITERATIONS else None
        rows.append([_scenario_title(scenario), f"{it:,}"]
                    + [_f(row["us_per_iteration"].get(p), 1) for p in planners]
                    + [_f(row["pvm_over_torque"], 3),
                       "–" if row["pvm_faster_pct"] is None else f"{row['pvm_faster_pct']:.2f} %",
                       "–" if paper is None else f"{paper:.2f} %"])
    lines += _table(header, rows) + [""]

    lines += ["## Errors through the pipeline: raw -> smoothed -> final", "",
              "Mean tip position (m) / orientation (rad) errors of the connected path (raw), after shortcutting "
              "(smoothed) and of the delivered, timed trajectory (final; refined where a refinement step ran). "
              "*Raw within tol.* counts raw errors inside the scenario's tolerances.", ""]
    header = ["Scenario", "Planner", "Iterations", "Raw pos.", "Raw orient.", "Smoothed pos.", "Smoothed orient.",
              "Final pos.", "Final orient.", "Raw within tol.", "Collision-free", "Proper", "Refined",
              "Refinement time mean (s)"]
    rows = []
    for (scenario, planner, it), r in pipeline(reports).items():
        rows.append([_scenario_title(scenario), PLANNER_LABEL.get(planner, planner), f"{it:,}",
                     _f(r["raw_position_mean"]), _f(r["raw_angle_mean"]), _f(r["smoothed_position_mean"]),
                     _f(r["smoothed_angle_mean"]), _f(r["final_position_mean"]), _f(r["final_angle_mean"]),
                     f"{r['raw_within']}/{r['runs']}", f"{r['collision_free']}/{r['runs']}",
                     f"{r['proper']}/{r['runs']}", f"{r['refined']}/{r['runs']}", _f(r["refinement_time_mean"], 2)])
    lines += _table(header, rows) + [""]

    workers = provenance.get("estimate_workers") or 1
    est = estimate_campaign(reports, workers=workers)
    lines += ["## Cost per run and an estimate of the default campaign", "",
              "Mean seconds per run: search, post-processing (connection, smoothing, timing), verification on the "
              "full equations, and the run's wall time in its worker.", ""]
    header = ["Scenario", "Planner", "Iterations", "Search (s)", "Post-processing (s)", "Verification (s)",
              "Run wall time (s)"]
    rows = []
    for (scenario, planner, it), rs in _groups(reports).items():
        rows.append([_scenario_title(scenario), PLANNER_LABEL.get(planner, planner), f"{it:,}",
                     _f(_mean(r["search_time_s"] for r in rs), 2), _f(_mean(r["postprocess_time_s"] for r in rs), 2),
                     _f(_mean(r["verify_time_s"] for r in rs), 2),
                     _f(_mean((r.get("bench") or {}).get("wall_time_s") for r in rs), 2)])
    lines += _table(header, rows) + [""]
    its = ", ".join(f"{n:,}" for n in est["iterations"])
    max_measured = max(int(r["iterations"]) for r in reports)
    lines += [f"Estimate for {est['runs']} runs x iterations {its} of the measured scenario/planner pairs (the "
              "default campaign): tree-search time (without PEPs) extrapolated as c N^p from the largest measured "
              f"iteration count ({max_measured:,}), p the local exponent between the two largest counts (at least 1), "
              "plus the measured other costs per run (PEPs, smoothing, verification). An extrapolation from runs "
              "that shared the machine with each other: a rough figure, the rougher the further it reaches.", ""]
    header = ["Scenario", "Planner", "p", "Other per run (s)"] + [f"Run at {n:,} (s)" for n in est["iterations"]] + [
        "Total (s)"]
    rows = [[_scenario_title(sc), PLANNER_LABEL.get(p, p), _f(e["exponent"], 2), _f(e["overhead_s"], 2)]
            + [_f(e["run_s"][n], 1) for n in est["iterations"]] + [_f(e["seconds"], 0)]
            for (sc, p), e in est["pairs"].items()]
    lines += _table(header, rows) + [""]
    lines += [f"Total {est['cpu_seconds'] / 60:.1f} worker-minutes: about **{est['wall_seconds'] / 60:.1f} min** "
              f"wall time on {workers} worker(s).", ""]
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# Files.

def write_results_csv(reports, path: Path) -> Path:
    """One row per run, every report field (dotted keys for nested fields, lists as JSON)."""
    rows = [flatten(r) for r in sorted(reports, key=_order)]
    columns: dict[str, None] = {}
    for row in rows:
        columns.update(dict.fromkeys(row))
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    with tmp.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(columns), restval="")
        w.writeheader()
        w.writerows(rows)
    tmp.replace(path)
    return path


def write_tables(out: Path, *, command: str | None = None, plots: bool = True) -> dict:
    """results.csv, tables.md and the campaign plots of a campaign folder, from its run files."""
    from .campaign import CampaignError, _now, git_commit, machine_info, read_manifest
    out = Path(out)
    reports = load_reports(out)
    if not reports:
        raise CampaignError(f"{out}: no finished runs (runs/<scenario>/<planner>/<iterations>/seed-<s>.json)")
    manifest = read_manifest(out) or {}
    sessions = manifest.get("sessions", [])
    provenance = {"sessions": sessions, "fingerprint": manifest.get("fingerprint"),
                  "estimate_workers": os.cpu_count() or 1,
                  "tables": {"command": command, "date": _now(), "git_commit": git_commit(),
                             "machine": machine_info()}}
    csv_path = write_results_csv(reports, out / "results.csv")
    md = out / "tables.md"
    tmp = md.with_name(".tables.md.tmp")
    tmp.write_text(render_markdown(reports, provenance))
    tmp.replace(md)
    figures = []
    if plots:
        from .plots_campaign import write_campaign_plots
        figures = write_campaign_plots(reports, out / "plots")
    return {"reports": len(reports), "csv": csv_path, "tables": md, "plots": figures}
