"""planner.parallel: run_jobs hands every result (or error) over in this process, in order when it runs the
jobs itself, through a backend when given one, and in worker processes that ignore SIGINT; an interrupt
ends the pool at once; call_job, JobFailed and sigterm_as_interrupt keep their contracts."""
from __future__ import annotations

import math
import multiprocessing
import os
import pickle
import signal
import threading
import time

import pytest

from planner.parallel import JobFailed, call_job, run_jobs, sigterm_as_interrupt


def test_call_job_returns_the_value_or_the_traceback_text():
    assert call_job(math.factorial, 5) == (True, 120)
    ok, text = call_job(math.factorial, -1)
    assert ok is False and text.startswith("Traceback (most recent call last):")
    assert text.rstrip().endswith("ValueError: factorial() not defined for negative values")


def test_job_failed_keeps_its_job_and_text_and_pickles():
    err = JobFailed(("scenario-a", 3), "Traceback ...\nValueError: x")
    assert str(err) == "Traceback ...\nValueError: x" and err.job == ("scenario-a", 3)
    back = pickle.loads(pickle.dumps(err))
    assert type(back) is JobFailed and (back.job, back.text, str(back)) == (err.job, err.text, str(err))


def test_in_this_process_results_come_in_job_order_after_the_initializer():
    events = []
    run_jobs(lambda j: events.append(("run", j)) or j * j, [3, 1, 2], workers=1,
             on_result=lambda job, value: events.append(("result", job, value)),
             initializer=lambda *a: events.append(("init", a)), initargs=("x", 2))
    assert events == [("init", ("x", 2)), ("run", 3), ("result", 3, 9), ("run", 1), ("result", 1, 1), ("run", 2),
                      ("result", 2, 4)]


def test_a_single_job_runs_here_whatever_the_worker_count():
    seen = []
    # A lambda does not pickle: it ran in this process, not in a worker.
    run_jobs(lambda j: threading.get_ident(), ["only"], workers=8, on_result=lambda job, v: seen.append(v))
    assert seen == [threading.get_ident()]


def test_no_jobs_calls_nothing():
    called = []
    run_jobs(math.sqrt, [], workers=4, on_result=called.append, initializer=lambda: called.append("init"))
    run_jobs(math.sqrt, iter(()), workers=1, on_result=called.append, initializer=lambda: called.append("init"))
    assert called == []


def test_errors_go_to_on_error_and_the_other_jobs_go_on():
    results, errors = [], []
    run_jobs(math.factorial, [3, -1, 4], workers=1, on_result=lambda j, v: results.append((j, v)),
             on_error=lambda j, text: errors.append((j, text.splitlines()[-1])))
    assert results == [(3, 6), (4, 24)]
    assert errors == [(-1, "ValueError: factorial() not defined for negative values")]


def test_without_on_error_a_failing_job_raises_job_failed():
    results = []
    with pytest.raises(JobFailed) as info:
        run_jobs(math.factorial, [2, -5, 3], workers=1, on_result=lambda j, v: results.append(v))
    assert info.value.job == -5 and "ValueError" in info.value.text
    assert results == [2]                                   # the jobs after it are not run


def test_a_backend_runs_the_jobs_instead_of_the_pool():
    calls = []

    class Backend:
        def run(self, fn, jobs, **kwargs):
            calls.append((fn, jobs, kwargs))

    on_result, on_error, init, label = (lambda *a: None), (lambda *a: None), (lambda: None), str
    run_jobs(math.sqrt, (j for j in (4, 9)), workers=99, on_result=on_result, on_error=on_error, initializer=init,
             initargs=(1,), backend=Backend(), label=label)
    assert calls == [(math.sqrt, [4, 9], dict(on_result=on_result, on_error=on_error, initializer=init, initargs=(1,),
                                              label=label))]


def test_worker_processes_deliver_results_and_errors_and_ignore_sigint():
    results, errors = {}, {}
    run_jobs(math.factorial, [5, -1, 4, 6], workers=2, on_result=results.__setitem__,
             on_error=lambda j, text: errors.__setitem__(j, text.splitlines()[-1]))
    assert results == {5: 120, 4: 24, 6: 720}
    assert errors == {-1: "ValueError: factorial() not defined for negative values"}
    # Each worker sends itself SIGINT: ignored there (Ctrl-C is this process's to handle), so the job returns.
    delivered = []
    run_jobs(signal.raise_signal, [signal.SIGINT, signal.SIGINT], workers=2,
             on_result=lambda j, v: delivered.append(v))
    assert delivered == [None, None]


def test_an_interrupt_terminates_the_workers_without_waiting_for_their_jobs():
    def on_result(job, value):
        raise KeyboardInterrupt

    t0 = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        run_jobs(time.sleep, [0.0, 60.0, 60.0], workers=2, on_result=on_result)
    assert time.monotonic() - t0 < 20.0                     # not the 60 s of the jobs under way
    deadline = time.monotonic() + 10.0
    while multiprocessing.active_children() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert multiprocessing.active_children() == []


def test_sigterm_as_interrupt_raises_keyboard_interrupt_and_restores_the_handler():
    before = signal.getsignal(signal.SIGTERM)
    with pytest.raises(KeyboardInterrupt):
        with sigterm_as_interrupt():
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(5)                                   # interrupted by the handler long before this ends
    assert signal.getsignal(signal.SIGTERM) is before


def test_sigterm_as_interrupt_leaves_signals_alone_outside_the_main_thread():
    before, inside = signal.getsignal(signal.SIGTERM), []

    def body():
        with sigterm_as_interrupt():
            inside.append(signal.getsignal(signal.SIGTERM))

    thread = threading.Thread(target=body)
    thread.start()
    thread.join(30)
    assert inside == [before] and signal.getsignal(signal.SIGTERM) is before
