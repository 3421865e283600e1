"""A plan's result folder: ``report.json`` (its format tag is the folder's marker), ``trajectory.csv``
and the plots, written into a claimed :class:`planner.io.results_folder.ResultFolder`."""
from __future__ import annotations

import hashlib
import json
from pathlib import Path

from ..plots.plan_data import figure_names
from .jsonable import dumps
from .paths import display_path, results_root
from .results_folder import PLAN_RESULT, SPATIAL_PLAN_RESULT, ResultFolder
from .spatial_csv import write_spatial_csv
from .trajectory_csv import write_csv

__all__ = ["write_plan_result", "default_plan_folder", "result_kind"]


def default_plan_folder(scenario, *, smooth: bool = True, refine: bool = True, base=None) -> Path:
    """``results/<scenario>-<planner>-<iterations>-seed<seed>`` under the current directory: every
    input that changes the result is in the name, settings other than the scenario file's as a
    short hash of them, switched-off stages as ``-nosmooth``/``-norefine``."""
    s = scenario.settings
    name = f"{scenario.name}-{s.planner}-{s.iterations}-seed{s.seed}"
    if base is not None:
        changed = {k: v for k, v in vars(s).items() if getattr(base, k) != v
                   and k not in ("planner", "iterations", "seed")}
        if changed:
            name += "-set" + hashlib.sha256(json.dumps(changed, sort_keys=True).encode()).hexdigest()[:8]
    name += ("" if smooth else "-nosmooth") + ("" if refine else "-norefine")
    return results_root() / name


def write_plan_result(result, out: Path | str | ResultFolder, *, plots: bool = True, animate: bool = False,
                      plot_worker=None) -> Path:
    """Write ``result`` (a :class:`planner.pipeline.PlanResult`) into ``out``.

    Parameters
    ----------
    result : PlanResult
        What :func:`planner.api.plan` returned.
    out : path or ResultFolder
        The folder: new, empty, or an earlier plan result (replaced only once the new one is
        complete); anything else raises :class:`planner.io.results_folder.OutputFolderError`.
    plots, animate : bool
        Also write the scene and time-history plots, and the GIF animation.
    plot_worker : planner.plots.background.PlotWorker, optional
        A worker (of the plan's kind) that draws the figures while this writes the report and
        the trajectory (default: drawn here, after them).

    Returns
    -------
    Path
        The folder written.
    """
    spatial = getattr(result, "kind", "planar") == "spatial"
    folder = out if isinstance(out, ResultFolder) else ResultFolder.claim(out, result_kind(result))
    report = result.report.as_dict()
    report["scenario_file"] = display_path(report["scenario_file"])
    parallel = plots and plot_worker is not None
    with folder.writing() as tmp:
        try:
            if parallel:
                plot_worker.submit(result, tmp, figure_names(animate))
            (tmp / "report.json").write_text(dumps(report))
            (write_spatial_csv if spatial else write_csv)(result.trajectory, tmp / "trajectory.csv")
            if parallel:
                plot_worker.wait()
            elif plots and spatial:
                from ..plots.spatial import write_spatial_plots  # matplotlib only when plots are written
                write_spatial_plots(result, tmp, animate=animate)
            elif plots:
                from ..plots.plan import write_plots
                write_plots(result, tmp, animate=animate)
        except BaseException:
            if parallel:
                plot_worker.close()         # nothing may still write once the temporary folder goes
            raise
    return folder.path


def result_kind(result_or_scenario):
    """The result folder kind of a plan (or of a scenario's plan): planar or spatial."""
    return SPATIAL_PLAN_RESULT if getattr(result_or_scenario, "kind", "planar") == "spatial" else PLAN_RESULT
