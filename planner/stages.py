"""The stages of a plan, planar or spatial, and the clock that times them (``stage_seconds`` of a
plan's result, which ``spacerrt bench-plan`` prints)."""
from __future__ import annotations

import time

__all__ = ["STAGES", "StageClock"]

STAGES = ("context", "search", "connection", "smoothing", "refinement", "timing", "verification", "report")
"""The stages of a plan in order: the keys of its result's ``stage_seconds``.  search is the PEPs
and the tree search (the paper's computing time); refinement includes the corner rounding ahead
of the NLP; timing is the delivery (torque-limited timing and dense check of each candidate)."""


class StageClock:
    """Wall time per stage: each lap ends the named stage."""

    def __init__(self):
        self.seconds: dict[str, float] = {}
        self._last = time.perf_counter()

    def lap(self, stage: str) -> None:
        now = time.perf_counter()
        self.seconds[stage] = now - self._last
        self._last = now

    def plan_times(self) -> dict[str, float]:
        """The report's timings from the laps: search, plan (search, connection and smoothing),
        post (connection to timing) and verify."""
        st = self.seconds
        return {"search": st["search"], "plan": st["search"] + st["connection"] + st["smoothing"],
                "post": st["connection"] + st["smoothing"] + st["refinement"] + st["timing"],
                "verify": st["verification"]}
