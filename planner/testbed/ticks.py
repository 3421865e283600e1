"""The control loop shared by the planar and the spatial test bed: the joint reference at the
control ticks, the optional feed-forward torque, and the ticks themselves (the controller's
torque from the true joint angles, then one plant integration with that torque held)."""
from __future__ import annotations

import time

import numpy as np

from ..path.spline import ClampedSpline
from ..validity.geometry import TOUCH

__all__ = ["reference", "control_reference", "run_ticks", "run_figures"]


def _tick_times(planned, options) -> np.ndarray:
    """The control ticks from the plan's first sample to its end plus ``settle``."""
    period = 1.0 / options.control_rate
    ticks = int(round((float(planned.t[-1]) + options.settle - planned.t[0]) / period))
    return planned.t[0] + period * np.arange(ticks + 1)


def reference(planned, times: np.ndarray):
    """Joint reference, its rate and acceleration at ``times`` (a cubic spline through the plan's
    samples, clamped at rest at both ends; held at the final sample after it)."""
    spline = ClampedSpline(planned.t, planned.q)
    inside = np.minimum(times, planned.t[-1])
    q, dq, ddq = spline(inside), spline(inside, 1), spline(inside, 2)
    after = times > planned.t[-1]
    dq[after], ddq[after] = 0.0, 0.0
    return q, dq, ddq


def control_reference(model, planned, options):
    """(times, q_ref, dq_ref, feedforward) of a run: the control ticks, the joint reference and its
    rate there, and the nominal inverse-dynamics torque along it (zeros without feed-forward)."""
    n = model.n
    if planned.q.ndim != 2 or planned.q.shape[1] != n:
        raise ValueError(f"planned trajectory has {planned.q.shape[-1]} joints, the robot {model.robot.path} has {n}")
    times = _tick_times(planned, options)
    q_ref, dq_ref, ddq_ref = reference(planned, times)
    feedforward = (model.fn["inverse_dynamics"].batch(q_ref, dq_ref, ddq_ref) if options.feedforward
                   else np.zeros(q_ref.shape))
    return times, q_ref, dq_ref, feedforward


def run_ticks(plant, pid, x0: np.ndarray, joints: slice, q_ref, dq_ref, feedforward, acc, times, index: int):
    """(states, torques, seconds): the plant's state at every tick and the torque applied from it
    on; ``joints`` is where the joint angles sit in the state."""
    states = np.empty((len(times), x0.size))
    torque = np.empty((len(times), q_ref.shape[1]))
    x, last = x0, len(times) - 1
    t0 = time.perf_counter()
    for k in range(len(times)):
        states[k] = x
        u = torque[k] = pid.torque(x[joints], q_ref[k], dq_ref[k], feedforward[k])
        if k < last:
            x = plant(x, u, acc).full().ravel()
            if not np.all(np.isfinite(x)):
                raise FloatingPointError(f"run {index}: the plant state is not finite at t = {times[k + 1]:.3f} s")
    return states, torque, time.perf_counter() - t0


def run_figures(clearance, margin: float, joint_error, saturated_fraction: float, drift, disturbance) -> dict:
    """The figures every run reports beside its poses: clearance to the obstacles (collision at
    contact, inside the margin), joint tracking, and the disturbance it ran with (``drift`` the
    field vector in the plant's axes)."""
    min_clearance = float(np.min(clearance))
    return {
        "min_clearance_m": min_clearance,
        "collision": bool(min_clearance <= TOUCH),
        "margin_violated": bool(min_clearance < margin),
        "tracking": {"max_joint_error_rad": float(np.abs(joint_error).max()),
                     "final_joint_error_rad": np.abs(joint_error[-1]).tolist(),
                     "saturated_fraction": float(saturated_fraction)},
        "disturbance": {"drift_m_s2": list(drift), "mass_factors": list(disturbance.mass_factors),
                        "inertia_factors": list(disturbance.inertia_factors)},
    }
