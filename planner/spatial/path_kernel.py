"""Binding of the compiled spatial path operations (``modelgen/kernels/path3d.c``): the dense
check of a path (:meth:`planner.spatial.context.SpatialContext.valid_path`) and the shortcutting
(every sweep and acceptance test of :func:`planner.spatial.smooth.shortcut_reference`), each in
one call, with the same decisions on the same numbers."""
from __future__ import annotations

import ctypes
import weakref
from dataclasses import dataclass

import numpy as np

from ..model import array_address as addr
from ..validity.spatial_compiled import CompiledSpatialChecker

__all__ = ["SpatialShortcutLimits", "ShortcutCounts", "SpatialPathKernel", "path_kernel"]

_ll, _dbl, _p = ctypes.c_longlong, ctypes.c_double, ctypes.c_void_p


class _Checker(ctypes.Structure):
    _fields_ = [("com", _p), ("limits", _p), ("radius", _p), ("boxes", _p), ("n_box", _ll), ("spheres", _p),
                ("n_sph", _ll), ("sat_boxes", _p), ("n_sat", _ll), ("pairs", _p), ("n_pairs", _ll),
                ("margin", _dbl), ("resolution", _dbl)]


class _Shortcut(ctypes.Structure):
    _fields_ = [("goal_position", _dbl * 3), ("goal_quat", _dbl * 4), ("e0", _dbl * 4), ("position_limit", _dbl),
                ("angle_limit", _dbl), ("tilt_limit", _dbl), ("window", _ll), ("sweeps", _ll), ("stride", _ll)]


class _Turns(ctypes.Structure):
    _fields_ = [("m", _p), ("allowance", _p), ("joints", _p), ("attitudes", _p), ("skipped", _ll), ("kept", _ll)]


@dataclass(frozen=True)
class ShortcutCounts:
    """What a shortcutting did: moves accepted of the trials, and the segments of the turned rests
    skipped (checked before, turned by less than they allow) and kept for that."""
    moves: int
    trials: int
    skipped: int
    kept: int


@dataclass(frozen=True)
class SpatialShortcutLimits:
    """What a move must keep: the final tip within these of the goal pose, the final attitude
    within ``tilt_limit`` of ``e0``."""
    goal_position: tuple[float, float, float]
    goal_quat: tuple[float, float, float, float]
    e0: tuple[float, float, float, float]
    position_limit: float
    angle_limit: float
    tilt_limit: float


