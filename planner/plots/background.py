"""A plan's figures drawn by a worker process started before the plan (a planar plan's, or a
spatial one's: :data:`KINDS`).

Importing matplotlib takes about a third of a second and drawing the two figures about half a
second; ``spacerrt plan`` starts this worker before it plans, so that it imports matplotlib while
the plan runs, then starts the time histories (their axes and ticks) until the plan is done; it
then forks a helper of its own (matplotlib already imported) and the two draw the figures side
by side while the command writes the report and the trajectory.  One worker importing rather
than two leaves the command's plan a core of its own.  The worker is forked: it inherits NumPy
and the command line's modules and starts in milliseconds.  Where that is not possible or not
worth it (no ``fork`` start method, a single core, or another thread running, which makes forking
unsafe) :meth:`PlotWorker.start` returns None and the caller draws the figures itself.

Only the worker writes files, and only into the folder it is given (the result folder's
temporary one): its helper renders its figures in memory and sends them back, so that once the
worker has ended nothing writes there.  The worker reports every path written and sends back any
exception; the caller raises it, so a failed plot leaves no partial result folder behind.  The
worker leads a process group of its own, which its helper joins, so that both are stopped at
once (without a group it draws everything itself); on Linux each is also killed when the process
that forked it ends, so neither draws on for a command that is gone.
"""
from __future__ import annotations

import contextlib
import ctypes
import importlib
import multiprocessing
import os
import pickle
import signal
import threading
import traceback
from pathlib import Path

from .plan_data import plan_figure_data
from .spatial_data import spatial_figure_data

__all__ = ["PlotWorker", "PlotWorkerError", "KINDS"]

_STOPS = {signal.SIGINT, signal.SIGTERM}   # blocked across the fork: the worker sets its own handlers first

KINDS = {"planar": ("planner.plots.plan", plan_figure_data), "spatial": ("planner.plots.spatial", spatial_figure_data)}
"""A plan's kind: the figure module the worker imports, and what the command sends it of a result."""


class PlotWorkerError(RuntimeError):
    """The worker failed without an exception that could be sent back (it or a helper was
    killed, or its exception does not pickle); the message has the traceback or exit status."""


def _serve(conn, command_end, command: int, module: str) -> None:
    """The worker: import the figure code ``module``, wait for one job, draw it with its helper, answer."""
    command_end.close()      # the command's end, held here too, would hide the command's exit from recv
    _die_with(command)
    leads = _lead_own_group()
    signal.signal(signal.SIGINT, signal.SIG_IGN)      # Ctrl-C is the command's to handle: it closes us
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGTTOU, signal.SIG_IGN)     # a background group may still write to the terminal
    signal.pthread_sigmask(signal.SIG_UNBLOCK, _STOPS)
    try:
        figures = importlib.import_module(module)     # the import this worker exists to do early
    except BaseException as exc:                      # noqa: BLE001 - answered when the figures arrive
        figures, failure = None, _failure(exc)
    frames = {}
    if figures is not None:
        with contextlib.suppress(Exception):          # a head start only: the figures are drawn from scratch
            frames = _prepared_frames(figures, conn)
    try:
        job = conn.recv()
    except EOFError:                                  # the command ended
        return
    if job is None:
        return
    if figures is None:
        answer = failure
    else:
        answer = _draw_job(figures, conn, *job, frames=frames, helpers_allowed=leads)
    try:
        conn.send(answer)
    except OSError:                                   # the command is gone
        pass


def _prepared_frames(figures, conn) -> dict:
    """The figures that can be started before their data (``figures.FRAMES``), their ticks made
    until the job arrives (or the command ends): the wait for a plan's figures does part of their
    drawing.  A frame is never started once the job is there; a failure here only costs that head
    start (the figures are then drawn from scratch)."""
    frames = {}
    for name, make in figures.FRAMES.items():
        if conn.poll():
            return frames
        frames[name] = make()
        for _ in figures.prepare_ticks(frames[name]):
            if conn.poll():
                return frames
    return frames


