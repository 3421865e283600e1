"""The planners, one entry each: every list of planner names (settings, command-line choices, the
campaign, its tables and plots) reads this registry.

Adding a planner is one :class:`PlannerEntry` here plus its search function: a callable
``search(context, peps, rng, *, entry, progress, started) -> TreeSearchResult`` named by ``search`` as
``"module:function"`` (imported when the planner runs, so this module imports nothing of the
planner and every layer may read it).

A planner that also plans for spatial robots names its spatial search too, ``spatial_search``:
``search(context, space, peps, rng, *, entry, iterations, progress) -> SpatialSearchResult`` on a
:class:`planner.spatial.context.SpatialContext`.

The paper's three planners always run.  The peers (OMPL's control planners) depend on an optional
package: their entry names a probe (``requires``, ``"module:function"``, called with the entry)
that returns None where the planner can run and otherwise the reason it cannot, which every
command prints when such a planner is asked for (:func:`unavailable`).
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass

__all__ = ["PlannerEntry", "PLANNERS", "planner_names", "paper_planner_names", "available_planner_names",
           "unavailable", "get", "DEFAULT_PLANNER", "spatial_planner_names"]


@dataclass(frozen=True)
class PlannerEntry:
    name: str                   # as written in settings, on the command line and in run folders
    label: str                  # as printed in tables and plots
    trees: int                  # 2: grown from the start and from the PEPs; 1: from the start only
    extension: str              # "pvm" or "torque": how a node grows toward its seed
    search: str                 # "module:function" of the search (see the module docstring)
    cost: float                 # relative cost of a run per iteration (the campaign starts the dearest runs first)
    color: str                  # plot colour
    marker: str                 # plot marker
    paper: bool = True          # one of the paper's three planners (Tables III-VII)
    samples_peps: bool = False  # a one-tree planner whose goal draws its samples from the PEPs
    budgeted: bool = False      # its search ends at a wall-clock budget (settings.ompl_budget), not an iteration count
    requires: str | None = None     # "module:function" probe: None if the planner can run here, else why not
    spatial_search: str | None = None   # "module:function" of its search for spatial robots, if it has one

    @property
    def spatial(self) -> bool:
        """Whether it also plans for spatial robots (:mod:`planner.spatial`)."""
        return self.spatial_search is not None

    @property
    def needs_peps(self) -> bool:
        """Whether the search is given the PEPs (computed, and timed, before it)."""
        return self.trees == 2 or self.samples_peps

    def search_function(self):
        return _resolve(self.search)

    def spatial_search_function(self):
        if self.spatial_search is None:
            raise ValueError(f"planner {self.name!r} has no spatial search")
        return _resolve(self.spatial_search)


def _resolve(target: str):
    module, _, function = target.partition(":")
    return getattr(importlib.import_module(module), function)


# Costs: a whole run's wall time at 75,000 iterations in the default campaign (2 workers), about 1.4 s
# (BiRRT PVM), 1.4 s (torque permutation, since it keeps its expansions and leaves twins out of its
# k-d trees) and 1.15 s (RRT PVM); only the order matters.
_SPATIAL_BIRRT = "planner.spatial.search:run_spatial_birrt"
PLANNERS: dict[str, PlannerEntry] = {e.name: e for e in (
    PlannerEntry("birrt-pvm", "BiRRT PVM", 2, "pvm", "planner.search.run:run_birrt", 1.0, "#1f4e9c", "o",
                 spatial_search=_SPATIAL_BIRRT),
    PlannerEntry("birrt-torque", "BiRRT torque permutation", 2, "torque", "planner.search.run:run_birrt", 1.0,
                 "#d62728", "s"),
    PlannerEntry("rrt-pvm", "RRT PVM", 1, "pvm", "planner.search.run:run_rrt", 0.8, "#2ca02c", "^"),
    # OMPL's control planners on the same problem (planner.search.ompl_problem).  Their runs end at
    # a wall-clock budget or their first exact solution, not at an iteration count: the cost only
    # puts them among the dearest runs.
    *(PlannerEntry(f"ompl-{name}", f"OMPL {label}", 1, "control", "planner.search.ompl_search:run_ompl", 100.0,
                   color, marker, paper=False, samples_peps=peps, budgeted=True,
                   requires="planner.search.ompl_search:unavailable")
      for name, label, color, marker, peps in (("rrt", "RRT", "#ff7f0e", "v", True),
                                                ("est", "EST", "#9467bd", "D", True),
                                                ("kpiece1", "KPIECE1", "#8c564b", "P", False),
                                                ("sst", "SST", "#e377c2", "X", True),
                                                ("pdst", "PDST", "#17becf", "*", True))),
    # BiRRT PVM with a connection variant (planner/search/variants.py, docs/design.md section 3.13).
    PlannerEntry("birrt-connect", "BiRRT PVM connect until stall", 2, "pvm", "planner.search.run:run_birrt_variant",
                 1.0, "#bcbd22", "h", paper=False, spatial_search=_SPATIAL_BIRRT),
    PlannerEntry("birrt-bias", "BiRRT PVM biased sampling", 2, "pvm", "planner.search.run:run_birrt_variant", 1.0,
                 "#7f7f7f", "p", paper=False, spatial_search=_SPATIAL_BIRRT),
    PlannerEntry("birrt-shoot", "BiRRT PVM shooting connection", 2, "pvm", "planner.search.run:run_birrt_variant",
                 1.1, "#aec7e8", "<", paper=False),
    PlannerEntry("birrt-bias-shoot", "BiRRT PVM biased sampling + shooting", 2, "pvm",
                 "planner.search.run:run_birrt_variant", 1.1, "#98df8a", ">", paper=False),
)}
DEFAULT_PLANNER = "birrt-pvm"
_UNAVAILABLE: dict[str, str | None] = {}     # the probes' answers, asked once per process


def planner_names() -> tuple[str, ...]:
    """Every planner's name, in the registry's order (the paper's Tables III, IV, V, then the peers),
    whether or not it can run here (:func:`unavailable`)."""
    return tuple(PLANNERS)


def spatial_planner_names() -> tuple[str, ...]:
    """The planners that also plan for spatial robots."""
    return tuple(name for name, e in PLANNERS.items() if e.spatial)


def paper_planner_names() -> tuple[str, ...]:
    """The paper's three planners: what a campaign runs by default."""
    return tuple(name for name, entry in PLANNERS.items() if entry.paper)


def available_planner_names() -> tuple[str, ...]:
    """The planners that can run in this installation."""
    return tuple(name for name in PLANNERS if unavailable(name) is None)


def unavailable(name: str) -> str | None:
    """None if planner ``name`` can run here, else the reason it cannot (its probe's answer)."""
    entry = get(name)
    if entry.requires is None:
        return None
    if name not in _UNAVAILABLE:
        _UNAVAILABLE[name] = _resolve(entry.requires)(entry)
    return _UNAVAILABLE[name]


def get(name: str) -> PlannerEntry:
    """The entry of ``name``; KeyError names the known planners."""
    try:
        return PLANNERS[name]
    except KeyError:
        raise KeyError(f"unknown planner {name!r}; known: {', '.join(PLANNERS)}") from None
