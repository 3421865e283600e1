"""planner.plots.background: the forked worker (and the helper it forks) draw a plan's figures
into the folder given, byte for byte what the command's own process draws; a failure reaches the
caller with its exception type and traceback, a killed worker or helper as PlotWorkerError;
closing stops a busy worker and its helpers at once; Ctrl-C is left to the command; no worker is
forked beside a running thread."""
from __future__ import annotations

import os
import signal
import threading
import time

import pytest

from planner.plots import plan as figures
from planner.plots.background import PlotWorker, PlotWorkerError
from planner.plots.plan_data import figure_names, plan_figure_data

from .test_plan import synthetic_result

FORK = "fork" in __import__("multiprocessing").get_all_start_methods()
pytestmark = pytest.mark.skipif(not FORK, reason="no fork start method here")


@pytest.fixture(scope="module")
def data():
    return plan_figure_data(synthetic_result(sample_rate=5.0))


def _children_of(pid: int) -> list[int]:
    with open(f"/proc/{pid}/task/{pid}/children") as fh:
        return [int(p) for p in fh.read().split()]


def _running(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] not in ("Z", "X")
    except FileNotFoundError:
        return False


@pytest.mark.parametrize("parallel", [1, 2, 3])
def test_the_worker_draws_the_same_files_as_this_process(data, tmp_path, parallel):
    here, there = tmp_path / "here", tmp_path / "there"
    here.mkdir()
    there.mkdir()
    names = figure_names(animate=False)
    for name in names:
        figures.write_figure(data, here, name)
    with PlotWorker.start(parallel=parallel) as worker:
        worker.submit(data, there, names)
        written = worker.wait()
    assert [p.name for p in written] == names
    for name in names:
        assert (there / name).read_bytes() == (here / name).read_bytes(), name
    assert not worker.process.is_alive() and worker.process.exitcode == 0


def test_a_failure_is_raised_with_its_type_and_traceback_from_the_helper_too(data, tmp_path):
    for names in (["nothing.png", "scene.png"], ["scene.png", "nothing.png"]):     # the worker's, a helper's
        with PlotWorker.start() as worker:
            worker.submit(data, tmp_path, names)
            with pytest.raises(KeyError, match="nothing.png") as caught:
                worker.wait()
        assert isinstance(caught.value.__cause__, PlotWorkerError)
        assert "write_figure" in str(caught.value.__cause__)


def test_a_killed_worker_is_a_plot_worker_error(data, tmp_path):
    with PlotWorker.start() as worker:
        worker.submit(data, tmp_path, ["time_histories.png"])
        os.kill(worker.process.pid, signal.SIGKILL)
        with pytest.raises(PlotWorkerError, match="exit code -9"):
            worker.wait()


@pytest.mark.skipif(not os.path.exists("/proc/self/task"), reason="needs /proc to find the helper")
def test_a_killed_helper_is_a_plot_worker_error(data, tmp_path):
    with PlotWorker.start() as worker:
        worker.submit(data, tmp_path, ["time_histories.png", "scene.png"])
        deadline = time.monotonic() + 10
        while not _children_of(worker.process.pid):
            assert time.monotonic() < deadline
            time.sleep(0.005)
        os.kill(_children_of(worker.process.pid)[0], signal.SIGKILL)
        with pytest.raises(PlotWorkerError, match="helper ended"):
            worker.wait()


@pytest.mark.skipif(not os.path.exists("/proc/self/task"), reason="needs /proc to find the helper")
def test_closing_a_busy_worker_stops_it_and_its_helper_at_once(data, tmp_path):
    worker = PlotWorker.start()
    worker.submit(data, tmp_path, ["scene.png", "time_histories.png"])    # the helper has the slower one
    deadline = time.monotonic() + 10
    while not _children_of(worker.process.pid):
        assert time.monotonic() < deadline
        time.sleep(0.005)
    helper = _children_of(worker.process.pid)[0]
    started = time.perf_counter()
    worker.close()
    assert time.perf_counter() - started < 0.5 and not worker.process.is_alive()
    time.sleep(0.05)
    assert not _running(helper)                   # killed by the worker (a zombie until init reaps it)


def test_an_idle_worker_closes_cleanly():
    worker = PlotWorker.start()
    worker.close()
    assert worker.process.exitcode == 0


def test_ctrl_c_is_left_to_the_command(data, tmp_path):
    with PlotWorker.start() as worker:
        time.sleep(0.2)                                           # past the fork: the handlers are set
        os.kill(worker.process.pid, signal.SIGINT)
        time.sleep(0.2)
        assert worker.process.is_alive()
        worker.submit(data, tmp_path, ["scene.png"])
        assert [p.name for p in worker.wait()] == ["scene.png"]


def test_no_worker_is_forked_beside_a_running_thread():
    stop = threading.Event()
    thread = threading.Thread(target=stop.wait)
    thread.start()
    try:
        assert PlotWorker.start() is None
    finally:
        stop.set()
        thread.join()