class SpatialPathKernel:
    """The compiled path operations of a model with one checker (its margin, obstacles and checked
    pairs), the system CoM and the dense checks' resolution; built once and called many times."""

    def __init__(self, model, checker: CompiledSpatialChecker, com, resolution: float):
        lib, prefix = model.lib, model.robot.c_name
        (self._kept_attitudes,) = model.kernel_layout("path3d", (_Checker, _Shortcut, _Turns), extra=1)
        self.model, self.n = model, model.n
        self._com = np.array(com, dtype=float)          # a copy: the cache's key is its bytes
        self._com.flags.writeable = False
        if self._com.shape != (3,):
            raise ValueError(f"SpatialPathKernel: a CoM of 3 numbers expected, got shape {self._com.shape}")
        self._arrays = a = checker.kernel_arrays()               # kept alive: the struct points into them
        self._checker = _Checker(
            com=addr(self._com), limits=addr(a["limits"]), radius=addr(a["radius"]), boxes=addr(a["boxes"]),
            n_box=len(a["boxes"]), spheres=addr(a["spheres"]), n_sph=len(a["spheres"]),
            sat_boxes=addr(a["sat_boxes"]), n_sat=len(a["sat_boxes"]), pairs=addr(a["pairs"]),
            n_pairs=len(a["pairs"]), margin=checker.margin, resolution=float(resolution))
        self._checker_ref = ctypes.byref(self._checker)
        self._valid = lib[f"{prefix}_valid_path_spatial"]
        self._valid.argtypes, self._valid.restype = [_p, _ll, _p, _ll], ctypes.c_int
        self._shortcut = lib[f"{prefix}_shortcut_spatial"]
        self._shortcut.argtypes, self._shortcut.restype = [_p, _p, _p, _ll] + [_p] * 7, ctypes.c_int
        self.last_shortcut: ShortcutCounts | None = None     # of this kernel's last shortcut (diagnostics)

    def valid_path(self, configs: np.ndarray, skip_first: bool = False) -> bool:
        """:meth:`SpatialContext.valid_path` of the rows (ε, q) (K, 4 + n), or of every dense
        configuration but the first (``skip_first``: an edge from a tree's node)."""
        cfg = np.ascontiguousarray(configs, dtype=float)
        if cfg.ndim != 2 or cfg.shape[1] != 4 + self.n:
            raise ValueError(f"valid_path: configurations (K, {4 + self.n}) expected, got shape {cfg.shape}")
        rc = self._valid(self._checker_ref, len(cfg), addr(cfg), int(skip_first))
        if rc < 0:
            raise (ValueError("valid_path: a step of the path is NaN") if rc == -2
                   else RuntimeError("a generated function failed inside the spatial path kernel"))
        return bool(rc)

    def shortcut(self, points: np.ndarray, attitudes: np.ndarray, limits: SpatialShortcutLimits, window: int,
                 sweeps: int, stride: int = 1) -> tuple[np.ndarray, int]:
        """The shortcutting of the joint path ``points`` (K, n), whose attitudes are ``attitudes``
        (K, 4): the new path and the number of accepted moves (:attr:`last_shortcut` has more)."""
        q = np.array(points, dtype=float, order="C")
        e = np.array(attitudes, dtype=float, order="C")
        K, n = q.shape
        if n != self.n or e.shape != (K, 4):
            raise ValueError("shortcut: points (K, n) and their K attitudes (K, 4) expected")
        for name, size in (("goal_position", 3), ("goal_quat", 4), ("e0", 4)):
            if len(getattr(limits, name)) != size:
                raise ValueError(f"shortcut: limits.{name} of {size} numbers expected")
        params = _Shortcut(goal_position=(_dbl * 3)(*limits.goal_position), goal_quat=(_dbl * 4)(*limits.goal_quat),
                           e0=(_dbl * 4)(*limits.e0), position_limit=limits.position_limit,
                           angle_limit=limits.angle_limit, tilt_limit=limits.tilt_limit, window=int(window),
                           sweeps=int(sweeps), stride=max(1, int(stride)))
        z = max(1, int(window))
        cand, e_new, inc, lengths = np.empty_like(q), np.empty_like(e), np.empty((z, 4)), np.empty(z)
        counts = np.zeros(2, dtype=np.int64)
        kept_m, allowance, kept_joints = np.zeros(K, dtype=np.int64), np.empty(K), np.empty((K, 2, n))
        kept_attitudes = np.empty((K, self._kept_attitudes, 4))     # 2 KB a point: the path was checked at K
        turns = _Turns(m=addr(kept_m), allowance=addr(allowance), joints=addr(kept_joints),
                       attitudes=addr(kept_attitudes))
        rc = self._shortcut(self._checker_ref, ctypes.byref(params), ctypes.byref(turns), K, addr(q), addr(e),
                            addr(cand), addr(e_new), addr(inc), addr(lengths), addr(counts))
        self.last_shortcut = ShortcutCounts(moves=int(counts[0]), trials=int(counts[1]), skipped=turns.skipped,
                                            kept=turns.kept)
        if rc == 2:
            raise ValueError("shortcut: a step of the path is NaN")
        if rc:
            raise RuntimeError("a generated function failed inside the spatial path kernel")
        return q, int(counts[0])


# The kernels built for a checker, per (CoM, resolution): a plan's search asks for one at every edge.
_KERNELS: "weakref.WeakKeyDictionary[CompiledSpatialChecker, dict]" = weakref.WeakKeyDictionary()


def path_kernel(model, checker: CompiledSpatialChecker, com, resolution: float) -> SpatialPathKernel:
    """The :class:`SpatialPathKernel` of these, built at the first call and kept while the checker
    lives."""
    per_checker = _KERNELS.setdefault(checker, {})
    key = (np.ascontiguousarray(com, dtype=float).tobytes(), float(resolution))
    if key not in per_checker:
        per_checker[key] = SpatialPathKernel(model, checker, com, resolution)
    return per_checker[key]
