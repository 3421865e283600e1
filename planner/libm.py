"""``arccos`` and ``arctan2`` elementwise by libm's ``acos`` and ``atan2`` (Python's ``math``), on
every CPU.  NumPy runs its own AVX-512 versions of these where the CPU has AVX-512 (its
``X86_V4`` target), which differ from libm's in the last bit for a few percent of arguments;
without AVX-512 NumPy calls libm.  The planner's angles (the spatial metric and attitude angles,
the refinement's separating lines, the tip-angle error) take these instead, so that a plan's
doubles do not depend on whether the CPU has AVX-512 (docs/reproducibility.md).  The arrays are
small (a few hundred angles a call): a call costs about 0.1 µs an element more than NumPy's."""
from __future__ import annotations

import math

import numpy as np

__all__ = ["arccos", "arctan2"]

_ACOS = np.frompyfunc(math.acos, 1, 1)
_ATAN2 = np.frompyfunc(math.atan2, 2, 1)


def arccos(x) -> np.ndarray:
    """libm's acos of every element of ``x`` (each in [-1, 1] or NaN: outside, math's ValueError);
    a NumPy float for a scalar, as NumPy's."""
    return _floats(_ACOS(np.asarray(x, dtype=float)))


def arctan2(y, x) -> np.ndarray:
    """libm's atan2 of every pair of ``y`` and ``x``, broadcast together; a NumPy float for scalars."""
    return _floats(_ATAN2(np.asarray(y, dtype=float), np.asarray(x, dtype=float)))


def _floats(values) -> np.ndarray:
    out = np.asarray(values, dtype=float)
    return out[()] if out.ndim == 0 else out
