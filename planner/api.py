"""``planner.plan``: the whole method on one scenario, as the command line runs it.

PEPs -> tree search -> connection -> smoothing -> refinement (NLP) -> time parametrisation ->
verification on the full dynamics -> report.  Pure computation: writing files is :mod:`planner.output`'s job.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from modelgen.spec import SpecError

from .birrt import TreeSearchResult, grow_birrt, grow_rrt
from .collision import CollisionChecker
from .connect import JointPath, choose_connection, satellite_angles, tip_errors
from .extend import EdgeValidator
from .model import Model, load_model
from .pep import find_peps
from .refine import refine_path
from .scenario import Scenario, load_scenario, with_settings
from .smooth import cosine_resample, round_corners, shortcut
from .trajectory import Trajectory, time_parametrise, torque_limited_knots
from .validity import CompiledChecker
from .verify import simulate_full

__all__ = ["plan", "PlanResult", "InvalidStartError", "EXIT_PROPER", "EXIT_NOT_FOUND"]

EXIT_PROPER, EXIT_NOT_FOUND = 0, 3
SEARCH_EXTRA_MARGIN = 0.003      # m: the tree search and the connection keep this much farther off
SMOOTHING_EXTRA_MARGIN = 0.003   # m, see plan()


class InvalidStartError(SpecError):
    """The start configuration is in collision (or violates limits)."""


@dataclass
class PlanResult:
    scenario: Scenario
    report: dict
    search: TreeSearchResult
    peps: np.ndarray
    raw_path: JointPath
    smoothed_q: np.ndarray          # the joint points that were timed: refined if report["refined"]
    trajectory: Trajectory
    model: Model
    unrefined_q: np.ndarray | None = None   # the smoothed points before refinement
    refinement_input_q: np.ndarray | None = None   # what the refinement started from (corners rounded)

    @property
    def success(self) -> bool:
        return bool(self.report["success"])

    @property
    def exit_code(self) -> int:
        return EXIT_PROPER if self.success else EXIT_NOT_FOUND


def _within(errors: dict, goal) -> bool:
    return (errors["tip_position_error_m"] <= goal.position_tolerance
            and errors["tip_angle_error_rad"] <= goal.angle_tolerance)


def plan(scenario: Scenario | str | Path, *, iterations: int | None = None, seed: int | None = None,
         planner: str | None = None, smooth: bool = True, refine: bool = True, progress: bool = False,
         model: Model | None = None, verify: bool = True, settings: dict | None = None) -> PlanResult:
    """Plan one scenario.  ``settings`` overrides planner settings by name (like ``--set``);
    ``refine=False`` skips the refinement NLP (planner.refine) after smoothing."""
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    overrides = dict(settings or {})
    for key, value in (("iterations", iterations), ("seed", seed), ("planner", planner)):
        if value is not None:
            overrides[key] = value
    if overrides:
        scenario = with_settings(scenario, overrides, "plan()")
    s = scenario.settings
    model = model or load_model(scenario.robot.path)
    reference = CollisionChecker.for_scenario(scenario)
    checker = CompiledChecker(model, reference)
    start_q = np.asarray(scenario.start.joints)
    com = model.system_com(scenario.start.sat_angle, start_q)
    if not checker.valid_configurations(model, np.array([scenario.start.sat_angle]), start_q[None, :], com)[0]:
        raise InvalidStartError(scenario.path, "start.joints_deg",
                                "a collision-free start configuration (the arm touches an obstacle, "
                                "the satellite or itself)")
    # Tree paths run along the edges of free space, and the timing spline strays from the
    # resampled path by up to about a millimetre (more at the connection's kink), which would cross
    # the margin there.  So the search, the connection and the resampling see obstacles 3 mm
    # larger than the delivered trajectory is checked against, as the shortcutting does.
    # The start itself may be closer than that (Scenario A's is, by 0.7 mm): then the padding is
    # what the start allows (bisection), else tree 1 could not leave it.
    extra = _start_slack(model, scenario, start_q, com, SEARCH_EXTRA_MARGIN)
    search_reference = CollisionChecker.for_scenario(scenario, extra)
    search_checker = CompiledChecker(model, search_reference)
    t_start = time.perf_counter()
    rng = np.random.default_rng(s.seed)
    bar = _progress_bar(s.iterations, scenario.name, s.planner) if progress else None
    callback = None if bar is None else (lambda k, d: (bar.update(k), bar.set_postfix(distance=f"{d:.4f}",
                                                                                       refresh=False)))
    try:
        if s.planner == "rrt-pvm":
            peps, pep_summary = np.zeros((0, model.node_size)), None
            search = grow_rrt(model, scenario, search_checker, com, rng, progress=callback)
        else:
            pep_result = find_peps(model, scenario, search_reference, com, s)
            peps, pep_summary = pep_result.nodes, pep_result.summary.as_dict()
            search = grow_birrt(model, scenario, search_checker, com, peps, rng, progress=callback,
                                extension="torque" if s.planner == "birrt-torque" else "pvm")
    finally:
        if bar is not None:
            bar.close()
    t_search = time.perf_counter()

    validator = EdgeValidator(model, checker, com, s.edge_resolution)
    search_validator = EdgeValidator(model, search_checker, com, s.edge_resolution)
    raw, connection = choose_connection(model, search, search_validator, com, scenario.goal)
    raw_err = tip_errors(model, com, raw.sat_angle[-1], raw.q[-1], scenario.goal)
    resampled = _resample_collision_free(model, scenario, search_validator, validator, com, raw.q, s.smooth_points)
    points, moves, rounding, rounded_err = resampled, 0, 0, None
    if smooth and s.smooth_sweeps > 0:
        # Shortcut against obstacles inflated a little more than the margin: the timing spline
        # passes within millimetres of the straight segments that the shortcutting checks.
        strict = CompiledChecker(model, CollisionChecker.for_scenario(scenario, SMOOTHING_EXTRA_MARGIN))
        points, moves = _smooth(model, scenario, EdgeValidator(model, strict, com, s.edge_resolution), com,
                                resampled)
    t_smooth = time.perf_counter()
    sat_pts = satellite_angles(model, scenario.start.sat_angle, points)
    smooth_err = tip_errors(model, com, sat_pts[-1], points[-1], scenario.goal)
    unrefined, refinement_input = points, None
    # Candidates in order of preference: the refined path, the smoothed one, the unshortcut one;
    # the first whose timed trajectory is collision-free is delivered (else the last).
    candidates = [(points, False)] + ([(resampled, False)] if moves else [])
    if refine:
        # Shortcutting leaves corners that the timing turns into torque spikes; rounded here, as
        # the refinement then restores the final pose (if it is not delivered, neither is this).
        to_refine = points
        if moves:
            to_refine, rounding = _round_corners(model, scenario, search_validator, points)
            if rounding:
                sat_r = satellite_angles(model, scenario.start.sat_angle, to_refine)
                rounded_err = tip_errors(model, com, sat_r[-1], to_refine[-1], scenario.goal)
        refinement_input = to_refine
        refined = refine_path(model, scenario, to_refine, scenario.start.sat_angle, com)
        refinement = {"enabled": True, **refined.report}
        if refined.delivered:
            candidates.insert(0, (refined.q, True))
    else:
        refinement = {"enabled": False, "delivered": False, "reason": "disabled"}
    for points, is_refined in candidates:
        # Knot times that keep the torque limits where the duration allows (uniform if they are kept).
        _, traj, timing = torque_limited_knots(model, com, scenario.start.sat_angle, points, scenario.duration,
                                               s.sample_rate)
        collision_free = validator.valid_path(traj.configs)
        if collision_free:
            break
        if is_refined:
            refinement.update(delivered=False, reason="the timed refined trajectory collides (dense check)")
    if moves and points is resampled:
        moves = 0           # delivered the unshortcut path rather than a colliding one
    is_refined = bool(is_refined and collision_free)
    final_err = tip_errors(model, com, traj.sat_angle[-1], traj.q[-1], scenario.goal)
    points_xy = model.fn["joint_positions"].batch(traj.sat_angle, traj.q, com)
    clearance = float(checker.clearance(traj.sat_angle, points_xy).min()) if scenario.obstacles else math.inf
    t_done = time.perf_counter()
    verification = simulate_full(model, com, traj) if verify else {"success": False, "message": "skipped"}
    t_verify = time.perf_counter()

    success = bool(collision_free and _within(final_err, scenario.goal))
    report = {
        "scenario": scenario.name,
        "scenario_file": scenario.path,
        "planner": s.planner,
        "seed": s.seed,
        "iterations": s.iterations,
        "success": success,
        "nodes": int(sum(len(t) for t in search.trees)),
        "nodes_per_tree": [len(t) for t in search.trees],
        "peps": int(len(peps)),
        "pep_summary": pep_summary,
        "tree_distance": float(search.distance),
        "connection_offset_rad": raw.offset.tolist(),
        "connection": connection,
        "raw": raw_err,
        "smoothed": smooth_err,
        "final": final_err,
        "refined": is_refined,
        "refinement": refinement,
        "smoothing": {"enabled": bool(smooth), "accepted_moves": int(moves), "points": int(len(resampled)),
                      "rounding_sweeps": int(rounding), "rounded": rounded_err,
                      "rounding_delivered": bool(rounding and is_refined)},
        "collision_free": bool(collision_free),
        "search_margin_m": float(search_reference.margin),
        "min_clearance_m": clearance,
        # The largest |u| / max_torque along the delivered trajectory: the knot times are spread to
        # keep the limits, but a fixed duration cannot always.
        "max_torque_fraction": _max_torque_fraction(model, traj),
        "timing": {"torque_limited_rounds": len(timing), "max_torque_fraction_uniform": timing[0]},
        "plan_time_s": t_smooth - t_start,
        "search_time_s": t_search - t_start,
        "us_per_iteration": (t_search - t_start) / max(1, s.iterations) * 1e6,
        "postprocess_time_s": t_done - t_search,
        "verify_time_s": t_verify - t_done,
        "extension_attempts": search.stats["attempts"],
        "extensions_rejected": search.stats["rejected"],
        "connections_repeated": search.stats["repeated_connections"],   # skipped: exact repeats
        "connections_stalled": search.stats["stalled_connections"],     # dropped: too little progress
        "verification": verification,
        "tolerances": {"position_m": scenario.goal.position_tolerance, "angle_rad": scenario.goal.angle_tolerance},
        "duration_s": scenario.duration,
        "model_hash": model.model_hash,
        "settings": {k: getattr(s, k) for k in s.__dataclass_fields__},
    }
    return PlanResult(scenario=scenario, report=report, search=search, peps=peps, raw_path=raw,
                      smoothed_q=points, trajectory=traj, model=model, unrefined_q=unrefined,
                      refinement_input_q=refinement_input)


def _max_torque_fraction(model, traj) -> float:
    limits = np.array([link.max_torque for link in model.robot.links])
    return float((np.abs(traj.torque) / limits).max())


def _start_slack(model, scenario, start_q, com, most: float, steps: int = 12) -> float:
    """The largest extra margin up to `most` at which the start is still valid (90 % of it)."""
    def valid(extra):
        ref = CollisionChecker.for_scenario(scenario, extra)
        return bool(ref.valid_configurations(model, np.array([scenario.start.sat_angle]), start_q[None, :], com)[0])

    if valid(most):
        return most
    lo, hi = 0.0, most
    for _ in range(steps):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if valid(mid) else (lo, mid)
    return 0.9 * lo


def _resample_collision_free(model, scenario, path_validator, validator, com, q, n_points: int, doublings: int = 3):
    """Cosine resampling (smoothing step (a)) joins points of the tree's path by straight
    segments, which cut its corners, and the timing spline through them strays a little from
    those segments; the number of points is doubled (up to `doublings` times) until both the
    resampled path (by `path_validator`) and its timed trajectory (by `validator`) are collision-free."""
    for k in range(doublings + 1):
        points = cosine_resample(q, n_points * 2 ** k)
        sat = satellite_angles(model, scenario.start.sat_angle, points)
        if path_validator.valid_path(np.column_stack([sat, points])):
            timed = time_parametrise(model, com, scenario.start.sat_angle, points, scenario.duration,
                                     scenario.settings.sample_rate)
            if validator.valid_path(timed.configs):
                break
    return points


def _smooth(model, scenario, validator, com, points):
    """Shortcutting that keeps collision-freedom and never pushes the final tip error past the
    tolerances (smoothing moves the satellite, so it moves the final tip too)."""
    goal, sat0 = scenario.goal, scenario.start.sat_angle
    state = {"sat": satellite_angles(model, sat0, points)}
    state["err"] = tip_errors(model, com, state["sat"][-1], points[-1], goal)
    # Smoothing may trade a little final accuracy for smoothness, but no more than a tenth of
    # the tolerance beyond the unsmoothed error, and never past the tolerance itself.
    err0 = state["err"]
    pos_limit = max(err0["tip_position_error_m"],
                    min(goal.position_tolerance, err0["tip_position_error_m"] + goal.position_tolerance / 10))
    ang_limit = max(err0["tip_angle_error_rad"],
                    min(goal.angle_tolerance, err0["tip_angle_error_rad"] + goal.angle_tolerance / 10))
    lo, hi = goal.sat_angle_range
    keep_range = lo <= state["sat"][-1] <= hi

    def acceptable(candidate, i, j):
        # Only the segments from point i to point j moved.  The satellite-angle increment of a
        # segment depends on its joint path alone, so every later point turns by the same angle.
        inc = model.fn["sat_angle_increment"].batch(candidate[i:j], candidate[i + 1:j + 1])
        moved = state["sat"][i] + np.cumsum(inc)
        sat = np.concatenate([state["sat"][:i + 1], moved, state["sat"][j + 1:] + (moved[-1] - state["sat"][j])])
        err = tip_errors(model, com, sat[-1], candidate[-1], goal)
        if err["tip_position_error_m"] > pos_limit or err["tip_angle_error_rad"] > ang_limit:
            return False
        if keep_range and not lo <= sat[-1] <= hi:
            return False
        # The moved window first (where most moves fail), then the turned rest of the path.
        for a, b in ((i, j + 1), (j, len(sat))):
            if b - a > 1 and not validator.valid_path(np.column_stack([sat[a:b], candidate[a:b]])):
                return False
        state["sat"] = sat
        return True

    s = scenario.settings
    # A path resampled more densely than smooth_points (see _resample_collision_free) gets a
    # proportionally wider window and stride: the same shortcuts in path length, at the same
    # number of trials.
    dense = max(1, len(points) // s.smooth_points)
    window = s.smooth_window * dense
    return shortcut(points, window, s.smooth_sweeps, acceptable, stride=dense)


def _round_corners(model, scenario, validator, points):
    """Corner rounding of the shortcut path (planner.smooth.round_corners) ahead of the
    refinement, which restores the final tip pose and satellite range it changes; collision-
    freedom is all it has to keep (checked at the planning margin, as the search was)."""
    sat0 = scenario.start.sat_angle

    def segments_ok(candidate):
        # The start (fixed) is valid at the planning margin by construction (_start_slack).
        configs = np.column_stack([satellite_angles(model, sat0, candidate), candidate])
        return validator(configs[:-1], configs[1:, None, :])

    return round_corners(points, scenario.settings.smooth_rounding_sweeps, segments_ok,
                         lambda q: cosine_resample(q, len(q)))


def _progress_bar(total: int, name: str, planner: str):
    from tqdm import tqdm
    return tqdm(total=total, desc=f"{name} {planner}", unit="it", unit_scale=True, leave=False, disable=None)

