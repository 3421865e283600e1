"""``spacerrt bench-plan``: one planner on one scenario over many seeds, in parallel workers.

Prints per-seed results and a summary: proper trajectories, mean raw (connected, unsmoothed)
and final tip errors, search time per iteration and its ratio to the compiled propagation
kernel's batched cost for two extensions (measured in the same run).

That floor is measured where the search extends: from nodes of the runs' own trees, toward
random seeds.  From one node (Scenario A's start at rest, where an earlier version measured it)
an extension costs about 30 % less: sin and cos take a different branch for each range of their
argument, and only when the joint angles stay close together (within ±0.3 rad, measured) does the
branch predictor always guess right; across the joint limits, as in the trees, it does not.
That figure is printed too.
"""
from __future__ import annotations

import os
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

__all__ = ["run_plan_benchmark"]


def _one(args):
    scenario, iterations, seed, planner, smooth, overrides = args
    from .api import plan
    from .scenario import apply_overrides, load_scenario
    sc = apply_overrides(load_scenario(scenario), overrides)
    result = plan(sc, iterations=iterations, seed=seed, planner=planner, smooth=smooth)
    r = result.report
    row = {k: r[k] for k in ("seed", "success", "nodes", "tree_distance", "raw", "final", "search_time_s",
                             "us_per_iteration", "collision_free")}
    # A sample of the trees' nodes, where the floor is measured (FLOOR_NODES in all).
    rng = np.random.default_rng(seed)
    trees = result.search.trees
    row["floor_nodes"] = np.concatenate([t.nodes[rng.integers(0, len(t), FLOOR_NODES // len(trees))]
                                         for t in trees])
    return row


FLOOR_NODES = 4096


def _kernel_floor_us(scenario_path, nodes: np.ndarray | None = None) -> float:
    """Two batched PVM extensions (µs): from `nodes` (default: the start, at rest) toward random seeds."""
    from .extend import PVMExtender
    from .model import load_model
    from .scenario import load_scenario
    from .space import StateSpace
    sc = load_scenario(scenario_path)
    model = load_model(sc.robot.path)
    f = model.fn["extend_pvm"]
    rng = np.random.default_rng(0)
    if nodes is None:
        nodes = np.tile(np.r_[0.0, sc.start.joints, np.zeros(model.n + 1)], (FLOOR_NODES, 1))
        seeds = nodes[:, :model.n + 1] + rng.uniform(-1, 1, (FLOOR_NODES, model.n + 1))
    else:
        seeds = StateSpace.for_scenario(sc).sample(rng, len(nodes))[:, :model.n + 1]
    gains = PVMExtender(model, sc.settings, +1).gains
    # The least of 20 batches: a shared machine slows some of them down, never speeds one up.
    best = min(_timed(lambda: f.batch(nodes, seeds, gains)) for _ in range(20))
    return 2 * best / len(nodes) * 1e6


def _timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def run_plan_benchmark(scenario, *, iterations: int, seeds: int, first_seed: int = 1, planner=None,
                       workers: int | None = None, smooth: bool = True, overrides=(), out=print) -> dict:
    from tqdm import tqdm
    workers = workers or os.cpu_count() or 1
    jobs = [(str(scenario), iterations, s, planner, smooth, list(overrides)) for s in range(first_seed, first_seed + seeds)]
    rows = []
    with ProcessPoolExecutor(max_workers=workers) as pool:
        for row in tqdm(pool.map(_one, jobs), total=len(jobs), desc="bench-plan", disable=None, leave=False):
            rows.append(row)
            out(f"seed {row['seed']:3d}: {'proper' if row['success'] else 'NOT proper'}; raw "
                f"{row['raw']['tip_position_error_m'] * 1000:7.2f} mm {row['raw']['tip_angle_error_rad']:.4f} rad; "
                f"final {row['final']['tip_position_error_m'] * 1000:7.2f} mm "
                f"{row['final']['tip_angle_error_rad']:.4f} rad; nodes {row['nodes']}; "
                f"search {row['search_time_s']:.2f} s")
    nodes = np.concatenate([r.pop("floor_nodes") for r in rows])
    floor = _kernel_floor_us(scenario, nodes[np.random.default_rng(0).permutation(len(nodes))[:FLOOR_NODES]])
    floor_at_start = _kernel_floor_us(scenario)
    raw_p = np.array([r["raw"]["tip_position_error_m"] for r in rows])
    raw_a = np.array([r["raw"]["tip_angle_error_rad"] for r in rows])
    us = np.array([r["us_per_iteration"] for r in rows])
    summary = {"runs": len(rows), "proper": int(sum(r["success"] for r in rows)),
               "raw_position_mean_m": float(raw_p.mean()), "raw_angle_mean_rad": float(raw_a.mean()),
               "us_per_iteration_mean": float(us.mean()), "kernel_floor_us": floor,
               "ratio_to_floor": float(us.mean() / floor), "kernel_floor_at_start_us": floor_at_start,
               "ratio_to_floor_at_start": float(us.mean() / floor_at_start)}
    out(f"{scenario}: {summary['proper']}/{summary['runs']} proper at {iterations} iterations; mean raw error "
        f"{summary['raw_position_mean_m']:.4f} m {summary['raw_angle_mean_rad']:.4f} rad; "
        f"{summary['us_per_iteration_mean']:.1f} us/iteration ({workers} workers in parallel); kernel floor "
        f"(2 batched extensions from the trees' nodes) {floor:.2f} us/iteration, ratio "
        f"{summary['ratio_to_floor']:.2f}; from the start at rest {floor_at_start:.2f} us, ratio "
        f"{summary['ratio_to_floor_at_start']:.2f}")
    return summary
