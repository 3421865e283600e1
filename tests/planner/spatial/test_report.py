"""planner.spatial.report: a spatial plan report built field by field survives report.json (as_dict,
JSON, from_dict) exactly, nests its errors as the three spatial figures, is tagged so that a reader
tells it from a planar report, and reads back reports that lack the optional fields or carry
unknown ones."""
from __future__ import annotations

import dataclasses
import json

import pytest

from planner.io.results_folder import PLAN_RESULT, SPATIAL_PLAN_RESULT
from planner.report import ConnectionInfo, PlanReport, PlanStatus, RunInfo, SearchInfo, TimingInfo
from planner.scenario import PlannerSettings
from planner.spatial.context import SpatialTipErrors
from planner.spatial.report import (
    SPATIAL_REPORT_FORMAT,
    SpatialPEPInfo,
    SpatialPlanReport,
    SpatialRefinementInfo,
    SpatialSmoothingInfo,
    SpatialTolerances,
    SpatialVerificationInfo,
)


def _errors(scale: float) -> SpatialTipErrors:
    return SpatialTipErrors(0.01 * scale, 0.02 * scale, 0.03 * scale)


def _report(**changes) -> SpatialPlanReport:
    r = SpatialPlanReport(
        scenario="spatial-hinge", scenario_file="params/scenarios/spatial_hinge.toml", planner="birrt-bias",
        seed=3, iterations=1200, status=PlanStatus.OUT_OF_TOLERANCE, success=False, nodes=1500,
        nodes_per_tree=[700, 800], peps=12,
        pep_summary=SpatialPEPInfo(attitudes_sampled=16, solutions=40, outside_limits=5, in_collision=3,
                                   seconds=1.25, consistent=False),
        tree_distance=0.0123, connection_offset_rad=[0.01, -0.02, 0.0, 0.03, 0.0, 0.0, -0.01],
        connection=ConnectionInfo(candidates=9, checked=2, pair=[17, 4], pair_distance=0.013, pair_rank=1,
                                  collision_free=True),
        raw=_errors(1.0), raw_within_tolerance=True, smoothed=_errors(0.5), final=_errors(0.25), refined=True,
        refinement=SpatialRefinementInfo(enabled=True, delivered=True, status="Solve_Succeeded", success=True,
                                         iterations=7, rounds=2, trust_radius_rad=0.6, variables=2200,
                                         constraints=900, points=200, input_points=240, extra_margin_m=0.003,
                                         before=_errors(0.5), after=_errors(1e-6), max_joint_change_rad=0.04,
                                         time_s=0.9),
        smoothing=SpatialSmoothingInfo(enabled=True, accepted_moves=31, points=200, rounding_sweeps=20,
                                       rounded=_errors(0.7)),
        collision_free=True, search_margin_m=0.023, min_clearance_m=0.031, max_torque_fraction=0.4,
        timing=TimingInfo(torque_limited_rounds=1, max_torque_fraction_uniform=0.4),
        plan_time_s=12.0, search_time_s=9.0, us_per_iteration=7500.0, postprocess_time_s=2.5, verify_time_s=1.0,
        extension_attempts=2300, extensions_rejected=40, connections_repeated=200, connections_stalled=35,
        verification=SpatialVerificationInfo(success=True, passed=False, failures=["max_com_drift_m 2e-06 > 1e-06"],
                                             rhs_evaluations=3000, max_joint_deviation_rad=1e-8,
                                             max_attitude_deviation_rad=2e-8, max_sat_position_deviation_m=3e-9,
                                             final_tip_deviation_m=4e-9, final_tip_angle_deviation_rad=5e-9,
                                             max_linear_momentum=1e-12, max_angular_momentum=2e-12,
                                             momentum_scale=0.5, linear_momentum_scale=0.9, max_com_drift_m=2e-6,
                                             max_quaternion_norm_drift=1e-13,
                                             final_tip=[0.25, -0.68, 0.4, 0.0, 1.0, 0.0, 0.0]),
        tolerances=SpatialTolerances(position_m=0.05, angle_rad=0.0873, max_tilt_rad=0.1745),
        allowed_collisions=[[1, 3], [3, 5]], duration_s=60.0, model_hash="ab" * 32,
        settings=PlannerSettings(planner="birrt-bias", seed=3, iterations=1200, pvm_arithmetic="scalar"),
        search=SearchInfo(propagations=2300, propagations_per_s=255.0, time_to_solution_s=9.0),
        run=RunInfo(wall_time_s=14.0, verify=True, pid=4242, host="node-1", grid={"dt": 0.2}))
    return dataclasses.replace(r, **changes)


def test_a_report_survives_report_json_exactly():
    report = _report()
    text = json.dumps(report.as_dict())
    again = SpatialPlanReport.from_dict(json.loads(text))
    assert again == report
    assert again.status is PlanStatus.OUT_OF_TOLERANCE and isinstance(again.refinement.after, SpatialTipErrors)
    assert isinstance(again.pep_summary, SpatialPEPInfo) and isinstance(again.run, RunInfo)


def test_the_json_nests_the_three_spatial_errors_and_the_tags():
    data = _report().as_dict()
    assert data["raw"] == {"tip_position_error_m": 0.01, "tip_angle_error_rad": 0.02, "satellite_tilt_rad": 0.03}
    assert data["refinement"]["after"]["satellite_tilt_rad"] == pytest.approx(3e-8)
    assert data["status"] == "out of tolerance"
    assert data["kind"] == "spatial" and data["format"] == SPATIAL_REPORT_FORMAT == "spacerrt-spatial-plan-report/1"
    # The result folder knows it by that tag, and a planar report by another.
    assert SPATIAL_PLAN_RESULT.format == SPATIAL_REPORT_FORMAT != PLAN_RESULT.format
    assert PlanReport.__dataclass_fields__["format"].default != SPATIAL_REPORT_FORMAT
    assert data["settings"]["planner"] == "birrt-bias" and data["settings"]["iterations"] == 1200


def test_optional_fields_default_and_unknown_keys_are_ignored():
    data = _report().as_dict()
    for key in ("search", "run"):
        del data[key]
    del data["refinement"]["after"]
    data["a_later_field"] = 1
    again = SpatialPlanReport.from_dict(data)
    assert again.search is None and again.run is None and again.refinement.after is None
    assert again == _report(search=None, run=None,
                            refinement=dataclasses.replace(_report().refinement, after=None))


def test_a_report_without_a_required_field_is_refused():
    data = _report().as_dict()
    del data["tree_distance"]
    with pytest.raises(TypeError, match="tree_distance"):
        SpatialPlanReport.from_dict(data)


def test_a_refinement_that_did_not_run_needs_only_two_fields():
    info = SpatialRefinementInfo(enabled=False, delivered=False, reason="disabled")
    again = SpatialPlanReport.from_dict(json.loads(json.dumps(_report(refinement=info).as_dict())))
    assert again.refinement == info and again.refinement.iterations is None
