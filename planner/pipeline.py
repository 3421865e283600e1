"""``plan``: the whole method on one scenario, as a short sequence of stages on one planning context.

PEPs and tree search -> connection -> smoothing -> corner rounding and refinement (NLP) ->
delivery (torque-limited timing, dense check) -> verification on the full dynamics -> report.
Pure computation: writing files is :mod:`planner.io`'s job, exit codes the command line's.
"""
from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from modelgen.spec import SpecError

from . import registry
from .context import InvalidStartError, PlanningContext
from .kinematics import TipErrors
from .model import Model, load_model
from .path.connect import JointPath, choose_connection
from .path.delivery import Candidate, Delivery, deliver, max_torque_fraction
from .path.postprocess import SmoothedPath, round_path_corners, smooth_stage
from .path.timing import Trajectory
from .path.verify import judge, simulate_full
from .progress import search_bar
from .refine import refine_path
from .report import (
    ConnectionInfo,
    PlanReport,
    PlanStatus,
    RefinementInfo,
    SearchInfo,
    SmoothingInfo,
    TimingInfo,
    Tolerances,
    VerificationInfo,
    from_dict,
)
from .resources import check_plan_resources
from .scenario import Scenario, load_scenario, with_plan_arguments
from .search.pep import find_peps
from .search.result import TreeSearchResult
from .stages import STAGES, StageClock

__all__ = ["plan", "PlanResult", "InvalidStartError", "STAGES"]


@dataclass
class PlanResult:
    """Everything a plan computed.  ``report`` is what report.json holds.

    Parameters
    ----------
    scenario : Scenario
        The scenario planned, with the settings the plan used.
    report : PlanReport
        The typed report (report.json is its ``as_dict()``).
    search : TreeSearchResult
        The trees and their closest pair.
    peps : ndarray
        The potential end positions, shape (P, 2 + 2n) (none for a single-tree planner).
    raw_path : JointPath
        The connected, unsmoothed path.
    delivered_q : ndarray
        The joint points that were timed (the refined path if ``report.refined``).
    trajectory : Trajectory
        The delivered, timed trajectory (trajectory.csv).
    model : Model
        The model planned with.
    smoothed_q : ndarray or None
        The shortcut path, before corner rounding and refinement.
    refinement_input_q : ndarray or None
        What the refinement started from (corners rounded).
    stage_seconds : dict
        Wall time (s) of each stage of the plan, keyed by :data:`STAGES` (search: PEPs and tree
        search; smoothing: resampling and shortcutting; refinement: corner rounding and the NLP;
        timing: the torque-limited timing and dense check of the delivery).
    """
    scenario: Scenario
    report: PlanReport
    search: TreeSearchResult
    peps: np.ndarray                # (P, 2 + 2n) the roots of tree 2 (none for a single-tree planner)
    raw_path: JointPath             # the connected, unsmoothed path
    delivered_q: np.ndarray         # the joint points that were timed: refined if report.refined
    trajectory: Trajectory          # the delivered, timed trajectory (trajectory.csv)
    model: Model
    smoothed_q: np.ndarray | None = None           # the shortcut points (before rounding and refinement)
    refinement_input_q: np.ndarray | None = None   # what the refinement started from (corners rounded)
    stage_seconds: dict = field(default_factory=dict)   # wall time of each of STAGES (not in the report)

    @property
    def status(self) -> PlanStatus:
        return self.report.status

    @property
    def success(self) -> bool:
        return self.report.status is PlanStatus.PROPER


@dataclass(frozen=True)
class _Search:
    peps: np.ndarray
    pep_summary: object
    result: TreeSearchResult
    seconds: float


@dataclass(frozen=True)
class _Refinement:
    candidate: Candidate | None     # the refined path, if the refinement delivered one
    input_q: np.ndarray | None      # its input (corners rounded)
    rounding_sweeps: int
    rounded: TipErrors | None
    info: dict                      # RefinementInfo fields


