"""planner.plots.background: forked workers draw a plan's figures into the folder given, byte for
byte what the command's own process draws; a worker's failure reaches the caller with its
exception type and traceback, a killed worker as PlotWorkerError; closing stops busy workers at
once; Ctrl-C is left to the command; no worker is forked beside a running thread."""
from __future__ import annotations

import os
import signal
import threading
import time

import pytest

from planner.plots import plan as figures
from planner.plots.background import PlotWorkerError, PlotWorkers
from planner.plots.plan_data import figure_names, plan_figure_data

from .test_plan import synthetic_result

pytestmark = pytest.mark.skipif(PlotWorkers.start(count=0) is None, reason="no fork start method here")


@pytest.fixture(scope="module")
def data():
    return plan_figure_data(synthetic_result(sample_rate=5.0))


def test_the_workers_draw_the_same_files_as_this_process(data, tmp_path):
    here, there = tmp_path / "here", tmp_path / "there"
    here.mkdir()
    there.mkdir()
    for name in figure_names(animate=False):
        figures.write_figure(data, here, name)
    with PlotWorkers.start() as workers:
        workers.submit(data, there, figure_names(animate=False))
        written = workers.wait()
    assert sorted(p.name for p in written) == ["scene.png", "time_histories.png"]
    for name in ("scene.png", "time_histories.png"):
        assert (there / name).read_bytes() == (here / name).read_bytes(), name
    assert all(not p.is_alive() for p in workers.processes)


def test_a_single_worker_draws_every_figure_asked_for(data, tmp_path):
    with PlotWorkers.start(count=1) as workers:
        workers.submit(data, tmp_path, ["scene.png", "time_histories.png"])
        assert sorted(p.name for p in workers.wait()) == ["scene.png", "time_histories.png"]


def test_a_workers_exception_is_raised_with_its_type_and_traceback(data, tmp_path):
    with PlotWorkers.start() as workers:
        workers.submit(data, tmp_path, ["scene.png", "nothing.png"])
        with pytest.raises(KeyError, match="nothing.png") as caught:
            workers.wait()
    assert isinstance(caught.value.__cause__, PlotWorkerError)
    assert "write_figure" in str(caught.value.__cause__)


def test_a_killed_worker_is_a_plot_worker_error(data, tmp_path):
    with PlotWorkers.start(count=1) as workers:
        workers.submit(data, tmp_path, ["time_histories.png"])
        os.kill(workers.processes[0].pid, signal.SIGKILL)
        with pytest.raises(PlotWorkerError, match="exit code -9"):
            workers.wait()


def test_closing_stops_a_busy_worker_at_once_and_an_idle_one_cleanly(data, tmp_path):
    workers = PlotWorkers.start(count=2)
    workers.submit(data, tmp_path, ["time_histories.png"])      # the second worker gets nothing to do
    started = time.perf_counter()
    workers.close()
    assert time.perf_counter() - started < 1.5
    assert all(not p.is_alive() for p in workers.processes)
    assert workers.processes[1].exitcode == 0


def test_ctrl_c_is_left_to_the_command(data, tmp_path):
    with PlotWorkers.start(count=1) as workers:
        time.sleep(0.2)                                           # past the fork: the handlers are set
        os.kill(workers.processes[0].pid, signal.SIGINT)
        time.sleep(0.2)
        assert workers.processes[0].is_alive()
        workers.submit(data, tmp_path, ["scene.png"])
        assert [p.name for p in workers.wait()] == ["scene.png"]


def test_no_worker_is_forked_beside_a_running_thread():
    stop = threading.Event()
    thread = threading.Thread(target=stop.wait)
    thread.start()
    try:
        assert PlotWorkers.start() is None
    finally:
        stop.set()
        thread.join()
