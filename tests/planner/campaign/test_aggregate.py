"""planner.campaign.aggregate, on hand-made reports with answers worked out by hand: the number helpers
(non-finite values, JSON's "inf" strings), the order of groups and swept values, the tolerance and
satellite-angle tests (planar and spatial), the peer cells, the paper comparison's iteration count,
the cost estimate's edge cases and reading a campaign's run files.  (Min/mean/max cells, the
performance ratio, the pipeline and connection cells and a power-law estimate are in test_runner.py.)"""
from __future__ import annotations

import json
import math
from types import SimpleNamespace

import pytest
from campaign_reports import TEMPLATE, report, report_dict

from planner import registry
from planner.campaign import aggregate as ag
from planner.campaign.config import CampaignError
from planner.report import PlanReport
from planner.spatial.report import SPATIAL_REPORT_FORMAT, SpatialPlanReport


def spatial_dict(tilt=0.05, max_tilt=0.1, **changes) -> dict:
    errors = {"tip_position_error_m": 0.01, "tip_angle_error_rad": 0.02, "satellite_tilt_rad": tilt}
    data = report_dict(scenario="spatial-handle", format=SPATIAL_REPORT_FORMAT, raw=errors, smoothed=errors,
                       final=errors, raw_within_tolerance=True, allowed_collisions=[[0, 1]],
                       pep_summary={"attitudes_sampled": 4, "solutions": 2, "outside_limits": 0, "in_collision": 0,
                                    "seconds": 0.0, "consistent": True},
                       tolerances={"position_m": 0.05, "angle_rad": 0.1, "max_tilt_rad": max_tilt})
    data.update(changes)
    return data


def test_number_reads_json_numbers_and_the_strings_of_infinities():
    assert math.isnan(ag.number(None))
    assert ag.number("inf") == math.inf and ag.number("-inf") == -math.inf and ag.number(3) == 3.0


def test_stat_mean_and_median_use_only_the_finite_values():
    s = ag.stat([1.0, None, "inf", 3.0, math.nan, 2, "-inf"])
    assert (s.min, s.mean, s.max, s.n) == (1.0, 2.0, 3.0, 3)
    assert ag.stat([None, "inf", math.nan]) is None and ag.stat([]) is None
    assert math.isnan(ag.mean([None])) and ag.mean([1, 2, "inf"]) == 1.5
    assert ag.median([4.0, None, 1.0, 3.0, 10.0]) == 3.5                  # even count: the middle two's mean
    assert ag.median([5, "inf", 1, 2]) == 2 and math.isnan(ag.median(["-inf"]))


def test_scenario_title_names_the_papers_scenarios_and_leaves_others_alone():
    assert ag.scenario_title("scenario-a") == "Scenario A"
    assert ag.scenario_title("scenario-big-one") == "Scenario Big One"
    assert ag.scenario_title("spatial-handle") == "spatial-handle"


def test_planner_rank_follows_the_registry_and_unknown_planners_go_last():
    names = registry.planner_names()
    assert [ag.planner_rank(p) for p in names] == list(range(len(names)))
    assert ag.planner_rank("retired-planner") == len(names)
    assert ag.is_paper_planner("rrt-pvm") and not ag.is_paper_planner("ompl-rrt")
    assert not ag.is_paper_planner("birrt-bias") and ag.is_paper_planner("retired-planner")


def test_grid_sort_key_orders_numbers_by_value_before_strings():
    grids = [(("dt", 10),), (("dt", "none"),), (("dt", 2),), (("dt", 0.5),), (("dt", "auto"),)]
    assert sorted(grids, key=ag.grid_sort_key) == [(("dt", 0.5),), (("dt", 2),), (("dt", 10),), (("dt", "auto"),),
                                                   (("dt", "none"),)]


def test_grid_of_and_swept_keys_read_the_runs_grid_in_order_of_appearance():
    plain = report(run={"wall_time_s": 1.0, "verify": False, "pid": 1})
    a = report(run={"wall_time_s": 1.0, "verify": False, "pid": 1, "grid": {"dt": 0.2, "gu": 1.0}})
    b = report(run={"wall_time_s": 1.0, "verify": False, "pid": 1, "grid": {"batch": 64, "dt": 0.3}})
    assert ag.grid_of(plain) == () and ag.grid_of(report(run=None)) == ()
    assert ag.grid_of(a) == (("dt", 0.2), ("gu", 1.0))
    assert ag.swept_keys([plain, a, b]) == ["dt", "gu", "batch"]


