"""Jobs on a Dask cluster (``dask.distributed``, the optional ``spacerrt[dask]``): the ``backend``
of :func:`planner.parallel.run_jobs`, for ``spacerrt bench --dask`` and ``spacerrt simulate --dask``.

``--dask local:N`` starts a ``LocalCluster`` of N single-threaded worker processes on this machine
(listening on 127.0.0.1 only, no dashboard); ``--dask tcp://HOST:PORT`` connects to a running
scheduler (``dask scheduler``) and its workers (``dask worker tcp://HOST:PORT``), on any machines.
Before anything is submitted the connection is checked: a scheduler must answer, at least one
worker must be there, every worker must run the same spacerrt code (a hash of its sources)
and the same versions of the packages results depend on, and all of them must compute with the
same numerics (:func:`planner.numerics.numerics_identity`: the machine's SIMD, BLAS and libm
variants), so that a run's doubles do not depend on the worker it landed on.

The contract is run_jobs' own: results come back to this process, which writes them, so a
campaign resumes whatever computed its runs.  Every job is seeded and free of side effects on
the worker, which makes Dask's handling of a lost worker safe: a job under way on a worker that
dies is run again on another (``distributed.scheduler.allowed-failures`` times, 3 by default,
then it is reported failed as ``KilledWorker`` and left for a restart), and its future resolves
once, so a run is never lost and never delivered twice, though it may be computed twice.  A job
that raises is not retried (it would raise again).  On Ctrl-C or SIGTERM the futures are
cancelled and, for ``local:N``, the workers are stopped (the nanny kills a busy one after 4 s);
the workers of a remote cluster finish the job they are in and go idle.

A worker keeps its state from one job to the next: ``initializer(*initargs)`` runs in a worker
process before its first job of a run_jobs call, unless the last initializer it ran was the same
function with the same arguments (which set up the same state), and again whenever it switches
between calls; a worker process runs one job at a time (start workers with ``--nthreads 1``, one
per core).
"""
from __future__ import annotations

import hashlib
import logging
import pickle
import platform
import re
import threading
import uuid
from dataclasses import dataclass
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

from .errors import UserError
from .numerics import numerics_identity
from .parallel import JobFailed, call_job, sigterm_as_interrupt

__all__ = ["DaskTarget", "DaskBackend", "parse_target", "code_identity", "INSTALL_HINT", "CONNECT_TIMEOUT_S"]

INSTALL_HINT = 'pip install "spacerrt[dask]"'
CONNECT_TIMEOUT_S = 10.0
_ADDRESS = re.compile(r"(tcp|tls)://(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9][A-Za-z0-9.-]*):(\d{1,5})")
_PACKAGES = ("numpy", "scipy", "sympy", "casadi")      # results (and model caches) depend on their versions
_TASK_LOCK = threading.Lock()
_ACTIVE = {"token": None}           # the run_jobs call whose initializer last ran in this process


@dataclass(frozen=True)
class DaskTarget:
    text: str                       # as given
    local_workers: int | None       # local:N
    address: str | None             # a scheduler's address


def parse_target(text: str, option: str = "--dask") -> DaskTarget:
    """``local:N`` (N >= 1) or a scheduler address ``tcp://HOST:PORT`` / ``tls://HOST:PORT``;
    UserError naming ``option`` otherwise."""
    text = str(text).strip()
    if text.startswith("local:"):
        count = text.removeprefix("local:")
        if count.isdigit() and int(count) >= 1:
            return DaskTarget(text, int(count), None)
        raise UserError(f"{option} {text}: local:N with N an integer >= 1 expected (N worker processes here)")
    match = _ADDRESS.fullmatch(text)
    if match and 1 <= int(match.group(3)) <= 65535:
        return DaskTarget(text, None, text)
    raise UserError(f"{option} {text!r}: local:N (a cluster of N processes here) or a Dask scheduler's address "
                    f"tcp://HOST:PORT expected (the port of 'dask scheduler' is 8786 by default)")


