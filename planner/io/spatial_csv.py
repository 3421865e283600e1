"""``trajectory.csv`` of a spatial plan (docs/formats.md): exactly the columns

    t, sat_qw, sat_qx, sat_qy, sat_qz, sat_x, sat_y, sat_z, q1..qn,
    tip_x, tip_y, tip_z, tip_qw, tip_qx, tip_qy, tip_qz

(s, m, rad; inertial axes with the origin at the initial satellite CoM; the satellite quaternion
rotates satellite axes into inertial axes, the tip quaternion is the tip frame's, sign-continuous
along the file)."""
from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..spatial.quaternion import sign_continuous
from .trajectory_csv import TrajectoryFileError, read_rows

__all__ = ["SpatialPlannedTrajectory", "spatial_columns", "write_spatial_csv", "read_spatial_csv",
           "QUATERNION_NORM_TOLERANCE"]

QUATERNION_NORM_TOLERANCE = 1e-6
"""How far from 1 the norm of a quaternion read from a file may be (its 10 significant digits)."""


@dataclass(frozen=True)
class SpatialPlannedTrajectory:
    """The columns of a spatial trajectory file."""
    t: np.ndarray               # (T,) s, strictly increasing
    attitude: np.ndarray        # (T, 4) satellite quaternion (w, x, y, z), unit
    sat_position: np.ndarray    # (T, 3)
    q: np.ndarray               # (T, n)
    tip: np.ndarray             # (T, 7) position, quaternion
    lines: tuple[int, ...] | None = field(default=None, compare=False)   # file line of each row, if read

    @classmethod
    def from_trajectory(cls, traj) -> "SpatialPlannedTrajectory":
        """From a :class:`planner.spatial.timing.SpatialTrajectory` (what a spatial plan delivers)."""
        return cls(t=np.asarray(traj.t, float), attitude=np.asarray(traj.attitude, float),
                   sat_position=np.asarray(traj.sat_position, float), q=np.asarray(traj.q, float),
                   tip=np.asarray(traj.tip, float))


def spatial_columns(n: int) -> list[str]:
    """The columns of an n-joint spatial robot's trajectory file."""
    return (["t", "sat_qw", "sat_qx", "sat_qy", "sat_qz", "sat_x", "sat_y", "sat_z"] + [f"q{i + 1}" for i in range(n)]
            + ["tip_x", "tip_y", "tip_z", "tip_qw", "tip_qx", "tip_qy", "tip_qz"])


def write_spatial_csv(traj, path: Path) -> None:
    """Write a :class:`planner.spatial.timing.SpatialTrajectory`, 10 significant digits."""
    data = np.column_stack([traj.t, traj.attitude, traj.sat_position, traj.q, traj.tip])
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(spatial_columns(traj.q.shape[1]))
        for row in data:
            w.writerow([f"{v:.10g}" for v in row])


def read_spatial_csv(path: Path | str, n: int, robot_file: str = "the robot") -> SpatialPlannedTrajectory:
    """An n-joint spatial robot's trajectory file; every problem is a
    :class:`~planner.io.trajectory_csv.TrajectoryFileError` naming the file, where, and what was expected."""
    a, lines = read_rows(path, spatial_columns(n), n, robot_file)
    for name, cols in (("sat_qw..sat_qz", slice(1, 5)), ("tip_qw..tip_qz", slice(11 + n, 15 + n))):
        norms = np.linalg.norm(a[:, cols], axis=1)
        bad = np.flatnonzero(np.abs(norms - 1.0) > QUATERNION_NORM_TOLERANCE)
        if len(bad):
            raise TrajectoryFileError(path, f"line {lines[bad[0]]}, columns {name}",
                                      f"a unit quaternion (norm 1 within {QUATERNION_NORM_TOLERANCE:g}), "
                                      f"got norm {norms[bad[0]]:.6g} ({norms[bad[0]] - 1:+.2g} from 1)")
    # Whatever wrote the file, its quaternions come back sign-continuous (the test bed interpolates them).
    tip = a[:, 8 + n:15 + n]
    return SpatialPlannedTrajectory(t=a[:, 0], attitude=sign_continuous(a[:, 1:5]), sat_position=a[:, 5:8],
                                    q=a[:, 8:8 + n], tip=np.column_stack([tip[:, :3], sign_continuous(tip[:, 3:])]),
                                    lines=lines)
