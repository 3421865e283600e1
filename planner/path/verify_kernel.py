"""Binding of the compiled verification integrator (``modelgen/kernels/dop853.h``, with the
right-hand side of ``verify.c`` for a planar robot and ``verify3d.c`` for a spatial one): the full
equations driven by the reduced inverse dynamics along a timed trajectory's spline, integrated by
DOP853 in one call."""
from __future__ import annotations

import ctypes
from dataclasses import dataclass

import numpy as np

from ..model import Model
from ..model import array_address as addr
from .spline import ClampedSpline

__all__ = ["FullMotion", "integrate_full", "has_verify_kernel", "joint_motion_coefficients"]

_ll, _dbl, _p = ctypes.c_longlong, ctypes.c_double, ctypes.c_void_p
MAX_STEPS = 10_000_000
"""Steps after which the compiled integration gives up (a trajectory of 30 s takes about 1,000)."""
MIN_RTOL = 100 * np.finfo(float).eps
"""The smallest relative tolerance, as SciPy's ``solve_ivp`` raises smaller ones to it: below it the
steps shrink to rounding noise (rtol 1e-20 ran about 10^8 right-hand sides before)."""


def _message(rc: int) -> str:
    return {1: "a generated function failed during the integration",
            2: "Required step size is less than spacing between numbers.",
            3: f"more than {MAX_STEPS} steps"}.get(rc, f"error {rc}")


@dataclass(frozen=True)
class FullMotion:
    """The full-equation states at the requested times, or why there are none."""
    success: bool
    message: str
    Q: np.ndarray | None = None         # (T, 3 + n) coordinates (x_s, y_s, Θ, θ); spatial (T, 7 + n) (r₀, ε, q)
    dQ: np.ndarray | None = None        # (T, 3 + n) their rates; spatial (T, 6 + n) (v₀, ω₀, q̇)
    nfev: int = 0                       # right-hand-side evaluations
    steps: int = 0                      # accepted steps
    rejected: int = 0                   # rejected steps


def has_verify_kernel(model: Model) -> bool:
    """Whether the model's library has the compiled integrator."""
    if model.lib is None:
        return False
    try:
        model.lib[f"{model.robot.c_name}_simulate_full"]
    except AttributeError:
        return False
    return True


def joint_motion_coefficients(spline: ClampedSpline) -> tuple[np.ndarray, np.ndarray]:
    """(breaks, coefficients) of (q, dq, ddq)(t) as one piecewise cubic: coefficients of shape
    (4, pieces, 3n), highest power first, the layout of scipy's PPoly."""
    c = spline.c                                    # (4, pieces, n)
    deg = np.array([3.0, 2.0, 1.0])
    d1 = np.concatenate([np.zeros((1,) + c.shape[1:]), c[:3] * deg[:, None, None]])
    d2 = np.concatenate([np.zeros((2,) + c.shape[1:]), c[:2] * np.array([6.0, 2.0])[:, None, None]])
    return (np.ascontiguousarray(spline.x, dtype=float),
            np.ascontiguousarray(np.concatenate([c, d1, d2], axis=2), dtype=float))


def integrate_full(model: Model, spline: ClampedSpline, y0: np.ndarray, t_eval: np.ndarray,
                   rtol: float = 1e-10, atol: float = 1e-10, knot_stops: bool = True) -> FullMotion:
    """The full equations from the state y0 = (Q, dQ) at t_eval[0] to t_eval[-1], with the joint
    torques of the reduced inverse dynamics along ``spline``; states at every t_eval (``rtol``
    at least :data:`MIN_RTOL`).  Planar and spatial robots alike (the kernel is the model's)."""
    fn = model.lib[f"{model.robot.c_name}_simulate_full"]
    fn.argtypes = [_ll, _p, _p, _p, _ll, _p, _dbl, _dbl, _ll, ctypes.c_int, _p, _p]
    fn.restype = ctypes.c_int
    # The state's parts: full_forward_dynamics's coordinates Q and rates dQ.
    (_, nq), (_, nv) = model.fn["full_forward_dynamics"].inputs[:2]
    breaks, coeffs = joint_motion_coefficients(spline)
    y0 = np.ascontiguousarray(y0, dtype=float)
    t_eval = np.ascontiguousarray(t_eval, dtype=float)
    if y0.shape != (nq + nv,) or t_eval.ndim != 1 or len(t_eval) < 1 or np.any(np.diff(t_eval) < 0):
        raise ValueError(f"integrate_full: y0 of {nq + nv} numbers (Q, dQ) and increasing t_eval expected")
    out = np.empty((len(t_eval), nq + nv))
    info = np.zeros(3, dtype=np.int64)
    rc = fn(len(breaks) - 1, addr(breaks), addr(coeffs), addr(y0), len(t_eval), addr(t_eval),
            max(float(rtol), MIN_RTOL), atol, MAX_STEPS, int(knot_stops), addr(out), addr(info))
    nfev, steps, rejected = (int(v) for v in info)
    if rc:
        return FullMotion(False, _message(rc), nfev=nfev, steps=steps, rejected=rejected)
    return FullMotion(True, "", out[:, :nq], out[:, nq:], nfev, steps, rejected)
