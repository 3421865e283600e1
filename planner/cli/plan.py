"""``spacerrt plan`` (one scenario, one planner, one seed) and ``spacerrt demo`` (what ``make demo``
runs: Scenario A)."""
from __future__ import annotations

import argparse
import contextlib
import math
from pathlib import Path

from ..io.paths import REPOSITORY, display_path
from ..io.plan_result import default_plan_folder, result_kind, write_plan_result
from ..io.results_folder import PLAN_RESULT, ResultFolder
from ..plots.background import PlotWorker
from ..registry import planner_names
from ..report import PlanReport, PlanStatus
from ..scenario import apply_overrides, load_scenario, setting_help, with_settings
from ..scenario_spatial import load_any_scenario
from .errors import EXIT_NOT_PROPER, EXIT_OK

__all__ = ["register", "summary_lines", "exit_code"]


def register(sub) -> None:
    p = sub.add_parser("plan", help="plan a collision-free trajectory for a scenario file",
                       epilog="planner settings for --set KEY=VALUE (default, meaning):\n" + setting_help(),
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scenario", help="scenario TOML file")
    p.add_argument("--planner", choices=planner_names(), help="default: the scenario's")
    p.add_argument("--iterations", type=int, help="main-loop iterations (each extends both trees)")
    p.add_argument("--seed", type=int, help="random seed (results are reproducible from it)")
    p.add_argument("--out", help="output folder (default results/<scenario>-<planner>-<iterations>-seed<seed>/ "
                                 "under the current directory); an existing folder is replaced only if it is an "
                                 "earlier plan result")
    p.add_argument("--no-smooth", action="store_true", help="skip the shortcutting step (re-timing still applies)")
    p.add_argument("--no-refine", action="store_true",
                   help="skip the refinement NLP that removes the final tip error (planner.refine)")
    p.add_argument("--no-plots", action="store_true", help="write report.json and trajectory.csv only")
    p.add_argument("--animate", action="store_true", help="also write animation.gif")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a planner setting")
    p.set_defaults(func=run_plan)

    d = sub.add_parser("demo", help="plan Scenario A and print a summary (what `make demo` runs)")
    d.add_argument("--seed", type=int, default=1)
    d.set_defaults(func=run_demo)


def exit_code(report: PlanReport) -> int:
    return EXIT_OK if report.status is PlanStatus.PROPER else EXIT_NOT_PROPER


def summary_lines(report: PlanReport) -> list[str]:
    r, f = report.raw, report.final
    lines = [
        f"{report.scenario} / {report.planner} / seed {report.seed}: "
        + ("PROPER trajectory" if report.success else f"no proper trajectory ({report.status.value})"),
        f"  iterations {report.iterations}, nodes {report.nodes} {report.nodes_per_tree}, "
        f"PEPs {report.peps}, tree distance {report.tree_distance:.4f}",
        f"  raw tip error   {r.tip_position_error_m * 1000:8.2f} mm {math.degrees(r.tip_angle_error_rad):7.3f} deg"
        f"  (satellite {math.degrees(r.final_satellite_angle_rad):6.2f} deg)",
        f"  final tip error {f.tip_position_error_m * 1000:8.2f} mm {math.degrees(f.tip_angle_error_rad):7.3f} deg"
        f"  (satellite {math.degrees(f.final_satellite_angle_rad):6.2f} deg)",
        f"  collision-free {report.collision_free}, min clearance {report.min_clearance_m:.4f} m, "
        f"largest torque {report.max_torque_fraction:.2f} x the limit",
        f"  search {report.search_time_s:.2f} s ({report.us_per_iteration:.1f} us/iteration), "
        f"smoothing {report.plan_time_s - report.search_time_s:.2f} s, verification {report.verify_time_s:.2f} s",
    ]
    return _with_refinement_and_verification(lines, report, "full-dynamics check")


def _with_refinement_and_verification(lines: list[str], report, check: str) -> list[str]:
    """The summary lines with the refinement's (fifth) and the verification's (last) added."""
    ref, v = report.refinement, report.verification
    if ref.enabled:
        outcome = "delivered" if report.refined else f"not delivered: {ref.reason or '?'}"
        lines.insert(4, f"  refinement {ref.status or '?'}, {ref.iterations or 0} IPOPT iterations, "
                        f"{ref.time_s or 0.0:.2f} s, {outcome}")
    if v.success:
        lines.append(f"  {check}: final tip deviation {v.final_tip_deviation_m:.2e} m, "
                     f"momentum |P| {v.max_linear_momentum:.1e}, |L| {v.max_angular_momentum:.1e}"
                     + ("" if v.passed else f"; FAILED: {'; '.join(v.failures)}"))
    return lines


def spatial_summary_lines(report) -> list[str]:
    """The printed summary of a spatial plan's report."""
    r, f = report.raw, report.final

    def errors(e):
        return (f"{e.tip_position_error_m * 1000:8.3f} mm {math.degrees(e.tip_angle_error_rad):7.3f} deg"
                f"  (tilt {math.degrees(e.satellite_tilt_rad):5.2f} deg)")
    lines = [
        f"{report.scenario} / {report.planner} / seed {report.seed}: "
        + ("PROPER trajectory" if report.success else f"no proper trajectory ({report.status.value})"),
        f"  iterations {report.iterations}, nodes {report.nodes} {report.nodes_per_tree}, "
        f"PEPs {report.peps}, tree distance {report.tree_distance:.4f}",
        f"  raw tip error   {errors(r)}" + ("  within tolerance" if report.raw_within_tolerance else ""),
        f"  final tip error {errors(f)}",
        f"  collision-free {report.collision_free}, min clearance {report.min_clearance_m:.4f} m, "
        f"largest torque {report.max_torque_fraction:.3g} x the limit",
        f"  PEPs and search {report.search_time_s:.2f} s ({report.us_per_iteration:.0f} us/iteration), "
        f"post-processing {report.postprocess_time_s:.2f} s, verification {report.verify_time_s:.2f} s",
    ]
    return _with_refinement_and_verification(lines, report, "full (6+n) check")


def run_plan(args) -> int:
    """Plan one scenario, print the summary and write the result folder.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``plan`` (``spacerrt plan --help``).

    Returns
    -------
    int
        The exit code (0 proper, 3 no proper trajectory).
    """
    scenario = load_any_scenario(args.scenario)
    spatial = scenario.kind == "spatial"
    base = scenario.settings
    if args.set:
        scenario = apply_overrides(scenario, args.set)
    for key, value in (("iterations", args.iterations), ("seed", args.seed), ("planner", args.planner)):
        if value is not None:
            scenario = with_settings(scenario, {key: value}, f"--{key}")
    smooth, refine = not args.no_smooth, not args.no_refine
    out = Path(args.out) if args.out else default_plan_folder(scenario, smooth=smooth, refine=refine, base=base)
    folder = ResultFolder.claim(out, result_kind(scenario))     # before planning: a bad --out costs nothing
    with _plot_worker(plots=not args.no_plots, kind=scenario.kind) as worker:
        if spatial:
            from ..spatial.pipeline import plan_spatial as plan
        else:
            from ..pipeline import plan  # imported here: the planner only for the commands that plan
        result = plan(scenario, smooth=smooth, refine=refine, progress=True)
        for line in (spatial_summary_lines if spatial else summary_lines)(result.report):
            print(line)
        write_plan_result(result, folder, plots=not args.no_plots, animate=args.animate, plot_worker=worker)
    print(f"  results in {display_path(folder.path)}")
    return exit_code(result.report)


def _plot_worker(plots: bool, kind: str = "planar"):
    """A worker that imports matplotlib while the plan (of ``kind``) runs and draws its figures, as
    a context that stops it (a context of None where the figures, if any, are drawn in this process)."""
    return (PlotWorker.start(kind=kind) if plots else None) or contextlib.nullcontext()


def run_demo(args) -> int:
    """Plan Scenario A at 10,000 iterations, print the summary and write its folder.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``demo`` (``spacerrt demo --help``).

    Returns
    -------
    int
        The exit code (0 proper, 3 no proper trajectory).
    """
    scenario_file = REPOSITORY / "params/scenarios/scenario_a.toml"
    iterations = 10000
    print(f"planning {display_path(scenario_file)} with BiRRT PVM, {iterations} iterations, seed {args.seed}")
    scenario = with_settings(load_scenario(scenario_file), {"iterations": iterations, "seed": args.seed}, "demo")
    folder = ResultFolder.claim(default_plan_folder(scenario), PLAN_RESULT)
    with _plot_worker(plots=True) as worker:
        from ..pipeline import plan

        result = plan(scenario, progress=True)
        for line in summary_lines(result.report):
            print(line)
        write_plan_result(result, folder, plot_worker=worker)
    print(f"  results and plots in {display_path(folder.path)}/")
    return exit_code(result.report)
