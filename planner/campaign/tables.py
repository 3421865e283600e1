"""A campaign's tables: ``tables.md`` laid out as the paper's Tables III-VII (with the paper's
figures beside ours), raw -> smoothed -> final errors, planner speed and cost estimates, and
``results.csv`` (one row per run, every report field).  Aggregation is
:mod:`planner.campaign.aggregate`'s; this module renders and writes."""
from __future__ import annotations

import csv
import io
import os
import shlex
from pathlib import Path

from ..io.atomic import write_text_atomic
from .aggregate import (
    PAPER_ITERATIONS,
    PAPER_PVM_FASTER_PCT,
    PAPER_RUNS,
    aggregate,
    connection,
    estimate_campaign,
    flatten,
    groups,
    load_reports,
    mean,
    paper_comparison,
    performance,
    pipeline,
    planner_rank,
    scenario_title,
    swept_keys,
)
from .config import CampaignError
from .manifest import git_commit, machine_info, now, read_manifest
from .markdown import grid_cells
from .markdown import label as _label
from .markdown import number_text as _f
from .markdown import stat_texts as _s
from .markdown import table as _table
from .studies import peer_section, sweep_section

__all__ = ["render_markdown", "write_results_csv", "write_tables", "PAPER_TABLE"]

PAPER_TABLE = {("scenario-a", "birrt-pvm"): "III", ("scenario-a", "birrt-torque"): "IV",
               ("scenario-a", "rrt-pvm"): "V", ("scenario-b", "birrt-pvm"): "VII"}
PAPER_SUMMARY_TABLE = {"scenario-a": "VI"}


def _session_backend(s: dict) -> str:
    backend = s.get("backend") or {}
    if backend.get("kind") == "dask":
        return (f"Dask {backend.get('target')} ({backend.get('workers')} workers on "
                f"{', '.join(h for h in backend.get('hosts') or [] if h) or '?'})")
    return f"{(s.get('config') or {}).get('workers')} worker(s)"


def _provenance_lines(provenance: dict) -> list[str]:
    lines = []
    for i, s in enumerate(provenance.get("sessions", []), 1):
        m = s.get("machine") or {}
        lines.append(f"- Campaign session {i}: `{s.get('command') or shlex.join(s.get('argv', []))}`")
        lines.append(f"  - started {s.get('started')}, finished {s.get('finished')}, status {s.get('status')}; "
                     f"{s.get('computed', 0)} runs computed, {s.get('skipped', 0)} already present, "
                     f"{s.get('failed', 0)} failed; wall time {_f(s.get('wall_time_s'), 1)} s on "
                     f"{_session_backend(s)}")
        lines.append(f"  - machine: {m.get('platform')}, {m.get('cpu_count')} CPUs, Python {m.get('python')}, "
                     f"host {m.get('hostname')}; git commit {s.get('git_commit') or 'unknown'}")
    written = provenance.get("tables")
    if written:
        lines.append(f"- Tables written {written.get('date')} by `{written.get('command')}` "
                     f"(git commit {written.get('git_commit') or 'unknown'}, "
                     f"{written.get('machine', {}).get('platform')}, {written.get('machine', {}).get('cpu_count')} "
                     "CPUs)")
    fp = provenance.get("fingerprint") or {}
    if fp:
        lines.append("- Robot files (sha256): " + ", ".join(f"{k} {v[:12]}" for k, v in fp.get("robots", {}).items())
                     + "; scenario files: " + ", ".join(f"{k} {v[:12]}" for k, v in fp.get("scenarios", {}).items())
                     + f"; setting overrides: {fp.get('overrides') or 'none'}{_pvm_text(fp)}; smoothing "
                     f"{'on' if fp.get('smooth', True) else 'off'}"
                     + (f"; swept settings: {', '.join(fp['grid_keys'])}" if fp.get("grid_keys") else "")
                     + (f"; OMPL budget {fp['ompl_budget']:g} s" if fp.get("ompl_budget") is not None else ""))
    return lines


def _pvm_text(fp: dict) -> str:
    """"; PVM arithmetic: lanes" from the fingerprint's settings (nothing for an older manifest)."""
    values = sorted({v["pvm_arithmetic"] for v in fp.get("settings", {}).values() if "pvm_arithmetic" in v})
    return f"; PVM arithmetic: {', '.join(values)}" if values else ""


