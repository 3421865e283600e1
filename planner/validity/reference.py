"""The reference validity checker (paper Sec. 3.6): links as segments, obstacles and the satellite
as oriented rectangles, joint limits, in NumPy.  The compiled kernel
(:mod:`planner.validity.compiled`) is tested against it, its clearance figures included (the test
bed uses them directly).

Everything is vectorised: a batch of N states is one set of NumPy expressions in which
states, links, obstacles and link pairs are broadcast axes (no Python loops).

A state is ``(sat_angle, points)`` with ``points`` the (n+2, 2) rows of
:meth:`planner.model.Model.joint_positions`: satellite CoM, joints 1..n, tip.
Link i (1-based) is the segment ``points[i] -> points[i+1]``.
"""
from __future__ import annotations

import numpy as np

from modelgen.spec import Robot

from .geometry import (
    box_box_distance,
    box_box_intersect,
    segment_box_distance,
    segment_box_intersect,
    segments_intersect,
)

__all__ = ["CollisionChecker"]


class CollisionChecker:
    """The validity checker: a robot's collision geometry and joint limits, a scenario's obstacles
    inflated by its margin.  Immutable after construction (its arrays are read-only).

    A state is invalid if any link segment meets an inflated obstacle, any of links 2..n meets
    the satellite box (link 1 starts at the mount and is excluded), two non-adjacent links
    (|i − j| ≥ 2) meet, or the satellite box meets an inflated obstacle.
    """

    __slots__ = ("n", "margin", "joint_lower", "joint_upper", "satellite_half", "obstacle_center",
                 "obstacle_cos", "obstacle_sin", "obstacle_half", "inflated_half", "_pair_i", "_pair_j")

    def __init__(self, robot: Robot, obstacles, margin: float):
        margin = float(margin)
        if not np.isfinite(margin) or margin < 0.0:
            raise ValueError(f"collision margin must be a non-negative number, got {margin!r}")
        obstacles = tuple(obstacles)
        n = robot.n
        centers = np.array([o.center for o in obstacles], dtype=float).reshape(-1, 2)
        angles = np.array([o.angle for o in obstacles], dtype=float)
        half = np.array([o.size for o in obstacles], dtype=float).reshape(-1, 2) / 2.0
        pairs = np.array([(i, j) for i in range(n) for j in range(i + 2, n)], dtype=int).reshape(-1, 2)
        values = dict(
            n=n, margin=margin,
            joint_lower=np.array([l.joint_limits[0] for l in robot.links], dtype=float),
            joint_upper=np.array([l.joint_limits[1] for l in robot.links], dtype=float),
            satellite_half=np.asarray(robot.satellite.size, dtype=float) / 2.0,
            obstacle_center=centers, obstacle_cos=np.cos(angles), obstacle_sin=np.sin(angles),
            obstacle_half=half, inflated_half=half + margin, _pair_i=pairs[:, 0], _pair_j=pairs[:, 1])
        for name, value in values.items():
            if isinstance(value, np.ndarray):
                value.setflags(write=False)
            object.__setattr__(self, name, value)

    def __setattr__(self, name, value):
        raise AttributeError("CollisionChecker is immutable")

    def __repr__(self):
        return (f"CollisionChecker(n={self.n}, obstacles={len(self.obstacle_center)}, "
                f"margin={self.margin:g})")

    @classmethod
    def for_scenario(cls, scenario, extra: float = 0.0) -> "CollisionChecker":
        """The scenario's robot and obstacles, at its margin plus `extra`."""
        return cls(scenario.robot, scenario.obstacles, scenario.margin + extra)

    # -- argument handling ---------------------------------------------------------------------
    def _states(self, sat_angle, points):
        pts = np.asarray(points, dtype=float)
        single = pts.ndim == 2
        if single:
            pts = pts[None]
        if pts.ndim != 3 or pts.shape[1:] != (self.n + 2, 2):
            raise ValueError(f"points must be ({self.n + 2}, 2) or (N, {self.n + 2}, 2), got {np.shape(points)}")
        sat = np.asarray(sat_angle, dtype=float)
        if sat.ndim > 1 or (sat.ndim == 1 and sat.shape[0] not in (1, pts.shape[0])):
            raise ValueError(f"sat_angle must be a scalar or ({pts.shape[0]},), got {sat.shape}")
        sat = np.broadcast_to(sat.reshape(-1), (pts.shape[0],))
        return single, sat, pts

    # -- checks --------------------------------------------------------------------------------
    def within_limits(self, q):
        """True where every joint is inside its limits (inclusive); q is (n,) or (N, n)."""
        q = np.asarray(q, dtype=float)
        if q.shape[-1:] != (self.n,) or q.ndim > 2:
            raise ValueError(f"q must be ({self.n},) or (N, {self.n}), got {q.shape}")
        return np.all((q >= self.joint_lower) & (q <= self.joint_upper), axis=-1)

    def valid_points(self, sat_angle, points):
        """True where the state (satellite angle, joint positions) is collision-free."""
        single, sat, pts = self._states(sat_angle, points)
        n = self.n
        ok = np.ones(pts.shape[0], dtype=bool)
        p0, p1 = pts[:, 1:n + 1], pts[:, 2:n + 2]                  # links, (N, n, 2)
        sc, ss, sat_center = np.cos(sat), np.sin(sat), pts[:, 0]
        if len(self.obstacle_center):
            oc, ocos, osin, oh = self.obstacle_center, self.obstacle_cos, self.obstacle_sin, self.inflated_half
            hit = segment_box_intersect(p0[:, :, None], p1[:, :, None], oc, ocos, osin, oh)   # (N, n, M)
            ok &= ~hit.any(axis=(1, 2))
            hit = box_box_intersect(sat_center[:, None], sc[:, None], ss[:, None], self.satellite_half,
                                    oc, ocos, osin, oh)                                    # (N, M)
            ok &= ~hit.any(axis=1)
        if n >= 2:
            hit = segment_box_intersect(p0[:, 1:], p1[:, 1:], sat_center[:, None], sc[:, None], ss[:, None],
                                        self.satellite_half)                               # (N, n-1)
            ok &= ~hit.any(axis=1)
        if len(self._pair_i):
            i, j = self._pair_i, self._pair_j
            hit = segments_intersect(p0[:, i], p1[:, i], p0[:, j], p1[:, j])               # (N, pairs)
            ok &= ~hit.any(axis=1)
        return ok[0] if single else ok

    def clearance(self, sat_angle, points):
        """Smallest Euclidean distance from any link segment or the satellite box to any real
        (uninflated) obstacle; 0 where they meet (never negative); +inf without obstacles."""
        single, sat, pts = self._states(sat_angle, points)
        n = self.n
        if not len(self.obstacle_center):
            d = np.full(pts.shape[0], np.inf)
            return d[0] if single else d
        oc, ocos, osin, oh = self.obstacle_center, self.obstacle_cos, self.obstacle_sin, self.obstacle_half
        links = segment_box_distance(pts[:, 1:n + 1, None], pts[:, 2:n + 2, None], oc, ocos, osin, oh)
        body = box_box_distance(pts[:, 0, None], np.cos(sat)[:, None], np.sin(sat)[:, None],
                                self.satellite_half, oc, ocos, osin, oh)
        d = np.minimum(links.min(axis=(1, 2)), body.min(axis=1))
        return d[0] if single else d

    def valid_configurations(self, model, sat_angle, q, com):
        """Joint limits and collisions for configurations (sat_angle (N,), q (N, n)) given the
        fixed system CoM; single arguments give a single bool."""
        q = np.asarray(q, dtype=float)
        single = q.ndim == 1
        qb = np.ascontiguousarray(np.atleast_2d(q))
        sat = np.ascontiguousarray(np.broadcast_to(np.asarray(sat_angle, dtype=float).reshape(-1), (qb.shape[0],)))
        ok = self.within_limits(qb) & self.valid_points(sat, model.joint_positions(sat, qb, com))
        return ok[0] if single else ok

    def valid_config_rows(self, model, configs, com):
        """:meth:`valid_configurations` for rows (Θ, θ_1..θ_n) of shape (N, 1+n)."""
        configs = np.asarray(configs, dtype=float)
        return self.valid_configurations(model, configs[:, 0], configs[:, 1:], com)

    def valid_nodes(self, model, nodes, com):
        """:meth:`valid_configurations` for planner nodes [Θ, θ_1..θ_n, rates...] (N, 2+2n)."""
        nodes = np.asarray(nodes, dtype=float)
        return self.valid_configurations(model, nodes[..., 0], nodes[..., 1:1 + self.n], com)

    def contacts(self, sat_angle: float, points) -> list[str]:
        """Every contact of one state, in words (for error messages): which link touches which
        obstacle (``obstacles[i]`` of the scenario), the satellite, or which other link."""
        _, sat, pts = self._states(sat_angle, points)
        p0, p1, n = pts[0, 1:self.n + 1], pts[0, 2:self.n + 2], self.n
        c, s, centre = np.cos(sat[0]), np.sin(sat[0]), pts[0, 0]
        found = []
        oc, ocos, osin, oh = self.obstacle_center, self.obstacle_cos, self.obstacle_sin, self.inflated_half
        for m in range(len(oc)):
            for i in range(n):
                if segment_box_intersect(p0[i], p1[i], oc[m], ocos[m], osin[m], oh[m]):
                    found.append(f"link {i + 1} touches obstacles[{m}] (inflated by the margin)")
            if box_box_intersect(centre, c, s, self.satellite_half, oc[m], ocos[m], osin[m], oh[m]):
                found.append(f"the satellite body touches obstacles[{m}] (inflated by the margin)")
        for i in range(1, n):
            if segment_box_intersect(p0[i], p1[i], centre, c, s, self.satellite_half):
                found.append(f"link {i + 1} touches the satellite body")
        for i, j in zip(self._pair_i, self._pair_j):
            if segments_intersect(p0[i], p1[i], p0[j], p1[j]):
                found.append(f"links {i + 1} and {j + 1} touch each other")
        return found
