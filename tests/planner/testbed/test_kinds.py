"""planner.testbed.kinds: one choice of the planar or the spatial test bed's functions."""
from __future__ import annotations

import pytest

from planner.io.spatial_csv import read_spatial_csv
from planner.io.trajectory_csv import read_csv
from planner.testbed import report, spatial_report
from planner.testbed.kinds import select_testbed
from planner.testbed.run import simulate_run
from planner.testbed.spatial_run import simulate_spatial_run


def test_the_planar_bed_reads_checks_runs_and_reports_with_the_planar_functions():
    bed = select_testbed("planar")
    assert (bed.read, bed.check_start, bed.check_kinematics, bed.run, bed.build_report, bed.write,
            bed.summary_lines) == (read_csv, report.check_start, report.check_kinematics, simulate_run,
                                   report.build_report, report.write_simulation, report.summary_lines)


def test_the_spatial_bed_reads_checks_runs_and_reports_with_the_spatial_functions():
    bed = select_testbed("spatial")
    sr = spatial_report
    assert (bed.read, bed.check_start, bed.check_kinematics, bed.run, bed.build_report, bed.write,
            bed.summary_lines) == (read_spatial_csv, sr.check_spatial_start, sr.check_spatial_kinematics,
                                   simulate_spatial_run, sr.build_spatial_report, sr.write_spatial_simulation,
                                   sr.spatial_summary_lines)


def test_another_kind_is_refused_by_name():
    with pytest.raises(ValueError, match="'planar' or 'spatial' scenario expected, got 'orbital'"):
        select_testbed("orbital")