def plan(scenario: Scenario | str | Path, *, iterations: int | None = None, seed: int | None = None,
         planner: str | None = None, smooth: bool = True, refine: bool = True, progress: bool = False,
         model: Model | None = None, verify: bool = True, settings: dict | None = None) -> PlanResult:
    """Plan one scenario.

    Parameters
    ----------
    scenario : Scenario, str or Path
        A loaded scenario or the path of a scenario file.
    iterations, seed, planner : optional
        Override the scenario's planner settings of the same names.
    smooth : bool
        Run the shortcutting step (the resampling and timing always run).
    refine : bool
        Run the refinement NLP (:func:`planner.refine.refine_path`) after smoothing.
    progress : bool
        Show a progress bar of the search.
    model : Model, optional
        The loaded model of the scenario's robot (loaded, and built if stale, when omitted).
    verify : bool
        Simulate the delivered trajectory on the full equations.
    settings : dict, optional
        Further planner settings by name, as ``--set`` gives them.

    Returns
    -------
    PlanResult
        The trajectory, the trees and paths of every stage, and the typed report.

    Raises
    ------
    SpecError
        Bad settings, an invalid start (:class:`InvalidStartError`), a goal without potential end
        positions, or settings whose memory would not fit (:class:`planner.resources.ResourceError`).
    """
    scenario = _with_overrides(scenario, iterations, seed, planner, settings)
    reason = registry.unavailable(scenario.settings.planner)
    if reason is not None:
        raise SpecError(scenario.path, "planner.planner", f"a planner that can run here; "
                                                          f"{scenario.settings.planner}: {reason}")
    check_plan_resources(scenario)
    model = model or load_model(scenario.robot.path)
    clock = StageClock()
    ctx = PlanningContext.build(scenario, model)
    clock.lap("context")
    found = _search(ctx, registry.get(scenario.settings.planner), progress)
    clock.lap("search")
    raw, connection = choose_connection(model, found.result, ctx.search_validator, ctx.com, ctx.goal)
    clock.lap("connection")
    smoothed = smooth_stage(ctx, raw.q, smooth)
    clock.lap("smoothing")
    refined = _refine(ctx, smoothed, refine)
    clock.lap("refinement")
    candidates = ([refined.candidate] if refined.candidate else []) + [Candidate(smoothed.points, "smoothed")]
    if smoothed.moves:
        candidates.append(Candidate(smoothed.resampled, "resampled"))
    delivery = deliver(ctx, candidates)
    clock.lap("timing")
    figures = simulate_full(model, ctx.com, delivery.trajectory) if verify else {"success": False,
                                                                                   "message": "skipped"}
    clock.lap("verification")
    times = {**clock.plan_times(), "search": found.seconds}
    report = build_report(ctx, found, raw, connection, smoothed, refined, delivery, figures, times, smooth)
    clock.lap("report")
    return PlanResult(scenario=scenario, report=report, search=found.result, peps=found.peps, raw_path=raw,
                      delivered_q=delivery.candidate.points, trajectory=delivery.trajectory, model=model,
                      smoothed_q=smoothed.points, refinement_input_q=refined.input_q, stage_seconds=clock.seconds)


def _with_overrides(scenario, iterations, seed, planner, settings) -> Scenario:
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    return with_plan_arguments(scenario, iterations, seed, planner, settings)


def _search(ctx: PlanningContext, entry: registry.PlannerEntry, progress: bool) -> _Search:
    """PEPs (for planners with a goal tree) and the tree search, timed together (the paper's
    computing time)."""
    s = ctx.settings
    t0 = time.perf_counter()
    rng = np.random.default_rng(s.seed)
    bar = search_bar(s.iterations, ctx.scenario.name, s.planner) if progress else None
    callback = None if bar is None else (lambda k, d: (bar.update(k), bar.set_postfix(distance=f"{d:.4f}",
                                                                                       refresh=False)))
    peps, summary = np.zeros((0, ctx.model.node_size)), None
    try:
        if entry.needs_peps:
            found = find_peps(ctx.model, ctx.scenario, ctx.search_reference, ctx.com, s)
            peps, summary = found.nodes, found.summary
        result = entry.search_function()(ctx, peps, rng, entry=entry, progress=callback, started=t0)
    finally:
        if bar is not None:
            bar.close()
    return _Search(peps, summary, result, time.perf_counter() - t0)


def _refine(ctx: PlanningContext, smoothed: SmoothedPath, enabled: bool) -> _Refinement:
    """Corner rounding (only of a shortcut path: its corners are the timing's torque spikes) and
    the refinement NLP, which restores the final pose the rounding changes."""
    if not enabled:
        return _Refinement(None, None, 0, None, {"enabled": False, "delivered": False, "reason": "disabled"})
    to_refine, sweeps, rounded = smoothed.points, 0, None
    if smoothed.moves:
        to_refine, sweeps = round_path_corners(ctx, smoothed.points)
        if sweeps:
            rounded = ctx.path_errors(to_refine)
    result = refine_path(ctx.model, ctx.scenario, to_refine, ctx.sat0, ctx.com, reference=ctx.reference,
                         validator=ctx.validator)
    candidate = Candidate(result.q, "refined") if result.delivered else None
    return _Refinement(candidate, to_refine, sweeps, rounded, {"enabled": True, **result.report})


