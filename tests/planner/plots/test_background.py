"""planner.plots.background: the forked worker (and the helper it forks) draw a plan's figures
into the folder given, byte for byte what the command's own process draws; a failure reaches the
caller with its exception type and traceback (a failed import of the figure code included), a
killed worker or helper as PlotWorkerError; closing kills an unfinished worker and its helper at
once; the worker ends when the command dies; Ctrl-C is left to the command; no worker is forked
beside a running thread or on one core.

The suite itself leaves idle daemon threads behind (Dask's), so these tests start the worker
with ``refuse_beside_threads=False``; the refusal is tested on its own."""
from __future__ import annotations

import multiprocessing
import os
import pickle
import signal
import subprocess
import sys
import threading
import time

import pytest

import planner.plots
from planner.plots import background
from planner.plots import plan as figures
from planner.plots.background import PlotWorker, PlotWorkerError
from planner.plots.plan_data import figure_names, plan_figure_data

from .test_plan import synthetic_result

pytestmark = pytest.mark.skipif("fork" not in multiprocessing.get_all_start_methods() or not os.path.isdir("/proc"),
                                reason="needs the fork start method and /proc")


@pytest.fixture(scope="module")
def data():
    return plan_figure_data(synthetic_result(sample_rate=5.0))


def start(**options) -> PlotWorker:
    worker = PlotWorker.start(refuse_beside_threads=False, **options)
    assert worker is not None, "this machine has a single core"
    return worker


def until(condition, seconds: float = 20.0):
    deadline = time.monotonic() + seconds
    while not condition():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.005)


def children_of(pid: int) -> list[int]:
    with open(f"/proc/{pid}/task/{pid}/children") as fh:
        return [int(p) for p in fh.read().split()]


def running(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] not in ("Z", "X")
    except FileNotFoundError:
        return False


def ignores_sigint(pid: int) -> bool:
    with open(f"/proc/{pid}/status") as fh:
        mask = int(next(line for line in fh if line.startswith("SigIgn:")).split()[1], 16)
    return bool(mask & (1 << (signal.SIGINT - 1)))


@pytest.mark.parametrize("parallel", [1, 2, 3])
def test_the_worker_draws_the_same_files_as_this_process(data, tmp_path, parallel):
    here, there = tmp_path / "here", tmp_path / "there"
    here.mkdir()
    there.mkdir()
    names = figure_names(animate=False)
    for name in names:
        figures.write_figure(data, here, name)
    with start(parallel=parallel) as worker:
        worker.submit(data, there, names)
        written = worker.wait()
    assert [p.name for p in written] == names
    for name in names:
        assert (there / name).read_bytes() == (here / name).read_bytes(), name
    assert sorted(p.name for p in there.iterdir()) == sorted(names)


def test_a_failure_is_raised_with_its_type_and_traceback_from_the_helper_too(data, tmp_path):
    for names in (["nothing.png", "scene.png"], ["scene.png", "nothing.png"]):     # the worker's, the helper's
        with start() as worker:
            worker.submit(data, tmp_path, names)
            with pytest.raises(KeyError, match="nothing.png") as caught:
                worker.wait()
        assert isinstance(caught.value.__cause__, PlotWorkerError)
        assert "write_figure" in str(caught.value.__cause__)


class _Unpicklable(Exception):
    """Pickles (by its args), but its __init__ wants two arguments: loading it fails."""

    def __init__(self, a, b):
        super().__init__(f"{a} and {b}")


def test_an_exception_that_does_not_unpickle_is_a_plot_worker_error_with_the_traceback(data, tmp_path,
                                                                                       monkeypatch):
    with pytest.raises(TypeError):
        pickle.loads(pickle.dumps(_Unpicklable(1, 2)))

    def fail(*args):
        raise _Unpicklable("one", "two")
    monkeypatch.setattr(figures, "write_figure", fail)     # the forked worker inherits it
    with start() as worker:
        worker.submit(data, tmp_path, ["scene.png"])
        with pytest.raises(PlotWorkerError, match="one and two"):
            worker.wait()


