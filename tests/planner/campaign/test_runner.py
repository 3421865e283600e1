"""planner.campaign (aggregate, tables, runner) / planner.plots.campaign / spacerrt bench.

Aggregation is checked on hand-made reports with known answers; the campaign machinery (resume,
results.csv, the command line) on tiny real campaigns of Scenario A (a few hundred iterations,
no verification, short smoothing)."""
from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import pytest

from planner.campaign import aggregate as tables_aggregate
from planner.campaign import config as cc
from planner.campaign import runner as cp
from planner.campaign import tables
from planner.cli import main
from planner.numerics import numerics_identity
from planner.report import PlanReport

ROOT = Path(__file__).resolve().parents[3]
SCENARIO_A = ROOT / "params" / "scenarios" / "scenario_a.toml"
TINY = dict(planners=("birrt-pvm", "rrt-pvm"), iterations=(150,), runs=2, workers=1, verify=False, refine=False,
            overrides=("smooth_sweeps=2",))


# --------------------------------------------------------------------------------------------
# Hand-made reports.

def _template() -> dict:
    """A complete report of made-up values (PlanReport's every field), for fake() to edit."""
    errors = {"tip_position_error_m": 0.0, "tip_angle_error_rad": 0.0, "final_satellite_angle_rad": 0.0}
    return {"scenario": "scenario-a", "scenario_file": "scenario_a.toml", "planner": "birrt-pvm", "seed": 1,
            "iterations": 1000, "status": "proper", "success": True, "nodes": 100, "nodes_per_tree": [50, 50],
            "peps": 10, "pep_summary": {"count": 10, "angles_sampled": 5, "angles_with_peps": 5,
                                        "sat_angle_range_rad": [0.0, 0.1], "seconds": 0.0},
            "tree_distance": 0.5, "connection_offset_rad": [0.0, 0.0, 0.0], "connection": {"candidates": 1},
            "raw": dict(errors), "smoothed": dict(errors), "final": dict(errors), "refined": False,
            "refinement": {"enabled": False, "delivered": False}, "smoothing": {"enabled": True, "accepted_moves": 0,
                                                                                 "points": 200, "rounding_sweeps": 0},
            "collision_free": True, "search_margin_m": 0.023, "min_clearance_m": "inf", "max_torque_fraction": 0.5,
            "timing": {"torque_limited_rounds": 1, "max_torque_fraction_uniform": 0.5}, "plan_time_s": 1.5,
            "search_time_s": 1.0, "us_per_iteration": 1000.0, "postprocess_time_s": 0.5, "verify_time_s": 0.0,
            "extension_attempts": 0, "extensions_rejected": 0, "connections_repeated": 0, "connections_stalled": 0,
            "verification": {"success": False, "message": "skipped"},
            "tolerances": {"position_m": 0.05, "angle_rad": 0.0872665}, "duration_s": 30.0, "model_hash": "0",
            "settings": {"dt": 0.3, "planner": "birrt-pvm"}, "run": {"wall_time_s": 2.0, "verify": False, "pid": 1}}


