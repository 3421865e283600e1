"""The planning context of a spatial plan (the spatial counterpart of
:class:`planner.context.PlanningContext`): the model, the scenario, the fixed system CoM, the
start, the allowed-collision list, the compiled validity checkers at the pipeline's margins, and
what every stage asks of the model along joint paths (attitudes, tip errors, dense checks).

Margins as in the planar pipeline: the scenario's (the delivered trajectory, ``checker``), the
planning margin :data:`planner.context.SEARCH_EXTRA_MARGIN` farther off (less where the start is
closer: search, connection, resampling, corner rounding, ``search_checker``) and
:data:`planner.context.SMOOTHING_EXTRA_MARGIN` farther off (the shortcutting, ``smoothing_checker``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..context import SEARCH_EXTRA_MARGIN, SMOOTHING_EXTRA_MARGIN, InvalidStartError
from ..model import Model
from ..validity.spatial import SpatialChecker, allowed_collisions
from ..validity.spatial_compiled import CompiledSpatialChecker
from .path_kernel import SpatialPathKernel, path_kernel
from .quaternion import quat_angle, quat_cumprod, slerp_steps

__all__ = ["SpatialContext", "SpatialTipErrors", "start_allowed_collisions"]


@dataclass(frozen=True)
class SpatialTipErrors:
    """The tip's final errors against the goal, and the satellite's final tilt."""
    tip_position_error_m: float
    tip_angle_error_rad: float          # geodesic angle between the tip's and the goal's attitudes
    satellite_tilt_rad: float           # geodesic angle of the satellite's attitude from the start's


def start_allowed_collisions(scenario, model: Model) -> tuple:
    """The link pairs left out of the self-collision test (:func:`allowed_collisions`), sampled with
    the satellite at the scenario's start attitude (deterministic: a plan and a test bed agree)."""
    e0, q0 = np.asarray(scenario.start.sat_quat, float), np.asarray(scenario.start.joints, float)
    com = model.fn["system_com"](e0, q0)
    fn = model.fn["joint_positions"]
    return tuple(allowed_collisions(scenario.robot, lambda q: fn.batch(np.tile(e0, (len(q), 1)), q, com)))


