"""planner.report: a complete PlanReport (every nested record filled) through as_dict, JSON and
from_dict exactly; what from_dict does with unknown, missing and optional keys; the status enum;
without_timings; and schema() as the dotted leaves of a report's JSON object."""
from __future__ import annotations

import copy
import dataclasses
import json

import pytest

from planner.kinematics import TipErrors
from planner.report import (
    REPORT_FORMAT,
    TIMING_FIELDS,
    ConnectionInfo,
    PlanReport,
    PlanStatus,
    RefinementInfo,
    RunInfo,
    SearchInfo,
    SmoothingInfo,
    TimingInfo,
    Tolerances,
    VerificationInfo,
    from_dict,
    schema,
    without_timings,
)
from planner.scenario import PlannerSettings
from planner.search.pep import PEPSummary


def full_report(**changes) -> PlanReport:
    """A report with every optional record present (lists where JSON gives lists back)."""
    e = TipErrors(0.02, 0.01, 0.1)
    fields = dict(
        scenario="scenario-a", scenario_file="params/scenarios/scenario_a.toml", planner="birrt-pvm", seed=3,
        iterations=1000, status=PlanStatus.VERIFICATION_FAILED, success=False, nodes=2100, nodes_per_tree=[1000, 1100],
        peps=12, pep_summary=PEPSummary(count=12, angles_sampled=42, angles_with_peps=9,
                                        sat_angle_range_rad=[-0.1, 0.2], branches={}, branch_ranges_rad={},
                                        solutions=30, starts=1008, seconds=0.25),
        tree_distance=0.4, connection_offset_rad=[0.01, -0.02, 0.0],
        connection=ConnectionInfo(candidates=64, checked=3, pair=[10, 20], pair_distance=0.3, pair_rank=2,
                                  collision_free=True),
        raw=e, smoothed=TipErrors(0.03, 0.02, 0.1), final=TipErrors(0.01, 0.005, 0.12), refined=True,
        refinement=RefinementInfo(enabled=True, delivered=True, status="Solve_Succeeded", success=True, iterations=40,
                                  rounds=2, variables=600, constraints=500, triples=30, triples_total=90, points=200,
                                  input_points=200, extra_margin_m=0.003, screen_distance_m=0.1, before=e,
                                  after=TipErrors(0.0, 0.0, 0.12), max_joint_change_rad=0.05, time_s=1.5),
        smoothing=SmoothingInfo(enabled=True, accepted_moves=7, points=200, rounding_sweeps=20, rounded=e,
                                rounding_delivered=True),
        collision_free=True, search_margin_m=0.0209, min_clearance_m=0.021, max_torque_fraction=0.8,
        timing=TimingInfo(torque_limited_rounds=2, max_torque_fraction_uniform=1.3), plan_time_s=2.0,
        search_time_s=0.5, us_per_iteration=16.0, postprocess_time_s=1.0, verify_time_s=0.3, extension_attempts=2000,
        extensions_rejected=50, connections_repeated=4, connections_stalled=6,
        verification=VerificationInfo(success=True, passed=False, failures=["final tip deviation"], rhs_evaluations=900,
                                      max_joint_deviation_rad=1e-6, final_tip=[1.2, -0.15, -1.0]),
        tolerances=Tolerances(position_m=0.05, angle_rad=0.087, sat_angle_range_rad=[-0.35, 0.35]), duration_s=30.0,
        model_hash="ab" * 32, settings=PlannerSettings(iterations=1000, seed=3),
        run=RunInfo(wall_time_s=5.0, verify=True, pid=1234, host="node1", backend="process pool"),
        search=SearchInfo(propagations=4000, propagations_per_s=8000.0, time_to_solution_s=0.5, library="ompl 2.0.1"))
    return PlanReport(**(fields | changes))


def leaves(obj, prefix=""):
    """Dotted names of a JSON object's values that are not non-empty objects."""
    if isinstance(obj, dict) and obj:
        return [n for k, v in obj.items() for n in leaves(v, f"{prefix}{k}.")]
    return [prefix[:-1]]


