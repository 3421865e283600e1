"""The clamped cubic spline: SciPy's CubicSpline(bc_type="clamped") bit for bit, and the
interpolation conditions on their own."""
import platform

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from planner.path.spline import ClampedSpline

X86_64 = platform.machine().lower() in ("x86_64", "amd64")


def assert_scipys(ours, scipy):
    """The same doubles, signed zeros included (NaN where SciPy has NaN).  Bit for bit where SciPy
    and its LAPACK are built without fused multiply-adds, as on x86-64; elsewhere (aarch64's
    compilers fuse by default) within rounding."""
    ours, scipy = np.asarray(ours, dtype=float), np.asarray(scipy, dtype=float)
    assert ours.shape == scipy.shape
    nan = np.isnan(scipy)
    np.testing.assert_array_equal(np.isnan(ours), nan)
    if X86_64:
        np.testing.assert_array_equal(ours[~nan].view(np.uint64), scipy[~nan].view(np.uint64))
    else:
        np.testing.assert_allclose(ours[~nan], scipy[~nan], rtol=1e-12, atol=0)


def _cases(count: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    for trial in range(count):
        m = int(rng.integers(2, 40))
        if trial % 7 == 3:      # whole seconds: a pivot exactly as large as the entry below it
            x = np.arange(m, dtype=float) * float(rng.integers(1, 3))
        else:                   # intervals from 0.01 to about 30: beyond 1 the elimination interchanges rows
            x = np.cumsum(rng.uniform(0.01, 1.0, m) * 10 ** rng.uniform(-2, 1.5)) - rng.uniform(0, 5)
        shape = (m,) if trial % 4 == 0 else (m, int(rng.integers(1, 5)))
        yield x, rng.normal(size=shape) * 10 ** rng.uniform(-3, 2)


def test_the_coefficients_are_scipys_bit_for_bit():
    pivoted = 0
    for x, y in _cases(400):
        ours, scipy = ClampedSpline(x, y), CubicSpline(x, y, bc_type="clamped")
        np.testing.assert_array_equal(ours.x, scipy.x)
        assert_scipys(ours.c, scipy.c)
        pivoted += bool(np.any(np.diff(x)[1:] > 1.0))
    assert pivoted > 50          # the row interchanges were exercised


@pytest.mark.parametrize("nu", [0, 1, 2, 3, 4])
def test_the_values_and_derivatives_are_scipys_bit_for_bit(nu):
    rng = np.random.default_rng(nu)
    for x, y in _cases(100, seed=10 + nu):
        ours, scipy = ClampedSpline(x, y), CubicSpline(x, y, bc_type="clamped")
        # inside, at the knots, beyond both ends, and not finite
        t = np.concatenate([rng.uniform(x[0] - 1, x[-1] + 1, 40), x, [np.nan, np.inf, -np.inf]])
        assert_scipys(ours(t, nu), scipy(t, nu))
        assert_scipys(ours(x[len(x) // 2], nu), scipy(x[len(x) // 2], nu))      # a scalar time
        assert_scipys(ours(t.reshape(-1, 1), nu), scipy(t.reshape(-1, 1), nu))
        assert_scipys(ours(-0.0, nu), scipy(-0.0, nu))


def test_it_interpolates_with_zero_end_slopes_and_is_c2():
    rng = np.random.default_rng(3)
    x = np.cumsum(rng.uniform(0.2, 3.0, 12))
    y = rng.normal(size=(12, 3))
    spline = ClampedSpline(x, y)
    np.testing.assert_allclose(spline(x), y, atol=1e-12)
    np.testing.assert_allclose(spline(x[[0, -1]], 1), 0.0, atol=1e-12)
    eps = 1e-9                                       # each side of the inner knots
    for nu in (0, 1, 2):
        np.testing.assert_allclose(spline(x[1:-1] - eps, nu), spline(x[1:-1] + eps, nu), atol=1e-6)
    # the third derivative is constant on a piece and jumps at the knots
    assert not np.allclose(spline(x[1:-1] - eps, 3), spline(x[1:-1] + eps, 3))


def test_two_points_give_a_smooth_step():
    spline = ClampedSpline([0.0, 2.0], [1.0, 3.0])
    np.testing.assert_allclose(spline([0.0, 1.0, 2.0]), [1.0, 2.0, 3.0])
    np.testing.assert_allclose(spline([0.0, 2.0], 1), [0.0, 0.0])


@pytest.mark.parametrize("x, y, expected", [
    ([0.0], [1.0], "at least 2"),
    ([[0.0, 1.0]], [1.0, 2.0], "1-D"),
    ([0.0, 1.0, 2.0], [1.0, 2.0], "expected 3 points"),
    ([0.0, 1.0, 1.0], [1.0, 2.0, 3.0], "strictly increasing"),
    ([0.0, 2.0, 1.0], [1.0, 2.0, 3.0], "strictly increasing"),
    ([0.0, np.nan, 1.0], [1.0, 2.0, 3.0], "finite"),
    ([0.0, 1.0, 2.0], [1.0, np.inf, 3.0], "finite"),
])
def test_bad_knots_or_points_are_refused(x, y, expected):
    with pytest.raises(ValueError, match=expected):
        ClampedSpline(x, y)


def test_complex_points_are_refused():
    with pytest.raises(ValueError, match="real"):
        ClampedSpline([0.0, 1.0], [0.0, 1j])


@pytest.mark.parametrize("nu", [-1, 1.5, None, np.nan, True])
def test_a_bad_derivative_order_is_refused(nu):
    with pytest.raises(ValueError, match="derivative order"):
        ClampedSpline([0.0, 1.0], [0.0, 1.0])([0.5], nu)


def test_the_knots_are_the_splines_own():
    x = np.array([0.0, 1.0, 2.0])
    spline = ClampedSpline(x, [0.0, 1.0, 0.0])
    before = spline(0.5)
    x[0] = -5.0
    assert spline(0.5) == before