@dataclass(frozen=True)
class SpatialContext:
    scenario: object
    model: Model
    com: np.ndarray                         # the fixed system CoM, inertial
    e0: np.ndarray                          # the start attitude
    q0: np.ndarray                          # the start joints
    allowed: tuple                          # link pairs left out of the self-collision test
    checker: CompiledSpatialChecker         # at the scenario's margin (its .reference: the NumPy checker)
    search_checker: CompiledSpatialChecker
    smoothing_checker: CompiledSpatialChecker
    resolution: float                       # rad: the largest joint or attitude step of a dense check

    @classmethod
    def build(cls, scenario, model: Model) -> "SpatialContext":
        """The context of a plan; :class:`InvalidStartError` if the start is not valid."""
        e0, q0 = np.asarray(scenario.start.sat_quat, float), np.asarray(scenario.start.joints, float)
        com = model.fn["system_com"](e0, q0)
        allowed = start_allowed_collisions(scenario, model)
        start = np.r_[e0, q0][None, :]

        def at(margin: float) -> CompiledSpatialChecker:
            return CompiledSpatialChecker(model, SpatialChecker(scenario.robot, scenario.obstacles, margin, allowed))

        checker = at(scenario.margin)
        if not checker.valid_configs(start, com)[0]:
            raise InvalidStartError(scenario.path, "start.joints_deg",
                                    f"a collision-free start configuration within the joint limits and the margin "
                                    f"({scenario.margin:g} m): {_contacts(checker.reference, model, e0, q0, com)}")
        search = at(scenario.margin + _start_slack(lambda m: at(m).valid_configs(start, com)[0], scenario.margin,
                                                   SEARCH_EXTRA_MARGIN))
        return cls(scenario, model, com, e0, q0, allowed, checker, search,
                   at(scenario.margin + SMOOTHING_EXTRA_MARGIN), scenario.settings.edge_resolution)

    @property
    def n(self) -> int:
        return self.model.n

    def checker_at(self, extra: float) -> CompiledSpatialChecker:
        """A compiled checker ``extra`` beyond the scenario's margin."""
        sc = self.scenario
        return CompiledSpatialChecker(self.model, SpatialChecker(sc.robot, sc.obstacles, sc.margin + extra,
                                                                 self.allowed))

    @property
    def goal(self):
        return self.scenario.goal

    @property
    def settings(self):
        return self.scenario.settings

    def valid_configs(self, configs: np.ndarray, checker: CompiledSpatialChecker | None = None) -> np.ndarray:
        """(N,) bool of configurations (ε, q) rows (N, 4 + n)."""
        return (checker or self.checker).valid_configs(configs, self.com)

    def clearances(self, configs: np.ndarray) -> dict:
        """The reference checker's clearances by kind (see :meth:`SpatialChecker.distances`)."""
        e, q = np.ascontiguousarray(configs[:, :4]), np.ascontiguousarray(configs[:, 4:])
        points = self.model.fn["joint_positions"].batch(e, q, self.com)
        sat = self.model.fn["sat_position"].batch(e, q, self.com)
        return self.checker.reference.distances(e, sat, points)

    def min_clearance(self, configs: np.ndarray) -> float:
        """The smallest clearance to an obstacle or a satellite box along the configurations."""
        d = self.clearances(configs)
        values = [v.min() for k, v in d.items() if k != "self" and v.size]
        return float(min(values)) if values else float("inf")

    def report_clearance(self, configs: np.ndarray) -> float:
        """:meth:`min_clearance` by the compiled checker (``collision3d.c``), the report's figure.
        The refinement keeps the reference's: its margins follow those doubles."""
        return float(self.checker.clearances(configs, self.com).min()) if len(configs) else float("inf")

    def _steps(self, a: np.ndarray, b: np.ndarray) -> int:
        step = np.maximum(np.abs(b[:, 4:] - a[:, 4:]).max(axis=1), quat_angle(a[:, :4], b[:, :4]))
        return int(np.clip(np.ceil(step.max() / self.resolution), 1, 64))

    def _interpolate(self, a: np.ndarray, b: np.ndarray, t: np.ndarray) -> np.ndarray:
        """(K, M, 4 + n): configurations at fractions t (M,) of the segments a -> b."""
        t = t[None, :, None]
        q = a[:, None, 4:] + t * (b[:, None, 4:] - a[:, None, 4:])
        return np.concatenate([slerp_steps(a[:, :4], b[:, :4], t), q], axis=2)

    def dense(self, configs: np.ndarray, steps: int | None = None) -> np.ndarray:
        """The configurations of a path (K, 4 + n) with interpolated ones between consecutive rows,
        no joint step and no attitude angle larger than the edge resolution (or ``steps`` per segment)."""
        if len(configs) < 2:
            return configs
        a, b = configs[:-1], configs[1:]
        m = self._steps(a, b) if steps is None else int(steps)
        inner = self._interpolate(a, b, np.arange(1, m + 1) / m).reshape(-1, configs.shape[1])
        return np.concatenate([configs[:1], inner])

    def path_kernel(self, checker: CompiledSpatialChecker | None = None) -> SpatialPathKernel:
        """The compiled path operations with ``checker`` (default the scenario's margin's)."""
        return path_kernel(self.model, checker or self.checker, self.com, self.resolution)

    def valid_path(self, configs: np.ndarray, checker: CompiledSpatialChecker | None = None) -> bool:
        """Every densely interpolated configuration of the path is valid."""
        return bool(np.all(self.valid_configs(self.dense(configs), checker)))

    def valid_segments(self, configs: np.ndarray, checker: CompiledSpatialChecker | None = None) -> np.ndarray:
        """(K-1,) bool: each segment of the path, both ends and the dense states between, valid."""
        a, b = configs[:-1], configs[1:]
        m = self._steps(a, b)
        states = self._interpolate(a, b, np.arange(m + 1) / m)
        return self.valid_configs(states.reshape(-1, configs.shape[1]), checker).reshape(len(a), m + 1).all(axis=1)

    def attitudes(self, q: np.ndarray, e_start=None) -> np.ndarray:
        """ε along the piecewise-linear joint path q (K, n), from ``e_start`` (default the start's):
        it depends on the path's geometry only (the system is nonholonomic)."""
        start = self.e0 if e_start is None else np.asarray(e_start, float)
        if len(q) < 2:
            return np.tile(start, (len(q), 1))
        deltas = self.model.fn["attitude_increment"].batch(np.ascontiguousarray(q[:-1]), np.ascontiguousarray(q[1:]))
        return quat_cumprod(start, deltas)

    def configs(self, q: np.ndarray) -> np.ndarray:
        """(K, 4 + n) rows (ε, q) of the joint path q, attitudes integrated from the start."""
        return np.column_stack([self.attitudes(q), q])

    def tip_errors(self, e: np.ndarray, q: np.ndarray) -> SpatialTipErrors:
        """The tip's errors against the goal at (ε, q)."""
        g = self.scenario.goal
        tip = self.model.fn["tip_pose"](np.asarray(e, float), np.asarray(q, float), self.com)
        return SpatialTipErrors(math.hypot(*(tip[:3] - np.asarray(g.tip_position))),
                                float(quat_angle(tip[3:], g.tip_quat)), float(quat_angle(e, self.e0)))

    def path_errors(self, q: np.ndarray) -> SpatialTipErrors:
        """The final tip errors of the joint path q (attitude integrated along it)."""
        return self.tip_errors(self.attitudes(q)[-1], q[-1])

    def within_tolerance(self, err: SpatialTipErrors) -> bool:
        g = self.scenario.goal
        return (err.tip_position_error_m <= g.position_tolerance and err.tip_angle_error_rad <= g.angle_tolerance
                and err.satellite_tilt_rad <= g.satellite_max_tilt)


def _start_slack(valid_at, margin: float, most: float, steps: int = 12) -> float:
    """The largest extra margin up to ``most`` at which the start is still valid (90 % of it)."""
    if valid_at(margin + most):
        return most
    lo, hi = 0.0, most
    for _ in range(steps):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if valid_at(margin + mid) else (lo, mid)
    return 0.9 * lo


def _contacts(reference: SpatialChecker, model, e0, q0, com) -> str:
    """What the start touches, by kind of contact (or the joint limits)."""
    if not reference.within_limits(q0[None, :])[0]:
        return "a joint is outside its limits"
    d = reference.distances(e0[None, :], model.fn["sat_position"](e0, q0, com)[None, :],
                            model.fn["joint_positions"](e0, q0, com)[None, :, :])
    found = [f"{kind} clearance {float(v.min()):.3g} m" for kind, v in d.items()
             if v.size and v.min() <= (0.0 if kind == "self" else reference.margin)]
    return "; ".join(found) or "a satellite box touches an obstacle"