def _draw_job(figures, conn, data, folder: Path, shares: list[list[str]], *, frames: dict, helpers_allowed: bool):
    """Share 0 drawn here into ``folder`` (into its prepared ``frames``), the others by helpers in
    memory, written here."""
    if not helpers_allowed:    # a helper could not be stopped with this worker: draw everything here
        shares = [[name for share in shares for name in share]]
    helpers = [_fork_helper(figures, data, share, conn) for share in shares[1:]]
    answers = [_answer(lambda name: figures.write_figure(data, folder, name, frames.get(name)), shares[0])]
    for helper in helpers:
        answer = _collect(*helper)
        if answer[0] == "ok":
            for name, png in answer[1]:
                (folder / name).write_bytes(png)
            answer = ("ok", [folder / name for name, _ in answer[1]])
        answers.append(answer)
    failures = [a for a in answers if a[0] != "ok"]
    return failures[0] if failures else ("ok", [path for a in answers for path in a[1]])


def _die_with(parent: int) -> None:
    """Linux: be killed when the process that forked this one ends (PR_SET_PDEATHSIG), so that
    nothing draws on for a command that is gone; elsewhere nothing."""
    try:
        prctl = ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return
    if prctl(1, signal.SIGKILL, 0, 0, 0) == 0 and os.getppid() != parent:
        os._exit(1)                                   # it ended before the request took hold


def _lead_own_group() -> bool:
    """Make this process the leader of a new process group; whether it is one."""
    try:
        os.setpgid(0, 0)
    except OSError:
        pass
    return os.getpgid(0) == os.getpid()


def _failure(exc: BaseException):
    """("error", the exception pickled or None, the traceback) of the exception being handled."""
    text = traceback.format_exc()
    try:
        return ("error", pickle.dumps(exc), text)
    except Exception:                                 # noqa: BLE001 - an exception that does not pickle
        return ("error", None, text)


def _answer(produce, names: list[str]):
    """("ok", [produce(name) for each name]) or :func:`_failure`'s answer."""
    try:
        return ("ok", [produce(name) for name in names])
    except BaseException as exc:                      # noqa: BLE001 - every failure goes back to the caller
        return _failure(exc)


def _fork_helper(figures, data, names: list[str], worker_conn):
    """A child of the worker rendering ``names``: (its pid, the end its answer arrives on)."""
    answer, send = multiprocessing.Pipe(duplex=False)
    worker = os.getpid()
    pid = os.fork()
    if pid == 0:                                      # the helper: render, answer, and leave at once
        try:
            _die_with(worker)
            worker_conn.close()                       # so a dead worker's command sees its end at once
            answer.close()
            send.send(_answer(lambda name: (name, figures.figure_png(data, name)), names))   # writes no file
        finally:
            os._exit(0)
    send.close()
    return pid, answer


def _collect(pid: int, answer):
    """A helper's answer, once it has ended."""
    try:
        result = answer.recv()
    except (EOFError, OSError):                       # it died without answering
        result = None
    answer.close()
    _, status = os.waitpid(pid, 0)
    if result is None:
        result = ("error", None, f"a plotting helper ended with wait status {status}")
    return result


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:                            # not on Linux
        return os.cpu_count() or 1


