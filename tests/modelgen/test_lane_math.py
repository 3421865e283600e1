"""lane_math.h (modelgen/kernels/): its sine and cosine against mpmath at 40 digits, the same doubles
from a vectorised and a scalar build, and the lanes beyond its range flagged for libm."""
from __future__ import annotations

import ctypes

import mpmath
import numpy as np
import pytest
from lane_build import build

SOURCE = """
#define SR_LANES 4
#include "lane_math.h"
void lane_sin(long long n, const double* x, double* y) { for (long long i = 0; i < n; ++i) y[i] = sr_sin_core(x[i]); }
void lane_cos(long long n, const double* x, double* y) { for (long long i = 0; i < n; ++i) y[i] = sr_cos_core(x[i]); }
void lane_far(long long n, const double* x, double* y) {
  for (long long i = 0; i < n; ++i) y[i] = (double)sr_far(x[i]);
}
void simd_sin(long long n, const double* x, double* y) {
  for (long long i = 0; i + SR_LANES <= n; i += SR_LANES) {
    int l;
#pragma omp simd
    for (l = 0; l < SR_LANES; ++l) y[i + l] = sr_sin_core(x[i + l]);
  }
}
"""


@pytest.fixture(scope="module")
def libs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("lane_math")
    (tmp / "lane_math_test.c").write_text(SOURCE)
    return {kind: build(tmp, kind, [tmp / "lane_math_test.c"], vector=kind == "vector")
            for kind in ("vector", "scalar")}


def call(lib, name: str, x: np.ndarray) -> np.ndarray:
    x = np.ascontiguousarray(x, dtype=float)
    y = np.empty_like(x)
    getattr(lib, name)(ctypes.c_longlong(len(x)), ctypes.c_void_p(x.ctypes.data), ctypes.c_void_p(y.ctypes.data))
    return y


def ulps(values: np.ndarray, exact) -> np.ndarray:
    """|value - exact| in units of the last place of the exact value (as a double)."""
    out = []
    for v, e in zip(values, exact):
        spacing = np.spacing(abs(float(e))) if float(e) != 0.0 else np.spacing(0.0)
        out.append(float(abs(mpmath.mpf(float(v)) - e)) / spacing)
    return np.array(out)


@pytest.mark.parametrize("name,exact", [("lane_sin", mpmath.sin), ("lane_cos", mpmath.cos)])
def test_the_sine_and_cosine_are_within_an_ulp(libs, name, exact):
    rng = np.random.default_rng(3)
    x = np.concatenate([rng.uniform(-np.pi / 4, np.pi / 4, 1500), rng.uniform(-20, 20, 3000),
                        rng.uniform(-1e5, 1e5, 1000), rng.uniform(-1e-6, 1e-6, 300),
                        np.arange(-64, 65) * np.pi / 4, [0.0, -0.0, 5e-324, 1e5, -1e5]])
    with mpmath.workdps(40):
        errors = ulps(call(libs["vector"], name, x), [exact(mpmath.mpf(float(v))) for v in x])
    # Measured 0.75 ulp at most; libm's is about 0.5.  Below 1 ulp means the answer is always one
    # of the two doubles around the exact value.
    assert errors.max() < 1.0, x[errors.argmax()]


def test_the_quadrants_are_right_at_the_multiples_of_a_quarter_turn(libs):
    k = np.arange(-8, 9)
    x = k * (np.pi / 2)
    sines, cosines = call(libs["vector"], "lane_sin", x), call(libs["vector"], "lane_cos", x)
    assert np.allclose(sines, np.sin(x), rtol=0, atol=1e-15)
    assert np.allclose(cosines, np.cos(x), rtol=0, atol=1e-15)
    assert np.array_equal(np.round(sines), [0, 1, 0, -1] * 4 + [0])     # k = -8 is a full turn down


def test_a_vectorised_and_a_scalar_build_compute_the_same_doubles(libs):
    x = np.random.default_rng(5).uniform(-30, 30, 4000)
    vector = call(libs["vector"], "simd_sin", x)
    assert np.array_equal(vector, call(libs["scalar"], "simd_sin", x))
    assert np.array_equal(vector, call(libs["scalar"], "lane_sin", x))


def test_the_signs_of_zero_are_libms(libs):
    zeros = np.array([0.0, -0.0])
    assert np.signbit(call(libs["vector"], "simd_sin", np.r_[zeros, zeros])).tolist() == [False, True] * 2
    assert call(libs["vector"], "lane_cos", zeros).tolist() == [1.0, 1.0]


def test_arguments_beyond_the_range_are_flagged_for_libm(libs):
    x = np.array([0.0, 1e5, -1e5, np.nextafter(1e5, np.inf), -2e5, 1e300, np.inf, -np.inf, np.nan, 3.0])
    assert call(libs["vector"], "lane_far", x).tolist() == [0, 0, 0, 1, 1, 1, 1, 1, 1, 0]
