"""The test bed's plant and controller gains.

The plant is ``full_forward_dynamics(Q, dQ, u, acc)`` of the robot (Q = (x_s, y_s, Θ, θ)); ``acc``
is a uniform field acceleration, which is exactly what a tilted table does to every air bearing.
With parameter errors the same equations take the perturbed masses and inertias as inputs (the
generated ``full_forward_dynamics_params``), so nothing is derived at run time.  The torque is
held constant between control ticks (zero-order hold) and the plant is integrated over each tick
by ``substeps`` classical RK4 steps unrolled into one CasADi function (:func:`tick_integrator`).
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from ..model import Model
from .options import Disturbance

__all__ = ["plant_dynamics", "tick_integrator", "unrolled_rk4", "pid_gains", "triple_pole_gains"]


def plant_dynamics(model: Model, disturbance: Disturbance):
    """The plant's ``full_forward_dynamics`` ``(Q, dQ, u, acc) -> ddQ`` as a ``casadi.Function``.

    Nominal parameters: the model's own serialised function (the expression the compiled C was
    generated from).  Perturbed parameters: the generated function with the inertial parameters
    as inputs, bound to the plant's masses and inertias (evaluated in CasADi's virtual machine).
    """
    if disturbance.nominal_parameters:
        return model.casadi("full_forward_dynamics")
    robot, n = model.robot, model.n
    masses = np.array([robot.satellite.mass] + [link.mass for link in robot.links]) * disturbance.mass_factors
    inertias = (np.array([robot.satellite.inertia] + [link.inertia for link in robot.links])
                * disturbance.inertia_factors)
    general = model.casadi("full_forward_dynamics_params")
    Q, dQ, u, acc = ca.SX.sym("Q", n + 3), ca.SX.sym("dQ", n + 3), ca.SX.sym("u", n), ca.SX.sym("acc", 2)
    return ca.Function("plant_dynamics", [Q, dQ, u, acc], [general(Q, dQ, u, acc, ca.DM(masses), ca.DM(inertias))])


def tick_integrator(dynamics, n: int, period: float, substeps: int):
    """casadi.Function ``(x, u, acc) -> x`` over one control period: ``substeps`` RK4 steps with the
    torque held (x = (Q, dQ), 2(n+3) numbers).  One call per tick keeps the Python overhead to
    ~50 us; the VM costs ~2 ns per instruction (~8000 per RK4 step for n = 3)."""
    size = n + 3
    x = ca.SX.sym("x", 2 * size)
    u = ca.SX.sym("u", n)
    acc = ca.SX.sym("acc", 2)
    h = period / substeps

    def rhs(z):
        return ca.vertcat(z[size:], dynamics(z[:size], z[size:], u, acc))

    return ca.Function("plant_tick", [x, u, acc], [unrolled_rk4(rhs, x, h, substeps)], ["x", "u", "acc"], ["x_next"])


def unrolled_rk4(rhs, z, h: float, substeps: int, project=None):
    """``substeps`` classical RK4 steps of ``dz/dt = rhs(z)`` as one symbolic expression;
    ``project`` (e.g. renormalising a quaternion) is applied after each step."""
    for _ in range(substeps):
        k1 = rhs(z)
        k2 = rhs(z + h / 2 * k1)
        k3 = rhs(z + h / 2 * k2)
        k4 = rhs(z + h * k3)
        z = z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        if project is not None:
            z = project(z)
    return z


def triple_pole_gains(inertia, bandwidth: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Kp, Ki, Kd) per joint: closed-loop poles of J s³ + Kd s² + Kp s + Ki at s = -bandwidth
    (triple) for joint inertias J."""
    inertia, w = np.asarray(inertia, dtype=float), float(bandwidth)
    return 3.0 * inertia * w ** 2, inertia * w ** 3, 3.0 * inertia * w


def pid_gains(model: Model, q0, bandwidth: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`triple_pole_gains` with J = the nominal reduced inertia's diagonal at ``q0``."""
    return triple_pole_gains(np.diag(np.asarray(model.reduced_inertia(np.asarray(q0, float)), dtype=float)),
                             bandwidth)