def code_identity(packages=()) -> dict:
    """What two machines must share to compute the same results: a hash of spacerrt's sources
    (planner and modelgen, kernels included) and the versions of Python and of the packages
    results depend on (and of ``packages``; None where one is not installed)."""
    root = Path(__file__).resolve().parents[1]
    digest = hashlib.sha256()
    for package in ("planner", "modelgen"):
        for path in sorted((root / package).rglob("*")):
            if path.suffix in (".py", ".c", ".h") and "__pycache__" not in path.parts:
                digest.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    identity = {"spacerrt sources sha256": digest.hexdigest(), "python": platform.python_version()}
    for name in (*_PACKAGES, *packages):
        try:
            identity[name] = version(name)
        except PackageNotFoundError:
            identity[name] = None
    return identity


def _run_task(fn, job, initializer, initargs, token):
    """On a worker: the job through :func:`planner.parallel.call_job`, after the initializer of
    its run_jobs call if this process last ran another's (one job per process at a time)."""
    with _TASK_LOCK:
        if initializer is not None and _ACTIVE["token"] != token:
            initializer(*initargs)
            _ACTIVE["token"] = token
        return call_job(fn, job)


def _ignore_interrupts_plugin(distributed):
    """A plugin that makes a LocalCluster's worker processes ignore SIGINT, as the process pool's
    do: Ctrl-C reaches the whole process group, and this process stops them itself (each would
    otherwise print a KeyboardInterrupt traceback)."""
    class IgnoreInterrupts(distributed.WorkerPlugin):
        idempotent = True
        name = "spacerrt-ignore-sigint"

        def setup(self, worker):
            import signal
            import threading
            if threading.current_thread() is threading.main_thread():
                signal.signal(signal.SIGINT, signal.SIG_IGN)

    return IgnoreInterrupts()


def _import_distributed():
    try:
        import distributed
    except ImportError as exc:
        raise UserError(f"--dask: the optional package distributed is not installed ({INSTALL_HINT}): {exc}") from None
    return distributed