def _connection_lines(reports, swept: list[str]) -> list[str]:
    """The section on connecting the trees (issue 13): raw within tolerance, tree distance and raw errors."""
    lines = ["## Connecting the trees: raw paths", "",
             "How close the trees came: the raw path is the connected, unsmoothed, unrefined one. *Raw within tol.* "
             "counts raw paths whose final tip position and angle errors are within the scenario's tolerances "
             "and whose final satellite angle is inside the goal's range (*Sat. angle in range* counts the "
             "latter alone). Medians over the runs; the distance between the trees is that of Eq. 21 (for RRT "
             "PVM Eq. 35's D).", ""]
    header = ["Scenario", "Planner", *swept, "Iterations", "Raw within tol.", "Sat. angle in range",
              "Distance between trees (median)", "Raw pos. err. median (m)", "max", "Raw orient. err. median (rad)",
              "Search time median (s)"]
    rows = []
    for (scenario, planner, it, grid), c in connection(reports).items():
        rows.append([scenario_title(scenario), _label(planner), *grid_cells(grid, swept), f"{it:,}",
                     f"{c['raw_within']}/{c['runs']}",
                     f"{c['raw_sat_in_range']}/{c['runs']}", _f(c["tree_distance_median"]),
                     _f(c["position_median"]), _f(c["position"].max if c["position"] else None),
                     _f(c["angle_median"]), _f(c["search_time_median"], 2)])
    return lines + _table(header, rows) + [""]


def render_markdown(reports, provenance: dict | None = None) -> str:
    """tables.md of a campaign: provenance, the paper's tables per scenario, the peer and sweep
    studies (where the campaign has them), speed, errors through the pipeline, cost."""
    provenance = provenance or {}
    swept = swept_keys(reports)
    lines = ["# spacerrt bench: results campaign (paper Section 4)", ""]
    lines += _provenance_lines(provenance)
    lines += ["", f"{len(reports)} run reports. Errors are those of the raw trajectory (connected, unsmoothed: "
              "`report.raw`), as in the paper's tables. *Search time* is `search_time_s` (PEPs + tree search, "
              "the paper's computing time); *plan time* is `plan_time_s` (+ connection and smoothing). "
              "*Raw within tol.* counts runs whose raw errors are within the scenario's tolerances and whose raw "
              "final satellite angle is inside the goal's range (the paper's "
              "proper trajectories were unsmoothed; the raw path's collision status is not in the report); "
              "*Proper* counts `report.success` (the delivered trajectory - smoothed, and refined where a "
              "refinement step ran - collision-free with final tip errors within the tolerances). For RRT PVM "
              "the distance column is the Cartesian D of Eq. 35 (m + rad), for the BiRRT planners the Eq. 21 "
              "distance between the trees, for OMPL's planners the goal distance of the path's end (below 1 "
              "inside the goal region)."
              + (f" Swept settings ({', '.join(swept)}) are columns of every table." if swept else ""), ""]
    cells = aggregate(reports)
    for scenario in sorted({k[0] for k in cells}):
        lines += _scenario_section(reports, cells, scenario, swept)
    lines += peer_section(reports) + sweep_section(reports)
    lines += _performance_section(reports, swept) + _pipeline_section(reports, swept)
    lines += _connection_lines(reports, swept)
    lines += _cost_section(reports, swept, provenance.get("estimate_workers") or 1)
    return "\n".join(lines)


