"""Binding of the compiled spatial shortcutting (``modelgen/kernels/shortcut3d.c``): every sweep
and every trial's acceptance test of :func:`planner.spatial.smooth.shortcut_reference` in one call,
with the same decisions on the same numbers."""
from __future__ import annotations

import ctypes
from dataclasses import dataclass

import numpy as np

from ..validity.spatial_compiled import CompiledSpatialChecker

__all__ = ["SpatialShortcutLimits", "shortcut_spatial_compiled"]

_ll, _dbl, _p = ctypes.c_longlong, ctypes.c_double, ctypes.c_void_p


class _Checker(ctypes.Structure):
    _fields_ = [("com", _p), ("limits", _p), ("radius", _p), ("boxes", _p), ("n_box", _ll), ("spheres", _p),
                ("n_sph", _ll), ("sat_boxes", _p), ("n_sat", _ll), ("pairs", _p), ("n_pairs", _ll),
                ("margin", _dbl), ("resolution", _dbl)]


class _Shortcut(ctypes.Structure):
    _fields_ = [("goal_position", _dbl * 3), ("goal_quat", _dbl * 4), ("e0", _dbl * 4), ("position_limit", _dbl),
                ("angle_limit", _dbl), ("tilt_limit", _dbl), ("window", _ll), ("sweeps", _ll), ("stride", _ll)]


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


def _addr(a: np.ndarray) -> int:
    return a.__array_interface__["data"][0]


def _function(model, kind: str):
    return model.lib[f"{model.robot.c_name}_{kind}"]


def _check_layout(model) -> None:
    fn = _function(model, "shortcut3d_struct_sizes")
    fn.argtypes, fn.restype = [_p], None
    sizes = (_ll * 2)()
    fn(sizes)
    for struct, size in zip((_Checker, _Shortcut), sizes):
        if ctypes.sizeof(struct) != size:
            raise RuntimeError(f"{model.library}: the spatial shortcut kernel's {struct.__name__} has {size} bytes, "
                               f"its binding {ctypes.sizeof(struct)}: rebuild the model (spacerrt modelgen)")


def shortcut_spatial_compiled(model, checker: CompiledSpatialChecker, com, resolution: float, points: np.ndarray,
                              attitudes: np.ndarray, limits: SpatialShortcutLimits, window: int, sweeps: int,
                              stride: int = 1) -> tuple[np.ndarray, int]:
    """The shortcutting of the joint path ``points`` (K, n), whose attitudes are ``attitudes`` (K, 4),
    checked by ``checker`` at ``resolution``: the new path and the number of accepted moves."""
    _check_layout(model)
    fn = _function(model, "shortcut_spatial")
    fn.argtypes = [_p, _p, _ll] + [_p] * 7
    fn.restype = ctypes.c_int
    q = np.array(points, dtype=float, order="C")
    e = np.array(attitudes, dtype=float, order="C")
    K, n = q.shape
    if n != model.n or e.shape != (K, 4):
        raise ValueError("shortcut_spatial_compiled: points (K, n) and their K attitudes (K, 4) expected")
    com = np.ascontiguousarray(com, dtype=float)
    a = checker.kernel_arrays()
    struct = _Checker(com=_addr(com), limits=_addr(a["limits"]), radius=_addr(a["radius"]), boxes=_addr(a["boxes"]),
                      n_box=len(a["boxes"]), spheres=_addr(a["spheres"]), n_sph=len(a["spheres"]),
                      sat_boxes=_addr(a["sat_boxes"]), n_sat=len(a["sat_boxes"]), pairs=_addr(a["pairs"]),
                      n_pairs=len(a["pairs"]), margin=checker.margin, resolution=float(resolution))
    params = _Shortcut(goal_position=(_dbl * 3)(*limits.goal_position), goal_quat=(_dbl * 4)(*limits.goal_quat),
                       e0=(_dbl * 4)(*limits.e0), position_limit=limits.position_limit,
                       angle_limit=limits.angle_limit, tilt_limit=limits.tilt_limit, window=int(window),
                       sweeps=int(sweeps), stride=max(1, int(stride)))
    z = max(1, int(window))
    cand, e_new, inc, lengths = np.empty_like(q), np.empty_like(e), np.empty((z, 4)), np.empty(z)
    counts = np.zeros(2, dtype=np.int64)
    rc = fn(ctypes.byref(struct), ctypes.byref(params), K, _addr(q), _addr(e), _addr(cand), _addr(e_new),
            _addr(inc), _addr(lengths), _addr(counts))
    if rc == 2:
        raise ValueError("shortcut_spatial_compiled: a step of the path is NaN")
    if rc:
        raise RuntimeError("a generated function failed inside the spatial shortcut kernel")
    return q, int(counts[0])