def test_as_dict_is_plain_json_with_enum_values_and_nested_objects():
    d = full_report().as_dict()
    assert json.loads(json.dumps(d, allow_nan=False)) == d
    assert d["status"] == "verification failed" and type(d["status"]) is str
    assert d["raw"] == {"tip_position_error_m": 0.02, "tip_angle_error_rad": 0.01, "final_satellite_angle_rad": 0.1}
    assert d["settings"]["iterations"] == 1000 and d["format"] == REPORT_FORMAT == "spacerrt-plan-report/1"
    # Tuples become lists.
    assert full_report(nodes_per_tree=(1, 2)).as_dict()["nodes_per_tree"] == [1, 2]


def test_json_round_trip_is_exact():
    report = full_report()
    back = PlanReport.from_dict(json.loads(json.dumps(report.as_dict())))
    assert back == report
    assert back.status is PlanStatus.VERIFICATION_FAILED and isinstance(back.refinement.after, TipErrors)
    assert isinstance(back.settings, PlannerSettings) and isinstance(back.pep_summary, PEPSummary)


def test_from_dict_ignores_unknown_keys_and_defaults_missing_optional_ones():
    d = full_report().as_dict()
    d["a_future_field"] = 1
    d["raw"]["a_future_subfield"] = 2
    for key in ("run", "search", "format"):
        del d[key]
    del d["refinement"]["before"]
    d["pep_summary"] = None
    back = PlanReport.from_dict(d)
    assert back.run is None and back.search is None and back.format == REPORT_FORMAT
    assert back.refinement.before is None and back.pep_summary is None and back.raw == full_report().raw
    del d["seed"]
    with pytest.raises(TypeError, match="seed"):
        PlanReport.from_dict(d)


def test_a_report_from_before_the_pvm_setting_reads_as_the_scalar_pvm_it_ran():
    """Missing settings take today's defaults, except those whose earlier runs used another value
    (PlannerSettings.ABSENT_MEANS): the PVM ran scalar before pvm_arithmetic existed."""
    d = full_report().as_dict()
    del d["settings"]["pvm_arithmetic"], d["settings"]["smooth_window"]
    back = PlanReport.from_dict(d)
    assert back.settings.pvm_arithmetic == "scalar" != PlannerSettings().pvm_arithmetic
    assert back.settings.smooth_window == PlannerSettings().smooth_window


def test_from_dict_passes_instances_and_none_through():
    report = full_report()
    assert from_dict(PlanReport, report) is report and from_dict(PlanReport, None) is None
    assert from_dict(PlanStatus, "proper") is PlanStatus.PROPER


def test_plan_status_values_and_only_proper_is_success():
    assert {s.value for s in PlanStatus} == {"proper", "out of tolerance", "colliding", "verification failed"}
    assert PlanStatus.PROPER == "proper" and json.dumps(PlanStatus.COLLIDING) == '"colliding"'
    with pytest.raises(ValueError):
        PlanStatus("failed")


def test_without_timings_drops_exactly_the_timing_fields_and_leaves_its_input():
    d = full_report().as_dict()
    original = copy.deepcopy(d)
    stripped = without_timings(d)
    assert d == original
    gone = set(leaves(d)) - set(leaves(stripped))
    assert gone == {n for n in leaves(d) if n in TIMING_FIELDS or n.split(".")[0] in TIMING_FIELDS}
    assert "run" not in stripped and "seconds" not in stripped["pep_summary"] and "count" in stripped["pep_summary"]
    # Two computations differing in their timings only agree; any other difference shows.
    faster = full_report(plan_time_s=1.0, run=dataclasses.replace(full_report().run, host="node2"),
                         pep_summary=dataclasses.replace(full_report().pep_summary, seconds=9.0)).as_dict()
    assert without_timings(faster) == stripped
    assert without_timings(full_report(nodes=2101).as_dict()) != stripped
    assert without_timings(full_report(pep_summary=None).as_dict())["pep_summary"] is None


def test_schema_is_the_dotted_leaves_of_a_full_report():
    names = schema()
    assert len(names) == len(set(names))
    # branches and branch_ranges_rad are objects by label (left empty here): leaves of their own.
    assert set(names) == set(leaves(full_report().as_dict()))
    assert {"raw.tip_position_error_m", "settings.dt", "refinement.after.final_satellite_angle_rad", "status",
            "run.wall_time_s", "search.library"} <= set(names)
    assert all(any(n == t or n.startswith(t + ".") for n in names) for t in TIMING_FIELDS)
    assert schema(TipErrors, "final.") == ["final.tip_position_error_m", "final.tip_angle_error_rad",
                                           "final.final_satellite_angle_rad"]
