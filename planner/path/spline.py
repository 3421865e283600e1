"""The C2 cubic spline of a timed trajectory: through points at strictly increasing knot times,
with zero velocity at both ends (clamped), held as piecewise cubics.

Why not SciPy's ``CubicSpline(x, y, bc_type="clamped")``, which this computes: importing
``scipy.interpolate`` takes 0.35 s, a third of a whole ``spacerrt plan``, for one small linear
system.  The doubles are the same: the slopes come from the same tridiagonal system, solved by
the elimination of LAPACK's ``dgtsv`` (partial pivoting, which interchanges rows where a knot
interval exceeds the pivot), and the polynomials are evaluated term by term in the same order.
tests/planner/path/test_spline.py holds them equal to SciPy's bit for bit on x86-64, where SciPy
and its LAPACK are built without fused multiply-adds (elsewhere, within rounding).
"""
from __future__ import annotations

import numbers

import numpy as np

__all__ = ["ClampedSpline"]


class ClampedSpline:
    """``ClampedSpline(x, y)``: the spline through (x[i], y[i]) with zero end slopes; y of shape
    (len(x),) + trailing.  ``x`` are the breakpoints and ``c`` the coefficients, shape
    (4, pieces) + trailing, highest power first in the local coordinate t - x[piece] (the
    layout of SciPy's ``PPoly``).  Outside [x[0], x[-1]] the end pieces are extended."""

    def __init__(self, x, y):
        if np.iscomplexobj(x) or np.iscomplexobj(y):
            raise ValueError("spline knots and points must be real")
        x = np.array(x, dtype=float)            # a copy: the caller may change its array afterwards
        y = np.asarray(y, dtype=float)
        if x.ndim != 1 or len(x) < 2:
            raise ValueError(f"spline knots: expected a 1-D array of at least 2 times, got shape {x.shape}")
        if y.ndim < 1 or y.shape[0] != len(x):
            raise ValueError(f"spline points: expected {len(x)} points (one per knot), got shape {y.shape}")
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
            raise ValueError("spline knots and points must be finite")
        dx = np.diff(x)
        if np.any(dx <= 0):
            raise ValueError("spline knots must be strictly increasing")
        dxr = dx.reshape((-1,) + (1,) * (y.ndim - 1))
        slope = np.diff(y, axis=0) / dxr
        columns = int(np.prod(y.shape[1:]))
        s = _clamped_slopes(dx, slope.reshape(len(dx), columns)).reshape(y.shape)
        excess = (s[:-1] + s[1:] - 2 * slope) / dxr        # the end slopes' excess over the chord's, per second
        self.x = x
        self.c = np.stack((excess / dxr, (slope - s[:-1]) / dxr - excess, s[:-1], y[:-1]))
        # (pieces, 4, columns): one gather per evaluation fetches a piece's four coefficients
        self._by_piece = np.ascontiguousarray(self.c.reshape(4, len(dx), columns).transpose(1, 0, 2))

    def __call__(self, t, nu: int = 0) -> np.ndarray:
        """The spline's ``nu``-th derivative at the times ``t`` (any shape): shape t.shape +
        trailing; NaN where t is NaN."""
        if not isinstance(nu, numbers.Integral) or isinstance(nu, bool) or nu < 0:
            raise ValueError(f"spline derivative order: expected an integer >= 0, got {nu!r}")
        t = np.asarray(t, dtype=float)
        flat = t.ravel()
        piece = np.clip(np.searchsorted(self.x, flat, side="right") - 1, 0, len(self.x) - 2)
        c = self._by_piece[piece]                                       # (len(t), 4, columns)
        s = (flat - self.x[piece])[:, None]
        # As SciPy's PPoly sums: term k (power k, k >= nu) is c[3 - k] * s**(k - nu) * k!/(k - nu)!,
        # added in increasing k to 0.0, s's power built by repeated products.
        out, power = np.zeros((len(flat), c.shape[2])), None
        with np.errstate(invalid="ignore", over="ignore"):      # infinite t: inf or NaN, as SciPy's
            for k in range(int(nu), 4):
                factor = float(np.prod(np.arange(k, k - int(nu), -1)))     # k! / (k - nu)!, 1.0 for nu = 0
                term = c[:, 3 - k] if power is None else c[:, 3 - k] * power
                out = out + term * factor
                power = s if power is None else power * s
        out[np.isnan(flat)] = np.nan
        return out.reshape(t.shape + self.c.shape[2:])


def _clamped_slopes(dx: np.ndarray, slope: np.ndarray) -> np.ndarray:
    """The knot slopes (len(dx) + 1, columns) of the C2 spline with zero end slopes: the
    tridiagonal system dx[i] s[i-1] + 2 (dx[i-1] + dx[i]) s[i] + dx[i-1] s[i+1]
    = 3 (dx[i] slope[i-1] + dx[i-1] slope[i]), s[0] = s[-1] = 0, solved as ``dgtsv`` does
    (Gaussian elimination with partial pivoting, then back substitution)."""
    m = len(dx) + 1
    diag = [1.0] + [2 * (dx[i - 1] + dx[i]) for i in range(1, m - 1)] + [1.0]
    upper = [0.0] + [float(dx[i - 1]) for i in range(1, m - 1)]           # a[i, i + 1]
    lower = [float(dx[i + 1]) for i in range(m - 2)] + [0.0]               # a[i + 1, i]
    b = np.zeros((m, slope.shape[1]))
    b[1:-1] = 3 * (dx[1:, None] * slope[:-1] + dx[:-1, None] * slope[1:])
    rhs = [list(col) for col in b.T]            # Python floats: the same IEEE operations, faster per element
    second = [0.0] * m                          # the second superdiagonal an interchange fills in
    for i in range(m - 1):
        if abs(diag[i]) >= abs(lower[i]):
            fact = lower[i] / diag[i]
            diag[i + 1] = diag[i + 1] - fact * upper[i]
            for col in rhs:
                col[i + 1] = col[i + 1] - fact * col[i]
            lower[i] = 0.0
        else:
            fact = diag[i] / lower[i]
            diag[i] = lower[i]
            temp = diag[i + 1]
            diag[i + 1] = upper[i] - fact * temp
            if i < m - 2:
                second[i] = upper[i + 1]
                upper[i + 1] = -fact * second[i]
            upper[i] = temp
            for col in rhs:
                col[i], col[i + 1] = col[i + 1], col[i] - fact * col[i + 1]
    for col in rhs:
        col[m - 1] = col[m - 1] / diag[m - 1]
        col[m - 2] = (col[m - 2] - upper[m - 2] * col[m - 1]) / diag[m - 2]
        for i in range(m - 3, -1, -1):
            col[i] = (col[i] - upper[i] * col[i + 1] - second[i] * col[i + 2]) / diag[i]
    return np.array(rhs).T.reshape(m, slope.shape[1])
