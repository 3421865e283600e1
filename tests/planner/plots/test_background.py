"""planner.plots.background: the forked worker (and the helper it forks) draw a plan's figures
into the folder given, byte for byte what the command's own process draws (a planar plan's and a
spatial one's; each kind's figure module has what the worker calls); a failure reaches the
caller with its exception type and traceback (a failed import of the figure code included), a
killed worker or helper as PlotWorkerError; closing kills an unfinished worker and its helper at
once; the worker ends when the command dies; Ctrl-C is left to the command; no worker is forked
beside a running thread or on one core.

The suite itself leaves idle daemon threads behind (Dask's), so these tests start the worker
with ``refuse_beside_threads=False``; the refusal is tested on its own."""
from __future__ import annotations

import functools
import multiprocessing
import os
import pickle
import signal
import subprocess
import sys
import threading
import time
from types import SimpleNamespace

import pytest
from processes import children_of, running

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
    if worker is None:
        pytest.skip("a single core: no plot worker")
    return worker


def slow(monkeypatch, seconds: float, *names: str) -> None:
    """Make the figure functions ``names`` of planner.plots.plan wait first (a forked worker and
    its helper inherit it): the drawing outlasts whatever a test does meanwhile."""
    for name in names:
        real = getattr(figures, name)
        monkeypatch.setattr(figures, name, lambda *a, _real=real: (time.sleep(seconds), _real(*a))[1])


def until(condition, seconds: float = 20.0):
    deadline = time.monotonic() + seconds
    while not condition():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.005)


def ignores_sigint(pid: int) -> bool:
    with open(f"/proc/{pid}/status") as fh:
        mask = int(next(line for line in fh if line.startswith("SigIgn:")).split()[1], 16)
    return bool(mask & (1 << (signal.SIGINT - 1)))


def assert_the_worker_draws_what_this_process_draws(module, data, tmp_path, before=None, **options):
    """Every PNG figure drawn here by ``module`` and by a worker started with ``options`` (after
    ``before()`` if given): the same files, byte for byte, and nothing else in the worker's folder."""
    here, there = tmp_path / "here", tmp_path / "there"
    here.mkdir(parents=True)
    there.mkdir()
    names = figure_names(animate=False)
    for name in names:
        module.write_figure(data, here, name)
    with start(**options) as worker:
        if before is not None:
            before()
        worker.submit(data, there, names)
        assert [p.name for p in worker.wait()] == names
    for name in names:
        assert (there / name).read_bytes() == (here / name).read_bytes(), name
    assert sorted(p.name for p in there.iterdir()) == sorted(names)


@pytest.mark.parametrize("parallel", [1, 2, 3])
def test_the_worker_draws_the_same_files_as_this_process(data, tmp_path, parallel):
    assert_the_worker_draws_what_this_process_draws(figures, data, tmp_path, parallel=parallel)


def test_the_spatial_worker_draws_the_same_files_as_this_process(tmp_path):
    from timed_moves import spatial_stand_in

    from planner.plots import spatial as spatial_figures
    from planner.plots.spatial_data import spatial_figure_data

    data = spatial_figure_data(spatial_stand_in())
    assert_the_worker_draws_what_this_process_draws(spatial_figures, data, tmp_path, kind="spatial")


def test_each_kinds_figure_module_has_what_the_worker_calls():
    import importlib
    for kind, (module, data) in background.KINDS.items():
        figures_of_kind = importlib.import_module(module)
        assert set(figures_of_kind.FIGURES) == set(figure_names(animate=True)), kind
        assert set(figures_of_kind.PNG_FIGURES) == set(figure_names(animate=False)), kind
        assert set(figures_of_kind.FRAMES) <= set(figures_of_kind.PNG_FIGURES), kind
        assert callable(figures_of_kind.write_figure) and callable(figures_of_kind.figure_png) and callable(data)


def test_a_failure_is_raised_with_its_type_and_traceback_from_the_helper_too(data, tmp_path):
    for names, where in ((["nothing.png", "scene.png"], "write_figure"),     # the worker's own share
                         (["scene.png", "nothing.png"], "figure_png")):      # the helper's, rendered in memory
        with start() as worker:
            worker.submit(data, tmp_path, names)
            with pytest.raises(KeyError, match="nothing.png") as caught:
                worker.wait()
        assert isinstance(caught.value.__cause__, PlotWorkerError)
        assert where in str(caught.value.__cause__)


def test_closing_twice_does_nothing_and_a_failure_through_write_plan_result_keeps_its_type(tmp_path, monkeypatch):
    from planner.io.plan_result import write_plan_result

    result = synthetic_result(sample_rate=5.0)
    report = result.report
    result.report = SimpleNamespace(**vars(report), as_dict=functools.partial(dict, format="spacerrt-plan-result/1",
                                                                              scenario_file="s.toml"))

    def fail(*args):
        raise RuntimeError("the drawing failed")
    monkeypatch.setattr(figures, "write_figure", fail)     # the forked worker inherits it
    with start() as worker:
        with pytest.raises(RuntimeError, match="the drawing failed"):
            write_plan_result(result, tmp_path / "plan", plot_worker=worker)     # closes it on the way out
    worker.close()
    assert worker.exitcode is not None and list(tmp_path.iterdir()) == []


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


