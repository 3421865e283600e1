"""The spatial validity checker compiled: ``modelgen/kernels/collision3d.c`` behind the inputs of
:class:`planner.validity.spatial.SpatialChecker`, which stays the reference it is tested against
and serves the clearance figures.  One call checks a batch of configurations (ε, q): the kernel
evaluates the joint points and the satellite position itself."""
from __future__ import annotations

import ctypes

import numpy as np

from ..model import Model
from ..model import array_address as addr
from .spatial import SpatialChecker

__all__ = ["CompiledSpatialChecker"]

_c_int = ctypes.c_longlong


def _box_rows(boxes) -> np.ndarray:
    """Rows of 15: centre, rotation (row-major), half extents."""
    rows = [np.r_[c, np.asarray(r).ravel(), h] for c, r, h in boxes]
    return np.ascontiguousarray(np.reshape(rows, (-1, 15)), dtype=np.float64)


class CompiledSpatialChecker:
    """A :class:`SpatialChecker`'s geometry, limits, checked pairs and margin, checked in C."""

    def __init__(self, model: Model, reference: SpatialChecker):
        self.reference, self.n, self.margin = reference, reference.n, reference.margin
        self._fn = model.lib[f"{model.robot.c_name}_valid_spatial"]
        p = ctypes.c_void_p
        self._fn.argtypes = [_c_int, p, p, p, p, p, _c_int, p, _c_int, p, _c_int, p, _c_int, ctypes.c_double, p]
        self._fn.restype = ctypes.c_int
        self._clearance = model.lib[f"{model.robot.c_name}_clearance_spatial"]
        self._clearance.argtypes = [_c_int, p, p, p, p, _c_int, p, _c_int, p, _c_int, p]
        self._clearance.restype = ctypes.c_int
        self._allowance = model.lib[f"{model.robot.c_name}_turn_allowance_spatial"]
        self._allowance.argtypes = [_c_int, p, p, p, p, _c_int, p, _c_int, p, _c_int, p, _c_int, ctypes.c_double, p]
        self._allowance.restype = ctypes.c_int
        self._limits = np.ascontiguousarray(np.column_stack([reference.lower, reference.upper]).ravel())
        self._radius = np.ascontiguousarray(reference.radius, dtype=np.float64)
        self._boxes = _box_rows(reference.boxes)
        self._spheres = np.ascontiguousarray(np.reshape([np.r_[c, r] for c, r in reference.spheres], (-1, 4)),
                                             dtype=np.float64)
        self._sat = _box_rows(reference.sat_boxes)
        self._pairs = np.ascontiguousarray(np.reshape(reference.pairs, (-1, 2)), dtype=np.int64)

    def _arguments(self, configs, com) -> tuple[np.ndarray, np.ndarray]:
        """Configuration rows (..., 4 + n) as a contiguous (N, 4 + n) array and the CoM (3,), checked:
        the kernel reads that many numbers."""
        cfg = np.ascontiguousarray(configs, dtype=np.float64)
        com = np.ascontiguousarray(com, dtype=np.float64)
        if cfg.ndim < 1 or cfg.shape[-1] != 4 + self.n:
            raise ValueError(f"configurations (ε, q) of {4 + self.n} numbers each expected, got shape {cfg.shape}")
        if com.shape != (3,):
            raise ValueError(f"a system CoM of 3 numbers expected, got shape {com.shape}")
        return cfg.reshape(-1, 4 + self.n), com

    def kernel_arrays(self) -> dict:
        """The arrays the kernel reads (limits, radii, obstacle boxes and spheres, satellite boxes,
        checked pairs), for other kernels that check configurations with it (path3d.c)."""
        return {"limits": self._limits, "radius": self._radius, "boxes": self._boxes, "spheres": self._spheres,
                "sat_boxes": self._sat, "pairs": self._pairs}

    def clearances(self, configs: np.ndarray, com) -> np.ndarray:
        """(N,) the least clearance of each configuration (ε, q) to the obstacles and of links 2..n
        to the satellite's boxes, radii subtracted (+inf if there is nothing to be clear of): the
        reference's distances of those kinds, minimised, within 1e-13 m (tested)."""
        cfg, com = self._arguments(configs, com)
        out = np.empty(len(cfg))
        if len(cfg) and self._clearance(len(cfg), addr(cfg), addr(com), addr(self._radius), addr(self._boxes),
                                        len(self._boxes), addr(self._spheres), len(self._spheres), addr(self._sat),
                                        len(self._sat), addr(out)):
            raise RuntimeError("clearance_spatial failed")
        return out

    def turn_allowances(self, configs: np.ndarray, com) -> np.ndarray:
        """(N,) for each valid configuration (ε, q): an angle (rad) by which it may turn about the
        system CoM ``com`` ((T ⊗ ε, q), T of at most that angle) and stay valid, every distance it
        moves still 1e-9 m beyond its test's limit; +inf if nothing that moves is tested; -1 where
        none is certain (the shortcut's turned rest, ``modelgen/kernels/collision3d.c``).  Joint
        limits are not looked at: a turn leaves the joints."""
        cfg, com = self._arguments(configs, com)
        out = np.empty(len(cfg))
        if len(cfg) and self._allowance(len(cfg), addr(cfg), addr(com), addr(self._radius), addr(self._boxes),
                                        len(self._boxes), addr(self._spheres), len(self._spheres), addr(self._sat),
                                        len(self._sat), addr(self._pairs), len(self._pairs), self.margin, addr(out)):
            raise RuntimeError("turn_allowance_spatial failed")
        return out

    def valid_configs(self, configs: np.ndarray, com) -> np.ndarray:
        """(N,) bool of configuration rows (ε, q), shape (N, 4 + n), system CoM ``com``."""
        cfg, com = self._arguments(configs, com)
        out = np.empty(len(cfg))
        if self._fn(len(cfg), addr(cfg), addr(com), addr(self._limits), addr(self._radius),
                    addr(self._boxes), len(self._boxes), addr(self._spheres), len(self._spheres),
                    addr(self._sat), len(self._sat), addr(self._pairs), len(self._pairs), self.margin, addr(out)):
            raise RuntimeError("valid_spatial failed")
        return out > 0.5
