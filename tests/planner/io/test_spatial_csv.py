"""planner.io.spatial_csv: the spatial trajectory file's columns, a write/read round trip, quaternions of
either sign read back sign-continuous, and the unit quaternion check (its tolerance, the line and the
columns it names) for any number of joints."""
from __future__ import annotations

import csv
from types import SimpleNamespace

import numpy as np
import pytest

from planner.io.spatial_csv import (
    QUATERNION_NORM_TOLERANCE,
    SpatialPlannedTrajectory,
    read_spatial_csv,
    spatial_columns,
    write_spatial_csv,
)
from planner.io.trajectory_csv import TrajectoryFileError


def unit_quaternions(rng, samples):
    """Slowly turning unit quaternions with positive neighbour products (sign-continuous already)."""
    q = np.array([1.0, 0.1, -0.2, 0.3]) + 0.05 * np.cumsum(rng.normal(size=(samples, 4)), axis=0)
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def trajectory(n, samples=6, seed=0):
    rng = np.random.default_rng(seed)
    tip = np.column_stack([rng.normal(size=(samples, 3)), unit_quaternions(rng, samples)])
    return SimpleNamespace(t=np.linspace(0.0, 1.0, samples), attitude=unit_quaternions(rng, samples),
                           sat_position=rng.normal(size=(samples, 3)), q=rng.normal(size=(samples, n)), tip=tip)


def test_spatial_columns_follow_the_documented_layout():
    assert spatial_columns(2) == ["t", "sat_qw", "sat_qx", "sat_qy", "sat_qz", "sat_x", "sat_y", "sat_z", "q1", "q2",
                                  "tip_x", "tip_y", "tip_z", "tip_qw", "tip_qx", "tip_qy", "tip_qz"]
    assert len(spatial_columns(7)) == 8 + 7 + 7


@pytest.mark.parametrize("n", [1, 6])
def test_write_then_read_round_trips_every_column(tmp_path, n):
    traj = trajectory(n)
    path = tmp_path / "trajectory.csv"
    write_spatial_csv(traj, path)
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == spatial_columns(n) and len(rows) == 7
    digits = [cell.removeprefix("-").split("e")[0].replace(".", "").lstrip("0") for cell in rows[3]]
    assert max(map(len, digits)) == 10                  # 10 significant digits
    back = read_spatial_csv(path, n)
    for name in ("t", "attitude", "sat_position", "q", "tip"):
        np.testing.assert_allclose(getattr(back, name), getattr(traj, name), rtol=5e-10, atol=1e-15)


def test_quaternions_of_either_sign_come_back_sign_continuous(tmp_path):
    """q and -q are one rotation: a file whose writer flipped some rows reads as the unflipped trajectory."""
    traj = trajectory(2, samples=8, seed=4)
    flip = np.array([1, -1, -1, 1, -1, 1, 1, -1.0])[:, None]
    written = SimpleNamespace(**{**vars(traj), "attitude": traj.attitude * flip,
                                 "tip": np.column_stack([traj.tip[:, :3], traj.tip[:, 3:] * flip[::-1]])})
    path = tmp_path / "trajectory.csv"
    write_spatial_csv(written, path)
    back = read_spatial_csv(path, 2)
    # The first row keeps its sign (the satellite's is +, the tip's -); every later row follows its neighbour.
    np.testing.assert_allclose(back.attitude, traj.attitude, rtol=5e-10, atol=1e-15)
    np.testing.assert_allclose(back.tip[:, 3:], -traj.tip[:, 3:], rtol=5e-10, atol=1e-15)
    np.testing.assert_allclose(back.tip[:, :3], traj.tip[:, :3], rtol=5e-10, atol=1e-15)


def test_spatial_planned_trajectory_from_a_trajectory_takes_float_arrays():
    p = SpatialPlannedTrajectory.from_trajectory(SimpleNamespace(t=[0, 1], attitude=[[1, 0, 0, 0]] * 2,
                                                                 sat_position=[[0, 0, 0]] * 2, q=[[1], [2]],
                                                                 tip=[[0, 0, 0, 1, 0, 0, 0]] * 2))
    assert p.attitude.dtype == float and p.q.tolist() == [[1.0], [2.0]] and p.tip.shape == (2, 7)


def write_rows(path, n, attitude, tip_quaternion):
    """Two samples at rest, with the given second-row quaternions (exact text, no rounding)."""
    zeros = ["0"] * (3 + n + 3)
    rows = [spatial_columns(n), ["0", "1", "0", "0", "0", *zeros, "1", "0", "0", "0"],
            ["1", *map(repr, attitude), *zeros, *map(repr, tip_quaternion)]]
    with open(path, "w", newline="") as fh:
        csv.writer(fh).writerows(rows)


@pytest.mark.parametrize("n", [1, 3])
def test_a_quaternion_within_the_norm_tolerance_is_accepted(tmp_path, n):
    path = tmp_path / "t.csv"
    slack = 0.5 * QUATERNION_NORM_TOLERANCE
    write_rows(path, n, [1.0 + slack, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, -(1.0 - slack)])
    back = read_spatial_csv(path, n)
    assert back.attitude[1, 0] == pytest.approx(1.0 + slack, abs=0)
    assert back.q.shape == (2, n) and back.tip.shape == (2, 7)


@pytest.mark.parametrize("n", [1, 3])
@pytest.mark.parametrize("which, columns", [("satellite", "sat_qw..sat_qz"), ("tip", "tip_qw..tip_qz")])
def test_a_quaternion_off_the_unit_sphere_is_refused_naming_its_line_and_columns(tmp_path, n, which, columns):
    path = tmp_path / "t.csv"
    bad = [0.0, 0.6, 0.0, 0.81]         # norm sqrt(0.36 + 0.6561) = 1.0080179
    good = [1.0, 0.0, 0.0, 0.0]
    write_rows(path, n, bad if which == "satellite" else good, bad if which == "tip" else good)
    with pytest.raises(TrajectoryFileError) as info:
        read_spatial_csv(path, n)
    message = str(info.value)
    assert message.startswith(f"{path}: line 3, columns {columns}: a unit quaternion (norm 1 within 1e-06)"), message
    assert message.endswith("got norm 1.00802 (+0.008 from 1)")


def test_a_refused_norm_is_printed_distinguishably_from_1(tmp_path):
    path = tmp_path / "t.csv"
    write_rows(path, 2, [0.0, 0.6, 0.0, 0.800004], [1.0, 0.0, 0.0, 0.0])     # norm 1 + 3.2e-6
    with pytest.raises(TrajectoryFileError) as info:
        read_spatial_csv(path, 2)
    assert str(info.value).endswith("got norm 1 (+3.2e-06 from 1)")


def test_a_wrong_joint_count_names_the_robot(tmp_path):
    path = tmp_path / "t.csv"
    write_rows(path, 2, [1.0, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0])
    with pytest.raises(TrajectoryFileError, match=r"header: 3 joint columns q1..q3 for arm.toml \(3 links\), got 2"):
        read_spatial_csv(path, 3, "arm.toml")
