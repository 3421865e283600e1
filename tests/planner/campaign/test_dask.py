"""The Dask backend of spacerrt bench / simulate (planner.dask_backend): a LocalCluster computes the
same run reports as the process pool (timings aside), each run once; a worker killed during a
campaign loses no run and delivers none twice; bad --dask input exits 2 before anything is written."""
from __future__ import annotations

import dataclasses
import json
import os
import signal
import threading
import time
from pathlib import Path

import pytest

distributed = pytest.importorskip("distributed", reason='the optional package distributed is not installed '
                                                        '(pip install "spacerrt[dask]")')

from planner import dask_backend  # noqa: E402
from planner.campaign import config as cc  # noqa: E402
from planner.campaign import runner as cp  # noqa: E402
from planner.cli import main  # noqa: E402
from planner.errors import UserError  # noqa: E402
from planner.report import without_timings  # noqa: E402

ROOT = Path(__file__).resolve().parents[3]
SCENARIO_A = ROOT / "params" / "scenarios" / "scenario_a.toml"
QUIET = dict(progress=False, log=lambda *_: None)


def _reports(out: Path) -> dict:
    return {f.relative_to(out).as_posix(): json.loads(f.read_text()) for f in cc.finished_runs(out)}


@pytest.fixture
def cluster():
    """A LocalCluster of 2 single-threaded worker processes on 127.0.0.1, and a client of it."""
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None) as c, distributed.Client(c) as client:
        yield c, client


def test_targets_are_parsed_and_bad_ones_named():
    assert dask_backend.parse_target("local:3") == dask_backend.DaskTarget("local:3", 3, None)
    t = dask_backend.parse_target("tcp://scheduler.lab:8786")
    assert t.address == "tcp://scheduler.lab:8786" and t.local_workers is None
    assert dask_backend.parse_target("tls://[::1]:8786").address == "tls://[::1]:8786"
    for bad in ("local:0", "local:x", "local:", "scheduler:8786", "tcp://host", "tcp://host:0", "tcp://host:70000",
                "http://host:8786", ""):
        with pytest.raises(UserError, match="--dask"):
            dask_backend.parse_target(bad)


@pytest.mark.parametrize("args, fragment", [
    (["--dask", "local:0"], "local:N"),
    (["--dask", "nowhere"], "tcp://HOST:PORT"),
    (["--dask", "local:2", "--workers", "2"], "--workers: not with --dask"),
])
def test_bad_dask_options_exit_2_and_write_nothing(tmp_path, capsys, args, fragment):
    out = tmp_path / "never"
    assert main(["bench", str(SCENARIO_A), "--iterations", "100", "--runs", "1", *args, "--out", str(out)]) == 2
    assert fragment in capsys.readouterr().err
    assert not out.exists()


