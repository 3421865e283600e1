"""What a tree search starts from and what it returns."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..model import Model
from ..scenario import Scenario
from .space import StateSpace
from .tree import Tree

__all__ = ["TreeSearchResult", "search_start"]


@dataclass
class TreeSearchResult:
    trees: list[Tree]
    pair: tuple[int, int]          # (node in tree 1, node in tree 2), or (best node, -1) for RRT
    distance: float                # Eq. 21 between the pair; the Cartesian D (Eq. 35) for RRT
    stats: dict = field(default_factory=dict)


def search_start(model: Model, scenario: Scenario, iterations: int | None):
    """What every tree planner starts from: (iteration count, state space, start node at rest,
    states per edge)."""
    s = scenario.settings
    iterations = s.iterations if iterations is None else iterations
    start = np.r_[scenario.start.sat_angle, scenario.start.joints, np.zeros(model.n + 1)]
    substeps = model.substeps
    return iterations, StateSpace.for_scenario(scenario), start, substeps
