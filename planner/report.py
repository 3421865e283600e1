"""The plan report: one typed object, its fields documented here once.

:func:`planner.pipeline.plan` fills a :class:`PlanReport`; ``report.json`` is its
:meth:`PlanReport.as_dict`; the campaign, its tables and plots and the command line read reports
back with :meth:`PlanReport.from_dict` and use the attributes.  Times are seconds, lengths metres,
angles radians.  docs/formats.md lists the same fields for readers of the JSON.
"""
from __future__ import annotations

import dataclasses
import enum
import types
import typing
from dataclasses import dataclass, field

from .kinematics import TipErrors
from .scenario import PlannerSettings
from .search.pep import PEPSummary

__all__ = ["REPORT_FORMAT", "PlanStatus", "TipErrors", "ConnectionInfo", "SmoothingInfo", "RefinementInfo",
           "TimingInfo", "VerificationInfo", "Tolerances", "SearchInfo", "RunInfo", "PlanReport", "to_dict",
           "from_dict", "schema", "without_timings", "TIMING_FIELDS"]

REPORT_FORMAT = "spacerrt-plan-report/1"
"""The ``format`` tag of report.json (also the marker of a plan's result folder)."""


class PlanStatus(str, enum.Enum):
    """How a plan ended.  Only ``PROPER`` is a success; the command line maps it to exit 0, every
    other status to exit 3."""
    PROPER = "proper"                             # collision-free, within the tolerances, verified (if run)
    OUT_OF_TOLERANCE = "out of tolerance"         # collision-free, but the final tip misses the tolerances
    COLLIDING = "colliding"                       # no candidate path gave a collision-free timed trajectory
    VERIFICATION_FAILED = "verification failed"   # the full equations do not reproduce the plan


@dataclass(frozen=True)
class ConnectionInfo:
    """Which close cross-tree pair was joined (:func:`planner.path.connect.choose_connection`)."""
    candidates: int                     # pairs examined (0: a single-tree planner, nothing to join)
    checked: int | None = None          # pairs collision-checked until one passed
    pair: list[int] | None = None       # (tree-1 node, tree-2 node) of the delivered path
    pair_distance: float | None = None  # Eq. 21 distance of that pair
    pair_rank: int | None = None        # its rank among the candidates by distance (0: the closest)
    collision_free: bool | None = None  # whether its shifted tree-2 branch is collision-free


@dataclass(frozen=True)
class SmoothingInfo:
    enabled: bool                       # shortcutting ran
    accepted_moves: int                 # shortcut moves kept (0 if the unshortcut path was delivered)
    points: int                         # points of the resampled path
    rounding_sweeps: int                # corner-rounding sweeps before the refinement
    rounded: TipErrors | None = None    # errors of the corner-rounded path (if rounded)
    rounding_delivered: bool = False    # the delivered path is the refined rounded one


@dataclass(frozen=True)
class RefinementInfo:
    """The refinement NLP (:mod:`planner.refine`); most fields only when it ran."""
    enabled: bool
    delivered: bool
    reason: str | None = None           # why the refined path was not delivered
    status: str | None = None           # IPOPT's return status
    success: bool | None = None
    iterations: int | None = None       # IPOPT iterations over all rounds
    rounds: int | None = None           # solves (the screened collision triples may grow)
    variables: int | None = None
    constraints: int | None = None
    triples: int | None = None          # (segment, collision pair) separations in the problem
    triples_total: int | None = None
    points: int | None = None           # waypoints optimised
    input_points: int | None = None
    extra_margin_m: float | None = None
    screen_distance_m: float | None = None
    before: TipErrors | None = None
    after: TipErrors | None = None
    max_joint_change_rad: float | None = None
    time_s: float | None = None


@dataclass(frozen=True)
class TimingInfo:
    torque_limited_rounds: int          # timings evaluated (1: the uniform knot times were kept)
    max_torque_fraction_uniform: float  # largest |u| / max_torque with uniform knot times


