"""The planner's validity checker: the compiled kernel behind the interface of
:class:`planner.collision.CollisionChecker` (which stays the reference and serves clearance)."""
from __future__ import annotations

import numpy as np

from .collision import CollisionChecker
from .model import Model

__all__ = ["CompiledChecker"]


class CompiledChecker:
    def __init__(self, model: Model, reference: CollisionChecker):
        self.reference, self.kernel = reference, model.validity
        self.n = reference.n
        self.limits = np.column_stack([reference.joint_lower, reference.joint_upper]).ravel()
        self.obstacles = np.column_stack([reference.obstacle_center, reference.obstacle_cos,
                                          reference.obstacle_sin, reference.inflated_half]).reshape(-1, 6)
        self.sat_half = np.asarray(reference.satellite_half, dtype=float)

    def valid_config_rows(self, model, configs, com):
        """Configurations as rows (Θ, θ_1..θ_n), shape (N, 1+n): the planner's own layout."""
        return self.kernel(configs, com, self.limits, self.obstacles, self.sat_half)

    def valid_configurations(self, model, sat_angle, q, com):
        q = np.asarray(q, dtype=float)
        single = q.ndim == 1
        qb = np.atleast_2d(q)
        sat = np.broadcast_to(np.asarray(sat_angle, dtype=float).reshape(-1), (len(qb),))
        ok = self.valid_config_rows(model, np.column_stack([sat, qb]), com)
        return ok[0] if single else ok

    def valid_nodes(self, model, nodes, com):
        nodes = np.asarray(nodes, dtype=float)
        return self.valid_configurations(model, nodes[..., 0], nodes[..., 1:1 + self.n], com)

    def within_limits(self, q):
        return self.reference.within_limits(q)

    def valid_points(self, sat_angle, points):
        return self.reference.valid_points(sat_angle, points)

    def clearance(self, sat_angle, points):
        return self.reference.clearance(sat_angle, points)
