"""Nearest nodes of spatial trees, by the compiled kernel ``modelgen/kernels/nearest3d.c``.

The search's nearest node: the compiled kernel (``modelgen/kernels/nearest3d.c``) bounds
Eq. 21 below and above at every node and returns the few nodes that may be the nearest; the metric
itself (:meth:`planner.spatial.space.SpatialSpace.distance`, libm's acos included) is evaluated
on those alone.  The node and its distance are the brute force's over the whole tree, to the last
bit (the first node of least distance; with a NaN, the first NaN, as NumPy's argmin)."""
from __future__ import annotations

import ctypes

import numpy as np

from ..model import array_address as addr
from .space import SpatialSpace

__all__ = ["SpatialNearest", "close_pairs"]

_ll, _p = ctypes.c_longlong, ctypes.c_void_p


class SpatialNearest:
    """``nearest(nodes, count, x)`` for one spatial model and space; its scratch arrays grow with the
    trees."""

    def __init__(self, model, space: SpatialSpace):
        if model.n != space.n:
            raise ValueError(f"SpatialNearest: a model of {model.n} joints and a space of {space.n}")
        self.space, self.dim = space, space.dim
        self._fn = model.lib[f"{model.robot.c_name}_nearest_candidates_spatial"]
        self._fn.argtypes, self._fn.restype = [_p, _ll, _p, _p, _p, _p, _p], _ll
        self._x = np.empty(self.dim)
        self._x_addr = addr(self._x)
        self._scratch(64)

    def _scratch(self, size: int) -> None:
        self._cand, self._c, self._rest, self._bound = (np.empty(size, dtype=np.int64), np.empty(size),
                                                        np.empty(size), np.empty(size))
        self._addrs = [addr(a) for a in (self._cand, self._c, self._rest, self._bound)]

    def nearest(self, nodes: np.ndarray, count: int, x: np.ndarray) -> tuple[int, float]:
        """The first of the rows ``nodes[:count]`` (count >= 1) at the least Eq. 21 distance from
        ``x``, and that distance: ``int(d.argmin())`` and ``d.min()`` of
        ``space.distance(nodes[:count], x)``, to the last bit.  ``nodes`` is a tree's whole node
        array (C-contiguous float rows), checked at every call: the kernel reads ``count`` rows."""
        if nodes.dtype != np.float64 or not nodes.flags.c_contiguous or nodes.ndim != 2 or nodes.shape[1] != self.dim:
            raise ValueError(f"SpatialNearest: a C-contiguous float array of rows of {self.dim} expected, got "
                             f"{nodes.dtype} {nodes.shape}")
        if not 1 <= count <= len(nodes):
            raise ValueError(f"SpatialNearest.nearest: count {count} of {len(nodes)} rows")
        self._x[:] = x
        if len(self._cand) < count:
            self._scratch(2 * count)
        k = self._fn(addr(nodes), count, self._x_addr, *self._addrs)
        d = self.space.from_parts(self._c[:k], self._rest[:k])
        j = int(d.argmin())
        return int(self._cand[j]), float(d[j])


def close_pairs(model, rows: np.ndarray, queries: np.ndarray, bound: float) -> tuple[np.ndarray, np.ndarray]:
    """For each query row, the nearest row of ``rows`` within ``bound`` as SciPy's cKDTree finds it
    (its sums, and its test: the squared distance below ``bound**2``; a k-d tree in nearest3d.c),
    ties to the lower index: ``(dist, index)``, ``inf`` and -1 where none is.  The rows are tree
    nodes embedded as the tree connection embeds them (:mod:`planner.spatial.connect`), of the
    model's node size."""
    dim = 7 + 2 * model.n
    rows, queries = (np.ascontiguousarray(a, dtype=np.float64) for a in (rows, queries))
    for name, a in (("rows", rows), ("queries", queries)):
        if a.ndim != 2 or a.shape[1] != dim:
            raise ValueError(f"close_pairs: {name} of {dim} columns expected, got shape {a.shape}")
    dist, index = np.full(len(queries), np.inf), np.full(len(queries), -1, dtype=np.int64)
    if not len(rows) or not len(queries):
        return dist, index
    c_name = model.robot.c_name
    sizes, nodes, node_bytes = model.lib[f"{c_name}_close_pairs_sizes"], _ll(), _ll()
    sizes.argtypes, sizes.restype = [_ll, ctypes.POINTER(_ll), ctypes.POINTER(_ll)], None
    sizes(len(rows), ctypes.byref(nodes), ctypes.byref(node_bytes))
    idx, tree = np.empty(len(rows), dtype=np.int64), np.empty((nodes.value, -(-node_bytes.value // 8)))
    fn = model.lib[f"{c_name}_close_pairs_spatial"]
    fn.argtypes, fn.restype = [_p, _ll, _p, _ll, ctypes.c_double, _p, _p, _p, _p], None
    fn(addr(rows), len(rows), addr(queries), len(queries), float(bound), addr(idx), addr(tree), addr(index),
       addr(dist))
    return dist, index
