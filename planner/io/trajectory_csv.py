"""``trajectory.csv``, written by ``spacerrt plan`` and read by ``spacerrt simulate``: one module,
one column list (docs/formats.md).

Columns: ``t, sat_angle, q1..qn, sat_x, sat_y, tip_x, tip_y, tip_angle`` (s, rad, m; inertial
axes with the origin at the initial satellite CoM), then ``sat_rate, dq1..dqn, u1..un``.  A
reader needs the leading columns only; further columns may follow.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from modelgen.spec import SpecError

__all__ = ["PlannedTrajectory", "TrajectoryFileError", "leading_columns", "columns", "write_csv", "read_rows",
           "read_csv", "file_line"]


class TrajectoryFileError(SpecError):
    """A trajectory CSV is unusable; the message names the file, where, and what was expected."""

    def __init__(self, path, where: str, expected: str):
        self.path, self.key, self.expected = str(path), where, expected
        ValueError.__init__(self, f"{path}: {where}: {expected}")


@dataclass(frozen=True)
class PlannedTrajectory:
    """The leading columns of a trajectory file."""
    t: np.ndarray               # (T,) s, strictly increasing
    sat_angle: np.ndarray       # (T,)
    q: np.ndarray               # (T, n)
    sat_position: np.ndarray    # (T, 2)
    tip: np.ndarray             # (T, 3) x, y, angle
    lines: tuple[int, ...] | None = field(default=None, compare=False)   # file line of each row, if read

    @classmethod
    def from_trajectory(cls, traj) -> "PlannedTrajectory":
        """From a :class:`planner.path.timing.Trajectory` (what :func:`planner.api.plan` returns)."""
        return cls(t=np.asarray(traj.t, float), sat_angle=np.asarray(traj.sat_angle, float),
                   q=np.asarray(traj.q, float), sat_position=np.asarray(traj.sat_position, float),
                   tip=np.asarray(traj.tip, float))


def leading_columns(n: int) -> list[str]:
    """The columns every trajectory file of an n-joint robot starts with."""
    return ["t", "sat_angle"] + [f"q{i + 1}" for i in range(n)] + ["sat_x", "sat_y", "tip_x", "tip_y", "tip_angle"]


def columns(n: int) -> list[str]:
    """Every column :func:`write_csv` writes."""
    return leading_columns(n) + ["sat_rate"] + [f"dq{i + 1}" for i in range(n)] + [f"u{i + 1}" for i in range(n)]


def write_csv(traj, path: Path) -> None:
    """Write a :class:`planner.path.timing.Trajectory`, 10 significant digits."""
    n = traj.q.shape[1]
    data = np.column_stack([traj.t, traj.sat_angle, traj.q, traj.sat_position, traj.tip, traj.sat_rate, traj.dq,
                            traj.torque])
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(columns(n))
        for row in data:
            w.writerow([f"{v:.10g}" for v in row])


def file_line(planned, row: int) -> int:
    """The line of a trajectory file that holds data row ``row`` (blank lines are skipped on reading)."""
    return planned.lines[row] if planned.lines is not None else row + 2


def read_rows(path: Path | str, expected: list[str], n: int,
              robot_file: str = "the robot") -> tuple[np.ndarray, tuple[int, ...]]:
    """The ``expected`` leading columns of a trajectory file as a (T, len(expected)) array, rows
    with strictly increasing ``t``, and the file line of each row; every problem is a
    :class:`TrajectoryFileError` naming the file, the line or column, and what was expected.
    ``expected`` holds q1..qn for n joints."""
    path = Path(path)
    if path.is_dir():
        raise TrajectoryFileError(path, "<file>", "a trajectory CSV file; this is a folder")
    rows, starts, start = [], [], 1     # the file line each row starts on (a quoted field may span lines)
    try:
        with open(path, newline="") as fh:
            reader = csv.reader(fh)
            for row in reader:
                rows.append(row)
                starts.append(start)
                start = reader.line_num + 1
    except OSError as exc:
        raise TrajectoryFileError(path, "<file>", f"a readable trajectory CSV file ({exc.strerror})") from None
    except UnicodeDecodeError as exc:
        raise TrajectoryFileError(path, "<file>", f"a CSV text file ({exc})") from None
    except csv.Error as exc:
        # A stray double quote opens a quoted field that runs on to the end of the file.
        raise TrajectoryFileError(path, f"line {start}", f"a CSV row of numbers; the row from here does not "
                                                         f"parse ({exc}; an unclosed quote?)") from None
    if not rows:
        raise TrajectoryFileError(path, "line 1", f"a header {','.join(expected)}[,...]; the file is empty")
    header = [h.strip() for h in rows[0]]
    first = expected.index("q1")
    joints = 0
    while first + joints < len(header) and header[first + joints] == f"q{joints + 1}":
        joints += 1
    after = expected[first + n:]
    if header[:first] == expected[:first] and joints != n and \
            header[first + joints:first + joints + len(after)] == after:
        raise TrajectoryFileError(path, "header", f"{n} joint columns q1..q{n} for {robot_file} "
                                                  f"({n} links), got {joints}")
    if header[:len(expected)] != expected:
        raise TrajectoryFileError(path, "header", f"columns {','.join(expected)}[,...] (docs/formats.md), "
                                                  f"got {','.join(header[:len(expected) + 1])}")
    data, lines = [], []
    for line, row in zip(starts[1:], rows[1:]):
        if not row or all(not c.strip() for c in row):
            continue
        spans = " (a quoted field runs over several lines: an unclosed quote?)" if any("\n" in c for c in row) else ""
        if len(row) != len(header):
            raise TrajectoryFileError(path, f"line {line}", f"{len(header)} fields as in the header, got "
                                                            f"{len(row)}{spans}")
        try:
            values = [float(c) for c in row[:len(expected)]]
        except ValueError:
            raise TrajectoryFileError(path, f"line {line}", "numbers in the columns "
                                                            f"{','.join(expected)}{spans}") from None
        if not all(math.isfinite(v) for v in values):
            raise TrajectoryFileError(path, f"line {line}", "finite numbers (no nan or inf)")
        data.append(values)
        lines.append(line)
    if len(data) < 2:
        raise TrajectoryFileError(path, "rows", f"at least 2 samples, got {len(data)}")
    a = np.array(data)
    t = a[:, 0]
    bad = np.flatnonzero(np.diff(t) <= 0)
    if len(bad):
        k = bad[0] + 1
        raise TrajectoryFileError(path, f"line {lines[k]}", f"t strictly increasing, got {float(t[k]):g} "
                                                            f"after {float(t[k - 1]):g}")
    return a, tuple(lines)


def read_csv(path: Path | str, n: int, robot_file: str = "the robot") -> PlannedTrajectory:
    """The leading columns of an n-joint robot's trajectory file (see :func:`read_rows`)."""
    a, lines = read_rows(path, leading_columns(n), n, robot_file)
    return PlannedTrajectory(t=a[:, 0], sat_angle=a[:, 1], q=a[:, 2:2 + n], sat_position=a[:, 2 + n:4 + n],
                             tip=a[:, 4 + n:7 + n], lines=lines)