class DaskBackend:
    """An open connection to a Dask cluster (a LocalCluster it started, or a scheduler); a context
    manager that closes it (and stops a LocalCluster's workers)."""

    def __init__(self, target: DaskTarget, client, cluster=None):
        self.target, self.client, self.cluster = target, client, cluster
        self.numerics: dict | None = None     # the workers' numerics_identity, once checked

    @classmethod
    def open(cls, target: DaskTarget | str, *, packages=(), timeout: float | None = None) -> "DaskBackend":
        """Start or reach the cluster and check its workers (UserError naming --dask if it cannot
        be used: no scheduler answers within ``timeout`` s (default :data:`CONNECT_TIMEOUT_S`), no
        worker, another spacerrt or package version, workers of different numerics)."""
        target = parse_target(target) if isinstance(target, str) else target
        timeout = CONNECT_TIMEOUT_S if timeout is None else timeout
        distributed = _import_distributed()
        cluster = None
        try:
            if target.local_workers is not None:
                cluster = distributed.LocalCluster(n_workers=target.local_workers, threads_per_worker=1,
                                                   processes=True, host="127.0.0.1", dashboard_address=None,
                                                   silence_logs=logging.ERROR)
                client = distributed.Client(cluster, timeout=timeout)
                client.register_plugin(_ignore_interrupts_plugin(distributed))
            else:
                client = distributed.Client(target.address, timeout=timeout)
        except (OSError, TimeoutError) as exc:
            if cluster is not None:
                cluster.close()
            raise UserError(f"--dask {target.text}: no Dask scheduler answered within {timeout:g} s ({exc}); start "
                            f"one with 'dask scheduler' and workers with 'dask worker ADDRESS'") from None
        backend = cls(target, client, cluster)
        try:
            backend._check(packages, timeout)
        except BaseException:
            backend.close()
            raise
        return backend

    def _check(self, packages, timeout) -> None:
        where = f"--dask {self.target.text}"
        try:
            self.client.wait_for_workers(1, timeout=timeout)
        except TimeoutError:
            raise UserError(f"{where}: the scheduler has no workers after {timeout:g} s (start them with "
                            f"'dask worker {self.client.scheduler.address} --nthreads 1')") from None
        try:
            self.client.get_versions(check=True)
        except ValueError as exc:
            raise UserError(f"{where}: the workers' Dask environment differs from this one: {exc}") from None
        mine = code_identity(packages)
        try:
            theirs = self.client.run(code_identity, packages)
        except Exception as exc:        # a worker that cannot import spacerrt
            raise UserError(f"{where}: the workers cannot run spacerrt ({type(exc).__name__}: {exc}); install it "
                            f"there ({INSTALL_HINT}) at the same version") from None
        for worker, identity in sorted(theirs.items()):
            differ = [f"{k} {identity.get(k)} (here {v})" for k, v in mine.items() if identity.get(k) != v]
            if differ:
                raise UserError(f"{where}: worker {worker} differs from this machine: {'; '.join(differ)}; every "
                                f"machine needs the same spacerrt and packages")
        kinds: dict[tuple, list[str]] = {}
        for worker, identity in sorted(self.client.run(numerics_identity).items()):
            kinds.setdefault(tuple(sorted(identity.items())), []).append(worker)
        if len(kinds) > 1:
            groups = sorted(kinds.items(), key=lambda kind: (-len(kind[1]), kind[1]))
            keys = sorted({k for identity, _ in groups for k, _ in identity})
            differ = [k for k in keys if len({dict(identity).get(k) for identity, _ in groups}) > 1]
            described = "; ".join(f"{', '.join(workers)}: " + ", ".join(f"{k} {dict(identity).get(k)}" for k in differ)
                                  for identity, workers in groups)
            raise UserError(f"{where}: the workers compute with different numerics ({described}); their runs would "
                            f"differ in the last digits (docs/reproducibility.md): use workers on machines of one kind")
        self.numerics = dict(next(iter(kinds)))

    @property
    def label(self) -> str:
        return f"dask {self.target.text}"

    def describe(self) -> dict:
        """What a campaign's manifest records of the cluster."""
        info = self.client.scheduler_info()
        workers = info.get("workers", {})
        return {"kind": "dask", "target": self.target.text, "scheduler": info.get("address"),
                "workers": len(workers), "hosts": sorted({w.get("host") for w in workers.values()}),
                "threads": sum(w.get("nthreads", 0) for w in workers.values()),
                "distributed": version("distributed"), "numerics": self.numerics}

    def run(self, fn, jobs, *, on_result, on_error=None, initializer=None, initargs=(), label=None) -> None:
        """run_jobs' contract on the cluster (see the module docstring)."""
        distributed = _import_distributed()
        jobs = list(jobs)
        call = uuid.uuid4().hex[:10]
        token = hashlib.sha256(pickle.dumps((getattr(initializer, "__qualname__", None), initargs))).hexdigest()
        futures = {}
        try:
            with sigterm_as_interrupt():
                for i, job in enumerate(jobs):      # in the caller's order: the first ones first
                    name = label(job) if label is not None else f"{getattr(fn, '__name__', 'job')}-{i}"
                    future = self.client.submit(_run_task, fn, job, initializer, initargs, token,
                                                key=f"spacerrt-{name}-{call}", pure=False, retries=0,
                                                priority=len(jobs) - i)
                    futures[future] = job
                for future in distributed.as_completed(list(futures)):
                    job = futures.pop(future)
                    try:
                        ok, value = future.result()
                    except Exception as exc:       # KilledWorker: its worker died allowed-failures times
                        ok, value = False, f"{type(exc).__name__}: {exc}"
                    future.release()
                    if ok:
                        on_result(job, value)
                    elif on_error is None:
                        raise JobFailed(job, value)
                    else:
                        on_error(job, value)
        except BaseException:
            if futures:
                self.client.cancel(list(futures), force=True)
            raise

    def close(self) -> None:
        try:
            self.client.close()
        finally:
            if self.cluster is not None:
                self.cluster.close()

    def __enter__(self) -> "DaskBackend":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