def fake(scenario="scenario-a", planner="birrt-pvm", iterations=1000, seed=1, pos=0.01, ang=0.02, success=True,
         search=1.0, nodes=100, distance=0.5, **extra) -> PlanReport:
    r = _template()
    r.update({"scenario": scenario, "planner": planner, "iterations": iterations, "seed": seed, "success": success,
              "nodes": nodes, "nodes_per_tree": [nodes // 2, nodes - nodes // 2], "tree_distance": distance,
              "raw": {"tip_position_error_m": pos, "tip_angle_error_rad": ang, "final_satellite_angle_rad": 0.1},
              "smoothed": {"tip_position_error_m": pos * 2, "tip_angle_error_rad": ang * 2,
                           "final_satellite_angle_rad": 0.1},
              "final": {"tip_position_error_m": pos * 3, "tip_angle_error_rad": ang * 3,
                        "final_satellite_angle_rad": 0.1},
              "plan_time_s": search + 0.5, "search_time_s": search, "us_per_iteration": search / iterations * 1e6,
              "settings": {"dt": 0.3, "planner": planner},
              "run": {"wall_time_s": search + 1.0, "verify": False, "pid": 1, "numerics": numerics_identity()}})
    r.update(extra)
    return PlanReport.from_dict(r)


def test_aggregate_gives_min_mean_max_and_proper_counts():
    reports = [fake(seed=1, pos=0.01, ang=0.03, success=True, search=1.0, nodes=100, distance=0.2),
               fake(seed=2, pos=0.04, ang=0.01, success=False, search=3.0, nodes=200, distance=0.4),
               fake(seed=3, pos=0.07, ang=0.05, success=True, search=2.0, nodes=300, distance=0.9),
               fake(planner="rrt-pvm", seed=1, pos=0.5, ang=0.5, success=False),
               fake(iterations=3000, seed=1, pos=0.002, success=True)]
    cells = tables_aggregate.aggregate(reports)
    assert set(cells) == {("scenario-a", "birrt-pvm", 1000, ()), ("scenario-a", "rrt-pvm", 1000, ()),
                          ("scenario-a", "birrt-pvm", 3000, ())}
    c = cells[("scenario-a", "birrt-pvm", 1000, ())]
    assert c["runs"] == 3 and c["proper"] == 2
    assert c["raw_within"] == 2             # 0.07 m is outside the 0.05 m tolerance
    assert c["nodes_mean"] == pytest.approx(200.0)
    assert c["tree_distance_mean"] == pytest.approx(0.5)
    assert (c["position"].min, c["position"].mean, c["position"].max) == pytest.approx((0.01, 0.04, 0.07))
    assert (c["angle"].min, c["angle"].mean, c["angle"].max) == pytest.approx((0.01, 0.03, 0.05))
    assert (c["search_time"].min, c["search_time"].mean, c["search_time"].max) == pytest.approx((1.0, 2.0, 3.0))
    assert c["plan_time_mean"] == pytest.approx(2.5)
    assert cells[("scenario-a", "rrt-pvm", 1000, ())]["proper"] == 0
    assert cells[("scenario-a", "birrt-pvm", 3000, ())]["position"].mean == pytest.approx(0.002)


def test_raw_errors_not_final_ones_fill_the_tables():
    c = tables_aggregate.aggregate([fake(pos=0.01, ang=0.02)])[("scenario-a", "birrt-pvm", 1000, ())]
    assert c["position"].mean == pytest.approx(0.01)      # final is 0.03 in fake()
    assert c["angle"].mean == pytest.approx(0.02)


def test_performance_ratio_of_pvm_to_torque():
    reports = [fake(planner="birrt-pvm", seed=s, search=t, iterations=75000) for s, t in ((1, 1.0), (2, 3.0))]
    reports += [fake(planner="birrt-torque", seed=s, search=t, iterations=75000) for s, t in ((1, 5.0), (2, 3.0))]
    reports += [fake(planner="rrt-pvm", seed=1, search=0.75, iterations=75000)]
    perf = tables_aggregate.performance(reports)
    row = perf[("scenario-a", 75000, ())]
    assert row["pvm_over_torque"] == pytest.approx(0.5)
    assert row["pvm_faster_pct"] == pytest.approx(50.0)
    assert row["us_per_iteration"]["birrt-pvm"] == pytest.approx(2.0 / 75000 * 1e6)
    assert row["us_per_iteration"]["rrt-pvm"] == pytest.approx(10.0)
    # Without torque-permutation runs there is no ratio.
    assert tables_aggregate.performance(reports[:2])[("scenario-a", 75000, ())]["pvm_over_torque"] is None
    md = tables.render_markdown(reports)
    line = next(l for l in md.splitlines() if l.startswith("| Scenario A | 75,000 |"))
    assert "0.500" in line and "50.00 %" in line and "52.46 %" in line      # ours and the paper's


def test_pipeline_reads_refinement_keys_when_present():
    reports = [fake(seed=1, pos=0.1, ang=0.2), fake(seed=2, pos=0.01, ang=0.02, refined=True,
                                                    refinement={"enabled": True, "delivered": True, "time_s": 4.0})]
    row = tables_aggregate.pipeline(reports)[("scenario-a", "birrt-pvm", 1000, ())]
    assert row["raw_position_mean"] == pytest.approx(0.055)
    assert row["smoothed_position_mean"] == pytest.approx(0.11)
    assert row["final_angle_mean"] == pytest.approx(0.33)
    assert row["refined"] == 1
    assert row["refinement_time_mean"] == pytest.approx(4.0)
    assert row["raw_within"] == 1                   # 0.01 m / 0.02 rad inside 0.05 m / 5 deg; 0.1 m is not
    cells = tables_aggregate.pipeline([fake()])
    assert math.isnan(cells[("scenario-a", "birrt-pvm", 1000, ())]["refinement_time_mean"])


def test_raw_within_tolerance_asks_for_the_final_satellite_angle_in_its_range_too():
    inside = {"position_m": 0.05, "angle_rad": 0.0872665, "sat_angle_range_rad": [-0.2, 0.2]}
    outside = dict(inside, sat_angle_range_rad=[0.15, 0.3])      # fake()'s raw final satellite angle is 0.1
    reports = [fake(seed=1, tolerances=inside), fake(seed=2, tolerances=outside),
               fake(seed=3, pos=0.07, tolerances=inside),
               fake(seed=4)]                 # a report without the range (written before it was recorded)
    key = ("scenario-a", "birrt-pvm", 1000, ())
    c = tables_aggregate.connection(reports)[key]
    assert c["runs"] == 4 and c["raw_within"] == 2 and c["raw_sat_in_range"] == 3
    assert tables_aggregate.aggregate(reports)[key]["raw_within"] == 2
    assert tables_aggregate.pipeline(reports)[key]["raw_within"] == 2


def test_connection_medians_and_their_table():
    reports = [fake(seed=s, pos=p, ang=a, distance=d, search=t)
               for s, p, a, d, t in ((1, 0.01, 0.03, 0.2, 1.0), (2, 0.09, 0.01, 0.4, 3.0), (3, 0.02, 0.05, 0.9, 2.0))]
    reports.append(fake(planner="rrt-pvm", pos=0.3, distance=1.5))
    c = tables_aggregate.connection(reports)[("scenario-a", "birrt-pvm", 1000, ())]
    assert (c["tree_distance_median"], c["position_median"], c["angle_median"]) == pytest.approx((0.4, 0.02, 0.03))
    assert c["position"].max == pytest.approx(0.09) and c["search_time_median"] == pytest.approx(2.0)
    assert c["raw_within"] == 2
    md = tables.render_markdown(reports)
    section = md[md.index("## Connecting the trees"):]
    row = next(l for l in section.splitlines() if l.startswith("| Scenario A | BiRRT PVM | 1,000 |"))
    cells = [x.strip() for x in row.strip("|").split("|")]
    assert cells[3:] == ["2/3", "3/3", "0.4000", "0.0200", "0.0900", "0.0300", "2.00"]
    assert "| Scenario A | RRT PVM | 1,000 | 0/1 |" in section


def test_paper_table_layout_and_reference_figures():
    reports = [fake(seed=s, iterations=n, pos=0.01 * s) for s in (1, 2) for n in (10000, 75000)]
    reports += [fake(planner="rrt-pvm", seed=1, iterations=75000, pos=0.2)]
    md = tables.render_markdown(reports)
    assert "### BiRRT PVM (paper Table III)" in md and "### RRT PVM (paper Table V)" in md
    assert "(paper Table VI)" in md
    row = next(l for l in md.splitlines() if l.startswith("| 10,000 |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[3:6] == ["0.0100", "0.0150", "0.0200"]      # tip position error min / mean / max
    assert cells[-2:] == ["2/2", "2/2"]                       # raw within tolerances, proper
    summary = next(l for l in md.splitlines() if l.startswith("| BiRRT PVM |"))
    assert "0.0172" in summary and "0.0248" in summary       # the paper's figures beside ours
    assert "| RRT PVM |" in md and "0.0460" in md


def test_estimate_recovers_a_power_law():
    reports = [fake(planner="birrt-pvm", iterations=n, search=1e-5 * n ** 1.2, seed=1) for n in (1000, 3000)]
    est = tables_aggregate.estimate_campaign(reports, iterations=(10000,), runs=2, workers=2)
    e = est["pairs"][("scenario-a", "birrt-pvm")]
    assert e["exponent"] == pytest.approx(1.2)
    assert e["overhead_s"] == pytest.approx(1.0)
    assert e["run_s"][10000] == pytest.approx(1e-5 * 10000 ** 1.2 + 1.0)
    assert est["wall_seconds"] == pytest.approx(est["cpu_seconds"] / 2) == pytest.approx(e["run_s"][10000])


def test_flatten_uses_dotted_keys_and_json_lists():
    flat = tables_aggregate.flatten({"a": 1, "b": {"c": 2.5, "d": {"e": "x"}}, "f": [1, 2], "g": {}, "h": None})
    assert flat == {"a": 1, "b.c": 2.5, "b.d.e": "x", "f": "[1, 2]", "g": "{}", "h": None}


def test_grid_and_bad_configs():
    config = cc.CampaignConfig((str(SCENARIO_A),), planners=("rrt-pvm",), iterations=(10, 20), runs=3, seed_base=5)
    grid = cc.run_grid(config, cc.load_scenarios(config))
    assert [(s.iterations, s.seed) for s in grid] == [(10, 5), (10, 6), (10, 7), (20, 5), (20, 6), (20, 7)]
    assert cc.run_path(Path("o"), grid[0]) == Path("o/runs/scenario-a/rrt-pvm/10/seed-5.json")
    for bad in (dict(planners=("rrt",)), dict(iterations=(0,)), dict(runs=0), dict(workers=0), dict(seed_base=-1),
                dict(planners=()), dict(iterations=(10, 10))):
        with pytest.raises(cc.CampaignError):
            cc.CampaignConfig((str(SCENARIO_A),), **bad).check()


# --------------------------------------------------------------------------------------------
# A tiny real campaign, shared by the tests below.

@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench") / "campaign"
    config = cc.CampaignConfig((str(SCENARIO_A),), **TINY)
    summary = cp.run_campaign(config, out, command="test", progress=False, log=lambda *_: None)
    return config, out, summary


def test_campaign_writes_one_report_per_run(tiny):
    config, out, summary = tiny
    assert summary.total == 4 and summary.skipped == 0 and len(summary.computed) == 4 and not summary.failed
    files = cc.finished_runs(out)
    assert [f.relative_to(out).as_posix() for f in files] == [
        f"runs/scenario-a/{p}/150/seed-{s}.json" for p in ("birrt-pvm", "rrt-pvm") for s in (1, 2)]
    for f in files:
        r = json.loads(f.read_text())
        p, it, seed = f.parts[-3], int(f.parts[-2]), int(f.stem.split("-")[1])
        assert (r["planner"], r["iterations"], r["seed"], r["scenario"]) == (p, it, seed, "scenario-a")
        assert r["run"]["verify"] is False and r["settings"]["smooth_sweeps"] == 2
        assert r["verification"]["message"] == "skipped" and not r["refined"]
        assert r["smoothing"]["enabled"] is True
        assert r["nodes"] > 1 and "raw" in r and "final" in r
    manifest = json.loads((out / "campaign.json").read_text())
    assert manifest["fingerprint"]["overrides"] == ["smooth_sweeps=2"]
    assert manifest["sessions"][-1]["status"] == "complete" and manifest["sessions"][-1]["computed"] == 4
    # What computed the runs: this machine's numerics, in the folder's fingerprint and in each run.
    assert manifest["fingerprint"]["numerics"] == numerics_identity()
    assert manifest["sessions"][-1]["backend"]["numerics"] == numerics_identity()
    assert all(json.loads(f.read_text())["run"]["numerics"] == numerics_identity() for f in files)


def test_a_folder_of_runs_computed_with_other_numerics_is_refused_and_nothing_is_written(tiny, tmp_path):
    config, out0, _ = tiny
    out = tmp_path / "copy"
    import dataclasses
    import shutil
    shutil.copytree(out0, out)
    manifest = json.loads((out / "campaign.json").read_text())
    manifest["fingerprint"]["numerics"] = {**numerics_identity(), "blas": "openblas 0.3.31 Prescott"}
    (out / "campaign.json").write_text(json.dumps(manifest))
    before = {f: f.stat().st_mtime_ns for f in out.rglob("*") if f.is_file()}
    with pytest.raises(cc.CampaignError, match=r"this session would compute with other numerics than the runs in "
                                               r"this folder: blas .* \(the folder's: openblas 0.3.31 Prescott\)"):
        cp.run_campaign(dataclasses.replace(config, runs=3), out, command="test", progress=False, log=lambda *_: None)
    assert {f: f.stat().st_mtime_ns for f in out.rglob("*") if f.is_file()} == before
    # With nothing left to compute there is nothing to mix: the tables are written again.
    summary = cp.run_campaign(config, out, command="test", progress=False, log=lambda *_: None)
    assert summary.skipped == 4 and not summary.computed


def test_interrupted_campaign_resumes_only_the_missing_run(tiny, tmp_path):
    config, out0, _ = tiny
    out = tmp_path / "copy"
    import shutil
    shutil.copytree(out0, out)
    files = cc.finished_runs(out)
    before = {f: f.stat().st_mtime_ns for f in files}
    victim = out / "runs/scenario-a/birrt-pvm/150/seed-2.json"
    old = json.loads(victim.read_text())
    victim.unlink()
    # A half-written file of a killed campaign is not taken for a finished run.
    (victim.parent / ".seed-2.json.999.tmp").write_text("{")
    summary = cp.run_campaign(config, out, command="test", progress=False, log=lambda *_: None)
    assert [(s.planner, s.iterations, s.seed) for s in summary.computed] == [("birrt-pvm", 150, 2)]
    assert summary.skipped == 3
    for f, mtime in before.items():
        if f != victim:
            assert f.stat().st_mtime_ns == mtime, f"{f} was rewritten"
    new = json.loads(victim.read_text())
    for key in ("nodes", "tree_distance", "raw", "final", "success"):     # same seed, same result
        assert new[key] == old[key], key
    assert not list(out.glob("runs/**/.seed-*.tmp"))
    assert len(json.loads((out / "campaign.json").read_text())["sessions"]) == 2
    # Nothing left to do: a third session computes nothing.
    again = cp.run_campaign(config, out, command="test", progress=False, log=lambda *_: None)
    assert again.computed == [] and again.skipped == 4


def test_results_csv_has_one_row_per_run_with_flattened_fields(tiny):
    _, out, _ = tiny
    written = tables.write_tables(out, command="test", plots=False)
    with open(written["csv"], newline="") as fh:
        rows = list(csv.DictReader(fh))
    reports = [r.as_dict() for r in tables_aggregate.load_reports(out)]
    assert len(rows) == len(reports) == 4
    for row, r in zip(rows, reports):
        assert (row["planner"], int(row["seed"])) == (r["planner"], r["seed"])
        assert float(row["raw.tip_position_error_m"]) == r["raw"]["tip_position_error_m"]
        assert float(row["final.tip_angle_error_rad"]) == r["final"]["tip_angle_error_rad"]
        assert float(row["settings.dt"]) == r["settings"]["dt"]
        assert json.loads(row["nodes_per_tree"]) == r["nodes_per_tree"]
        assert row["run.verify"] == "False"
        assert set(row) >= set(tables_aggregate.flatten(r))
    md = written["tables"].read_text()
    assert "### BiRRT PVM (paper Table III)" in md and "### RRT PVM (paper Table V)" in md
    assert "`test`" in md and "git commit" in md and "CPUs" in md


def test_a_changed_setting_is_refused_and_nothing_is_written(tiny):
    config, out, _ = tiny
    before = {f: f.stat().st_mtime_ns for f in out.rglob("*") if f.is_file()}
    import dataclasses
    other = dataclasses.replace(config, overrides=("smooth_sweeps=3",))
    with pytest.raises(cc.CampaignError, match="made with smooth_sweeps = 2, this campaign's use 3"):
        cp.run_campaign(other, out, command="test", progress=False, log=lambda *_: None)
    with pytest.raises(cc.CampaignError, match="refine"):
        cp.run_campaign(dataclasses.replace(config, refine=True), out, command="test", progress=False,
                        log=lambda *_: None)
    assert {f: f.stat().st_mtime_ns for f in out.rglob("*") if f.is_file()} == before


def test_a_run_computed_with_other_numerics_is_reported_failed_and_not_written(tmp_path, monkeypatch):
    """A Dask worker that joined after the cluster was checked, on a machine of another kind: its
    run is not mixed into the folder (a restart computes it again)."""
    def runner_call(self, task):
        spec = task.spec
        report = fake(planner=spec.planner, iterations=spec.iterations, seed=spec.seed).as_dict()
        if spec.seed == 2:
            report["run"]["numerics"] = {**numerics_identity(), "libm": "glibc 2.36 sse2"}
            report["run"]["host"] = "late-joiner"
        return report

    monkeypatch.setattr(cp.Runner, "__call__", runner_call)
    config = cc.CampaignConfig((str(SCENARIO_A),), planners=("rrt-pvm",), iterations=(10,), runs=3, workers=1)
    summary = cp.run_campaign(config, tmp_path / "c", progress=False, log=lambda *_: None)
    assert [s.seed for s in summary.computed] == [1, 3]
    [(spec, message)] = summary.failed
    assert spec.seed == 2 and message == (f"computed on late-joiner with other numerics than the folder's runs: libm "
                                          f"glibc 2.36 sse2 (the folder's: {numerics_identity()['libm']}); not written "
                                          f"(docs/reproducibility.md)")
    assert not (tmp_path / "c/runs/scenario-a/rrt-pvm/10/seed-2.json").exists()


def test_a_failing_run_is_reported_and_left_for_a_restart(tmp_path, monkeypatch):
    def runner_call(self, task):
        spec = task.spec
        if spec.seed == 2:
            raise RuntimeError("boom")
        return fake(planner=spec.planner, iterations=spec.iterations, seed=spec.seed).as_dict()

    monkeypatch.setattr(cp.Runner, "__call__", runner_call)
    config = cc.CampaignConfig((str(SCENARIO_A),), planners=("rrt-pvm",), iterations=(10,), runs=3, workers=1)
    messages = []
    summary = cp.run_campaign(config, tmp_path / "c", progress=False, log=messages.append)
    assert [s.seed for s in summary.computed] == [1, 3]
    assert [s.seed for s, _ in summary.failed] == [2] and "boom" in summary.failed[0][1]
    assert any("FAILED" in m for m in messages)
    assert not (tmp_path / "c/runs/scenario-a/rrt-pvm/10/seed-2.json").exists()
    assert json.loads((tmp_path / "c/campaign.json").read_text())["sessions"][-1]["status"] == "failed runs"


# --------------------------------------------------------------------------------------------
# The command line.

@pytest.mark.slow
def test_cli_bench_in_worker_processes_then_tables_only(tmp_path, capsys):
    out = tmp_path / "cli"
    code = main(["bench", str(SCENARIO_A), "--planners", "rrt-pvm", "--iterations", "120", "--runs", "2",
                 "--workers", "2", "--no-verify", "--no-refine", "--set", "smooth_sweeps=1", "--out", str(out)])
    text = capsys.readouterr().out
    assert code == 0, text
    assert "2 runs computed" in text
    reports = tables_aggregate.load_reports(out)
    assert len({r.run.pid for r in reports}) >= 1 and all(r.planner == "rrt-pvm" for r in reports)
    md = (out / "tables.md").read_text()
    assert "--iterations 120 --runs 2 --seed-base 1 --workers 2" in md and "--no-refine" in md
    assert sorted(p.name for p in (out / "plots").iterdir()) == ["errors-scenario-a.png", "iterations-scenario-a.png"]
    (out / "tables.md").unlink()
    (out / "results.csv").unlink()
    assert main(["bench", "--tables-only", "--out", str(out), "--no-plots"]) == 0
    assert (out / "tables.md").is_file() and (out / "results.csv").is_file()
    assert "--tables-only" in (out / "tables.md").read_text()


BAD = {
    "unknown planner": (["--planners", "birrt-pvm,rrt"], "unknown planner 'rrt'"),
    "zero iterations": (["--iterations", "1000,0"], "--iterations"),
    "not a number": (["--iterations", "ten"], "--iterations"),
    "zero runs": (["--runs", "0"], "--runs"),
    "zero workers": (["--workers", "0"], "--workers"),
    "missing scenario": (["no/such/scenario.toml"], "scenario file not found"),
    "bad override": (["--set", "dt=-1"], "planner.dt"),
}


@pytest.mark.parametrize("case", BAD, ids=list(BAD))
def test_bad_input_exits_2_and_writes_nothing(tmp_path, capsys, case):
    extra, fragment = BAD[case]
    out = tmp_path / "never"
    args = ["bench", *([] if case == "missing scenario" else [str(SCENARIO_A)]), *extra, "--out", str(out)]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.startswith("spacerrt: error: ") and fragment in err, err
    assert not out.exists()


def test_tables_only_without_runs_exits_2(tmp_path, capsys):
    assert main(["bench", "--tables-only", "--out", str(tmp_path / "none")]) == 2
    (tmp_path / "empty").mkdir()
    assert main(["bench", "--tables-only", "--out", str(tmp_path / "empty")]) == 2
    assert "no finished runs" in capsys.readouterr().err