def test_groups_are_ordered_by_scenario_planner_rank_iterations_grid_and_seed():
    def r(scenario, planner, iterations, dt, seed):
        return report(scenario=scenario, planner=planner, iterations=iterations, seed=seed,
                      run={"wall_time_s": 1.0, "verify": False, "pid": 1, "grid": {"dt": dt}})
    reports = [r("scenario-b", "birrt-pvm", 1000, 2, 1), r("scenario-a", "rrt-pvm", 1000, 2, 2),
               r("scenario-a", "birrt-pvm", 10000, 2, 1), r("scenario-a", "birrt-pvm", 2000, 10, 1),
               r("scenario-a", "birrt-pvm", 2000, 2, 3), r("scenario-a", "birrt-pvm", 2000, 2, 1),
               r("scenario-a", "retired", 500, 2, 1)]
    g = ag.groups(reports)
    assert [(s, p, it, dict(grid)["dt"]) for s, p, it, grid in g] == [
        ("scenario-a", "birrt-pvm", 2000, 2), ("scenario-a", "birrt-pvm", 2000, 10),
        ("scenario-a", "birrt-pvm", 10000, 2), ("scenario-a", "rrt-pvm", 1000, 2), ("scenario-a", "retired", 500, 2),
        ("scenario-b", "birrt-pvm", 1000, 2)]
    assert [x.seed for x in g[("scenario-a", "birrt-pvm", 2000, (("dt", 2),))]] == [1, 3]


def test_within_tolerance_includes_its_bounds_and_needs_errors():
    r = report(tolerances={"position_m": 0.05, "angle_rad": 0.1, "sat_angle_range_rad": [-0.2, 0.1]})
    at_bounds = SimpleNamespace(tip_position_error_m=0.05, tip_angle_error_rad=0.1, final_satellite_angle_rad=0.1)
    assert ag.within_tolerance(at_bounds, r)
    assert not ag.within_tolerance(SimpleNamespace(**{**vars(at_bounds), "tip_angle_error_rad": 0.1001}), r)
    assert not ag.within_tolerance(SimpleNamespace(**{**vars(at_bounds), "final_satellite_angle_rad": -0.21}), r)
    assert not ag.within_tolerance(None, r)
    inf = SimpleNamespace(tip_position_error_m="inf", tip_angle_error_rad=0.0, final_satellite_angle_rad=0.0)
    assert not ag.within_tolerance(inf, r)                       # a JSON "inf" error is not within anything


def test_sat_angle_in_range_without_a_recorded_range_or_errors():
    r = report()                                                 # tolerances without sat_angle_range_rad
    assert ag.sat_angle_in_range(SimpleNamespace(final_satellite_angle_rad=99.0), r)
    assert not ag.sat_angle_in_range(None, r)


def test_a_spatial_report_is_judged_by_its_satellite_tilt():
    inside, outside = (SpatialPlanReport.from_dict(spatial_dict(tilt=t)) for t in (0.1, 0.1001))
    assert ag.sat_angle_in_range(inside.raw, inside) and ag.within_tolerance(inside.raw, inside)
    assert not ag.sat_angle_in_range(outside.raw, outside) and not ag.within_tolerance(outside.raw, outside)


def test_aggregate_peer_cells_average_the_search_records_that_exist():
    def ompl(seed, propagations, rate, to_solution, exact, budget):
        return report(planner="ompl-rrt", seed=seed, search={"propagations": propagations, "propagations_per_s": rate,
                                                             "time_to_solution_s": to_solution, "exact": exact,
                                                             "budget_s": budget})
    reports = [ompl(1, 100, 1000.0, 2.0, True, 10.0), ompl(2, 300, 3000.0, None, False, None),
               ompl(3, 200, 2000.0, 4.0, True, 20.0), report(planner="ompl-rrt", seed=4)]   # 4: no record
    c = ag.aggregate(reports)[("scenario-a", "ompl-rrt", 1000, ())]
    assert c["runs"] == 4 and c["propagations_mean"] == 200.0 and c["propagations_per_s_mean"] == 2000.0
    assert (c["time_to_solution"].min, c["time_to_solution"].mean, c["time_to_solution"].n) == (2.0, 3.0, 2)
    assert c["exact"] == 2 and c["budget_mean"] == 15.0
    plain = ag.aggregate([report()])[("scenario-a", "birrt-pvm", 1000, ())]
    assert math.isnan(plain["propagations_mean"]) and plain["time_to_solution"] is None and plain["exact"] == 0


def test_performance_leaves_out_planners_without_an_iteration_cost():
    reports = [report(planner="birrt-pvm", search_time_s=2.0, us_per_iteration=2000.0),
               report(planner="ompl-rrt", search_time_s=10.0, us_per_iteration=1e4),
               report(scenario="scenario-0", planner="rrt-pvm")]
    perf = ag.performance(reports)
    assert list(perf) == [("scenario-0", 1000, ()), ("scenario-a", 1000, ())]
    assert perf[("scenario-a", 1000, ())]["us_per_iteration"] == {"birrt-pvm": 2000.0}
    assert perf[("scenario-a", 1000, ())]["pvm_faster_pct"] is None