@dataclass(frozen=True)
class VerificationInfo:
    """The delivered trajectory on the full, unreduced equations (:mod:`planner.path.verify`)."""
    success: bool                       # the integration ran (False also when skipped)
    message: str | None = None          # why not
    passed: bool | None = None          # every deviation within its tolerance (None: not run)
    failures: list[str] = field(default_factory=list)   # the deviations beyond their tolerances
    rhs_evaluations: int | None = None
    max_joint_deviation_rad: float | None = None
    max_sat_angle_deviation_rad: float | None = None
    max_sat_position_deviation_m: float | None = None
    final_tip_deviation_m: float | None = None
    max_linear_momentum: float | None = None
    max_angular_momentum: float | None = None
    momentum_scale: float | None = None     # angular momentum the links' own motions would carry
    linear_momentum_scale: float | None = None  # linear momentum the links' own motions would carry
    max_com_drift_m: float | None = None
    final_tip: list[float] | None = None    # (x, y, angle) at the end of the full simulation


@dataclass(frozen=True)
class Tolerances:
    position_m: float
    angle_rad: float
    sat_angle_range_rad: list[float] | None = None   # the goal's final satellite angles (None: not recorded)


@dataclass(frozen=True)
class SearchInfo:
    """The search's work and when it had a solution, comparable across planners (the peer tables)."""
    propagations: int                   # propagations of the shared propagator the search used, settings.dt of
                                        # dynamics each (the torque permutation uses every combination's)
    propagations_per_s: float           # propagations / tree-search time (PEPs excluded)
    time_to_solution_s: float | None    # OMPL: from the start of the search (PEPs included) to its first state
                                        # in the goal region (None: none); the paper's planners return their one
                                        # path at the iteration count: their search time
    exact: bool | None = None           # OMPL: it found an exact solution (else its path is approximate)
    status: str | None = None           # OMPL's PlannerStatus
    budget_s: float | None = None       # OMPL: the wall-clock budget (PEPs included)
    max_propagations: int | None = None     # OMPL: the propagation cap that replaced the budget
    tree_vertices: int | None = None    # OMPL: vertices of its tree(s) at the end
    library: str | None = None          # "ompl 2.0.1"
    library_seed: int | None = None     # OMPL's global seed (the run's seed + 1)
    reproduction_error: float | None = None     # OMPL: largest deviation of its path's states from the shared
                                                # propagator's (0: the edges are ours)
    expansions_reused: int | None = None    # torque permutation: expansions that read a node's propagations
                                            # kept from its earlier expansion instead of propagating again


@dataclass(frozen=True)
class RunInfo:
    """How a campaign ran a plan (in its run files only)."""
    wall_time_s: float                  # the whole plan() call in its worker
    verify: bool
    pid: int
    host: str | None = None             # the worker's machine (pids repeat across machines)
    backend: str | None = None          # "process pool" or "dask <scheduler address>"
    grid: dict | None = None            # the swept settings of this run (spacerrt bench --grid), by key
    budget_source: str | None = None    # OMPL runs: where settings.ompl_budget came from
    numerics: dict | None = None        # the worker's planner.numerics.numerics_identity()


