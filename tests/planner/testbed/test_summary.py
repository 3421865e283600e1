"""planner.testbed.summary: min / mean / max of every figure of Tables VIII-IX over runs written by
hand, the counts of collisions, margin violations, invalid runs and flags, and other fields and flags
(as the spatial test bed passes them)."""
from __future__ import annotations

import pytest

from planner.testbed.summary import SUMMARY_FIELDS, SUMMARY_FLAGS, summarise


def _run(k: float, *, collision=False, margin=False, valid=True, in_range=True) -> dict:
    return {"goal_error": {"tip_position_m": 0.01 * k, "tip_angle_rad": -0.02 * k, "sat_angle_in_range": in_range},
            "reference_error": {"tip_position_m": 0.001 * k, "tip_angle_rad": 0.002 * k, "sat_angle_rad": 0.003 * k},
            "final": {"sat_angle_rad": 0.1 + k},
            "min_clearance_m": 0.05 - 0.01 * k, "tracking": {"max_joint_error_rad": 1e-3 * k},
            "collision": collision, "margin_violated": margin, "valid": valid}


def test_min_mean_max_of_every_field_and_the_counts():
    runs = [_run(1.0), _run(2.0, margin=True, valid=False, in_range=False), _run(6.0, collision=True, margin=True,
                                                                                valid=False)]
    s = summarise(runs)
    assert s["goal_tip_position_error_m"] == {"min": 0.01, "mean": pytest.approx(0.03), "max": 0.06}
    assert s["goal_tip_angle_error_rad"] == {"min": -0.12, "mean": pytest.approx(-0.06), "max": -0.02}  # signed
    assert s["reference_sat_angle_error_rad"]["max"] == pytest.approx(0.018)
    assert s["final_sat_angle_rad"] == {"min": 1.1, "mean": pytest.approx(3.1), "max": 6.1}
    assert s["min_clearance_m"]["min"] == pytest.approx(-0.01) and s["min_clearance_m"]["max"] == pytest.approx(0.04)
    assert s["max_joint_error_rad"]["mean"] == pytest.approx(3e-3)
    assert (s["runs"], s["collisions"], s["margin_violations"], s["invalid"], s["sat_angle_in_range"]) == (3, 1, 2, 2,
                                                                                                           2)
    assert set(s) == set(SUMMARY_FIELDS) | set(SUMMARY_FLAGS) | {"runs", "collisions", "margin_violations",
                                                                  "invalid"}


def test_one_run_is_its_own_min_mean_and_max():
    s = summarise([_run(2.5)])
    assert s["reference_tip_position_error_m"] == {"min": 0.0025, "mean": 0.0025, "max": 0.0025}
    assert (s["collisions"], s["invalid"], s["sat_angle_in_range"]) == (0, 0, 1)


def test_other_fields_and_flags():
    runs = [dict(_run(1.0), extra={"x": 2, "ok": True}), dict(_run(1.0), extra={"x": 5, "ok": False})]
    s = summarise(runs, {"x": ("extra", "x")}, {"ok": ("extra", "ok")})
    assert s["x"] == {"min": 2.0, "mean": 3.5, "max": 5.0} and s["ok"] == 1
    assert "goal_tip_position_error_m" not in s and "sat_angle_in_range" not in s
    assert s["runs"] == 2 and s["collisions"] == 0


def test_no_runs_is_refused_by_name():
    with pytest.raises(ValueError, match="summarise: no runs"):
        summarise([])