def test_a_killed_worker_is_noticed_at_once_and_its_helper_ends_with_it(data, tmp_path, monkeypatch):
    slow(monkeypatch, 5.0, "figure_png")
    with start() as worker:
        worker.submit(data, tmp_path, ["scene.png", "time_histories.png"])
        until(lambda: children_of(worker.pid))
        helper = children_of(worker.pid)[0]
        os.kill(worker.pid, signal.SIGKILL)
        started = time.monotonic()
        with pytest.raises(PlotWorkerError, match="exit code -9"):
            worker.wait()
        assert time.monotonic() - started < 2.5        # not after the helper's 5 s: it holds no end of our pipe
    until(lambda: not running(helper), seconds=2.5)    # killed with the worker (or by closing), not done


def test_a_killed_helper_is_a_plot_worker_error(data, tmp_path, monkeypatch):
    slow(monkeypatch, 5.0, "figure_png")
    with start() as worker:
        worker.submit(data, tmp_path, ["time_histories.png", "scene.png"])
        until(lambda: children_of(worker.process.pid))
        os.kill(children_of(worker.process.pid)[0], signal.SIGKILL)
        with pytest.raises(PlotWorkerError, match="helper ended"):
            worker.wait()


def test_closing_an_unfinished_worker_kills_it_and_its_helper(data, tmp_path, monkeypatch):
    slow(monkeypatch, 5.0, "write_figure", "figure_png")
    worker = start()
    worker.submit(data, tmp_path, ["scene.png", "time_histories.png"])
    until(lambda: children_of(worker.pid))
    helper = children_of(worker.pid)[0]
    worker.close()
    assert worker.exitcode == -signal.SIGKILL and list(tmp_path.iterdir()) == []   # only the worker writes
    until(lambda: not running(helper), seconds=2.5)    # killed with it (a zombie until init reaps it)


def test_closing_a_worker_that_got_no_figures_kills_it_at_once():
    worker = start()
    worker.close()
    assert worker.exitcode == -signal.SIGKILL


_COMMAND_THAT_DIES = """
import os, pickle, signal, sys, time
import planner.plots.plan as figures
from planner.plots.background import PlotWorker
for name in ("write_figure", "figure_png"):       # 10 s of drawing: the worker and helper would outlive us
    real = getattr(figures, name)
    setattr(figures, name, lambda *a, _real=real: (time.sleep(10), _real(*a))[1])
worker = PlotWorker.start()
print(worker.pid, flush=True)
if sys.argv[1] == "drawing":
    worker.submit(pickle.loads(bytes.fromhex(sys.argv[2])), sys.argv[3], ["scene.png", "time_histories.png"])
    while not open(f"/proc/{worker.pid}/task/{worker.pid}/children").read().split():
        time.sleep(0.005)
    print(open(f"/proc/{worker.pid}/task/{worker.pid}/children").read().split()[0], flush=True)
os.kill(os.getpid(), signal.SIGKILL)
"""


@pytest.mark.parametrize("phase", ["waiting", "drawing"])
def test_the_worker_and_its_helper_end_when_the_command_dies(data, tmp_path, phase):
    proc = subprocess.run([sys.executable, "-c", _COMMAND_THAT_DIES, phase, pickle.dumps(data).hex(), str(tmp_path)],
                          capture_output=True, text=True, timeout=60)
    pids = [int(p) for p in proc.stdout.split()]
    try:
        assert proc.returncode == -signal.SIGKILL, proc.stderr
        assert len(pids) == (2 if phase == "drawing" else 1)
        until(lambda: not any(running(p) for p in pids), seconds=3.0)     # long before their 10 s
        assert list(tmp_path.iterdir()) == []
    finally:
        for pid in pids:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass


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


class _Pipe:
    """A pipe end whose job arrives after ``polls`` polls (never if None)."""

    def __init__(self, polls):
        self.polls, self.asked = polls, 0

    def poll(self):
        self.asked += 1
        return self.polls is not None and self.asked > self.polls


def test_the_worker_makes_the_frames_ticks_until_the_job_arrives():
    steps = len(list(figures.prepare_ticks(figures.time_histories_frame())))
    assert steps == 12 * figures._PREPARED_TICKS            # 6 axes, x and y
    for polls, made in ((None, steps), (1, 1), (6, 6)):
        pipe = _Pipe(polls)
        frames = background._prepared_frames(figures, pipe)
        assert list(frames) == ["time_histories.png"] and pipe.asked == made + 1     # one poll before the frame
        axes = frames["time_histories.png"][1].flat
        ticks = sum(len(axis.majorTicks) for ax in axes for axis in (ax.xaxis, ax.yaxis))
        assert ticks == max(made, 12)      # every axis has its first tick from the start
    assert background._prepared_frames(figures, _Pipe(0)) == {}        # the job is there: no frame started


def test_a_failed_head_start_leaves_the_figures_to_be_drawn_from_scratch(data, tmp_path, monkeypatch):
    met = tmp_path / "failed"

    def broken(frame):
        met.touch()                                            # in the worker: the failure was met
        raise RuntimeError("no ticks today")
        yield
    monkeypatch.setattr(figures, "prepare_ticks", broken)     # the forked worker inherits it
    # The job is sent once the worker has met the failure.
    assert_the_worker_draws_what_this_process_draws(figures, data, tmp_path / "drawn",
                                                    before=lambda: until(met.exists))
