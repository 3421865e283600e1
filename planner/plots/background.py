"""A plan's figures drawn by worker processes started before the plan.

Importing matplotlib takes about a third of a second and drawing the two figures about half a
second; ``spacerrt plan`` starts these workers before it plans, so that they import matplotlib
while the plan runs and then draw the figures side by side while the command writes the report
and the trajectory.  The workers are forked: they inherit the imported planner and NumPy and
start in milliseconds.  Where forking is not possible or not safe (no ``fork`` start method,
or threads already running) :meth:`PlotWorkers.start` returns None and the caller draws the
figures itself.

A worker draws only into the folder it is given (the result folder's temporary one), reports
every path it wrote, and sends back any exception; the caller raises it, so a failed plot
leaves no partial result folder behind.
"""
from __future__ import annotations

import multiprocessing
import pickle
import signal
import threading
import traceback
from pathlib import Path

from .plan_data import plan_figure_data

__all__ = ["PlotWorkers", "PlotWorkerError"]


class PlotWorkerError(RuntimeError):
    """A worker failed without an exception that could be sent back (it was killed, or its
    exception does not pickle); the message has the worker's traceback or exit code."""


def _serve(conn) -> None:
    """A worker: import the figure code, wait for one job, draw it, answer."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)      # Ctrl-C is the command's to handle: it closes us
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    from . import plan as figures  # the import this worker exists to do early
    try:
        job = conn.recv()
    except EOFError:                                  # the command ended without plots
        return
    if job is None:
        return
    data, folder, names = job
    try:
        conn.send(("ok", [figures.write_figure(data, folder, name) for name in names]))
    except BaseException as exc:                      # noqa: BLE001 - every failure goes back to the caller
        text = traceback.format_exc()
        try:
            conn.send(("error", pickle.dumps(exc), text))
        except Exception:                             # noqa: BLE001 - an exception that does not pickle
            conn.send(("error", None, text))


class PlotWorkers:
    """Up to ``count`` forked workers, each drawing its share of one plan's figures once.

    Use as a context manager: leaving it stops workers that are still running."""

    def __init__(self, workers: list[tuple[multiprocessing.Process, object]]):
        self._workers = workers
        self._pending: list[tuple[multiprocessing.Process, object]] = []

    @property
    def processes(self) -> list[multiprocessing.Process]:
        """The worker processes (for their pids and exit codes)."""
        return [process for process, _ in self._workers]

    @classmethod
    def start(cls, count: int = 2) -> "PlotWorkers | None":
        """Fork ``count`` workers, or return None where that is not possible or not safe."""
        if "fork" not in multiprocessing.get_all_start_methods() or threading.active_count() > 1:
            return None        # forking a process with other threads running can deadlock the child
        ctx = multiprocessing.get_context("fork")
        workers = []
        for _ in range(count):
            parent_end, child_end = ctx.Pipe()
            process = ctx.Process(target=_serve, args=(child_end,), daemon=True, name="spacerrt-plots")
            process.start()
            child_end.close()
            workers.append((process, parent_end))
        return cls(workers)

    def submit(self, result, folder: Path | str, names: list[str]) -> None:
        """Send the figures ``names`` (:func:`planner.plots.plan_data.figure_names`, slowest first)
        of ``result`` to the workers: the first workers one figure each, the last the rest."""
        data = plan_figure_data(result)
        folder = Path(folder)
        k = len(self._workers)
        shares = [names[i:i + 1] for i in range(k - 1)] + [names[k - 1:]]
        for (process, conn), share in zip(self._workers, shares):
            if share:
                conn.send((data, folder, share))
                self._pending.append((process, conn))
            else:
                conn.send(None)

    def wait(self) -> list[Path]:
        """The paths the workers wrote, once all have answered; re-raises a worker's exception."""
        written, failure = [], None
        for process, conn in self._pending:
            try:
                answer = conn.recv()
            except (EOFError, OSError):               # it died without answering
                process.join()
                answer = ("error", None, f"the plotting process ended with exit code {process.exitcode}")
            if answer[0] == "ok":
                written.extend(answer[1])
            elif failure is None:
                failure = answer
        self._pending = []
        if failure is not None:
            _, exc, text = failure
            if exc is not None:
                raise pickle.loads(exc) from PlotWorkerError(text)
            raise PlotWorkerError(text)
        return written

    def close(self) -> None:
        """Stop the workers: a worker still drawing is terminated at once (its files are in a
        temporary folder the caller removes), an idle one is told to exit."""
        busy = {id(conn) for _, conn in self._pending}
        for process, conn in self._workers:
            if id(conn) in busy:
                process.terminate()
            else:
                try:
                    conn.send(None)
                except OSError:                       # it has exited already
                    pass
        for process, conn in self._workers:
            process.join(timeout=2.0)
            if process.is_alive():                    # still importing, or stuck: not worth waiting for
                process.terminate()
                process.join()
            conn.close()
        self._pending = []

    def __enter__(self) -> "PlotWorkers":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
