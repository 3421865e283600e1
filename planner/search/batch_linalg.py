"""Products and symmetric positive definite solves of stacks of small matrices, in a fixed order of
elementwise NumPy operations: the same doubles on every CPU.  NumPy's ``@`` and ``np.linalg.solve``
run in BLAS and LAPACK, whose kernels OpenBLAS picks by the CPU (Haswell's, SkylakeX's,
Sandybridge's, ...) and which sum in other orders, with or without FMA: the potential end
positions, found by damped Gauss-Newton steps, then differed between machines in their last
digits, and a spatial plan's in their number (docs/reproducibility.md).  Elementwise products,
sums, quotients and square roots are IEEE operations, correctly rounded in every SIMD target, and
no reduction is left to NumPy here, whose order could depend on the memory layout.

The matrices the planner solves are a few rows wide (3 for a planar tip, up to 13 unknowns for a
spatial arm) and come in stacks of hundreds to thousands, where a loop over the small dimension
with the stack in each operation costs less than LAPACK's per-matrix calls."""
from __future__ import annotations

import numpy as np

__all__ = ["matmul", "solve_spd"]


def matmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a @ b`` for stacks (..., m, k) and (..., k, n), broadcast as ``@`` does: each entry summed
    over k in order, one product and one addition at a time."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.ndim < 2 or b.ndim < 2 or a.shape[-1] != b.shape[-2]:
        raise ValueError(f"matmul: shapes {a.shape} and {b.shape} do not chain")
    out = a[..., :, 0:1] * b[..., 0:1, :]
    term = np.empty_like(out)
    for j in range(1, a.shape[-1]):
        out += np.multiply(a[..., :, j:j + 1], b[..., j:j + 1, :], out=term)
    return out


def solve_spd(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x with ``A x = b`` for a stack of symmetric positive definite A (..., n, n) and b (..., n, k),
    by Gaussian elimination without pivoting (as stable as Cholesky's for such matrices: every
    pivot is positive), then back substitution, each a rank-one update of the rows below or the
    entries above: n operations on the stack per stage.  A matrix that is not positive definite
    in floating point (a pivot ≤ 0) or holds NaN gives NaN in its x, never an exception: the
    caller's step is then rejected like any other that does not reduce its residual."""
    A, b = np.asarray(A, dtype=float), np.asarray(b, dtype=float)
    n = A.shape[-1] if A.ndim >= 2 else -1
    if A.ndim < 2 or b.ndim < 2 or A.shape[-2] != n or b.shape[-2] != n:
        raise ValueError(f"solve_spd: A {A.shape} must be square and match b {b.shape}")
    shape = np.broadcast_shapes(A.shape[:-2], b.shape[:-2])
    U = np.array(np.broadcast_to(A, shape + (n, n)))
    y = np.array(np.broadcast_to(b, shape + b.shape[-2:]))
    with np.errstate(invalid="ignore", divide="ignore"):
        for j in range(n):
            pivot = U[..., j, j:j + 1]
            pivot = np.where(pivot > 0.0, pivot, np.nan)       # not positive definite: NaN, not a wrong x
            factor = U[..., j + 1:, j:j + 1] / pivot[..., None]
            U[..., j + 1:, j + 1:] -= factor * U[..., j:j + 1, j + 1:]
            y[..., j + 1:, :] -= factor * y[..., j:j + 1, :]
            U[..., j, j] = pivot[..., 0]
        for i in reversed(range(n)):
            y[..., i, :] /= U[..., i, i, None]
            y[..., :i, :] -= U[..., :i, i, None] * y[..., i:i + 1, :]
    return y
