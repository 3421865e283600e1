"""The planner's validity checker: the compiled kernel (``modelgen/kernels/collision.c``) behind
the interface of :class:`planner.validity.reference.CollisionChecker`, which stays the reference
it is tested against."""
from __future__ import annotations

import ctypes

import numpy as np

from ..model import Model
from ..model import array_address as addr
from .reference import CollisionChecker

__all__ = ["CompiledChecker", "ValidityKernel", "BoundChecker"]

_c_int = ctypes.c_longlong


class ValidityKernel:
    """Binding of ``<robot>_valid_configurations``: joint limits and collisions for a batch of
    configurations in one call."""

    def __init__(self, model: Model):
        self.n = model.n
        self._fn = model.lib[f"{model.robot.c_name}_valid_configurations"]
        p = ctypes.c_void_p
        self._fn.argtypes = [_c_int, p, p, p, p, _c_int, p, p]
        self._fn.restype = ctypes.c_int

    def __call__(self, configs: np.ndarray, com, limits: np.ndarray, obstacles: np.ndarray,
                 sat_half: np.ndarray) -> np.ndarray:
        """configs (N, 1+n) rows (Θ, θ); obstacles (K, 6) rows (cx, cy, cos, sin, hx, hy) inflated."""
        cfg = np.ascontiguousarray(configs, dtype=np.float64).reshape(-1, self.n + 1)
        arrays = [np.ascontiguousarray(a, dtype=np.float64) for a in (com, limits, obstacles, sat_half)]
        out = np.empty(len(cfg))
        if self._fn(len(cfg), addr(cfg), addr(arrays[0]), addr(arrays[1]), addr(arrays[2]),
                    len(arrays[2]) if arrays[2].size else 0, addr(arrays[3]), addr(out)):
            raise RuntimeError("valid_configurations failed")
        return out > 0.5


class BoundChecker:
    """The kernel with one checker's constant arguments (CoM, limits, obstacles, satellite)
    converted once, answering one bool per call: for callers that check a single state or edge
    per call (OMPL's callbacks), where converting the arguments would cost more than the check."""

    def __init__(self, kernel: ValidityKernel, com, limits, obstacles, sat_half):
        self._fn, self.n = kernel._fn, kernel.n
        self._keep = [np.ascontiguousarray(a, dtype=np.float64) for a in (com, limits, obstacles, sat_half)]
        com_a, lim_a, obs_a, sat_a = (a.ctypes.data for a in self._keep)
        self._args = (com_a, lim_a, obs_a, len(self._keep[2]) if self._keep[2].size else 0, sat_a)
        self._out = np.empty(1024)
        self._one = np.empty((1, self.n + 1))

    def _run(self, rows: np.ndarray, out: np.ndarray) -> None:
        com_a, lim_a, obs_a, n_obst, sat_a = self._args
        if self._fn(len(rows), rows.ctypes.data, com_a, lim_a, obs_a, n_obst, sat_a, out.ctypes.data):
            raise RuntimeError("valid_configurations failed")

    def all_valid(self, configs: np.ndarray) -> bool:
        """Whether every row (Θ, θ_1..θ_n) of ``configs`` is valid."""
        rows = np.ascontiguousarray(configs, dtype=np.float64).reshape(-1, self.n + 1)
        out = self._out if len(rows) <= len(self._out) else np.empty(len(rows))
        self._run(rows, out)
        return bool(out[:len(rows)].min() > 0.5) if len(rows) else True

    def valid(self, config) -> bool:
        """Whether one configuration (Θ, θ_1..θ_n; a longer sequence is cut to that) is valid."""
        self._one[0] = config[:self.n + 1]
        self._run(self._one, self._out)
        return bool(self._out[0] > 0.5)


class CompiledChecker:
    """A :class:`CollisionChecker`'s robot, obstacles and margin, checked by the compiled kernel."""

    def __init__(self, model: Model, reference: CollisionChecker):
        self.reference, self.kernel = reference, ValidityKernel(model)
        self.n = reference.n
        self.margin = reference.margin
        self.limits = np.column_stack([reference.joint_lower, reference.joint_upper]).ravel()
        self.obstacles = np.column_stack([reference.obstacle_center, reference.obstacle_cos,
                                          reference.obstacle_sin, reference.inflated_half]).reshape(-1, 6)
        self.sat_half = np.ascontiguousarray(reference.satellite_half, dtype=float)
        self._real_obstacles = np.ascontiguousarray(
            np.column_stack([reference.obstacle_center, reference.obstacle_cos, reference.obstacle_sin,
                             reference.obstacle_half]).reshape(-1, 6))
        self._clearance = model.lib[f"{model.robot.c_name}_points_clearance"]
        self._clearance.argtypes = [_c_int, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, _c_int,
                                    ctypes.c_void_p, ctypes.c_void_p]
        self._clearance.restype = None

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

    def bound(self, com) -> BoundChecker:
        """This checker for one system CoM, with its arguments converted once (see BoundChecker)."""
        return BoundChecker(self.kernel, com, self.limits, self.obstacles, self.sat_half)

    def within_limits(self, q):
        return self.reference.within_limits(q)

    def valid_points(self, sat_angle, points):
        return self.reference.valid_points(sat_angle, points)

    def clearance(self, sat_angle, points):
        """The reference's clearance (the least distance of the bodies to the real obstacles, 0 where
        they meet), computed by the kernel's points_clearance."""
        single, sat, pts = self.reference._states(sat_angle, points)
        out = np.empty(len(pts))
        if len(pts):
            pts = np.ascontiguousarray(pts, dtype=np.float64)
            sat = np.ascontiguousarray(sat, dtype=np.float64)
            self._clearance(len(pts), sat.ctypes.data, pts.ctypes.data, self._real_obstacles.ctypes.data,
                            len(self._real_obstacles), self.sat_half.ctypes.data, out.ctypes.data)
        return out[0] if single else out
