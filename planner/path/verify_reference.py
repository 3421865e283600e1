"""The verification's integration by SciPy (``solve_ivp``, DOP853) with a Python right-hand side:
the reference that the compiled integrator (:mod:`planner.path.verify_kernel`) is tested against,
and the fallback for a model without it."""
from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp
from scipy.interpolate import PPoly

from ..model import Model
from .spline import ClampedSpline
from .verify_kernel import FullMotion

__all__ = ["integrate_full_scipy", "integrate_pieces", "joint_motion"]


def joint_motion(spline: ClampedSpline) -> PPoly:
    """(q, dq, ddq)(t) of a cubic spline as one piecewise polynomial: one evaluation per
    right-hand side instead of three (the integrator evaluates it tens of thousands of times).
    SciPy differentiates it: an independent statement of the compiled integrator's coefficients
    (:func:`planner.path.verify_kernel.joint_motion_coefficients`)."""
    spline = PPoly(spline.c, spline.x)
    parts = [spline, spline.derivative(1), spline.derivative(2)]
    degree = spline.c.shape[0]
    coeffs = [np.concatenate([np.zeros((degree - p.c.shape[0],) + p.c.shape[1:]), p.c]) for p in parts]
    return PPoly(np.concatenate(coeffs, axis=2), spline.x)


def integrate_full_scipy(model: Model, spline: ClampedSpline, y0: np.ndarray, t_eval: np.ndarray,
                         rtol: float = 1e-10, atol: float = 1e-10, knot_stops: bool = True) -> FullMotion:
    """What :func:`planner.path.verify_kernel.integrate_full` computes, by SciPy's DOP853: over the
    whole span in one ``solve_ivp`` (``knot_stops=False``), or one per piece of the spline."""
    n = model.n
    inverse, full_fd = model.fn["inverse_dynamics"], model.fn["full_forward_dynamics"]
    zero_acc = np.zeros(2)
    motion = joint_motion(spline)

    def rhs(t, y):
        q_dq_ddq = motion(t)
        u = inverse(q_dq_ddq[:n], q_dq_ddq[n:2 * n], q_dq_ddq[2 * n:])
        return np.concatenate([y[n + 3:], full_fd(y[:n + 3], y[n + 3:], u, zero_acc)])

    ok, message, Y, nfev = integrate_pieces(rhs, spline.x if knot_stops else (), y0, t_eval, rtol, atol)
    if not ok:
        return FullMotion(False, message, nfev=nfev)
    return FullMotion(True, "", Y[:, :n + 3], Y[:, n + 3:], nfev)


def integrate_pieces(rhs, knots, y0, t_eval, rtol: float = 1e-10, atol: float = 1e-10):
    """DOP853 from t_eval[0] to t_eval[-1], one solve_ivp per interval between the ``knots``
    inside the span (where the right-hand side's derivatives jump; none: one solve); returns
    (success, message, states at t_eval (T, len(y0)), right-hand-side evaluations)."""
    t_eval, y = np.asarray(t_eval, dtype=float), np.asarray(y0, dtype=float)
    knots = np.asarray(knots, dtype=float)
    inner = knots[(knots > t_eval[0]) & (knots < t_eval[-1])]
    bounds = np.concatenate([[t_eval[0]], inner, [t_eval[-1]]])
    nfev, rows = 0, [y[:, None]]
    for a, b in zip(bounds[:-1], bounds[1:]):
        sol = solve_ivp(rhs, (a, b), y, method="DOP853", rtol=rtol, atol=atol, dense_output=True)
        nfev += int(sol.nfev)
        if not sol.success:
            return False, str(sol.message), None, nfev
        inside = t_eval[(t_eval > a) & (t_eval <= b)]
        if len(inside):
            rows.append(sol.sol(inside))
        y = sol.y[:, -1]
    return True, "", np.concatenate(rows, axis=1).T, nfev
