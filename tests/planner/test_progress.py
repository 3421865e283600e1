"""planner.progress: a progress bar, even a disabled one, leaves no thread behind (tqdm's own
starts a monitor thread that outlives it, and a running thread keeps the plot worker from
being forked)."""
from __future__ import annotations

import subprocess
import sys

CODE = """
import threading
from {module} import {name} as Bar
with Bar(total=3, disable={disable}) as bar:
    bar.update(3)
print(threading.active_count())
"""


def _threads_after(module: str, name: str, disable) -> int:
    out = subprocess.run([sys.executable, "-c", CODE.format(module=module, name=name, disable=disable)],
                         capture_output=True, text=True, check=True).stdout
    return int(out.split()[-1])


def test_a_bar_leaves_no_thread_where_tqdms_leaves_its_monitor():
    assert _threads_after("tqdm", "tqdm", None) == 2                  # the monitor: what this module is for
    assert _threads_after("planner.progress", "ProgressBar", None) == 1
    assert _threads_after("planner.progress", "ProgressBar", False) == 1


def test_a_search_bar_names_the_scenario_and_planner_and_counts_iterations(monkeypatch):
    import planner.progress as progress
    seen = {}
    monkeypatch.setattr(progress, "ProgressBar", lambda **options: seen.update(options))
    progress.search_bar(20_000, "scenario-a", "birrt-pvm")
    assert seen == {"total": 20_000, "desc": "scenario-a birrt-pvm", "unit": "it", "unit_scale": True,
                    "leave": False, "disable": None}       # disable=None: shown on a terminal only
