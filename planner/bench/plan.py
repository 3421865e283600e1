"""``spacerrt bench-plan``: one planner on one scenario (planar or spatial) over many seeds, in
parallel workers.

Prints per-seed results and a summary: proper trajectories, mean raw (connected, unsmoothed)
and final tip errors, the wall time of every stage of each plan (search, connection, smoothing,
refinement, timing, verification, report) and of writing its result folder (output), per run and
in total, search time per iteration and its ratio to the compiled propagation kernel's batched
cost for the lane group of four that holds an iteration's two extensions (``pvm_arithmetic =
"lanes"``, the planar default), or with ``"scalar"`` for two extensions (measured in the same
run).  The model is loaded once per worker, as ``plan()`` with ``model=`` does it; the workers
run in parallel (``--workers 1`` for timings without a neighbour).

That floor is measured where the search extends: from nodes of the runs' own trees, toward
random seeds.  From one node (Scenario A's start at rest, where an earlier version measured it)
an extension costs about 30 % less: sin and cos take a different branch for each range of their
argument, and only when the joint angles stay close together (within ±0.3 rad, measured) does the
branch predictor always guess right; across the joint limits, as in the trees, it does not.
That figure is printed too.
"""
from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import numpy as np

from modelgen.settings import LANES

from ..errors import UserError
from ..io.plan_result import write_plan_result
from ..model import load_model
from ..parallel import run_jobs
from ..pipeline import plan
from ..progress import ProgressBar
from ..resources import check_plan_resources
from ..scenario import apply_overrides, load_scenario, with_settings
from ..scenario_spatial import load_any_scenario
from ..search.extend import PVMExtender, PVMLaneExtender
from ..search.space import StateSpace
from ..stages import STAGES

__all__ = ["run_plan_benchmark", "FLOOR_NODES"]


def _scenario(scenario, iterations, seed, planner, overrides):
    sc = apply_overrides(load_any_scenario(scenario), overrides)
    for key, value in (("iterations", iterations), ("seed", seed), ("planner", planner)):
        if value is not None:
            sc = with_settings(sc, {key: value}, f"--{key.replace('seed', 'first-seed')}")
    return sc


_MODELS: dict = {}
"""The models loaded by this worker process, by robot file."""


