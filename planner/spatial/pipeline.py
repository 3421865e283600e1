"""``plan_spatial``: the whole method on one spatial scenario, stage by stage on one context.

PEPs and tree search -> connection -> smoothing -> corner rounding and refinement (NLP) ->
delivery (torque-limited timing, dense check) -> verification on the full (6+n) equations ->
report.  Pure computation: writing files is :mod:`planner.io`'s job.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from modelgen.spec import SpecError

from .. import registry
from ..model import Model, load_model
from ..progress import search_bar
from ..report import ConnectionInfo, PlanStatus, SearchInfo, TimingInfo, from_dict
from ..resources import check_plan_resources
from ..scenario import with_plan_arguments
from ..scenario_spatial import SpatialScenario, load_spatial_scenario
from ..search.pep_spatial import find_spatial_peps
from ..stages import StageClock
from .connect import SpatialPath, choose_connection
from .context import SpatialContext
from .report import (
    SpatialPEPInfo,
    SpatialPlanReport,
    SpatialRefinementInfo,
    SpatialSmoothingInfo,
    SpatialTolerances,
    SpatialVerificationInfo,
)
from .search import SpatialSearchResult
from .smooth import SpatialSmoothedPath, round_spatial_corners, smooth_spatial
from .space import SpatialSpace
from .timing import SpatialTrajectory, torque_limited_spatial
from .verify import judge_spatial, simulate_full_spatial

__all__ = ["plan_spatial", "SpatialPlanResult", "SPATIAL_PLANNERS", "check_spatial_planner"]

SPATIAL_PLANNERS = registry.spatial_planner_names()
"""The registry's planners that have a spatial search."""


@dataclass
class SpatialPlanResult:
    """Everything a spatial plan computed; ``report`` is what report.json holds."""
    scenario: SpatialScenario
    report: SpatialPlanReport
    search: SpatialSearchResult
    peps: np.ndarray
    raw_path: SpatialPath
    delivered_q: np.ndarray
    trajectory: SpatialTrajectory
    model: Model
    context: SpatialContext
    smoothed_q: np.ndarray | None = None
    stage_seconds: dict = field(default_factory=dict)   # wall time of each of STAGES (not in the report)
    kind = "spatial"

    @property
    def status(self) -> PlanStatus:
        return self.report.status

    @property
    def success(self) -> bool:
        return self.report.status is PlanStatus.PROPER


@dataclass(frozen=True)
class _Delivery:
    label: str
    q: np.ndarray
    trajectory: SpatialTrajectory
    collision_free: bool
    history: list[float]
    rejected: tuple[str, ...]


def _overrides(scenario, iterations, seed, planner, settings) -> SpatialScenario:
    if not isinstance(scenario, SpatialScenario):
        scenario = load_spatial_scenario(scenario)
    scenario = with_plan_arguments(scenario, iterations, seed, planner, settings)
    check_spatial_planner(scenario)
    return scenario


def check_spatial_planner(scenario: SpatialScenario) -> None:
    """SpecError unless the spatial scenario's planner has a spatial search."""
    if scenario.settings.planner not in SPATIAL_PLANNERS:
        raise SpecError(scenario.path, "planner.planner", f"a planner with a spatial search "
                                                          f"({', '.join(SPATIAL_PLANNERS)}); got "
                                                          f"{scenario.settings.planner!r}")


def plan_spatial(scenario, *, iterations: int | None = None, seed: int | None = None, planner: str | None = None,
                 smooth: bool = True, refine: bool = True, progress: bool = False, model: Model | None = None,
                 verify: bool = True, settings: dict | None = None) -> SpatialPlanResult:
    """Plan one spatial scenario (the arguments as :func:`planner.pipeline.plan`'s).

    Parameters
    ----------
    scenario : SpatialScenario, str or Path
        A loaded spatial scenario or the path of one.
    iterations, seed, planner : optional
        Override the scenario's settings of the same names.
    smooth, refine, verify : bool
        Run the shortcutting, the refinement NLP, the verification on the full equations.
    progress : bool
        Show a progress bar of the search.
    model : Model, optional
        The robot's loaded model.
    settings : dict, optional
        Further planner settings by name.

    Returns
    -------
    SpatialPlanResult
        The trajectory, the trees, the paths and the typed report.
    """
    scenario = _overrides(scenario, iterations, seed, planner, settings)
    check_plan_resources(scenario)
    model = model or load_model(scenario.robot.path)
    clock = StageClock()
    ctx = SpatialContext.build(scenario, model)
    s = scenario.settings
    clock.lap("context")
    peps = find_spatial_peps(model, scenario, ctx.search_checker.reference, ctx.com)
    bar = search_bar(s.iterations, scenario.name, s.planner) if progress else None
    try:
        entry = registry.get(s.planner)
        found = entry.spatial_search_function()(ctx, SpatialSpace.for_scenario(scenario), peps.nodes,
                                                np.random.default_rng(s.seed), entry=entry,
                                                iterations=s.iterations,
                                                progress=None if bar is None else (lambda k, d: bar.update(k)))
    finally:
        if bar is not None:
            bar.close()
    clock.lap("search")
    raw, connection = choose_connection(ctx, found)
    clock.lap("connection")
    smoothed = smooth_spatial(ctx, raw.q, smooth)
    clock.lap("smoothing")
    refined_q, sweeps, refinement = _refine(ctx, smoothed, refine)
    clock.lap("refinement")
    candidates = ([("refined", refined_q)] if refined_q is not None else []) + [("smoothed", smoothed.points)]
    if smoothed.moves:
        candidates.append(("resampled", smoothed.resampled))
    delivery = _deliver(ctx, candidates)
    clock.lap("timing")
    figures = simulate_full_spatial(model, ctx.com, delivery.trajectory) if verify else {
        "success": False, "message": "skipped"}
    clock.lap("verification")
    report = _report(ctx, peps, found, raw, connection, smoothed, sweeps, refinement, delivery, figures,
                     clock.plan_times(), smooth)
    clock.lap("report")
    return SpatialPlanResult(scenario=scenario, report=report, search=found, peps=peps.nodes, raw_path=raw,
                             delivered_q=delivery.q, trajectory=delivery.trajectory, model=model, context=ctx,
                             smoothed_q=smoothed.points, stage_seconds=clock.seconds)