def test_paper_comparison_uses_75000_iterations_or_else_the_largest_count():
    reports = [report(iterations=n, seed=s) for n in (1000, 75000, 3000) for s in (1, 2)]
    reports += [report(scenario="scenario-b", planner=p, iterations=n) for p in ("birrt-torque", "birrt-connect")
                for n in (1000, 3000)]
    comp = ag.paper_comparison(reports)
    assert comp["scenario-a"]["iterations"] == 75000 and list(comp["scenario-a"]["rows"]) == [("birrt-pvm", ())]
    row = comp["scenario-a"]["rows"][("birrt-pvm", ())]
    assert row["paper"] == {"position_mean_m": 0.0172, "angle_mean_rad": 0.0248} and row["cells"]["runs"] == 2
    assert comp["scenario-b"]["iterations"] == 3000
    assert comp["scenario-b"]["rows"][("birrt-torque", ())]["paper"] == {"proper": 0}
    assert comp["scenario-b"]["rows"][("birrt-connect", ())]["paper"] == {}     # not one of the paper's


def test_estimate_with_one_count_scales_linearly_and_subtracts_the_peps():
    pep = dict(TEMPLATE["pep_summary"], seconds=0.5)
    # Tree search 2.5 - 0.5 = 2 s at 1000 iterations: c = 2e-3 s per iteration, p = 1.
    reports = [report(search_time_s=2.5, pep_summary=pep, run={"wall_time_s": 3.0, "verify": False, "pid": 1})]
    est = ag.estimate_campaign(reports, iterations=(4000, 10000), runs=3, workers=4)
    e = est["pairs"][("scenario-a", "birrt-pvm")]
    assert e["exponent"] == 1.0 and e["overhead_s"] == pytest.approx(1.0)      # 3 s wall - 2 s tree search
    assert e["run_s"] == pytest.approx({4000: 9.0, 10000: 21.0})
    assert e["seconds"] == pytest.approx(3 * 30.0) == est["cpu_seconds"]
    assert est["wall_seconds"] == pytest.approx(90.0 / 4) and est["iterations"] == (4000, 10000) and est["runs"] == 3


def test_estimate_never_extrapolates_below_linear_and_skips_what_it_cannot_use():
    # Tree search times falling with the count (noise): the exponent is held at 1, from the largest count.
    shrinking = [report(iterations=1000, search_time_s=4.0, run=None), report(iterations=2000, search_time_s=2.0,
                                                                             run=None)]
    others = [report(planner="ompl-rrt", search_time_s=5.0),                   # a budget, not a function of N
              report(planner="rrt-pvm", search_time_s=0.0)]                    # no positive tree-search time
    est = ag.estimate_campaign(shrinking + others, iterations=(8000,), runs=1)
    assert list(est["pairs"]) == [("scenario-a", "birrt-pvm")]
    e = est["pairs"][("scenario-a", "birrt-pvm")]
    assert e["exponent"] == 1.0 and e["overhead_s"] == 0.0                   # no run records: no other cost
    assert e["run_s"][8000] == pytest.approx(2.0 * 8000 / 2000)
    assert ag.estimate_campaign([], iterations=(10,))["pairs"] == {}


def write_run(out, data):
    path = out / "runs" / data["scenario"] / data["planner"] / str(data["iterations"]) / f"seed-{data['seed']}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data))
    return path


def test_load_reports_reads_planar_and_spatial_run_files_in_table_order(tmp_path):
    assert ag.load_reports(tmp_path) == []
    for data in (report_dict(planner="rrt-pvm", seed=1), report_dict(seed=2), report_dict(seed=1),
                 spatial_dict(seed=5), report_dict(iterations=200, seed=9)):
        write_run(tmp_path, data)
    reports = ag.load_reports(tmp_path)
    assert [(r.scenario, r.planner, r.iterations, r.seed) for r in reports] == [
        ("scenario-a", "birrt-pvm", 200, 9), ("scenario-a", "birrt-pvm", 1000, 1), ("scenario-a", "birrt-pvm", 1000, 2),
        ("scenario-a", "rrt-pvm", 1000, 1), ("spatial-handle", "birrt-pvm", 1000, 5)]
    assert [type(r) for r in reports] == [PlanReport] * 4 + [SpatialPlanReport]
    assert reports[-1].raw.satellite_tilt_rad == 0.05


@pytest.mark.parametrize("text", [
    "{", '{"scenario": "scenario-a"}', "[]",
], ids=["not JSON", "fields missing", "not an object"])
def test_an_unreadable_run_file_is_named_with_what_to_do(tmp_path, text):
    path = write_run(tmp_path, report_dict())
    path.write_text(text)
    with pytest.raises(CampaignError) as info:
        ag.load_reports(tmp_path)
    message = str(info.value)
    assert message.startswith(f"{path}: not a readable run report (") and message.endswith(
        "); delete it to recompute the run")