def test_a_worker_whose_import_fails_answers_with_the_import_error(data, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "planner.plots.plan", None)      # importing it then raises ImportError
    monkeypatch.delattr(planner.plots, "plan")
    with start() as worker:
        worker.submit(data, tmp_path, ["scene.png"])
        with pytest.raises(ImportError):
            worker.wait()
    assert list(tmp_path.iterdir()) == []


def test_a_worker_that_died_before_the_figures_is_a_plot_worker_error(data, tmp_path):
    with start() as worker:
        os.kill(worker.process.pid, signal.SIGKILL)
        worker.process.join()
        with pytest.raises(PlotWorkerError, match="exit code -9"):
            worker.submit(data, tmp_path, ["scene.png"])
            worker.wait()


def test_a_killed_worker_is_a_plot_worker_error(data, tmp_path):
    with start() as worker:
        worker.submit(data, tmp_path, ["time_histories.png"])
        os.kill(worker.process.pid, signal.SIGKILL)
        with pytest.raises(PlotWorkerError, match="exit code -9"):
            worker.wait()


def test_a_killed_worker_is_noticed_while_its_helper_still_draws(data, tmp_path):
    with start() as worker:
        worker.submit(data, tmp_path, ["scene.png", "time_histories.png"])    # the helper has the slower one
        until(lambda: children_of(worker.pid))
        helper = children_of(worker.pid)[0]
        os.kill(worker.pid, signal.SIGKILL)
        with pytest.raises(PlotWorkerError, match="exit code -9"):
            worker.wait()
        assert running(helper)        # the helper holds no end of the command's pipe
    until(lambda: not running(helper), seconds=5.0)    # closing killed it ...
    time.sleep(0.5)
    assert list(tmp_path.iterdir()) == []               # ... before it could write its figure


def test_a_killed_helper_is_a_plot_worker_error(data, tmp_path):
    with start() as worker:
        worker.submit(data, tmp_path, ["time_histories.png", "scene.png"])
        until(lambda: children_of(worker.process.pid))
        os.kill(children_of(worker.process.pid)[0], signal.SIGKILL)
        with pytest.raises(PlotWorkerError, match="helper ended"):
            worker.wait()


def test_closing_an_unfinished_worker_kills_it_and_its_helper(data, tmp_path):
    worker = start()
    worker.submit(data, tmp_path, ["scene.png", "time_histories.png"])    # the helper has the slower one
    until(lambda: children_of(worker.process.pid))
    helper = children_of(worker.pid)[0]
    worker.close()
    assert worker.exitcode == -signal.SIGKILL
    until(lambda: not running(helper), seconds=5.0)    # killed with it (a zombie until init reaps it) ...
    time.sleep(0.5)
    assert list(tmp_path.iterdir()) == []               # ... before it could write its figure


def test_closing_a_worker_that_got_no_figures_kills_it_at_once():
    worker = start()
    worker.close()
    assert worker.exitcode == -signal.SIGKILL


def test_the_worker_ends_when_the_command_dies():
    code = ("import os, signal, sys\n"
            "from planner.plots.background import PlotWorker\n"
            "worker = PlotWorker.start()\n"
            "print(worker.process.pid, flush=True)\n"
            "os.kill(os.getpid(), signal.SIGKILL)\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    pid = int(proc.stdout.split()[0])
    until(lambda: not running(pid))


def test_ctrl_c_is_left_to_the_command(data, tmp_path):
    with start() as worker:
        until(lambda: ignores_sigint(worker.process.pid))
        os.kill(worker.process.pid, signal.SIGINT)
        worker.submit(data, tmp_path, ["scene.png"])
        assert [p.name for p in worker.wait()] == ["scene.png"]


def test_no_worker_is_forked_beside_a_running_thread_or_on_one_core(monkeypatch):
    stop = threading.Event()
    thread = threading.Thread(target=stop.wait)
    thread.start()
    try:
        assert PlotWorker.start() is None
    finally:
        stop.set()
        thread.join()
    monkeypatch.setattr(background, "_cores", lambda: 1)
    assert PlotWorker.start(refuse_beside_threads=False) is None
