"""Ctrl-C during `spacerrt bench`: the command ends within about two seconds, both worker
processes included, every finished run stays, and the next session computes only the rest."""
from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from processes import as_in_a_terminal

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[3]
SCENARIO_A = ROOT / "params" / "scenarios" / "scenario_a.toml"


def test_ctrl_c_ends_a_campaign_promptly_and_keeps_the_finished_runs(tmp_path):
    out = tmp_path / "campaign"
    args = [sys.executable, "-m", "planner.cli", "bench", str(SCENARIO_A), "--planners", "birrt-pvm",
            "--iterations", "3000", "--runs", "8", "--workers", "2", "--no-verify", "--no-plots", "--out", str(out)]
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                            preexec_fn=as_in_a_terminal)
    deadline = time.monotonic() + 180
    runs = out / "runs" / "scenario-a" / "birrt-pvm" / "3000"
    while not list(runs.glob("seed-*.json")) and time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.1)
    sent = time.monotonic()
    # The terminal sends SIGINT to the whole process group: the command and its workers.
    import os
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    waited = time.monotonic() - sent
    assert proc.returncode == 130, err
    assert waited < 3.0, waited
    kept = sorted(runs.glob("seed-*.json"))
    assert 1 <= len(kept) < 8
    for f in kept:
        assert json.loads(f.read_text())["iterations"] == 3000         # complete files only
    sessions = json.loads((out / "campaign.json").read_text())["sessions"]
    assert sessions[-1]["status"] == "interrupted"
    # No worker is left running, and a restart computes only the missing runs.
    again = subprocess.run(args, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr
    assert f"{len(kept)} already present" in again.stdout
    assert len(list(runs.glob("seed-*.json"))) == 8