def _scenario_section(reports, cells, scenario: str, swept: list[str]) -> list[str]:
    lines = [f"## {scenario_title(scenario)}", ""]
    for planner in sorted({k[1] for k in cells if k[0] == scenario}, key=planner_rank):
        table = PAPER_TABLE.get((scenario, planner))
        lines += [f"### {_label(planner)}" + (f" (paper Table {table})" if table else ""), ""]
        header = [*swept, "Iterations", "Nodes (mean)", "Distance between trees (mean)",
                  "Tip pos. err. min (m)", "mean", "max", "Tip orient. err. min (rad)", "mean", "max",
                  "Search time min (s)", "mean", "max", "Plan time mean (s)", "Raw within tol.", "Proper"]
        rows = []
        for (sc, p, it, grid), c in cells.items():
            if sc == scenario and p == planner:
                rows.append([*grid_cells(grid, swept), f"{it:,}", _f(c["nodes_mean"], 0),
                             _f(c["tree_distance_mean"]), *_s(c["position"]), *_s(c["angle"]),
                             *_s(c["search_time"], 2), _f(c["plan_time_mean"], 2), f"{c['raw_within']}/{c['runs']}",
                             f"{c['proper']}/{c['runs']}"])
        lines += _table(header, rows) + [""]

    comp = paper_comparison(reports)[scenario]
    table = PAPER_SUMMARY_TABLE.get(scenario)
    lines += [f"### All planners at {comp['iterations']:,} iterations"
              + (f" (paper Table {table})" if table else "") + ", with the paper's figures", ""]
    if comp["iterations"] != PAPER_ITERATIONS:
        lines += [f"(The campaign has no {PAPER_ITERATIONS:,}-iteration runs; the paper's figures are for "
                  f"{PAPER_ITERATIONS:,}.)", ""]
    header = ["Planner", *swept, "Nodes (mean)", "Tip pos. err. mean (m)", "paper", "Tip orient. err. mean (rad)",
              "paper", "Search time mean (s)", "Raw within tol.", "paper (proper)", "Proper"]
    rows = []
    for (planner, grid), row in sorted(comp["rows"].items(), key=lambda kv: planner_rank(kv[0][0])):
        c, ref = row["cells"], row["paper"]
        rows.append([_label(planner), *grid_cells(grid, swept), _f(c["nodes_mean"], 0),
                     _f(c["position"].mean if c["position"] else None), _f(ref.get("position_mean_m")),
                     _f(c["angle"].mean if c["angle"] else None), _f(ref.get("angle_mean_rad")),
                     _f(c["search_time"].mean if c["search_time"] else None, 2),
                     f"{c['raw_within']}/{c['runs']}",
                     f"{ref['proper']}/{PAPER_RUNS}" if "proper" in ref else "–", f"{c['proper']}/{c['runs']}"])
    return lines + _table(header, rows) + [""]


def _performance_section(reports, swept: list[str]) -> list[str]:
    lines = ["## Planner performance", "",
             "Mean `us_per_iteration` (search time / iterations, PEPs included) of each of the paper's planners in "
             "this campaign, and the ratio of the mean search times BiRRT PVM / BiRRT torque permutation. The paper: "
             f"BiRRT PVM 52.46 % faster than torque permutation (Scenario A, {PAPER_ITERATIONS:,} iterations, "
             "Matlab). (OMPL's runs end at a time budget, not an iteration count: their speed is the peer table's "
             "propagations per second.)", ""]
    perf = performance(reports)
    planners = sorted({p for row in perf.values() for p in row["us_per_iteration"]}, key=planner_rank)
    header = ["Scenario", *swept, "Iterations"] + [f"{_label(p)} (us/it)" for p in planners] + [
        "PVM / torque time", "PVM faster by", "paper"]
    rows = []
    for (scenario, it, grid), row in perf.items():
        paper = PAPER_PVM_FASTER_PCT.get(scenario) if it == PAPER_ITERATIONS else None
        rows.append([scenario_title(scenario), *grid_cells(grid, swept), f"{it:,}"]
                    + [_f(row["us_per_iteration"].get(p), 1) for p in planners]
                    + [_f(row["pvm_over_torque"], 3),
                       "–" if row["pvm_faster_pct"] is None else f"{row['pvm_faster_pct']:.2f} %",
                       "–" if paper is None else f"{paper:.2f} %"])
    return lines + _table(header, rows) + [""]


def _pipeline_section(reports, swept: list[str]) -> list[str]:
    lines = ["## Errors through the pipeline: raw -> smoothed -> final", "",
             "Mean tip position (m) / orientation (rad) errors of the connected path (raw), after shortcutting "
             "(smoothed) and of the delivered, timed trajectory (final; refined where a refinement step ran). "
             "*Raw within tol.* counts raw errors inside the scenario's tolerances, the final satellite angle "
             "inside its range (for a spatial scenario: the tilt within its bound).", ""]
    header = ["Scenario", "Planner", *swept, "Iterations", "Raw pos.", "Raw orient.", "Smoothed pos.",
              "Smoothed orient.", "Final pos.", "Final orient.", "Raw within tol.", "Collision-free", "Proper",
              "Refined", "Refinement time mean (s)"]
    rows = []
    for (scenario, planner, it, grid), r in pipeline(reports).items():
        rows.append([scenario_title(scenario), _label(planner), *grid_cells(grid, swept), f"{it:,}",
                     _f(r["raw_position_mean"]), _f(r["raw_angle_mean"]), _f(r["smoothed_position_mean"]),
                     _f(r["smoothed_angle_mean"]), _f(r["final_position_mean"]), _f(r["final_angle_mean"]),
                     f"{r['raw_within']}/{r['runs']}", f"{r['collision_free']}/{r['runs']}",
                     f"{r['proper']}/{r['runs']}", f"{r['refined']}/{r['runs']}", _f(r["refinement_time_mean"], 2)])
    return lines + _table(header, rows) + [""]