def _one(args):
    scenario, iterations, seed, planner, smooth, overrides, plots = args
    sc = _scenario(scenario, iterations, seed, planner, overrides)
    model = _MODELS.get(sc.robot.path) or _MODELS.setdefault(sc.robot.path, load_model(sc.robot.path))
    spatial = sc.kind == "spatial"
    if spatial:
        from ..spatial.pipeline import plan_spatial as plan_one
    else:
        plan_one = plan
    t0 = time.perf_counter()
    result = plan_one(sc, smooth=smooth, model=model)
    t1 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="spacerrt-bench-plan-") as tmp:
        write_plan_result(result, Path(tmp) / "plan", plots=plots)
    t2 = time.perf_counter()
    r = result.report
    stages = {k: result.stage_seconds[k] for k in STAGES}
    stages["output"] = t2 - t1
    row = {"seed": r.seed, "success": r.success, "nodes": r.nodes, "tree_distance": r.tree_distance, "raw": r.raw,
           "final": r.final, "search_time_s": r.search_time_s, "us_per_iteration": r.us_per_iteration,
           "collision_free": r.collision_free, "stages": stages, "plan_s": t1 - t0, "total_s": t2 - t0}
    if not spatial:     # a sample of the trees' nodes, where the floor is measured (FLOOR_NODES in all)
        rng = np.random.default_rng(seed)
        trees = result.search.trees
        row["floor_nodes"] = np.concatenate([t.nodes[rng.integers(0, len(t), FLOOR_NODES // len(trees))]
                                             for t in trees])
    return row


FLOOR_NODES = 4096


def _kernel_floor_us(sc, nodes: np.ndarray | None = None) -> float:
    """The PVM extensions of one BiRRT iteration (µs) of the runs' scenario ``sc`` (overrides
    applied), batched, from `nodes` (default: the start, at rest) toward random seeds: with
    ``pvm_arithmetic = "lanes"`` (the default) one lane group (SR_LANES extensions' cost for the
    iteration's two, as the search calls it), with ``"scalar"`` two extend_pvm."""
    model = load_model(sc.robot.path)
    rng = np.random.default_rng(0)
    if nodes is None:
        nodes = np.tile(np.r_[0.0, sc.start.joints, np.zeros(model.n + 1)], (FLOOR_NODES, 1))
        seeds = nodes[:, :model.n + 1] + rng.uniform(-1, 1, (FLOOR_NODES, model.n + 1))
    else:
        seeds = StateSpace.for_scenario(sc).sample(rng, len(nodes))[:, :model.n + 1]
    lanes = sc.settings.pvm_arithmetic == "lanes"
    extend = (PVMLaneExtender if lanes else PVMExtender)(model, sc.settings, +1)
    # The least of 20 batches: a shared machine slows some of them down, never speeds one up.
    best = min(_timed(lambda: extend(nodes, seeds)) for _ in range(20))
    return (LANES if lanes else 2) * best / len(nodes) * 1e6


def _breakdown(stages: dict) -> str:
    """``search 0.110, connection 0.010, ...`` in the order of the stages (and their total)."""
    return ", ".join(f"{k} {v:.3f}" for k, v in stages.items()) + f" (sum {sum(stages.values()):.3f})"


def _timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def run_plan_benchmark(scenario, *, iterations: int | None, seeds: int, first_seed: int = 1, planner=None,
                       workers: int | None = None, smooth: bool = True, overrides=(), plots: bool = False,
                       out=print) -> dict:
    """Plan ``seeds`` seeds from ``first_seed`` in parallel and print the figures: per run and in
    total, the wall time of every stage of the plan (:data:`planner.stages.STAGES`) and of
    writing its result folder (``output``: report.json, trajectory.csv and, with ``plots``, the
    plots; into a temporary folder).  ``iterations`` None keeps the scenario's.  A spatial
    scenario is timed the same way, without the kernel floor (its search is Python).  Everything
    is validated here, before a worker starts (SpecError names the file or option and key)."""
    if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 1:
        raise UserError(f"--seeds: an integer >= 1 expected, got {seeds!r}")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise UserError(f"--workers: an integer >= 1 expected, got {workers!r}")
    first, last = (_scenario(scenario, iterations, seed, planner, list(overrides))
                   for seed in (first_seed, first_seed + seeds - 1))
    spatial = first.kind == "spatial"
    if spatial:
        from ..spatial.pipeline import check_spatial_planner
        check_spatial_planner(first)
    for sc in (first, last):
        check_plan_resources(sc)
    iterations = first.settings.iterations          # the scenario's unless --iterations
    workers = workers or os.cpu_count() or 1
    load_model(first.robot.path)                    # a stale model is rebuilt once, here
    jobs = [(str(scenario), iterations, s, planner, smooth, list(overrides), bool(plots))
            for s in range(first_seed, first_seed + seeds)]
    rows = []
    bar = ProgressBar(total=len(jobs), desc="bench-plan", disable=None, leave=False)

    def finished(job, row):
        rows.append(row)
        bar.update(1)
        raw, final = row["raw"], row["final"]
        out(f"seed {row['seed']:3d}: {'proper' if row['success'] else 'NOT proper'}; raw "
            f"{raw.tip_position_error_m * 1000:7.2f} mm {raw.tip_angle_error_rad:.4f} rad; "
            f"final {final.tip_position_error_m * 1000:7.2f} mm {final.tip_angle_error_rad:.4f} rad; "
            f"nodes {row['nodes']}; search {row['search_time_s']:.2f} s")
        out(f"  seconds: {_breakdown(row['stages'])}; plan {row['plan_s']:.3f}, with output {row['total_s']:.3f}")

    try:
        run_jobs(_one, jobs, workers=workers, on_result=finished)
    finally:
        bar.close()
    rows.sort(key=lambda r: r["seed"])
    raw_p = np.array([r["raw"].tip_position_error_m for r in rows])
    raw_a = np.array([r["raw"].tip_angle_error_rad for r in rows])
    us = np.array([r["us_per_iteration"] for r in rows])
    summary = {"runs": len(rows), "proper": int(sum(r["success"] for r in rows)),
               "raw_position_mean_m": float(raw_p.mean()), "raw_angle_mean_rad": float(raw_a.mean()),
               "us_per_iteration_mean": float(us.mean())}
    if not spatial:
        nodes = np.concatenate([r.pop("floor_nodes") for r in rows])
        runs_scenario = apply_overrides(load_scenario(scenario), list(overrides))
        floor = _kernel_floor_us(runs_scenario,
                                 nodes[np.random.default_rng(0).permutation(len(nodes))[:FLOOR_NODES]])
        floor_at_start = _kernel_floor_us(runs_scenario)
        lanes = runs_scenario.settings.pvm_arithmetic == "lanes"
        summary.update({"kernel_floor_us": floor, "ratio_to_floor": float(us.mean() / floor),
                        "kernel_floor_at_start_us": floor_at_start,
                        "ratio_to_floor_at_start": float(us.mean() / floor_at_start)})
    stages = {k: float(sum(r["stages"][k] for r in rows)) for k in rows[0]["stages"]}
    summary["stage_seconds_total"] = stages
    summary["plan_seconds"] = [float(r["plan_s"]) for r in rows]
    plan_s = np.array(summary["plan_seconds"])
    out(f"stages over {len(rows)} runs, total seconds: {_breakdown(stages)}; plan() median {np.median(plan_s):.3f} s "
        f"(min {plan_s.min():.3f}, max {plan_s.max():.3f}), with output "
        f"{np.median([r['total_s'] for r in rows]):.3f} s")
    head = (f"{scenario}: {summary['proper']}/{summary['runs']} proper at {iterations} iterations; mean raw error "
            f"{summary['raw_position_mean_m']:.4f} m {summary['raw_angle_mean_rad']:.4f} rad; "
            f"{summary['us_per_iteration_mean']:.1f} us/iteration ({workers} workers in parallel); ")
    if spatial:         # its search is Python around the generated extend_pvm: no compiled loop to compare
        out(head + "no kernel floor (the spatial search extends one node per generated extend_pvm call)")
        return summary
    out(head + f"kernel floor ({f'its 2 extensions in one lane group of {LANES},' if lanes else '2 batched extensions'}"
        f" from the trees' nodes) {floor:.2f} us/iteration, ratio {summary['ratio_to_floor']:.2f}; from the start "
        f"at rest {floor_at_start:.2f} us, ratio {summary['ratio_to_floor_at_start']:.2f}")
    return summary
