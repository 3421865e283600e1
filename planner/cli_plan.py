"""``spacerrt plan``: one scenario, one planner, one seed."""
from __future__ import annotations

import math
from pathlib import Path

__all__ = ["register", "summary_lines"]


def register(sub, repo: Path) -> None:
    p = sub.add_parser("plan", help="plan a collision-free trajectory for a scenario file")
    p.add_argument("scenario", help="scenario TOML file")
    p.add_argument("--planner", choices=["birrt-pvm", "rrt-pvm", "birrt-torque"], help="default: the scenario's")
    p.add_argument("--iterations", type=int, help="main-loop iterations (each extends both trees)")
    p.add_argument("--seed", type=int, help="random seed (results are reproducible from it)")
    p.add_argument("--out", help="output folder (default results/<scenario>-<planner>-<seed>/)")
    p.add_argument("--no-smooth", action="store_true", help="skip the shortcutting step (re-timing still applies)")
    p.add_argument("--no-refine", action="store_true",
                   help="skip the refinement NLP that removes the final tip error (planner.refine)")
    p.add_argument("--no-plots", action="store_true", help="write report.json and trajectory.csv only")
    p.add_argument("--animate", action="store_true", help="also write animation.gif")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a planner setting")
    p.set_defaults(func=lambda args: run_plan(args, repo))


def summary_lines(report: dict) -> list[str]:
    r, f = report["raw"], report["final"]
    lines = [
        f"{report['scenario']} / {report['planner']} / seed {report['seed']}: "
        f"{'PROPER trajectory' if report['success'] else 'no proper trajectory'}",
        f"  iterations {report['iterations']}, nodes {report['nodes']} {report['nodes_per_tree']}, "
        f"PEPs {report['peps']}, tree distance {report['tree_distance']:.4f}",
        f"  raw tip error   {r['tip_position_error_m'] * 1000:8.2f} mm {math.degrees(r['tip_angle_error_rad']):7.3f} deg"
        f"  (satellite {math.degrees(r['final_satellite_angle_rad']):6.2f} deg)",
        f"  final tip error {f['tip_position_error_m'] * 1000:8.2f} mm {math.degrees(f['tip_angle_error_rad']):7.3f} deg"
        f"  (satellite {math.degrees(f['final_satellite_angle_rad']):6.2f} deg)",
        f"  collision-free {report['collision_free']}, min clearance {report['min_clearance_m']:.4f} m, "
        f"largest torque {report['max_torque_fraction']:.2f} x the limit",
        f"  search {report['search_time_s']:.2f} s ({report['us_per_iteration']:.1f} us/iteration), "
        f"smoothing {report['plan_time_s'] - report['search_time_s']:.2f} s, verification {report['verify_time_s']:.2f} s",
    ]
    ref = report.get("refinement") or {}
    if ref.get("enabled"):
        outcome = "delivered" if report.get("refined") else f"not delivered: {ref.get('reason', '?')}"
        lines.insert(4, f"  refinement {ref.get('status', '?')}, {ref.get('iterations', 0)} IPOPT iterations, "
                        f"{ref.get('time_s', 0.0):.2f} s, {outcome}")
    v = report["verification"]
    if v.get("success"):
        lines.append(f"  full-dynamics check: final tip deviation {v['final_tip_deviation_m']:.2e} m, "
                     f"momentum |P| {v['max_linear_momentum']:.1e}, |L| {v['max_angular_momentum']:.1e}")
    return lines


def run_plan(args, repo: Path) -> int:
    from .api import plan
    from .output import default_out_dir, write_results
    from .scenario import apply_overrides, load_scenario

    scenario = load_scenario(args.scenario)
    if args.set:
        scenario = apply_overrides(scenario, args.set)
    result = plan(scenario, iterations=args.iterations, seed=args.seed, planner=args.planner,
                  smooth=not args.no_smooth, refine=not args.no_refine, progress=True)
    s = result.scenario.settings
    out = Path(args.out) if args.out else default_out_dir(repo, result.scenario.name, s.planner, s.seed)
    write_results(result, out, plots=not args.no_plots, animate=args.animate)
    for line in summary_lines(result.report):
        print(line)
    print(f"  results in {out}")
    return result.exit_code