def _refine(ctx: SpatialContext, smoothed: SpatialSmoothedPath, enabled: bool):
    if not enabled:
        return None, 0, {"enabled": False, "delivered": False, "reason": "disabled"}
    from .refine import refine_spatial  # CasADi only when a refinement runs
    points, sweeps = smoothed.points, 0
    if smoothed.moves:
        points, sweeps = round_spatial_corners(ctx, smoothed.points)
    q, delivered, info = refine_spatial(ctx, points)
    return (q if delivered else None), sweeps, info


def _deliver(ctx: SpatialContext, candidates) -> _Delivery:
    """Time each candidate and deliver the first collision-free one (else the last)."""
    sc, rejected = ctx.scenario, []
    for label, q in candidates:
        _, traj, history = torque_limited_spatial(ctx.model, ctx.com, ctx.e0, q, sc.duration, sc.settings.sample_rate)
        if ctx.valid_path(traj.configs):
            return _Delivery(label, q, traj, True, history, tuple(rejected))
        rejected.append(label)
    return _Delivery(label, q, traj, False, history, tuple(rejected))


def _report(ctx, peps, found, raw, connection, smoothed, sweeps, refinement, delivery, figures, times,
            smooth) -> SpatialPlanReport:
    s, traj = ctx.settings, delivery.trajectory
    final = ctx.tip_errors(traj.attitude[-1], traj.q[-1])
    raw_errors = ctx.tip_errors(raw.attitude[-1], raw.q[-1])
    passed, failures = judge_spatial(figures)
    status = (PlanStatus.VERIFICATION_FAILED if passed is False
              else PlanStatus.COLLIDING if not delivery.collision_free
              else PlanStatus.OUT_OF_TOLERANCE if not ctx.within_tolerance(final) else PlanStatus.PROPER)
    info = dict(refinement)
    if "refined" in delivery.rejected:
        info.update(delivered=False, reason="the timed refined trajectory collides (dense check)")
    limits = np.array([link.max_torque for link in ctx.model.robot.links])
    stats, trees = found.stats, found.trees
    g = ctx.goal
    return SpatialPlanReport(
        scenario=ctx.scenario.name, scenario_file=ctx.scenario.path, planner=s.planner, seed=s.seed,
        iterations=s.iterations, status=status, success=status is PlanStatus.PROPER,
        nodes=int(sum(len(t) for t in trees)), nodes_per_tree=[len(t) for t in trees], peps=int(len(peps.nodes)),
        pep_summary=SpatialPEPInfo(peps.attitudes_sampled, peps.solutions, peps.outside_limits, peps.in_collision,
                                   peps.seconds, peps.consistent),
        tree_distance=float(found.distance), connection_offset_rad=raw.offset.tolist(),
        connection=from_dict(ConnectionInfo, connection), raw=raw_errors,
        raw_within_tolerance=ctx.within_tolerance(raw_errors), smoothed=smoothed.errors, final=final,
        refined=delivery.label == "refined" and delivery.collision_free,
        refinement=from_dict(SpatialRefinementInfo, info),
        smoothing=SpatialSmoothingInfo(bool(smooth), int(smoothed.moves), int(len(smoothed.resampled)), int(sweeps)),
        collision_free=bool(delivery.collision_free), search_margin_m=float(ctx.search_checker.margin),
        min_clearance_m=ctx.report_clearance(traj.configs),
        max_torque_fraction=float((np.abs(traj.torque) / limits).max()),
        timing=TimingInfo(len(delivery.history), delivery.history[0]),
        plan_time_s=times["plan"], search_time_s=times["search"],
        us_per_iteration=times["search"] / max(1, s.iterations) * 1e6, postprocess_time_s=times["post"],
        verify_time_s=times["verify"], extension_attempts=stats["attempts"], extensions_rejected=stats["rejected"],
        connections_repeated=stats["repeated_connections"], connections_stalled=stats["stalled_connections"],
        verification=from_dict(SpatialVerificationInfo, dict(figures, passed=passed, failures=failures)),
        tolerances=SpatialTolerances(g.position_tolerance, g.angle_tolerance, g.satellite_max_tilt),
        allowed_collisions=[list(p) for p in ctx.allowed], duration_s=ctx.scenario.duration,
        model_hash=ctx.model.model_hash, settings=s,
        search=SearchInfo(propagations=int(stats["attempts"]),
                          propagations_per_s=stats["attempts"] / max(times["search"] - peps.seconds, 1e-9),
                          time_to_solution_s=times["search"]))

