"""Bounds on what a command may allocate, decided before anything big is allocated.

Each estimate is the bytes of the largest arrays a setting makes (trees, samples, paths), with a
factor for the temporaries that work on them; a plan or simulation whose estimate exceeds
:func:`memory_budget` is refused with a :class:`ResourceError` naming the key that makes it
big.  Plain counts have documented limits of their own (:data:`LIMITS`).
"""
from __future__ import annotations

import math
import os

from modelgen.spec import SpecError

from . import registry

__all__ = ["ResourceError", "memory_budget", "estimate_plan_bytes", "check_plan_resources", "check_samples",
           "LIMITS", "format_bytes", "SPATIAL_PEP_ATTITUDES", "TORQUE_EXPANSION_BYTES"]

BUDGET_FRACTION = 0.75
"""Of the machine's physical memory, what one command may plan to use."""

LIMITS = {
    "refine_max_points": 5000,      # NLP waypoints: IPOPT's factorisation grows faster than linearly
    "smooth_points": 200_000,       # resampled points (doubled up to 3 times where segments cut corners)
    "pep_starts": 100_000,          # Newton starts per sampled satellite angle
    "pep_samples": 10_000_000,      # Newton starts in all (starts x sampled angles)
    "samples": 100_000_000,         # samples of a timed trajectory (duration x rate)
}
"""Counts beyond which a setting is refused whatever the memory (each far beyond any use)."""

_TEMPORARIES = 3.0          # working copies beside the arrays counted (NumPy temporaries, k-d trees)

TORQUE_EXPANSION_BYTES = 32 * 2 ** 20
"""Bytes per search tree for the torque permutation's kept expansions (the propagations of every
combination from a node, for its next expansions: planner.search.kernel, search.c's
sr_kept_expansion)."""


class ResourceError(SpecError):
    """A setting whose memory or count is beyond what this machine (or a documented limit) allows."""


def memory_budget() -> int:
    """Bytes one command may plan to allocate: a fraction of the physical memory."""
    try:
        total = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        total = 8 * 2 ** 30
    return int(total * BUDGET_FRACTION)


def format_bytes(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if abs(n) < 1024 or unit == "PiB":
            return f"{n:.3g} {unit}"
        n /= 1024
    return f"{n:.3g} PiB"


def estimate_plan_bytes(scenario) -> dict[str, float]:
    """Bytes by what makes them, for a plan of ``scenario`` with its settings."""
    s, n = scenario.settings, scenario.robot.n
    dim, substeps = (7 if _spatial(scenario) else 2) + 2 * n, 4
    trees = 2
    entry = registry.PLANNERS.get(s.planner)
    torque = entry is not None and entry.extension == "torque"
    # node, edge states, torques, parent; the kernel's copies (the torque permutation's with a table
    # of the distinct rows)
    per_node = 8 * (dim * (substeps + 4) + n + 7 + (5 if torque else 0))
    samples = scenario.duration * s.sample_rate + 1
    kept = trees * TORQUE_EXPANSION_BYTES if torque else 0
    return {
        "iterations": _TEMPORARIES * trees * (s.iterations + 1) * per_node + kept,
        "duration": _TEMPORARIES * 4 * samples * 8 * (3 * n + 9),     # trajectory, spline, verification, checks
        "smooth_points": _TEMPORARIES * 8 * s.smooth_points * 8 * (n + 1) * 40,   # dense edge checks
        "pep_starts": _TEMPORARIES * s.pep_starts * _pep_angles(scenario) * 8 * (4 * n + 12),
    }


SPATIAL_PEP_ATTITUDES = 16
"""Satellite attitudes a spatial plan samples for its PEPs (planner.search.pep_spatial)."""


def _spatial(scenario) -> bool:
    return getattr(scenario, "kind", "planar") == "spatial"


def _pep_angles(scenario) -> float:
    """Sampled satellite angles (planar) or attitudes (spatial) of the PEP search."""
    if _spatial(scenario):
        return SPATIAL_PEP_ATTITUDES
    lo, hi = scenario.goal.sat_angle_range
    return math.floor(math.degrees(hi - lo) / scenario.settings.pep_angle_step_deg) + 2


def check_samples(source, key: str, count: float, what: str) -> None:
    """A sample count (duration x rate) within :data:`LIMITS`."""
    if not count <= LIMITS["samples"]:
        raise ResourceError(source, key, f"at most {LIMITS['samples']:,} {what}; this gives {count:.4g}")


def check_plan_resources(scenario) -> None:
    """Refuse a plan whose settings cannot fit (:class:`ResourceError` naming the key)."""
    s, source = scenario.settings, scenario.path
    for key in ("refine_max_points", "smooth_points", "pep_starts"):
        if getattr(s, key) > LIMITS[key]:
            raise ResourceError(source, f"planner.{key}", f"at most {LIMITS[key]:,}, got {getattr(s, key):,}")
    starts = s.pep_starts * _pep_angles(scenario)
    if starts > LIMITS["pep_samples"]:
        raise ResourceError(source, "planner.pep_starts", f"pep_starts x sampled satellite angles (or attitudes) "
                                                          f"at most {LIMITS['pep_samples']:,}; got {starts:,.0f}")
    check_samples(source, "duration", scenario.duration * s.sample_rate,
                  f"trajectory samples (duration {scenario.duration:g} s x sample_rate {s.sample_rate:g} Hz)")
    estimate = estimate_plan_bytes(scenario)
    budget = memory_budget()
    total = sum(estimate.values())
    if total > budget:
        key = max(estimate, key=estimate.get)
        prefix = "" if key == "duration" else "planner."
        raise ResourceError(source, prefix + key, f"settings whose memory fits this machine: the plan would need "
                                                  f"about {format_bytes(total)} ({format_bytes(estimate[key])} "
                                                  f"from {key}), more than the {format_bytes(budget)} allowed "
                                                  f"({BUDGET_FRACTION:.0%} of the physical memory)")