def build_report(ctx: PlanningContext, found: _Search, raw: JointPath, connection: dict, smoothed: SmoothedPath,
                 refined: _Refinement, delivery: Delivery, figures: dict, times: dict, smooth: bool) -> PlanReport:
    """The typed report of one plan: the stages' results, judged."""
    s, model, traj = ctx.settings, ctx.model, delivery.trajectory
    info = dict(refined.info)
    is_refined = delivery.candidate.label == "refined" and delivery.collision_free
    if "refined" in delivery.rejected:
        info.update(delivered=False, reason="the timed refined trajectory collides (dense check)")
    final = ctx.tip_errors(traj.sat_angle[-1], traj.q[-1])
    points_xy = model.fn["joint_positions"].batch(traj.sat_angle, traj.q, ctx.com)
    clearance = float(ctx.checker.clearance(traj.sat_angle, points_xy).min()) if ctx.scenario.obstacles else math.inf
    passed, failures = judge(figures)
    # A trajectory the full equations do not reproduce has no meaningful errors: that comes first.
    status = (PlanStatus.VERIFICATION_FAILED if passed is False
              else PlanStatus.COLLIDING if not delivery.collision_free
              else PlanStatus.OUT_OF_TOLERANCE if not ctx.within_tolerance(final) else PlanStatus.PROPER)
    stats, trees = found.result.stats, found.result.trees
    nodes = [int(k) for k in stats.get("nodes") or [len(t) for t in trees]]    # OMPL: its tree, not the path
    moves = 0 if delivery.candidate.label == "resampled" else smoothed.moves   # the unshortcut path went out
    return PlanReport(
        scenario=ctx.scenario.name, scenario_file=ctx.scenario.path, planner=s.planner, seed=s.seed,
        iterations=s.iterations, status=status, success=status is PlanStatus.PROPER,
        nodes=int(sum(nodes)), nodes_per_tree=nodes, peps=int(len(found.peps)),
        pep_summary=found.pep_summary, tree_distance=float(found.result.distance),
        connection_offset_rad=raw.offset.tolist(), connection=from_dict(ConnectionInfo, connection),
        raw=ctx.tip_errors(raw.sat_angle[-1], raw.q[-1]), smoothed=smoothed.errors, final=final,
        refined=is_refined, refinement=from_dict(RefinementInfo, info),
        smoothing=SmoothingInfo(enabled=bool(smooth), accepted_moves=int(moves), points=int(len(smoothed.resampled)),
                                rounding_sweeps=int(refined.rounding_sweeps), rounded=refined.rounded,
                                rounding_delivered=bool(refined.rounding_sweeps and is_refined)),
        collision_free=bool(delivery.collision_free), search_margin_m=float(ctx.search_reference.margin),
        min_clearance_m=clearance, max_torque_fraction=max_torque_fraction(ctx, traj),
        timing=TimingInfo(len(delivery.timing_history), delivery.timing_history[0]),
        plan_time_s=times["plan"], search_time_s=times["search"],
        us_per_iteration=times["search"] / max(1, s.iterations) * 1e6, postprocess_time_s=times["post"],
        verify_time_s=times["verify"], extension_attempts=stats["attempts"], extensions_rejected=stats["rejected"],
        connections_repeated=stats["repeated_connections"], connections_stalled=stats["stalled_connections"],
        verification=from_dict(VerificationInfo, dict(figures, passed=passed, failures=failures)),
        tolerances=Tolerances(ctx.goal.position_tolerance, ctx.goal.angle_tolerance,
                              [float(a) for a in ctx.goal.sat_angle_range]),
        duration_s=ctx.scenario.duration, model_hash=model.model_hash, settings=s, search=_search_info(found))


def _search_info(found: _Search) -> SearchInfo:
    """The search's propagations and their rate (tree search only: PEPs excluded), and when it had
    a solution (OMPL: its first state in the goal region; ours: the end of the search)."""
    stats = found.result.stats
    peps_s = found.pep_summary.seconds if found.pep_summary is not None else 0.0
    tree_s = stats.get("tree_search_s", found.seconds - peps_s)
    propagations = int(stats.get("propagations", stats["attempts"]))
    known = {f.name for f in dataclasses.fields(SearchInfo)}
    extra = {k: v for k, v in stats.items() if k in known and k not in ("propagations", "time_to_solution_s")}
    return SearchInfo(propagations=propagations, propagations_per_s=propagations / tree_s if tree_s > 0 else math.nan,
                      time_to_solution_s=stats.get("time_to_solution_s", found.seconds), **extra)
