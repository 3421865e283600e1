"""Processes seen through Linux's /proc: a process's children, and whether one still runs (a zombie
does not: it has ended, only its parent has not reaped it), and the signal dispositions of a command
started from a terminal."""
from __future__ import annotations

import signal


def children_of(pid: int) -> list[int]:
    """The children of ``pid`` (none once it has ended)."""
    try:
        with open(f"/proc/{pid}/task/{pid}/children") as fh:
            return [int(p) for p in fh.read().split()]
    except FileNotFoundError:
        return []


def running(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] not in ("Z", "X")
    except FileNotFoundError:
        return False


def as_in_a_terminal() -> None:
    """A ``preexec_fn``: SIGINT and SIGHUP with their default actions, as for a command typed in a
    terminal.  A suite started in the background (``make test &``, ``nohup``) passes them on ignored,
    and a Python started with SIGINT ignored keeps it ignored: a test's Ctrl-C would be lost."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGHUP, signal.SIG_DFL)
