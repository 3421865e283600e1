"""Nearest neighbours over a growing point set: a forest of SciPy KD-trees.

The logarithmic method: points enter a small buffer searched by brute force; when it fills
it becomes a KD-tree, and trees of equal size merge, so there are O(log N) trees and each
point is re-indexed O(log N) times.  Nothing is rebuilt on every insertion.

A query answers the lowest index of the points equal to the nearest one (as numbers: a zero's
sign does not count), as the search kernel does: a KD-tree picks any of equidistant points, and
the torque permutation's trees are mostly twins.
"""
from __future__ import annotations

import numpy as np

__all__ = ["NeighbourForest", "FirstRows"]


class FirstRows:
    """The lowest index of each distinct row seen, rows equal as numbers (a zero's sign does not
    count: such rows are at the same distance from every point)."""

    def __init__(self):
        self._seen: dict[bytes, int] = {}

    def add(self, row: np.ndarray, i: int) -> int:
        """Row i's lowest index: an earlier equal row's, else i."""
        return self._seen.setdefault((np.asarray(row) + 0.0).tobytes(), i)      # + 0.0: -0.0 becomes 0.0


class NeighbourForest:
    def __init__(self, dim: int, capacity: int, buffer_size: int = 128):
        self.dim = dim
        self.points = np.empty((capacity, dim))
        self.first = np.empty(capacity, dtype=np.int64)     # the lowest index of an equal point
        self._firsts = FirstRows()
        self.count = 0
        self.buffer_size = buffer_size
        self._trees: list[tuple[object, int, int]] = []     # (cKDTree, first index, size)
        self._buffer_start = 0

    def __len__(self) -> int:
        return self.count

    def add(self, points: np.ndarray) -> np.ndarray:
        """Insert points (already scaled for the metric); returns their indices."""
        points = np.atleast_2d(points)
        k = len(points)
        if self.count + k > len(self.points):
            grown = np.empty((max(2 * len(self.points), self.count + k), self.dim))
            grown[:self.count] = self.points[:self.count]
            self.points = grown
            first = np.empty(len(grown), dtype=np.int64)
            first[:self.count] = self.first[:self.count]
            self.first = first
        idx = np.arange(self.count, self.count + k)
        self.points[self.count:self.count + k] = points
        for i in idx:
            self.first[i] = self._firsts.add(self.points[i], int(i))
        self.count += k
        while self.count - self._buffer_start >= self.buffer_size:
            self._flush(self._buffer_start + self.buffer_size)
        return idx

    def _flush(self, end: int) -> None:
        from scipy.spatial import cKDTree  # here: the compiled search keeps its own trees, and
        # importing SciPy's spatial package costs 0.2 s of every command that imports the search
        start, size = self._buffer_start, end - self._buffer_start
        # Merge with trailing trees no larger than the new block (binary-counter merging).
        while self._trees and self._trees[-1][2] <= size:
            _, first, s = self._trees.pop()
            start, size = first, size + s
        self._trees.append((cKDTree(self.points[start:end]), start, size))
        self._buffer_start = end

    def query(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Nearest stored point for each row of x: (distances, indices)."""
        x = np.atleast_2d(x)
        best_d = np.full(len(x), np.inf)
        best_i = np.full(len(x), -1, dtype=np.int64)
        for tree, first, _ in self._trees:
            d, i = tree.query(x)
            better = d < best_d
            best_d[better], best_i[better] = d[better], i[better] + first
        if self.count > self._buffer_start:
            buf = self.points[self._buffer_start:self.count]
            d2 = ((x[:, None, :] - buf[None, :, :]) ** 2).sum(axis=2)
            j = d2.argmin(axis=1)
            d = np.sqrt(d2[np.arange(len(x)), j])
            better = d < best_d
            best_d[better], best_i[better] = d[better], j[better] + self._buffer_start
        found = best_i >= 0
        best_i[found] = self.first[best_i[found]]
        return best_d, best_i
