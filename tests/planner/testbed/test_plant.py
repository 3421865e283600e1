"""planner.testbed.plant on the CBK PAN robot: the PID gains put a triple closed-loop pole at
-bandwidth, the unrolled RK4 is RK4 (its stability polynomial, the projection after each step), a
control tick from rest under a uniform field moves everything by exactly ½ a T² and an internal
torque leaves the momentum at zero, and a plant whose masses and inertias are all doubled is the
nominal plant under half the torque."""
from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from planner.model import load_model
from planner.testbed.options import Disturbance
from planner.testbed.plant import pid_gains, plant_dynamics, tick_integrator, unrolled_rk4

ROBOT = Path(__file__).resolve().parents[3] / "params" / "robots" / "cbk_pan_planar_3dof.toml"
NOMINAL = Disturbance(drift=(0.0, 0.0), mass_factors=(1.0,) * 4, inertia_factors=(1.0,) * 4)


@pytest.fixture(scope="module")
def model():
    return load_model(ROBOT)


def test_pid_gains_place_a_triple_pole_at_minus_the_bandwidth(model):
    q0 = np.array([0.4, -0.8, 1.1])
    kp, ki, kd = pid_gains(model, q0, 10.0)
    inertia = np.diag(model.reduced_inertia(q0))
    assert np.all(inertia > 0)
    for j in range(3):
        roots = np.roots([inertia[j], kd[j], kp[j], ki[j]])          # J s³ + Kd s² + Kp s + Ki
        np.testing.assert_allclose(roots, -10.0, atol=1e-3)           # a triple root: error ~ eps^(1/3)
    # Twice the bandwidth: Kp x 4, Ki x 8, Kd x 2.
    kp2, ki2, kd2 = pid_gains(model, q0, 20.0)
    np.testing.assert_allclose([kp2 / kp, ki2 / ki, kd2 / kd], [[4] * 3, [8] * 3, [2] * 3], rtol=1e-12)


def test_unrolled_rk4_is_classical_rk4():
    z = ca.SX.sym("z")
    lam, h, m = -2.0, 0.1, 3
    out = ca.Function("f", [z], [unrolled_rk4(lambda y: lam * y, z, h, m)])
    x = lam * h
    # RK4's stability polynomial, once per substep.
    assert float(out(1.0)) == pytest.approx((1 + x + x ** 2 / 2 + x ** 3 / 6 + x ** 4 / 24) ** m, rel=1e-14)


def test_unrolled_rk4_projects_after_each_step():
    z = ca.SX.sym("z", 2)
    spin = lambda y: ca.vertcat(-y[1], y[0])      # noqa: E731  a rotation: RK4 alone shrinks the radius
    plain = ca.Function("p", [z], [unrolled_rk4(spin, z, 0.5, 4)])
    kept = ca.Function("k", [z], [unrolled_rk4(spin, z, 0.5, 4, project=lambda y: y / ca.norm_2(y))])
    assert abs(np.linalg.norm(plain([1.0, 0.0]).full()) - 1) > 1e-4
    assert np.linalg.norm(kept([1.0, 0.0]).full()) == pytest.approx(1.0, abs=1e-15)


def test_a_tick_from_rest_in_a_uniform_field_moves_everything_by_half_a_t_squared(model):
    tick = tick_integrator(plant_dynamics(model, NOMINAL), 3, 0.01, 2)
    assert tick.name_in() == ["x", "u", "acc"] and tick.name_out() == ["x_next"]
    x0 = np.r_[0.1, -0.2, 0.3, 0.4, -0.8, 1.1, np.zeros(6)]
    a = np.array([3e-4, -5e-4])
    x1 = tick(x0, np.zeros(3), a).full().ravel()
    # Every body accelerates by a, nothing turns; RK4 is exact for this quadratic motion.
    np.testing.assert_allclose(x1[:2], x0[:2] + 0.5 * a * 0.01 ** 2, rtol=0, atol=1e-17)
    np.testing.assert_allclose(x1[6:8], a * 0.01, rtol=0, atol=1e-17)
    np.testing.assert_allclose(x1[2:6], x0[2:6], atol=1e-16)
    np.testing.assert_allclose(x1[8:], 0.0, atol=1e-15)             # rounding of the field's terms


def test_joint_torques_leave_the_momentum_at_zero(model):
    tick = tick_integrator(plant_dynamics(model, NOMINAL), 3, 0.01, 2)
    x = np.r_[0.0, 0.0, 0.3, 0.4, -0.8, 1.1, np.zeros(6)]
    for _ in range(20):
        x = tick(x, np.array([0.5, -0.3, 0.2]), np.zeros(2)).full().ravel()
    momentum = np.ravel(model.fn["full_momentum"](x[:6], x[6:]))
    rate = np.abs(x[9:]).max()
    assert rate > 1e-2                                   # the joints move
    # Zero up to RK4's error, far below what the arm's own motion carries (max rate x Σ m l).
    scale = rate * sum(link.mass * link.length for link in model.robot.links)
    assert np.abs(momentum).max() < 1e-8 * scale


def test_the_nominal_plant_is_the_models_own_full_dynamics(model):
    plant = plant_dynamics(model, NOMINAL)
    args = (np.r_[0.1, 0.2, 0.3, 0.4, -0.8, 1.1], np.r_[0.01, -0.02, 0.03, 0.1, -0.2, 0.3], np.r_[0.5, -0.3, 0.2],
            np.r_[1e-4, -1e-4])
    np.testing.assert_allclose(np.ravel(plant(*args).full()), np.ravel(model.fn["full_forward_dynamics"](*args)),
                               rtol=1e-12, atol=1e-14)


def test_doubled_masses_and_inertias_are_the_nominal_plant_under_half_the_torque(model):
    """M -> 2M, the velocity terms and the field's force -> 2x: 2 M q̈ + 2 c = u + 2 f(a)."""
    doubled = plant_dynamics(model, Disturbance(drift=(0.0, 0.0), mass_factors=(2.0,) * 4, inertia_factors=(2.0,) * 4))
    nominal = model.casadi("full_forward_dynamics")
    rng = np.random.default_rng(3)
    for _ in range(5):
        Q, dQ, u, a = rng.uniform(-1, 1, 6), rng.uniform(-0.3, 0.3, 6), rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 2)
        np.testing.assert_allclose(doubled(Q, dQ, u, a).full(), nominal(Q, dQ, u / 2, a).full(), rtol=1e-9,
                                   atol=1e-12)
