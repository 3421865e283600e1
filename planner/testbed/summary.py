"""min / mean / max over a test bed's runs of the figures of the paper's Tables VIII-IX."""
from __future__ import annotations

import numpy as np

__all__ = ["SUMMARY_FIELDS", "SUMMARY_FLAGS", "summarise"]

SUMMARY_FIELDS = {
    "goal_tip_position_error_m": ("goal_error", "tip_position_m"),
    "goal_tip_angle_error_rad": ("goal_error", "tip_angle_rad"),
    "reference_tip_position_error_m": ("reference_error", "tip_position_m"),
    "reference_tip_angle_error_rad": ("reference_error", "tip_angle_rad"),
    "reference_sat_angle_error_rad": ("reference_error", "sat_angle_rad"),
    "final_sat_angle_rad": ("final", "sat_angle_rad"),
    "min_clearance_m": ("min_clearance_m",),
    "max_joint_error_rad": ("tracking", "max_joint_error_rad"),
}


def _field(metrics: dict, path: tuple) -> float:
    value = metrics
    for key in path:
        value = value[key]
    return float(value)


SUMMARY_FLAGS = {"sat_angle_in_range": ("goal_error", "sat_angle_in_range")}


def summarise(metrics: list[dict], fields: dict = SUMMARY_FIELDS, flags: dict = SUMMARY_FLAGS) -> dict:
    """min / mean / max over the runs of ``fields`` (by default the figures of Tables VIII-IX),
    plus counts of collisions, margin violations, invalid runs and of each of ``flags``."""
    if not metrics:
        raise ValueError("summarise: no runs to summarise")
    out = {}
    for name, path in fields.items():
        values = np.array([_field(m, path) for m in metrics])
        out[name] = {"min": float(values.min()), "mean": float(values.mean()), "max": float(values.max())}
    out["runs"] = len(metrics)
    out["collisions"] = int(sum(m["collision"] for m in metrics))
    out["margin_violations"] = int(sum(m["margin_violated"] for m in metrics))
    out["invalid"] = int(sum(not m["valid"] for m in metrics))
    for name, path in flags.items():
        out[name] = int(sum(bool(_field(m, path)) for m in metrics))
    return out
