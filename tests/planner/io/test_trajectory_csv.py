"""planner.io.trajectory_csv: the column lists, an exact write/read round trip (10 significant digits),
and each way a trajectory file is refused: a TrajectoryFileError (a SpecError, so exit 2) naming the
file, the line, header or rows, and what was expected."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from modelgen.spec import SpecError
from planner.io.trajectory_csv import (
    PlannedTrajectory,
    TrajectoryFileError,
    columns,
    leading_columns,
    read_csv,
    read_rows,
    write_csv,
)

HEADER_2 = "t,sat_angle,q1,q2,sat_x,sat_y,tip_x,tip_y,tip_angle"


def trajectory(n=2, samples=5, seed=0):
    rng = np.random.default_rng(seed)
    return SimpleNamespace(t=np.linspace(0.0, 2.0, samples), sat_angle=rng.normal(size=samples),
                           q=rng.normal(size=(samples, n)), sat_position=rng.normal(size=(samples, 2)),
                           tip=rng.normal(size=(samples, 3)), sat_rate=rng.normal(size=samples),
                           dq=rng.normal(size=(samples, n)), torque=rng.normal(size=(samples, n)))


def refused(path, n, *fragments, robot_file="the robot"):
    with pytest.raises(TrajectoryFileError) as info:
        read_csv(path, n, robot_file)
    message = str(info.value)
    assert message.startswith(f"{path}: "), message
    for fragment in fragments:
        assert fragment in message, (fragment, message)
    return info.value


def test_column_lists_follow_the_documented_layout():
    assert leading_columns(2) == HEADER_2.split(",")
    assert columns(2) == HEADER_2.split(",") + ["sat_rate", "dq1", "dq2", "u1", "u2"]
    assert leading_columns(1)[:3] == ["t", "sat_angle", "q1"] and len(columns(5)) == 7 + 5 + 1 + 5 + 5


def test_write_then_read_gives_the_leading_columns_to_ten_significant_digits(tmp_path):
    traj = trajectory(n=3)
    path = tmp_path / "trajectory.csv"
    write_csv(traj, path)
    rows = path.read_text().splitlines()
    assert rows[0].split(",") == columns(3) and len(rows) == 6
    assert rows[1].split(",")[0] == "0" and rows[2].split(",")[0] == "0.5"       # "%.10g": no trailing zeros
    back = read_csv(path, 3)
    for name in ("t", "sat_angle", "q", "sat_position", "tip"):
        np.testing.assert_allclose(getattr(back, name), getattr(traj, name), rtol=5e-10, atol=1e-300)
    assert back.q.shape == (5, 3) and back.sat_position.shape == (5, 2) and back.tip.shape == (5, 3)
    # Every written column, the trailing ones the reader skips too, in the documented order (read by NumPy).
    written = np.loadtxt(path, delimiter=",", skiprows=1)
    want = np.column_stack([traj.t, traj.sat_angle, traj.q, traj.sat_position, traj.tip, traj.sat_rate, traj.dq,
                            traj.torque])
    np.testing.assert_allclose(written, want, rtol=5e-10, atol=1e-300)


def test_planned_trajectory_from_a_trajectory_takes_float_arrays():
    p = PlannedTrajectory.from_trajectory(SimpleNamespace(t=[0, 1], sat_angle=[0, 0], q=[[1], [2]],
                                                          sat_position=[[0, 0], [0, 0]], tip=[[0, 0, 0], [1, 1, 1]]))
    assert p.q.dtype == float and p.q.shape == (2, 1) and p.tip[1].tolist() == [1.0, 1.0, 1.0]


def test_a_reader_takes_padded_headers_blank_lines_and_further_columns(tmp_path):
    path = tmp_path / "t.csv"
    path.write_text(" t , sat_angle,q1,q2,sat_x,sat_y,tip_x,tip_y,tip_angle,extra\n"
                    "0,1,2,3,4,5,6,7,8,x\n\n1,1,2,3,4,5,6,7,8,y\n")
    back = read_csv(path, 2)
    assert back.t.tolist() == [0.0, 1.0] and back.q.tolist() == [[2.0, 3.0]] * 2 and back.tip[0].tolist() == [6, 7, 8]


def test_read_rows_returns_the_expected_columns_in_their_order(tmp_path):
    path = tmp_path / "t.csv"
    path.write_text("t,a,q1,b\n0,1,2,3\n0.5,4,5,6\n")
    np.testing.assert_array_equal(read_rows(path, ["t", "a", "q1"], 1)[0], [[0, 1, 2], [0.5, 4, 5]])


def test_a_folder_a_missing_file_and_a_binary_file_are_refused(tmp_path):
    refused(tmp_path, 2, "<file>", "this is a folder")
    refused(tmp_path / "nope.csv", 2, "<file>", "a readable trajectory CSV file (No such file or directory)")
    (tmp_path / "bin.csv").write_bytes(b"\xff\xfe\x00binary")
    refused(tmp_path / "bin.csv", 2, "<file>", "a CSV text file")


def test_an_empty_file_and_a_wrong_header_are_refused(tmp_path):
    (tmp_path / "empty.csv").write_text("")
    refused(tmp_path / "empty.csv", 2, "line 1", "the file is empty")
    (tmp_path / "h.csv").write_text("time,sat_angle,q1,q2,sat_x,sat_y,tip_x,tip_y,tip_angle\n0,0,0,0,0,0,0,0,0\n")
    refused(tmp_path / "h.csv", 2, "header", f"columns {HEADER_2}[,...]", "got time,sat_angle")


def test_a_wrong_joint_count_names_the_robot_and_both_counts(tmp_path):
    path = tmp_path / "t.csv"
    path.write_text(HEADER_2 + "\n" + "0," * 8 + "0\n" + "1," * 8 + "1\n")
    refused(path, 3, "header", "3 joint columns q1..q3 for robot.toml (3 links), got 2", robot_file="robot.toml")


@pytest.mark.parametrize("row, fragments", [
    ("0,0,0,0,0,0,0,0", ("line 3", "9 fields as in the header, got 8")),
    ("1,0,x,0,0,0,0,0,0", ("line 3", "numbers in the columns t,sat_angle")),
    ("1,0,0,nan,0,0,0,0,0", ("line 3", "finite numbers (no nan or inf)")),
    ("1,0,0,0,0,0,0,-inf,0", ("line 3", "finite numbers")),
], ids=["field count", "not a number", "nan", "-inf"])
def test_a_bad_row_is_named_by_its_line(tmp_path, row, fragments):
    path = tmp_path / "t.csv"
    path.write_text(f"{HEADER_2}\n0,0,0,0,0,0,0,0,0\n{row}\n2,0,0,0,0,0,0,0,0\n")
    refused(path, 2, *fragments)


def test_a_stray_quote_is_named_by_the_line_of_its_row(tmp_path):
    """A lone double quote opens a quoted field that runs on to the end of the file; the csv
    module then fails far from it (here on its field limit), and the error names where that row
    starts."""
    path = tmp_path / "t.csv"
    rows = "".join(f"{k},0,0,0,0,0,0,0,0\n" for k in range(20000))
    path.write_text(f"{HEADER_2}\n0,0,0,0,0,0,0,0,0\n\"{rows}")
    refused(path, 2, "line 3", "the row from here does not parse", "field larger than field limit", "unclosed quote")


def test_lines_are_the_files_lines_after_a_quoted_field_over_two_lines(tmp_path):
    """A closed quoted field spanning two lines: the rows after it are still named by the file's
    lines; an unclosed one near the end (short enough to parse) is named with the hint."""
    path = tmp_path / "t.csv"
    row = "0,0,0,0,0,0,0,0,0\n"
    path.write_text(f'{HEADER_2},note\n{row[:-1]},"a\nb"\n1,0,0,0,0,0,0,0,0,x\n1,0,0,0,0,0,0,0,0,y\n')
    refused(path, 2, "line 5", "t strictly increasing, got 1 after 1")
    path.write_text(f"{HEADER_2}\n{row}1,0,0,0,0,0,0,0,0\n\"2,0,0,0,0,0,0,0,0\n3,0,0,0,0,0,0,0,0\n")
    refused(path, 2, "line 4", "9 fields as in the header, got 1", "an unclosed quote?")
    path.write_text(f'{HEADER_2}\n{row}1,0,0,0,0,0,0,0,0\n2,0,0,0,0,0,0,0,"0\n3,0,0,0,0,0,0,0,0\n')
    refused(path, 2, "line 4", "numbers in the columns", "an unclosed quote?")      # the field count still right


def test_fewer_than_two_samples_are_refused(tmp_path):
    path = tmp_path / "t.csv"
    path.write_text(f"{HEADER_2}\n0,0,0,0,0,0,0,0,0\n\n")
    refused(path, 2, "rows", "at least 2 samples, got 1")


def test_time_going_back_names_the_line_and_both_times(tmp_path):
    path = tmp_path / "t.csv"
    path.write_text(f"{HEADER_2}\n0,0,0,0,0,0,0,0,0\n0.25,0,0,0,0,0,0,0,0\n0.25,0,0,0,0,0,0,0,0\n")
    refused(path, 2, "line 4", "t strictly increasing, got 0.25 after 0.25")


def test_time_going_back_after_a_blank_line_names_the_files_line(tmp_path):
    path = tmp_path / "t.csv"
    path.write_text(f"{HEADER_2}\n\n0,0,0,0,0,0,0,0,0\n1,0,0,0,0,0,0,0,0\n1,0,0,0,0,0,0,0,0\n")
    refused(path, 2, "line 5", "t strictly increasing")        # the file's 5th line repeats t = 1


def test_the_error_is_a_spec_error_with_its_fields():
    err = TrajectoryFileError("runs/t.csv", "line 7", "finite numbers")
    assert isinstance(err, SpecError) and isinstance(err, ValueError)
    assert (err.path, err.key, err.expected) == ("runs/t.csv", "line 7", "finite numbers")
    assert str(err) == "runs/t.csv: line 7: finite numbers"         # no "key '...'" as a robot file's errors have


def test_each_row_knows_its_file_line_past_blank_lines(tmp_path):
    from planner.io.trajectory_csv import file_line

    path = tmp_path / "t.csv"
    path.write_text(f"{HEADER_2}\n\n0,0,0,0,0,0,0,0,0\n\n\n1,0,0,0,0,0,0,0,0\n2,0,0,0,0,0,0,0,0\n")
    planned = read_csv(path, 2)
    assert [file_line(planned, row) for row in range(3)] == [3, 6, 7]
    # A trajectory not read from a file counts from line 2 (the header is line 1).
    assert file_line(PlannedTrajectory(planned.t, planned.sat_angle, planned.q, planned.sat_position, planned.tip),
                     2) == 4
