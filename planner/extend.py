"""Tree extension: PVM node generation (paper Eqs. 22-24), torque permutation (the baseline),
and the motion validator that collision-checks whole edges in one vectorised call."""
from __future__ import annotations

import itertools

import numpy as np

from .collision import CollisionChecker
from .model import Model
from .scenario import PlannerSettings
from .space import StateSpace

__all__ = ["PVMExtender", "TorquePermutationExtender", "EdgeValidator"]


class PVMExtender:
    """Extends many nodes toward their seeds in one compiled call (extend_pvm batch).
    direction = +1 grows forward in time (tree 1), -1 backward (tree 2, DESIGN.md step 5)."""

    def __init__(self, model: Model, settings: PlannerSettings, direction: int):
        self.fn = model.fn["extend_pvm"]
        self.gains = np.array([settings.g1, settings.gu, settings.dt, float(direction), settings.joint_rate_bound,
                               1.0 if settings.torque_scaling == "inertia" else 0.0])
        self.n = model.n

    def __call__(self, near: np.ndarray, seeds: np.ndarray):
        states, torques = self.fn.batch(near, seeds[:, :self.n + 1], self.gains)
        return states, torques


class TorquePermutationExtender:
    """All 3^n combinations of {-u_c, 0, +u_c} per joint; keeps the result closest to the seed."""

    def __init__(self, model: Model, settings: PlannerSettings, space: StateSpace, direction: int):
        self.fn = model.fn["propagate"]
        umax = np.array([l.max_torque for l in model.robot.links]) * settings.torque_permutation_level
        self.combos = np.array(list(itertools.product((-1.0, 0.0, 1.0), repeat=model.n))) * umax
        self.dt = direction * settings.dt
        self.space = space

    def __call__(self, near: np.ndarray, seeds: np.ndarray):
        b, c = len(near), len(self.combos)
        states = self.fn.batch(np.repeat(near, c, axis=0), np.tile(self.combos, (b, 1)), self.dt)
        states = states.reshape(b, c, *states.shape[1:])
        d = self.space.distance(states[:, :, -1, :], seeds[:, None, :])
        best = d.argmin(axis=1)
        return states[np.arange(b), best], self.combos[best]


class EdgeValidator:
    """An edge (start node + intermediate states) is valid if every state, and linear
    interpolations between consecutive states no coarser than `resolution` rad, are within
    joint limits and collision-free."""

    def __init__(self, model: Model, checker: CollisionChecker, com: np.ndarray, resolution: float,
                 max_subdivisions: int = 32):
        self.model, self.checker, self.com = model, checker, np.asarray(com, dtype=float)
        self.resolution, self.max_sub = resolution, max_subdivisions
        self.n = model.n

    def configurations(self, start: np.ndarray, states: np.ndarray) -> np.ndarray:
        """(B, K, 1+n) configurations to check along each edge (start excluded)."""
        cfg = np.concatenate([start[:, None, :self.n + 1], states[:, :, :self.n + 1]], axis=1)
        diffs = np.diff(cfg, axis=1)
        m = int(np.clip(np.ceil(np.abs(diffs).max() / self.resolution), 1, self.max_sub)) if diffs.size else 1
        frac = np.arange(1, m + 1) / m
        dense = cfg[:, :-1, None, :] + frac[None, None, :, None] * diffs[:, :, None, :]
        return dense.reshape(len(cfg), -1, self.n + 1)

    def __call__(self, start: np.ndarray, states: np.ndarray) -> np.ndarray:
        if len(start) == 0:
            return np.zeros(0, dtype=bool)
        cfg = self.configurations(start, states)
        b, k, _ = cfg.shape
        flat = cfg.reshape(b * k, -1)
        return self.checker.valid_config_rows(self.model, flat, self.com).reshape(b, k).all(axis=1)

    def valid_path(self, configs: np.ndarray) -> bool:
        """A whole joint path (K, 1+n) of consecutive configurations, its first point included."""
        first = self.checker.valid_config_rows(self.model, configs[:1], self.com)[0]
        return bool(first) and (len(configs) == 1 or bool(self(configs[:1], configs[None, 1:])[0]))