def test_an_unreachable_scheduler_exits_2_and_writes_nothing(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(dask_backend, "CONNECT_TIMEOUT_S", 2.0)
    out = tmp_path / "never"
    assert main(["bench", str(SCENARIO_A), "--iterations", "100", "--runs", "1", "--dask", "tcp://127.0.0.1:9",
                 "--out", str(out)]) == 2
    assert "no Dask scheduler answered" in capsys.readouterr().err
    assert not out.exists()


TINY = dict(planners=("birrt-pvm", "ompl-rrt"), iterations=(300,), runs=2, verify=True, refine=True,
            overrides=("smooth_sweeps=2", "ompl_max_propagations=400"), ompl_budget=30.0)


@pytest.mark.slow
def test_local_cluster_reports_equal_the_process_pools(tmp_path):
    pytest.importorskip("ompl", reason='the optional package ompl is not installed (pip install "spacerrt[ompl]")')
    config = cc.CampaignConfig((str(SCENARIO_A),), workers=2, **TINY)
    pool = cp.run_campaign(config, tmp_path / "pool", **QUIET)
    dask = cp.run_campaign(dataclasses.replace(config, dask="local:2", workers=1), tmp_path / "dask", **QUIET)
    assert len(pool.computed) == len(dask.computed) == 4 and not pool.failed and not dask.failed
    a, b = _reports(tmp_path / "pool"), _reports(tmp_path / "dask")
    assert sorted(a) == sorted(b) and len(a) == 4
    for name in a:
        assert without_timings(a[name]) == without_timings(b[name]), name
        assert a[name]["run"]["backend"] == "process pool" and b[name]["run"]["backend"] == "dask local:2"
    assert len({r["run"]["pid"] for r in b.values()}) == 2       # both workers computed runs
    sessions = json.loads((tmp_path / "dask" / "campaign.json").read_text())["sessions"]
    assert sessions[-1]["backend"]["kind"] == "dask" and sessions[-1]["backend"]["workers"] == 2


@pytest.mark.slow
def test_runs_on_a_cluster_address_are_computed_exactly_once(tmp_path, cluster):
    c, client = cluster
    config = cc.CampaignConfig((str(SCENARIO_A),), planners=("birrt-pvm", "rrt-pvm"), iterations=(200,), runs=3,
                               verify=False, refine=False, overrides=("smooth_sweeps=1",), dask=c.scheduler_address)
    with distributed.get_task_stream(client) as stream:
        summary = cp.run_campaign(config, tmp_path / "c", **QUIET)
    executed = [t["key"] for t in stream.data if str(t["key"]).startswith("spacerrt-")]
    assert len(summary.computed) == 6 and len(executed) == 6 and len(set(executed)) == 6
    assert len(_reports(tmp_path / "c")) == 6


def _kill_a_busy_worker(client, killed: dict, deadline: float, out: Path) -> None:
    """Wait until a worker has had campaign tasks for a second, then SIGKILL its process; record
    which run files were written by 0.3 s after the kill: a run the worker finished just before
    its death may still be on its way to the command (the worker's processing list also holds its
    queued tasks, so the kill can come right after a run ends), and a run computed again after the
    kill takes longer than that."""
    pids = client.run(os.getpid)
    while time.monotonic() < deadline:
        busy = {w: set(keys) for w, keys in client.processing().items() if keys and w in pids}
        if busy:
            time.sleep(1.0)
            now = {w: set(keys) for w, keys in client.processing().items()}
            for worker, keys in busy.items():
                if keys & now.get(worker, set()):       # the same task still on it
                    os.kill(pids[worker], signal.SIGKILL)
                    time.sleep(0.3)
                    done = set(_reports(out)) if out.exists() else set()
                    killed.update(worker=worker, pid=pids[worker], keys=list(keys), done_before=done)
                    return
        time.sleep(0.1)


@pytest.mark.slow
def test_a_worker_killed_during_a_campaign_loses_no_run(tmp_path, cluster):
    c, client = cluster
    # Runs long enough (more than a second each) for the killer to find a busy worker, and for a
    # run computed again after the kill to end after the killer's look at the run files.
    config = cc.CampaignConfig((str(SCENARIO_A),), planners=("birrt-pvm",), iterations=(75000,), runs=4,
                               verify=True, refine=True, dask=c.scheduler_address)
    killed: dict = {}
    killer = threading.Thread(target=_kill_a_busy_worker,
                              args=(client, killed, time.monotonic() + 120, tmp_path / "c"))
    killer.start()
    try:
        summary = cp.run_campaign(config, tmp_path / "c", **QUIET)
    finally:
        killer.join()
    assert killed, "no worker was busy to be killed"
    assert not summary.failed and len(summary.computed) == 4
    assert len({(s.seed, s.planner) for s in summary.computed}) == 4         # none delivered twice
    reports = _reports(tmp_path / "c")
    assert sorted(r["seed"] for r in reports.values()) == [1, 2, 3, 4]
    # The run it was computing (and any after it) came from another worker; only runs it had
    # finished before it was killed carry its pid.
    after = {name for name in reports if name not in killed["done_before"]}
    assert after and all(reports[name]["run"]["pid"] != killed["pid"] for name in after)


@pytest.mark.slow
def test_simulate_on_a_local_cluster_equals_the_process_pool(tmp_path):
    import csv

    import numpy as np

    from planner.io.trajectory_csv import write_csv
    from planner.model import load_model
    from planner.path.timing import time_parametrise
    from planner.scenario import load_scenario

    sc = load_scenario(SCENARIO_A)
    model = load_model(sc.robot.path)
    start = np.asarray(sc.start.joints)
    com = model.system_com(sc.start.sat_angle, start)
    traj = time_parametrise(model, com, sc.start.sat_angle, np.linspace(start, start + np.array([0.3, 0.3, -0.3]), 8),
                            6.0, 100.0)
    path = tmp_path / "trajectory.csv"
    write_csv(traj, path)
    rows = {}
    for name, extra in (("pool", ["--workers", "2"]), ("dask", ["--dask", "local:2"])):
        out = tmp_path / name
        assert main(["simulate", str(SCENARIO_A), str(path), "--runs", "3", "--seed", "4", "--no-plots",
                     "--out", str(out), *extra]) == 0
        with open(out / "runs.csv", newline="") as fh:
            rows[name] = [{k: v for k, v in r.items() if "time" not in k} for r in csv.DictReader(fh)]
        report = json.loads((out / "simulation.json").read_text())
        assert report["backend"] == ("process pool" if name == "pool" else "dask local:2")
    assert rows["pool"] == rows["dask"] and len(rows["pool"]) == 3
