"""planner.stages: the clock's laps are consecutive wall-time intervals in the order taken, and the
report's timings are the documented sums of them."""
from __future__ import annotations

import time

from planner.stages import STAGES, StageClock


def test_laps_are_consecutive_intervals_in_order(monkeypatch):
    ticks = iter([10.0, 10.5, 12.0, 12.25])
    monkeypatch.setattr(time, "perf_counter", lambda: next(ticks))
    clock = StageClock()
    for stage in ("context", "search", "connection"):
        clock.lap(stage)
    assert clock.seconds == {"context": 0.5, "search": 1.5, "connection": 0.25}
    assert list(clock.seconds) == ["context", "search", "connection"]


def test_plan_times_are_the_sums_the_report_documents():
    clock = StageClock()
    clock.seconds = {stage: float(2 ** k) for k, stage in enumerate(STAGES)}   # 1, 2, 4, ... one bit each
    assert clock.plan_times() == {"search": 2.0, "plan": 2.0 + 4.0 + 8.0, "post": 4.0 + 8.0 + 16.0 + 32.0,
                                  "verify": 64.0}
