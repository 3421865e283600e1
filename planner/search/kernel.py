"""Binding of the compiled BiRRT main loop (``modelgen/kernels/search.c``).

The trees' arrays stay NumPy arrays owned by :class:`planner.search.tree.Tree`; the kernel writes
into them and returns the new node counts.  Its k-d tree lives in arrays kept here, one per
search tree, for the duration of a search.
"""
from __future__ import annotations

import ctypes

import numpy as np

from .. import resources
from ..model import Model
from ..model import array_address as addr
from ..validity import CompiledChecker
from .tree import Tree
from .variants import PAPER, ConnectVariant

__all__ = ["SearchKernel", "nearest_within", "solve_shooting"]

_ll, _dbl = ctypes.c_longlong, ctypes.c_double
_p = ctypes.c_void_p


def _structs(dim: int):
    class CTree(ctypes.Structure):
        _fields_ = [("count", _ll), ("capacity", _ll), ("nodes", _p), ("parent", _p), ("edges", _p),
                    ("torques", _p), ("scaled", _p), ("order", _p), ("points", _p), ("perm", _p),
                    ("block_capacity", _ll), ("kd", _p), ("kd_capacity", _ll), ("indexed", _ll),
                    ("rebuild_at", _ll), ("root", _ll), ("kd_used", _ll), ("blocks_used", _ll),
                    ("last_near", _ll), ("last_target", _ll), ("gains", _dbl * 6), ("dt", _dbl),
                    ("expansions", _p), ("expansion_node", _p), ("expansion_slots", _ll),
                    ("expansions_reused", _ll), ("first", _p), ("rank", _p), ("rows_seen", _p), ("row_slots", _ll),
                    ("distinct", _ll)]

    class CParams(ctypes.Structure):
        _fields_ = [("scale", _dbl * dim), ("resolution", _dbl), ("com", _dbl * 2), ("limits", _p),
                    ("obstacles", _p), ("n_obst", _ll), ("sat_half", _dbl * 2), ("connect_every", _ll),
                    ("min_progress", _dbl), ("extension", _ll), ("combos", _p), ("n_combos", _ll),
                    ("connect_steps", _ll), ("sample_stride", _ll), ("shoot_steps", _ll), ("shoot_iterations", _ll),
                    ("shoot_radius", _dbl), ("shoot_accept", _dbl), ("max_torque", _p)]

    class CState(ctypes.Structure):
        _fields_ = [("pair", _ll * 2), ("best", _dbl), ("attempts", _ll), ("rejected", _ll), ("repeats", _ll),
                    ("stalled", _ll), ("connect_more", _ll), ("biased", _ll), ("shots", _ll), ("shots_accepted", _ll),
                    ("shot_pair", _ll * 2)]

    return CTree, CParams, CState


def _cache_aligned(shape: tuple[int, ...], zeroed: bool = False) -> np.ndarray:
    """A float array whose data starts on a 64-byte cache line (NumPy's start 16 bytes into one):
    a leaf's rows and a k-d node's two children then straddle no more lines than they must."""
    size = int(np.prod(shape))
    flat = (np.zeros if zeroed else np.empty)(size + 8)
    skip = (-flat.ctypes.data % 64) // 8
    return flat[skip:skip + size].reshape(shape)


