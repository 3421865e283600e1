"""A hand-made planar run report (the fields a campaign's run file holds), shared by the campaign
tests: :data:`TEMPLATE` and its tip errors :data:`ERRORS`; :func:`report_dict` is a deep copy of it
with fields changed, :func:`report` the :class:`planner.report.PlanReport` of that."""
from __future__ import annotations

import copy

from planner.report import PlanReport

__all__ = ["ERRORS", "TEMPLATE", "report_dict", "report"]

ERRORS = {"tip_position_error_m": 0.01, "tip_angle_error_rad": 0.02, "final_satellite_angle_rad": 0.1}
TEMPLATE = {
    "scenario": "scenario-a", "scenario_file": "scenario_a.toml", "planner": "birrt-pvm", "seed": 1,
    "iterations": 1000, "status": "proper", "success": True, "nodes": 100, "nodes_per_tree": [50, 50], "peps": 10,
    "pep_summary": {"count": 10, "angles_sampled": 5, "angles_with_peps": 5, "sat_angle_range_rad": [0.0, 0.1],
                    "seconds": 0.0},
    "tree_distance": 0.5, "connection_offset_rad": [0.0, 0.0, 0.0], "connection": {"candidates": 1},
    "raw": ERRORS, "smoothed": ERRORS, "final": ERRORS, "refined": False,
    "refinement": {"enabled": False, "delivered": False},
    "smoothing": {"enabled": True, "accepted_moves": 0, "points": 200, "rounding_sweeps": 0},
    "collision_free": True, "search_margin_m": 0.023, "min_clearance_m": 0.1, "max_torque_fraction": 0.5,
    "timing": {"torque_limited_rounds": 1, "max_torque_fraction_uniform": 0.5}, "plan_time_s": 1.5,
    "search_time_s": 1.0, "us_per_iteration": 1000.0, "postprocess_time_s": 0.5, "verify_time_s": 0.0,
    "extension_attempts": 0, "extensions_rejected": 0, "connections_repeated": 0, "connections_stalled": 0,
    "verification": {"success": False, "message": "skipped"},
    "tolerances": {"position_m": 0.05, "angle_rad": 0.1}, "duration_s": 30.0, "model_hash": "0",
    "settings": {"dt": 0.3}, "run": {"wall_time_s": 2.0, "verify": False, "pid": 1},
}


def report_dict(**changes) -> dict:
    """A deep copy of TEMPLATE with ``changes`` applied."""
    data = copy.deepcopy(TEMPLATE)
    data.update(changes)
    return data


def report(**changes) -> PlanReport:
    """The PlanReport of ``report_dict(**changes)``."""
    return PlanReport.from_dict(report_dict(**changes))
