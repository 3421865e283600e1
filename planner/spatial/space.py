"""The spatial state space: node layout, the Eq. 21 metric with the geodesic attitude distance, and
seed sampling (attitudes uniform in the tilt ball around the start, joints within their limits,
rates within their bounds).

A node is X = (ε (4), q (n), ω (3), q̇ (n)), ε the satellite attitude (w, x, y, z) and ω = J_ω q̇
its angular velocity in satellite axes.  The metric is
    d² = ζ1 |ω_a − ω_b|² + ζ2 |q̇_a − q̇_b|² + ζ3 θ(ε_a, ε_b)² + ζ4 |q_a − q_b|²
with θ = 2 acos |⟨ε_a, ε_b⟩| the geodesic angle (ζ = 1).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..libm import arccos
from ..search.pep_spatial import sample_attitudes

__all__ = ["SpatialSpace"]


@dataclass(frozen=True)
class SpatialSpace:
    n: int
    q_low: np.ndarray           # (n,) joint limits
    q_high: np.ndarray
    rate_bound: np.ndarray      # (3 + n,) bounds of (ω, q̇) for sampling
    center: np.ndarray          # (4,) the start attitude
    max_tilt: float             # rad: attitudes are sampled within this geodesic angle of the center

    @classmethod
    def for_scenario(cls, scenario) -> "SpatialSpace":
        robot, s = scenario.robot, scenario.settings
        n = robot.n
        return cls(n=n, q_low=np.array([link.joint_limits[0] for link in robot.links]),
                   q_high=np.array([link.joint_limits[1] for link in robot.links]),
                   rate_bound=np.r_[np.full(3, s.sat_rate_bound), np.full(n, s.joint_rate_bound)],
                   center=np.asarray(scenario.start.sat_quat, dtype=float),
                   max_tilt=float(scenario.goal.satellite_max_tilt))

    @property
    def dim(self) -> int:
        return 7 + 2 * self.n

    def distance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Eq. 21 with the geodesic attitude angle, broadcasting over leading axes."""
        a, b = np.asarray(a), np.asarray(b)
        dot = np.abs(np.sum(a[..., :4] * b[..., :4], axis=-1))
        rest = np.sum((a[..., 4:] - b[..., 4:]) ** 2, axis=-1)
        return self.from_parts(np.clip(dot, 0.0, 1.0), rest)

    @staticmethod
    def from_parts(c: np.ndarray, rest: np.ndarray) -> np.ndarray:
        """Eq. 21 from c = |<ε_a, ε_b>| clipped to [0, 1] and the other coordinates' summed squared
        differences (:class:`planner.spatial.nearest.SpatialNearest` has them from its kernel)."""
        theta = 2.0 * arccos(c)                  # libm's acos on every CPU (planner.libm)
        return np.sqrt(theta ** 2 + rest)

    def sample(self, rng: np.random.Generator, count: int) -> np.ndarray:
        """``count`` seeds: attitude in the tilt ball, joints within their limits, rates in bounds."""
        out = np.empty((count, self.dim))
        out[:, :4] = sample_attitudes(self.center, self.max_tilt, count + 1, rng)[1:]
        out[:, 4:4 + self.n] = self.q_low + (self.q_high - self.q_low) * rng.random((count, self.n))
        out[:, 4 + self.n:] = self.rate_bound * (2 * rng.random((count, 3 + self.n)) - 1)
        return out
