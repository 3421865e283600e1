"""Processes seen through Linux's /proc: a process's children, and whether one still runs (a zombie
does not: it has ended, only its parent has not reaped it)."""
from __future__ import annotations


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