@dataclass(frozen=True)
class PlanReport:
    scenario: str                       # the scenario's name
    scenario_file: str
    planner: str
    seed: int
    iterations: int
    status: PlanStatus
    success: bool                       # status is PROPER
    nodes: int                          # in all trees
    nodes_per_tree: list[int]
    peps: int                           # potential end positions (roots of tree 2)
    pep_summary: PEPSummary | None
    tree_distance: float                # Eq. 21 between the trees' closest pair; Eq. 35's D for the RRT
    connection_offset_rad: list[float]  # the joint offset added to tree 2's branch
    connection: ConnectionInfo
    raw: TipErrors                      # the connected, unsmoothed, unrefined path (the paper's figure)
    smoothed: TipErrors                 # after shortcutting
    final: TipErrors                    # the delivered, timed trajectory (trajectory.csv)
    refined: bool                       # the delivered trajectory is the refined path
    refinement: RefinementInfo
    smoothing: SmoothingInfo
    collision_free: bool                # the delivered trajectory, densely checked at the scenario margin
    search_margin_m: float              # the margin the search kept
    min_clearance_m: float              # smallest distance to an obstacle along the trajectory
    max_torque_fraction: float          # largest |u| / max_torque along the delivered trajectory
    timing: TimingInfo
    plan_time_s: float                  # search + connection + smoothing
    search_time_s: float                # PEPs + tree search
    us_per_iteration: float
    postprocess_time_s: float           # connection, smoothing, refinement, timing
    verify_time_s: float
    extension_attempts: int
    extensions_rejected: int
    connections_repeated: int           # connection steps skipped as exact repeats
    connections_stalled: int            # connection steps dropped for too little progress
    verification: VerificationInfo
    tolerances: Tolerances
    duration_s: float
    model_hash: str
    settings: PlannerSettings
    format: str = REPORT_FORMAT
    run: RunInfo | None = None          # set by the campaign
    search: SearchInfo | None = None    # propagations, their rate, time to a solution (None in older reports)

    def as_dict(self) -> dict:
        """The JSON object of report.json."""
        return to_dict(self)

    @classmethod
    def from_dict(cls, data: dict) -> "PlanReport":
        """A report read back from report.json (keys it does not know are ignored)."""
        return from_dict(cls, data)


TIMING_FIELDS = ("plan_time_s", "search_time_s", "us_per_iteration", "postprocess_time_s", "verify_time_s",
                 "run", "pep_summary.seconds", "refinement.time_s", "search.propagations_per_s",
                 "search.time_to_solution_s")
"""The fields of a report's JSON that differ between two computations of the same run: timings, and
how and where the campaign ran it."""


def without_timings(report: dict) -> dict:
    """A report's JSON object (:meth:`PlanReport.as_dict`) without :data:`TIMING_FIELDS`: what two
    computations of one seeded run must agree on, whichever machine or backend computed them."""
    out = {k: v for k, v in report.items() if k not in TIMING_FIELDS}
    for name in TIMING_FIELDS:
        outer, _, inner = name.partition(".")
        if inner and isinstance(out.get(outer), dict):
            out[outer] = {k: v for k, v in out[outer].items() if k != inner}
    return out


# --------------------------------------------------------------------------------------------
# Conversion, generic over the dataclasses above.

def to_dict(obj):
    """Dataclasses as dicts, enums as their values, tuples as lists, recursively."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, enum.Enum):
        return obj.value
    if isinstance(obj, dict):
        return {k: to_dict(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_dict(v) for v in obj]
    return obj


def _dataclass_of(hint):
    """The dataclass (or enum) a field's type names, looking through ``X | None``."""
    if isinstance(hint, type) and (dataclasses.is_dataclass(hint) or issubclass(hint, enum.Enum)):
        return hint
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        for arg in typing.get_args(hint):
            found = _dataclass_of(arg)
            if found is not None:
                return found
    return None


def from_dict(cls, data):
    """An instance of dataclass ``cls`` from a dict written by :func:`to_dict`."""
    if data is None or isinstance(data, cls):
        return data
    if issubclass(cls, enum.Enum):
        return cls(data)
    hints = typing.get_type_hints(cls)
    absent = getattr(cls, "ABSENT_MEANS", {})
    values = {}
    for f in dataclasses.fields(cls):
        if f.name not in data:
            if f.name in absent:        # an older record: what it used, not today's default
                values[f.name] = absent[f.name]
            continue            # the default applies (a missing field without one raises below)
        inner = _dataclass_of(hints[f.name])
        value = data[f.name]
        if inner is not None and value is not None:
            value = from_dict(inner, value)
        values[f.name] = value
    return cls(**values)


def schema(cls=PlanReport, prefix: str = "") -> list[str]:
    """Every field of a report as a dotted name (``raw.tip_position_error_m``), nested dataclasses
    expanded: the list docs/formats.md documents."""
    names = []
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        inner = _dataclass_of(hints[f.name])
        if inner is not None and dataclasses.is_dataclass(inner):
            names += schema(inner, f"{prefix}{f.name}.")
        else:
            names.append(prefix + f.name)
    return names