class _IndexArrays:
    """The arrays of a k-d tree over the rows of ``nodes`` (C-contiguous, one node per row), as
    the kernel's search_sizes asks for them, and with ``twins`` the table of their distinct rows (a
    node whose row an earlier node has then stays out of the k-d tree); ``fields`` are the tree
    struct's members that point to them."""

    def __init__(self, sizes, nodes: np.ndarray, twins: bool):
        cap, dim = nodes.shape
        self.scaled = np.empty_like(nodes)
        self.order = np.empty(cap, dtype=np.int64)
        self.first = np.empty(cap, dtype=np.int64)
        self.rank = np.empty(cap if twins else 0, dtype=np.int64)
        slots = 1 << (2 * max(cap, 1) - 1).bit_length() if twins else 0    # at most half full
        assert slots & (slots - 1) == 0                     # search.c masks with slots - 1
        self.rows_seen = np.full(slots, -1, dtype=np.int64)
        blocks, block_rows, kd_nodes, kd_bytes = (_ll(), _ll(), _ll(), _ll())
        sizes(cap, *(ctypes.byref(v) for v in (blocks, block_rows, kd_nodes, kd_bytes)))
        # A leaf's block holds its rows coordinate by coordinate; the rows beyond a leaf's count are
        # measured with the others (kd_distance.h) and never considered: zeros, not garbage.
        self.points = _cache_aligned((blocks.value, dim, block_rows.value), zeroed=True)
        self.perm = np.empty(blocks.value * block_rows.value, dtype=np.int64)
        self.kd = _cache_aligned((kd_nodes.value, -(-kd_bytes.value // 8)))      # struct sr_kd_node
        self.fields = dict(nodes=addr(nodes), scaled=addr(self.scaled), order=addr(self.order),
                           points=addr(self.points), perm=addr(self.perm), block_capacity=blocks.value,
                           kd=addr(self.kd), kd_capacity=len(self.kd), first=addr(self.first),
                           rank=addr(self.rank), rows_seen=addr(self.rows_seen), row_slots=len(self.rows_seen),
                           distinct=0)


def expansion_slots(combos: int, substeps: int, dim: int, capacity: int, budget: int | None = None) -> int:
    """Nodes whose expansions a tree keeps: as many as ``budget`` bytes hold (default
    :data:`planner.resources.TORQUE_EXPANSION_BYTES`; none if one does not fit), and no more than
    the tree has room for."""
    budget = resources.TORQUE_EXPANSION_BYTES if budget is None else int(budget)
    return int(min(max(0, budget) // (combos * substeps * dim * 8), capacity))


class _KernelTree:
    """A Tree as the kernel sees it: its arrays plus the k-d tree arrays, and for the torque
    permutation (``combos`` propagations per expansion) the slots of its kept expansions."""

    def __init__(self, struct_type, sizes, tree: Tree, gains: np.ndarray, dt: float, combos: int = 0):
        self.tree = tree
        for arr in (tree.nodes, tree.parent, tree.edges, tree.torques):
            assert arr.flags.c_contiguous
        self._index = _IndexArrays(sizes, tree.nodes, twins=combos > 0)    # the torque permutation's are many
        cap, dim = tree.nodes.shape
        substeps = tree.edges.shape[1]
        slots = expansion_slots(combos, substeps, dim, cap) if combos else 0
        self._expansions = np.empty((slots, combos * substeps * dim))
        self._expansion_node = np.full(slots, -1, dtype=np.int64)
        self.c = struct_type(count=tree.count, capacity=cap, parent=addr(tree.parent),
                             edges=addr(tree.edges), torques=addr(tree.torques), **self._index.fields,
                             indexed=0, rebuild_at=0, root=-1, kd_used=0, blocks_used=0,
                             last_near=-1, last_target=-1,
                             gains=(_dbl * 6)(*gains), dt=dt, expansions=addr(self._expansions),
                             expansion_node=addr(self._expansion_node), expansion_slots=slots,
                             expansions_reused=0)

    def sync(self) -> None:
        self.tree.count = int(self.c.count)


class SearchKernel:
    """One search driven block by block from Python: the BiRRT (two trees, `run`) or the RRT
    baseline (one tree, `run_rrt`)."""

    def __init__(self, model: Model, checker: CompiledChecker, com, trees: list[Tree], *, scale: np.ndarray,
                 resolution: float, connect_every: int, min_progress: float, gains: list[np.ndarray],
                 combos: np.ndarray | None, dt: float, pair: tuple[int, int], best: float,
                 variant: ConnectVariant = PAPER, lanes: bool = False):
        """``combos``: the torque permutation's torques (None: the PVM); ``lanes``: the PVM in SIMD
        lanes (the model's extend_pvm_lanes, :class:`planner.search.extend.PVMLaneExtender`)."""
        dim = model.node_size
        CTree, CParams, CState = _structs(dim)
        model.kernel_layout("search", (CTree, CParams, CState))
        self._fn = getattr(model.lib, f"{model.robot.c_name}_grow_birrt")
        self._fn.argtypes = [_p, _p, _p, _p, _ll, _ll, _p, _p]
        self._fn.restype = ctypes.c_int
        self._fn_rrt = getattr(model.lib, f"{model.robot.c_name}_grow_rrt")
        self._fn_rrt.argtypes = [_p, _p, _p, _ll, _p, _p]
        self._fn_rrt.restype = ctypes.c_int
        # Arrays the parameter struct points into: kept alive by this object.
        self._limits = np.ascontiguousarray(checker.limits, dtype=float)
        self._obstacles = np.ascontiguousarray(checker.obstacles, dtype=float).reshape(-1, 6)
        self._combos = np.ascontiguousarray(np.zeros((1, model.n)) if combos is None else combos, dtype=float)
        self._max_torque = np.array([link.max_torque for link in model.robot.links], dtype=float)
        self.params = CParams(scale=(_dbl * dim)(*scale), resolution=resolution, com=(_dbl * 2)(*np.asarray(com)),
                              limits=addr(self._limits), obstacles=addr(self._obstacles),
                              n_obst=len(self._obstacles), sat_half=(_dbl * 2)(*checker.sat_half),
                              connect_every=connect_every, min_progress=min_progress,
                              extension=(2 if lanes else 0) if combos is None else 1,
                              combos=addr(self._combos), n_combos=len(self._combos),
                              connect_steps=variant.connect_steps, sample_stride=dim + (variant.bias > 0),
                              shoot_steps=variant.shoot_steps, shoot_iterations=variant.shoot_iterations,
                              shoot_radius=variant.shoot_radius, shoot_accept=variant.shoot_accept,
                              max_torque=addr(self._max_torque))
        sizes = _sizes_fn(model)
        self.trees = [_KernelTree(CTree, sizes, t, g, d * dt, 0 if combos is None else len(self._combos))
                      for t, g, d in zip(trees, gains, (+1, -1))]
        self.state = CState(pair=(_ll * 2)(*pair), best=best, attempts=0, rejected=0, repeats=0,
                            stalled=0, shot_pair=(_ll * 2)(-1, -1))

    def run(self, first: int, count: int, samples0: np.ndarray, samples1: np.ndarray) -> None:
        """Iterations [first, first + count); samples: one random seed per non-connection iteration
        (with the bias number as its last column for a biased variant)."""
        assert len(self.trees) == 2, "run() is the BiRRT; the RRT is run_rrt()"
        s0 = np.ascontiguousarray(samples0, dtype=float)
        s1 = np.ascontiguousarray(samples1, dtype=float)
        rc = self._fn(ctypes.byref(self.params), ctypes.byref(self.trees[0].c), ctypes.byref(self.trees[1].c),
                      ctypes.byref(self.state), first, count, addr(s0) if s0.size else None,
                      addr(s1) if s1.size else None)
        self._finish(rc)

    def run_rrt(self, samples: np.ndarray, goal: np.ndarray) -> None:
        """One RRT iteration per sample; goal = (x, y, angle, ξ1, ξ2) of the Cartesian distance."""
        s = np.ascontiguousarray(samples, dtype=float)
        g = np.ascontiguousarray(goal, dtype=float)
        rc = self._fn_rrt(ctypes.byref(self.params), ctypes.byref(self.trees[0].c), ctypes.byref(self.state),
                          len(s), addr(s) if s.size else None, addr(g))
        self._finish(rc)

    def _finish(self, rc: int) -> None:
        for t in self.trees:
            t.sync()
        if rc == 2:
            raise RuntimeError("tree capacity exceeded")
        if rc == 3:
            raise RuntimeError("shoot_steps outside the search kernel's range")
        if rc:
            raise RuntimeError("a generated function failed inside the search kernel")

    @property
    def pair(self) -> tuple[int, int]:
        return int(self.state.pair[0]), int(self.state.pair[1])

    @property
    def best(self) -> float:
        return float(self.state.best)

    @property
    def stats(self) -> dict:
        s = self.state
        stats = {"attempts": int(s.attempts), "rejected": int(s.rejected), "repeated_connections": int(s.repeats),
                 "stalled_connections": int(s.stalled), "connect_more": int(s.connect_more),
                 "biased_samples": int(s.biased), "shots": int(s.shots), "shots_accepted": int(s.shots_accepted)}
        if any(t.c.expansion_slots for t in self.trees):        # the torque permutation's kept expansions
            stats["expansions_reused"] = sum(int(t.c.expansions_reused) for t in self.trees)
        return stats


def _sizes_fn(model: Model):
    sizes = getattr(model.lib, f"{model.robot.c_name}_search_sizes")
    sizes.argtypes = [_ll, _p, _p, _p, _p]
    sizes.restype = None
    return sizes


def nearest_within(model: Model, nodes: np.ndarray, queries: np.ndarray, scale: np.ndarray,
                   bound: float) -> tuple[np.ndarray, np.ndarray]:
    """For each row of ``queries``, the nearest row of ``nodes`` (both unscaled nodes) closer than
    ``bound`` in the search's metric (Eq. 21: Euclidean after scaling by ``scale``), by the
    search kernel's k-d tree: (distances, inf where none is; indices, len(nodes) where none is),
    as SciPy's ``cKDTree.query(..., distance_upper_bound=bound)`` returns them.  Exact ties go to
    the lowest index."""
    dim = model.node_size
    nodes = np.ascontiguousarray(nodes, dtype=float)
    queries = np.ascontiguousarray(queries, dtype=float)
    scale = np.ascontiguousarray(scale, dtype=float)
    if nodes.ndim != 2 or nodes.shape[1] != dim or queries.ndim != 2 or queries.shape[1] != dim \
            or scale.shape != (dim,):
        raise ValueError(f"nearest_within: expected nodes and queries of {dim} columns and {dim} scales, got "
                         f"{nodes.shape}, {queries.shape} and {scale.shape}")
    if not (np.isfinite(nodes).all() and np.isfinite(queries).all() and np.isfinite(scale).all()):
        raise ValueError("nearest_within: nodes, queries and scales must be finite")
    if not float(bound) >= 0.0:
        raise ValueError(f"nearest_within: expected a bound >= 0 (inf for none), got {bound!r}")
    structs = _structs(dim)
    model.kernel_layout("search", structs)
    index_arrays = _IndexArrays(_sizes_fn(model), nodes, twins=True)
    tree = structs[0](count=len(nodes), capacity=len(nodes), **index_arrays.fields, root=-1)
    fn = model.lib[f"{model.robot.c_name}_nearest_within"]
    fn.argtypes = [_p, _p, _p, _ll, _dbl, _p, _p]
    fn.restype = None
    index, dist = np.empty(len(queries), dtype=np.int64), np.empty(len(queries))
    fn(ctypes.byref(tree), addr(scale), addr(queries), len(queries), float(bound), addr(index), addr(dist))
    none = index < 0
    dist[none], index[none] = np.inf, len(nodes)
    return dist, index


def solve_shooting(model: Model, x0: np.ndarray, target: np.ndarray, *, scale: np.ndarray, steps: int,
                   iterations: int, dt: float) -> tuple[np.ndarray, np.ndarray, float]:
    """The search kernel's shooting problem (``modelgen/kernels/shoot.c``) on its own: the ``steps``
    constant torques, each held for ``dt``, that take node ``x0`` to ``target``'s joint angles and
    rates, within the joints' max_torque.

    Returns
    -------
    torques : ndarray
        (steps, n) the best torques found.
    states : ndarray
        (steps x substeps, 2 + 2n) their propagation from x0, state after state.
    residual : float
        The norm of the scaled joint-state residual at the end.
    """
    n, dim = model.n, model.node_size
    fn = model.lib[f"{model.robot.c_name}_shoot"]
    fn.argtypes = [_p, _p, _p, _p, _ll, _ll, _dbl, _p, _p, _p]
    fn.restype = ctypes.c_int
    substeps = model.substeps
    args = [np.ascontiguousarray(a, dtype=float) for a in (x0, target, scale)]
    umax = np.array([link.max_torque for link in model.robot.links], dtype=float)
    torques, states, residual = np.zeros((steps, n)), np.zeros((steps * substeps, dim)), np.zeros(1)
    rc = fn(*map(addr, (*args, umax)), steps, iterations, dt, addr(torques), addr(states), addr(residual))
    if rc:
        raise ValueError(f"shooting steps {steps} outside 1..8" if rc == 3 else "a generated function failed")
    return torques, states, float(residual[0])
