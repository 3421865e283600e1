"""Tree extension: PVM node generation (paper Eqs. 22-24) and torque permutation (the baseline)."""
from __future__ import annotations

import ctypes
import itertools

import numpy as np

from ..model import Model
from ..scenario import PlannerSettings
from .space import StateSpace

__all__ = ["PVMExtender", "PVMLaneExtender", "LanePropagator", "TorquePermutationExtender", "make_extender"]


class PVMExtender:
    """Extends many nodes toward their seeds in one compiled call (extend_pvm batch).
    direction = +1 grows forward in time (tree 1), -1 backward (tree 2, see docs/design.md)."""

    def __init__(self, model: Model, settings: PlannerSettings, direction: int):
        self.fn = model.fn["extend_pvm"]
        self.gains = np.array([settings.g1, settings.gu, settings.dt, float(direction), settings.joint_rate_bound,
                               1.0 if settings.torque_scaling == "inertia" else 0.0])
        self.n = model.n

    def __call__(self, near: np.ndarray, seeds: np.ndarray):
        states, torques = self.fn.batch(near, seeds[:, :self.n + 1], self.gains)
        return states, torques


class PVMLaneExtender(PVMExtender):
    """The same extensions in SIMD lanes, SR_LANES at a time: the model's ``<robot>_extend_pvm_lanes``
    (``modelgen/kernels/lanes.c``), which the compiled search calls with ``pvm_arithmetic = "lanes"``.
    The torque is the generated ``pvm_torque``'s (the very function extend_pvm calls); the
    propagation's sines are lane_math.h's, so the states differ from :class:`PVMExtender`'s by rounding."""

    def __init__(self, model: Model, settings: PlannerSettings, direction: int, lib=None):
        """``lib``: another build of the model's library (a ctypes.CDLL) to call instead of its own."""
        super().__init__(model, settings, direction)
        self.lane_fn = (lib or model.lib)[f"{model.robot.c_name}_extend_pvm_lanes"]
        self.lane_fn.argtypes = [ctypes.c_longlong] + [ctypes.c_void_p] * 5
        self.lane_fn.restype = ctypes.c_int
        self.substeps, self.node_size = model.substeps, model.node_size

    def __call__(self, near: np.ndarray, seeds: np.ndarray):
        near = np.ascontiguousarray(near, dtype=float)
        if near.ndim != 2 or near.shape[1] != self.node_size or len(seeds) != len(near):
            raise ValueError(f"PVM lane extension: nodes (count, {self.node_size}) and as many seeds expected, got "
                             f"{near.shape} and {np.shape(seeds)}")
        seeds = np.ascontiguousarray(np.asarray(seeds, dtype=float)[:, :self.n + 1])
        gains = np.ascontiguousarray(np.tile(self.gains, (len(near), 1)))
        states = np.empty((len(near), self.substeps, self.node_size))
        torques = np.empty((len(near), self.n))
        if self.lane_fn(len(near), near.ctypes.data, seeds.ctypes.data, gains.ctypes.data, states.ctypes.data,
                        torques.ctypes.data):
            raise RuntimeError("the PVM lane extension failed (a generated function returned an error)")
        return states, torques


class LanePropagator:
    """Propagations of one node under many torques in groups of SIMD lanes: the model's
    ``<robot>_propagate_lanes`` (``modelgen/kernels/lanes.c``), which the compiled search's torque
    permutation calls too; groups of 4, and of 8 where the model has the wide lane unit of AVX-512
    CPUs and it passed lanes.c's check (the same doubles either way).  Its sines are lane_math.h's,
    so its states differ from ``model.fn["propagate"]``'s by rounding (docs/design.md, "Torque
    permutation in SIMD lanes")."""

    def __init__(self, model: Model, lib=None):
        """``lib``: another build of the model's library (a ctypes.CDLL) to call instead of its own."""
        self.fn = (lib or model.lib)[f"{model.robot.c_name}_propagate_lanes"]
        self.fn.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_longlong, ctypes.c_double, ctypes.c_void_p]
        self.fn.restype = ctypes.c_int
        self.substeps = model.substeps
        self.n, self.node_size = model.n, model.node_size

    def __call__(self, node: np.ndarray, torques: np.ndarray, dt: float) -> np.ndarray:
        """The states (torques, substeps, node size) of ``node`` propagated for ``dt`` under each row of
        ``torques`` (count x joints)."""
        node = np.ascontiguousarray(node, dtype=float)
        torques = np.ascontiguousarray(torques, dtype=float)
        if node.shape != (self.node_size,) or torques.ndim != 2 or torques.shape[1] != self.n:
            raise ValueError(f"lane propagation: a node of {self.node_size} and torques of shape (count, {self.n}) "
                             f"expected, got {node.shape} and {torques.shape}")
        out = np.empty((len(torques), self.substeps, self.node_size))
        if self.fn(node.ctypes.data, torques.ctypes.data, len(torques), float(dt), out.ctypes.data):
            raise RuntimeError("the lane propagation failed (the generated propagate returned an error)")
        return out


class TorquePermutationExtender:
    """All 3^n combinations of {-u_c, 0, +u_c} per joint; keeps the result closest to the seed.
    The combinations are propagated by :class:`LanePropagator`, as in the compiled search, so that
    this extender and the search grow the same trees."""

    def __init__(self, model: Model, settings: PlannerSettings, space: StateSpace, direction: int):
        self.lanes = LanePropagator(model)
        umax = np.array([l.max_torque for l in model.robot.links]) * settings.torque_permutation_level
        self.combos = np.array(list(itertools.product((-1.0, 0.0, 1.0), repeat=model.n))) * umax
        self.dt = direction * settings.dt
        self.space = space

    def propagate(self, node: np.ndarray) -> np.ndarray:
        """The states of every combination from one node: (combinations, substeps, node size)."""
        return self.lanes(node, self.combos, self.dt)

    def __call__(self, near: np.ndarray, seeds: np.ndarray):
        states = np.stack([self.propagate(node) for node in near])
        d = self.space.distance(states[:, :, -1, :], seeds[:, None, :])
        best = d.argmin(axis=1)
        return states[np.arange(len(near)), best], self.combos[best]


def make_extender(kind: str, model: Model, settings: PlannerSettings, space: StateSpace, direction: int):
    """The extender of a planner's extension kind ("pvm" or "torque") for one tree direction."""
    if kind == "torque":
        return TorquePermutationExtender(model, settings, space, direction)
    if settings.pvm_arithmetic == "lanes":
        return PVMLaneExtender(model, settings, direction)
    return PVMExtender(model, settings, direction)
