"""planner.campaign.tables: the provenance lines of tables.md (sessions, backends, the fingerprint), its
notes for campaigns without the paper's iteration count, swept columns, the cost estimate (worked out
by hand), results.csv (the union of every report's fields) and write_tables on a folder of run files.
(The paper tables' cells, the performance and connection rows are in test_runner.py.)"""
from __future__ import annotations

import csv
import json

import pytest
from campaign_reports import report, report_dict

from planner.campaign.config import CampaignError
from planner.campaign.manifest import CAMPAIGN_FORMAT, MANIFEST
from planner.campaign.tables import render_markdown, write_results_csv, write_tables

PROVENANCE = {
    "sessions": [
        {"command": "spacerrt bench --quick", "started": "T0", "finished": "T1", "status": "complete", "computed": 4,
         "skipped": 1, "failed": 0, "wall_time_s": 12.34, "config": {"workers": 2}, "git_commit": "abc123",
         "machine": {"platform": "Linux-x", "cpu_count": 8, "python": "3.11.9", "hostname": "box"}},
        {"argv": ["spacerrt", "bench", "--out", "my dir"], "status": "interrupted",
         "backend": {"kind": "dask", "target": "tcp://h:8786", "workers": 3, "hosts": ["a", "b", None]}},
    ],
    "tables": {"date": "D", "command": "spacerrt bench --tables-only", "git_commit": None,
               "machine": {"platform": "Linux-y", "cpu_count": 2}},
    "fingerprint": {"robots": {"cbk": "0123456789abcdef" * 4}, "scenarios": {"scenario-a": "fedcba9876543210" * 4},
                    "overrides": ["dt=0.4"], "smooth": False, "grid_keys": ["dt", "gu"], "ompl_budget": 2.5},
}


def test_provenance_lists_each_session_its_backend_and_the_fingerprint():
    lines = render_markdown([report()], PROVENANCE).splitlines()
    assert "- Campaign session 1: `spacerrt bench --quick`" in lines
    assert ("  - started T0, finished T1, status complete; 4 runs computed, 1 already present, 0 failed; wall time "
            "12.3 s on 2 worker(s)") in lines
    assert "  - machine: Linux-x, 8 CPUs, Python 3.11.9, host box; git commit abc123" in lines
    assert "- Campaign session 2: `spacerrt bench --out 'my dir'`" in lines          # argv, shell-quoted
    assert ("  - started None, finished None, status interrupted; 0 runs computed, 0 already present, 0 failed; "
            "wall time – s on Dask tcp://h:8786 (3 workers on a, b)") in lines
    assert "- Tables written D by `spacerrt bench --tables-only` (git commit unknown, Linux-y, 2 CPUs)" in lines
    assert ("- Robot files (sha256): cbk 0123456789ab; scenario files: scenario-a fedcba987654; setting overrides: "
            "['dt=0.4']; smoothing off; swept settings: dt, gu; OMPL budget 2.5 s") in lines
    # A manifest with the runs' settings names their PVM arithmetic (an older one cannot).
    with_settings = {**PROVENANCE, "fingerprint": {**PROVENANCE["fingerprint"], "settings": {
        "scenario-a": {"pvm_arithmetic": "lanes"}, "scenario-b": {"pvm_arithmetic": "scalar"}}}}
    assert any("setting overrides: ['dt=0.4']; PVM arithmetic: lanes, scalar; smoothing off" in line
               for line in render_markdown([report()], with_settings).splitlines())


def test_without_provenance_the_tables_start_with_the_count_of_reports():
    lines = render_markdown([report(), report(seed=2)]).splitlines()
    assert lines[0] == "# spacerrt bench: results campaign (paper Section 4)"
    assert lines[1] == "" and lines[2] == "" and lines[3].startswith("2 run reports. Errors are those of the raw")
    assert not any(line.startswith("- ") for line in lines[:4])


def test_a_campaign_without_75000_iterations_says_so_beside_the_papers_figures():
    md = render_markdown([report(iterations=3000)])
    assert "### All planners at 3,000 iterations (paper Table VI), with the paper's figures" in md
    assert "(The campaign has no 75,000-iteration runs; the paper's figures are for 75,000.)" in md
    assert "no 75,000-iteration runs" not in render_markdown([report(iterations=75000)])


