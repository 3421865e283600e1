"""Binding of the compiled post-processing loops (``modelgen/kernels/postprocess.c``): the whole
shortcutting of a joint path, every trial's acceptance test included, and the sweeps of the
corner rounding with their segment checks, each in one call."""
from __future__ import annotations

import ctypes
from dataclasses import dataclass

import numpy as np

from ..model import Model
from ..model import array_address as addr
from ..validity import EdgeValidator

__all__ = ["ShortcutLimits", "has_postprocess_kernel", "shortcut_compiled", "corner_sweeps_compiled"]

_ll, _dbl, _p = ctypes.c_longlong, ctypes.c_double, ctypes.c_void_p


class _Checker(ctypes.Structure):
    _fields_ = [("com", _dbl * 2), ("limits", _p), ("obstacles", _p), ("n_obst", _ll), ("sat_half", _dbl * 2),
                ("resolution", _dbl)]


class _Shortcut(ctypes.Structure):
    _fields_ = [("goal", _dbl * 3), ("position_limit", _dbl), ("angle_limit", _dbl), ("keep_range", _ll),
                ("range_lo", _dbl), ("range_hi", _dbl), ("window", _ll), ("sweeps", _ll), ("stride", _ll)]


@dataclass(frozen=True)
class ShortcutLimits:
    """What a shortcut move must keep: the final tip errors within these limits, and (if
    ``keep_range``) the final satellite angle within ``sat_range``."""
    goal: tuple[float, float, float]        # tip x, y, angle
    position_limit: float
    angle_limit: float
    keep_range: bool
    sat_range: tuple[float, float]


def _function(model: Model, kind: str):
    try:
        return model.lib[f"{model.robot.c_name}_{kind}"] if model.lib is not None else None
    except AttributeError:
        return None


def has_postprocess_kernel(model: Model) -> bool:
    """Whether the model's library has the compiled post-processing loops (planar robots)."""
    return _function(model, "shortcut") is not None


def _check_layout(model: Model) -> int:
    """Check the structs the binding mirrors; return the size of the kernel's certificate (bytes)."""
    (certificate,) = model.kernel_layout("postprocess", (_Checker, _Shortcut), extra=1)
    if certificate <= 0:
        raise RuntimeError(f"{model.library}: the post-processing kernel reports no certificate size: rebuild the "
                           "model (spacerrt modelgen)")
    return certificate


def _checker_struct(validator: EdgeValidator) -> tuple[_Checker, list[np.ndarray]]:
    """The validator's checker as the kernel sees it, and the arrays it points into (keep them alive)."""
    checker = validator.checker
    limits = np.ascontiguousarray(checker.limits, dtype=float)
    obstacles = np.ascontiguousarray(checker.obstacles, dtype=float).reshape(-1, 6)
    struct = _Checker(com=(_dbl * 2)(*validator.com), limits=addr(limits), obstacles=addr(obstacles),
                      n_obst=len(obstacles), sat_half=(_dbl * 2)(*checker.sat_half),
                      resolution=validator.resolution)
    if validator.max_sub != 32:
        raise ValueError("the compiled path checks subdivide at most 32 times")
    return struct, [limits, obstacles]


def shortcut_compiled(model: Model, validator: EdgeValidator, points: np.ndarray, sat: np.ndarray,
                      limits: ShortcutLimits, window: int, sweeps: int, stride: int = 1) -> tuple[np.ndarray, int]:
    """:func:`planner.path.smooth.shortcut` with the acceptance test of
    :func:`planner.path.postprocess.shortcut_path_reference`, in one compiled call: the path and
    the number of accepted moves.  ``sat`` is Θ integrated along ``points``."""
    certificate_bytes = _check_layout(model)
    fn = _function(model, "shortcut")
    fn.argtypes = [_p] * 2 + [_ll] + [_p] * 8
    fn.restype = ctypes.c_int
    q = np.array(points, dtype=float, order="C")
    K, n = q.shape
    if n != model.n or len(sat) != K:
        raise ValueError("shortcut_compiled: points (K, n) and their K satellite angles expected")
    sat = np.array(sat, dtype=float)
    checker, keep = _checker_struct(validator)
    stride = max(1, int(stride))
    params = _Shortcut(goal=(_dbl * 3)(*limits.goal), position_limit=limits.position_limit,
                       angle_limit=limits.angle_limit, keep_range=int(limits.keep_range),
                       range_lo=limits.sat_range[0], range_hi=limits.sat_range[1], window=int(window),
                       sweeps=int(sweeps), stride=stride)
    slots = K // stride + 1
    cand, sat_new = np.empty_like(q), np.empty(K)
    cache = np.empty(slots * max(1, int(window)))
    stamps = np.empty(K + slots, dtype=np.int64)
    certificates = np.empty(2 * K * certificate_bytes, dtype=np.uint8)   # per point, then per segment
    counts = np.zeros(3, dtype=np.int64)
    rc = fn(ctypes.byref(checker), ctypes.byref(params), K, addr(q), addr(sat), addr(cand), addr(sat_new),
            addr(cache), addr(stamps), addr(certificates), addr(counts))
    if rc == 2:
        raise ValueError("shortcut_compiled: a step of the path is NaN")
    if rc:
        raise RuntimeError("a generated function failed inside the shortcut kernel")
    del keep
    return q, int(counts[0])


def corner_sweeps_compiled(model: Model, validator: EdgeValidator, points: np.ndarray, sat0: float, sweeps: int,
                           rate: float = 0.25) -> np.ndarray:
    """:func:`planner.path.smooth.corner_sweeps` with the segment check of
    :func:`planner.path.postprocess.round_path_corners` (Θ integrated from ``sat0``, every segment
    at ``validator``'s checker), in one compiled call: the swept path."""
    _check_layout(model)
    fn = _function(model, "corner_sweeps")
    fn.argtypes = [_p, _dbl, _ll, _p, _ll, _dbl, _p, _p, _p, _p, _p]
    fn.restype = ctypes.c_int
    q = np.array(points, dtype=float, order="C")
    K, n = q.shape
    if n != model.n:
        raise ValueError("corner_sweeps_compiled: points (K, n) expected")
    checker, keep = _checker_struct(validator)
    trial, inc, sat, ok = np.empty_like(q), np.empty(K), np.empty(K), np.empty(K, dtype=np.uint8)
    seen = np.empty(2 * K * n)                  # the joints of each segment's last increment
    rc = fn(ctypes.byref(checker), float(sat0), K, addr(q), int(sweeps), float(rate), addr(trial), addr(inc),
            addr(seen), addr(sat), addr(ok))
    if rc == 2:
        raise ValueError("corner_sweeps_compiled: a step of the path is NaN")
    if rc:
        raise RuntimeError("a generated function failed inside the corner-rounding kernel")
    del keep
    return q