def _cost_section(reports, swept: list[str], workers: int) -> list[str]:
    lines = ["## Cost per run and an estimate of the default campaign", "",
             "Mean seconds per run: search, post-processing (connection, smoothing, timing), verification on the "
             "full equations, and the run's wall time in its worker.", ""]
    header = ["Scenario", "Planner", *swept, "Iterations", "Search (s)", "Post-processing (s)", "Verification (s)",
              "Run wall time (s)"]
    rows = []
    for (scenario, planner, it, grid), rs in groups(reports).items():
        rows.append([scenario_title(scenario), _label(planner), *grid_cells(grid, swept), f"{it:,}",
                     _f(mean(r.search_time_s for r in rs), 2), _f(mean(r.postprocess_time_s for r in rs), 2),
                     _f(mean(r.verify_time_s for r in rs), 2),
                     _f(mean(r.run.wall_time_s if r.run else None for r in rs), 2)])
    lines += _table(header, rows) + [""]
    est = estimate_campaign(reports, workers=workers)
    if not est["pairs"]:
        return lines
    its = ", ".join(f"{n:,}" for n in est["iterations"])
    max_measured = max(int(r.iterations) for r in reports)
    lines += [f"Estimate for {est['runs']} runs x iterations {its} of the measured scenario/planner pairs (the "
              "default campaign; the paper's planners only): tree-search time (without PEPs) extrapolated as c N^p "
              f"from the largest measured iteration count ({max_measured:,}), p the local exponent between the two "
              "largest counts (at least 1), plus the measured other costs per run (PEPs, smoothing, verification). "
              "An extrapolation from runs that shared the machine with each other: a rough figure, the rougher the "
              "further it reaches.", ""]
    header = ["Scenario", "Planner", "p", "Other per run (s)"] + [f"Run at {n:,} (s)" for n in est["iterations"]] + [
        "Total (s)"]
    rows = [[scenario_title(sc), _label(p), _f(e["exponent"], 2), _f(e["overhead_s"], 2)]
            + [_f(e["run_s"][n], 1) for n in est["iterations"]] + [_f(e["seconds"], 0)]
            for (sc, p), e in est["pairs"].items()]
    lines += _table(header, rows) + [""]
    return lines + [f"Total {est['cpu_seconds'] / 60:.1f} worker-minutes: about **{est['wall_seconds'] / 60:.1f} min** "
                    f"wall time on {workers} worker(s).", ""]


def write_results_csv(reports, path: Path) -> Path:
    """One row per run, every report field (dotted keys for nested fields, lists as JSON)."""
    rows = [flatten(r.as_dict()) for r in reports]
    columns: dict[str, None] = {}
    for row in rows:
        columns.update(dict.fromkeys(row))
    text = io.StringIO()
    w = csv.DictWriter(text, fieldnames=list(columns), restval="")
    w.writeheader()
    w.writerows(rows)
    return write_text_atomic(path, text.getvalue())


def write_tables(out: Path, *, command: str | None = None, plots: bool = True) -> dict:
    """results.csv, tables.md and the campaign plots of a campaign folder, from its run files."""
    out = Path(out)
    reports = load_reports(out)
    if not reports:
        raise CampaignError(f"{out}: no finished runs (runs/<scenario>/<planner>/<iterations>/seed-<s>.json)")
    manifest = read_manifest(out) or {}
    sessions = manifest.get("sessions", [])
    provenance = {"sessions": sessions, "fingerprint": manifest.get("fingerprint"),
                  "estimate_workers": os.cpu_count() or 1,
                  "tables": {"command": command, "date": now(), "git_commit": git_commit(),
                             "machine": machine_info()}}
    csv_path = write_results_csv(reports, out / "results.csv")
    md = write_text_atomic(out / "tables.md", render_markdown(reports, provenance))
    figures = []
    if plots:
        from ..plots.campaign import write_campaign_plots  # matplotlib only when plots are written
        figures = write_campaign_plots(reports, out / "plots")
    return {"reports": len(reports), "csv": csv_path, "tables": md, "plots": figures}