def test_swept_settings_become_columns_of_the_tables():
    runs = [report(seed=s, run={"wall_time_s": 2.0, "verify": False, "pid": 1, "grid": {"dt": dt}})
            for s, dt in ((1, 0.2), (2, 0.4))]
    md = render_markdown(runs)
    assert "Swept settings (dt) are columns of every table." in md
    assert "| dt | Iterations | Nodes (mean) |" in md
    assert "| 0.2 | 1,000 | 100 |" in md and "| 0.4 | 1,000 | 100 |" in md


def test_the_cost_estimate_extrapolates_the_measured_runs():
    # 1 s of tree search at 1,000 iterations: 1e-3 s per iteration (p = 1), plus 2 - 1 = 1 s of other work;
    # 20 runs x (10 + 1 + 25 + 1 + 75 + 1) s = 2,260 s = 37.7 min, over 4 workers 9.4 min.
    md = render_markdown([report()], {"estimate_workers": 4})
    lines = md.splitlines()
    assert "| Scenario A | BiRRT PVM | 1.00 | 1.00 | 11.0 | 26.0 | 76.0 | 2260 |" in lines
    assert "Total 37.7 worker-minutes: about **9.4 min** wall time on 4 worker(s)." in lines


def test_without_a_paper_planner_there_is_no_estimate():
    md = render_markdown([report(planner="ompl-rrt")])
    assert "## Cost per run and an estimate of the default campaign" in md
    assert "| Scenario A | OMPL RRT | 1,000 | 1.00 | 0.50 | 0.00 | 2.00 |" in md
    assert "worker-minutes" not in md and "Estimate for" not in md


def test_results_csv_has_the_union_of_every_reports_fields(tmp_path):
    plain = report(seed=1)
    ompl = report(seed=2, planner="ompl-rrt", search={"propagations": 7, "propagations_per_s": 70.0,
                                                      "time_to_solution_s": None})
    path = write_results_csv([plain, ompl], tmp_path / "results.csv")
    with open(path, newline="") as fh:
        reader = csv.DictReader(fh)
        header, rows = reader.fieldnames, list(reader)
    assert header.index("search.propagations") > header.index("run.pid")     # fields of later rows go last
    assert len(header) == len(set(header)) and header[:3] == ["scenario", "scenario_file", "planner"]
    assert rows[0]["search.propagations"] == "" and rows[1]["search.propagations"] == "7"
    assert rows[1]["search.time_to_solution_s"] == "" and rows[1]["planner"] == "ompl-rrt"
    assert rows[0]["nodes_per_tree"] == "[50, 50]" and rows[0]["raw.tip_position_error_m"] == "0.01"
    assert rows[0]["search"] == "" and "search" in header        # the first report's search is None


def test_write_tables_refuses_a_folder_without_runs(tmp_path):
    with pytest.raises(CampaignError, match=r"no finished runs \(runs/<scenario>/<planner>/<iterations>/seed-<s>"):
        write_tables(tmp_path)


def test_write_tables_writes_the_csv_and_the_tables_from_the_run_files(tmp_path):
    for seed in (1, 2):
        data = report_dict(seed=seed)
        path = tmp_path / "runs" / "scenario-a" / "birrt-pvm" / "1000" / f"seed-{seed}.json"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(data))
    (tmp_path / MANIFEST).write_text(json.dumps({"format": CAMPAIGN_FORMAT,
                                                 "sessions": [{"command": "spacerrt bench first"}]}))
    written = write_tables(tmp_path, command="spacerrt bench --tables-only", plots=False)
    assert written == {"reports": 2, "csv": tmp_path / "results.csv", "tables": tmp_path / "tables.md", "plots": []}
    md = written["tables"].read_text()
    assert "- Campaign session 1: `spacerrt bench first`" in md and "by `spacerrt bench --tables-only`" in md
    with open(written["csv"], newline="") as fh:
        assert [row["seed"] for row in csv.DictReader(fh)] == ["1", "2"]
    assert not (tmp_path / "plots").exists()
