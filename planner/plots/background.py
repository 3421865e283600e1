"""A plan's figures drawn by a worker process started before the plan.

Importing matplotlib takes about a third of a second and drawing the two figures about half a
second; ``spacerrt plan`` starts this worker before it plans, so that it imports matplotlib while
the plan runs; once the plan is done it forks a helper of its own (matplotlib already imported)
and the two draw the figures side by side while the command writes the report and the
trajectory.  One worker importing rather than two leaves the command's plan a core of its own.
The worker is forked: it inherits the imported planner and NumPy and starts in milliseconds.
Where forking is not possible or not safe (no ``fork`` start method, or threads already running)
:meth:`PlotWorker.start` returns None and the caller draws the figures itself.

The worker draws only into the folder it is given (the result folder's temporary one), reports
every path written, and sends back any exception; the caller raises it, so a failed plot leaves
no partial result folder behind.
"""
from __future__ import annotations

import multiprocessing
import os
import pickle
import signal
import threading
import traceback
from pathlib import Path

from .plan_data import plan_figure_data

__all__ = ["PlotWorker", "PlotWorkerError"]


class PlotWorkerError(RuntimeError):
    """The worker failed without an exception that could be sent back (it or a helper was
    killed, or its exception does not pickle); the message has the traceback or exit status."""


def _serve(conn) -> None:
    """The worker: import the figure code, wait for one job, draw it with its helpers, answer."""
    try:
        os.setpgid(0, 0)    # a process group of its own, which its helpers join: stopped as one
    except OSError:         # not allowed here: stopping then kills the worker alone (PlotWorker._kill)
        pass
    signal.signal(signal.SIGINT, signal.SIG_IGN)      # Ctrl-C is the command's to handle: it closes us
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    from . import plan as figures  # the import this worker exists to do early
    try:
        job = conn.recv()
    except EOFError:                                  # the command ended without plots
        return
    if job is None:
        return
    data, folder, shares = job
    helpers = [_fork_helper(figures, data, folder, share) for share in shares[1:]]
    answers = [_draw(figures, data, folder, shares[0])] + [_collect(*helper) for helper in helpers]
    failures = [a for a in answers if a[0] != "ok"]
    conn.send(failures[0] if failures else ("ok", [path for a in answers for path in a[1]]))


def _draw(figures, data, folder: Path, names: list[str]):
    """("ok", paths) or ("error", pickled exception or None, traceback)."""
    try:
        return ("ok", [figures.write_figure(data, folder, name) for name in names])
    except BaseException as exc:                      # noqa: BLE001 - every failure goes back to the caller
        text = traceback.format_exc()
        try:
            return ("error", pickle.dumps(exc), text)
        except Exception:                             # noqa: BLE001 - an exception that does not pickle
            return ("error", None, text)


def _fork_helper(figures, data, folder: Path, names: list[str]):
    """A child of the worker drawing ``names``: (its pid, the end its answer arrives on)."""
    answer, send = multiprocessing.Pipe(duplex=False)
    pid = os.fork()
    if pid == 0:                                      # the helper: draw, answer, and leave at once
        try:
            answer.close()
            send.send(_draw(figures, data, folder, names))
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
    _, status = os.waitpid(pid, 0)
    if result is None:
        result = ("error", None, f"a plotting helper ended with wait status {status}")
    return result


class PlotWorker:
    """The plot worker of one command: it draws one plan's figures once, in up to ``parallel``
    processes (itself, and helpers it forks when the figures arrive).

    Use as a context manager: leaving it stops the worker (and its helpers) if still drawing.  The
    worker leads a process group of its own, so the terminal's Ctrl-C does not reach it."""

    def __init__(self, process: multiprocessing.Process, conn, parallel: int):
        self.process, self._conn, self.parallel = process, conn, parallel
        self._busy = False

    @classmethod
    def start(cls, parallel: int = 2) -> "PlotWorker | None":
        """Fork the worker, or return None where that is not possible or not safe."""
        if "fork" not in multiprocessing.get_all_start_methods() or threading.active_count() > 1:
            return None        # forking a process with other threads running can deadlock the child
        ctx = multiprocessing.get_context("fork")
        parent_end, child_end = ctx.Pipe()
        process = ctx.Process(target=_serve, args=(child_end,), daemon=True, name="spacerrt-plots")
        process.start()
        child_end.close()
        try:
            os.setpgid(process.pid, process.pid)      # as the worker does: whichever runs first
        except OSError:                               # it did already (or is gone): either way done
            pass
        return cls(process, parent_end, max(1, parallel))

    def submit(self, result, folder: Path | str, names: list[str]) -> None:
        """Send the figures ``names`` (:func:`planner.plots.plan_data.figure_names`, slowest first)
        of ``result``: the first ``parallel - 1`` to a process each, the rest to the last."""
        k = min(self.parallel, len(names))
        shares = [names[i:i + 1] for i in range(k - 1)] + [names[k - 1:]]
        self._conn.send((plan_figure_data(result), Path(folder), shares))
        self._busy = True

    def wait(self) -> list[Path]:
        """The paths written, once every figure is drawn; re-raises the exception of a failed one."""
        try:
            answer = self._conn.recv()
        except (EOFError, OSError):                   # it died without answering
            self.process.join()
            answer = ("error", None, f"the plotting process ended with exit code {self.process.exitcode}")
        self._busy = False
        if answer[0] == "ok":
            return answer[1]
        _, exc, text = answer
        if exc is not None:
            raise pickle.loads(exc) from PlotWorkerError(text)
        raise PlotWorkerError(text)

    def close(self) -> None:
        """Stop the worker: still drawing, it and its helpers are killed at once (their files are
        in a temporary folder the caller removes); idle, it is told to exit."""
        if not self._busy:
            try:
                self._conn.send(None)
            except OSError:                           # it has exited already
                pass
            self.process.join(timeout=2.0)
        if self.process.is_alive():                   # drawing, still importing, or stuck
            self._kill()
        self.process.join()
        self._conn.close()
        self._busy = False

    def _kill(self) -> None:
        """SIGKILL to the worker's process group (it and its helpers), else to the worker."""
        try:
            os.killpg(self.process.pid, signal.SIGKILL)
        except OSError:
            self.process.kill()

    def __enter__(self) -> "PlotWorker":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
