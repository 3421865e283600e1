"""What differs between the planar and the spatial test bed, chosen once by the scenario's kind:
the trajectory reader, the checks against the scenario and the robot, one run, the report, its
files and the printed summary.  The spatial bed's modules are imported only when it is asked for."""
from __future__ import annotations

from types import SimpleNamespace

__all__ = ["select_testbed"]


def select_testbed(kind: str) -> SimpleNamespace:
    """The functions of the ``"planar"`` or ``"spatial"`` test bed: ``read``, ``check_start``,
    ``check_kinematics``, ``run``, ``build_report``, ``write``, ``summary_lines``."""
    if kind == "spatial":
        from ..io.spatial_csv import read_spatial_csv
        from . import spatial_report as r
        from .spatial_run import simulate_spatial_run
        return SimpleNamespace(read=read_spatial_csv, check_start=r.check_spatial_start,
                               check_kinematics=r.check_spatial_kinematics, run=simulate_spatial_run,
                               build_report=r.build_spatial_report, write=r.write_spatial_simulation,
                               summary_lines=r.spatial_summary_lines)
    if kind != "planar":
        raise ValueError(f"select_testbed: a 'planar' or 'spatial' scenario expected, got {kind!r}")
    from ..io.trajectory_csv import read_csv
    from . import report as r
    from .run import simulate_run
    return SimpleNamespace(read=read_csv, check_start=r.check_start, check_kinematics=r.check_kinematics,
                           run=simulate_run, build_report=r.build_report, write=r.write_simulation,
                           summary_lines=r.summary_lines)