class PlotWorker:
    """The plot worker of one command: it draws one plan's figures once, in up to ``parallel``
    processes (itself, and a helper it forks when the figures arrive).

    Use as a context manager: leaving it before the figures are drawn kills the worker and its
    helper at once (they have written nothing the command keeps).  The worker leads a process
    group of its own, so the terminal's Ctrl-C does not reach it."""

    def __init__(self, process: multiprocessing.Process, conn, parallel: int, kind: str = "planar"):
        self.process, self._conn, self.parallel, self.kind = process, conn, parallel, kind
        self.pid = process.pid
        self.exitcode: int | None = None          # once closed
        self._answered = self._closed = False

    @classmethod
    def start(cls, parallel: int = 2, *, kind: str = "planar", refuse_beside_threads: bool = True
              ) -> "PlotWorker | None":
        """Fork the worker for the figures of a plan of ``kind`` (a key of :data:`KINDS`), or return
        None where that is not possible or not worth it.

        ``refuse_beside_threads=False`` forks even with other threads running (the test suite's,
        whose threads are idle daemons): a thread holding a lock at the fork would leave the
        worker waiting for it."""
        module = KINDS[kind][0]
        if "fork" not in multiprocessing.get_all_start_methods() or _cores() < 2:
            return None
        if refuse_beside_threads and threading.active_count() > 1:
            return None
        ctx = multiprocessing.get_context("fork")
        parent_end, child_end = ctx.Pipe()
        process = ctx.Process(target=_serve, args=(child_end, parent_end, os.getpid(), module), daemon=True,
                              name="spacerrt-plots")
        blocked = signal.pthread_sigmask(signal.SIG_BLOCK, _STOPS)
        try:
            process.start()
        except OSError:                               # no fork now (no memory, too many processes)
            signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
            parent_end.close()
            child_end.close()
            return None
        try:
            signal.pthread_sigmask(signal.SIG_SETMASK, blocked)   # a Ctrl-C held back arrives here
            child_end.close()
            try:
                os.setpgid(process.pid, process.pid)  # as the worker does: whichever runs first
            except OSError:                           # it did already (or may not): either way done
                pass
            return cls(process, parent_end, max(1, parallel), kind)
        except BaseException:
            process.kill()
            process.join()
            parent_end.close()
            raise

    def submit(self, result, folder: Path | str, names: list[str]) -> None:
        """Send the figures ``names`` (:func:`planner.plots.plan_data.figure_names`, slowest first)
        of ``result`` (a plan of the worker's kind): the first ``parallel - 1`` to a process each,
        the rest to the last."""
        k = min(self.parallel, len(names))
        shares = [names[i:i + 1] for i in range(k - 1)] + [names[k - 1:]]
        data = KINDS[self.kind][1](result)
        try:
            self._conn.send((data, Path(folder), shares))
        except OSError:                               # it died before the figures reached it
            self.process.join()
            raise PlotWorkerError(f"the plotting process ended (exit code {self.process.exitcode}) before "
                                  f"the figures reached it") from None

    def wait(self) -> list[Path]:
        """The paths written, once every figure is drawn; re-raises the exception of a failed one."""
        try:
            answer = self._conn.recv()
            self._answered = True                     # it answers only once its helper has ended
        except (EOFError, OSError):                   # it died without answering: its helper may draw on
            self.process.join()
            answer = ("error", None, f"the plotting process ended with exit code {self.process.exitcode}")
        if answer[0] == "ok":
            return answer[1]
        _, pickled, text = answer
        try:
            error = pickle.loads(pickled) if pickled is not None else None
        except Exception:                             # noqa: BLE001 - pickles, but does not unpickle
            error = None
        if error is None:
            raise PlotWorkerError(text)
        raise error from PlotWorkerError(text)

    def close(self) -> None:
        """Stop the worker: once it has answered it is ending by itself; before that it and its
        helper are killed at once (what it wrote is in a temporary folder the caller removes).
        Closing again does nothing."""
        if self._closed:                              # write_plan_result closes it on failure, then the with
            return
        self._closed = True
        if not self._answered:
            self._kill()
        self.process.join()                           # only the worker writes: nothing writes after this
        self.exitcode = self.process.exitcode
        self._conn.close()
        self.process.close()

    def _kill(self) -> None:
        """SIGKILL to the worker's process group (it and its helper; the group outlives a dead
        worker while its helper runs), else to the worker."""
        try:
            os.killpg(self.process.pid, signal.SIGKILL)
        except OSError:
            self.process.kill()

    def __enter__(self) -> "PlotWorker":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
