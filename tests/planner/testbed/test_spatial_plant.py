"""planner.testbed.spatial_plant on the UR5 servicer: a control tick from rest under a uniform field
moves the satellite by exactly ½ a T² in inertial axes (its velocity Rᵀ a T in satellite axes) and turns
nothing; joint torques keep the quaternion a unit one and the momentum at zero; the nominal plant is the
model's own full dynamics and a plant with every mass and inertia doubled is it under half the torque."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from planner.model import load_model
from planner.testbed.options import Disturbance
from planner.testbed.spatial_plant import perturbed_robot, spatial_plant_dynamics, spatial_tick_integrator
from planner.validity.spatial import quat_rotation

ROBOT = Path(__file__).resolve().parents[3] / "params" / "robots" / "ur5_servicer_6dof.toml"


@pytest.fixture(scope="module")
def model():
    return load_model(ROBOT)


def _factors(model, value):
    return Disturbance(drift=(0.0, 0.0), mass_factors=(value,) * (model.n + 1),
                       inertia_factors=(value,) * (model.n + 1))


@pytest.fixture(scope="module")
def tick(model):
    return spatial_tick_integrator(spatial_plant_dynamics(model, _factors(model, 1.0)), model.n, 0.01, 2)


def _attitude():
    e = np.array([np.cos(0.3), 0.6 * np.sin(0.3), 0.0, 0.8 * np.sin(0.3)])       # 0.6 rad about (0.6, 0, 0.8)
    return e / np.linalg.norm(e)


def test_a_tick_from_rest_in_a_uniform_field_moves_the_satellite_by_half_a_t_squared(model, tick):
    n = model.n
    assert tick.name_in() == ["x", "u", "acc"] and tick.size1_in(0) == 13 + 2 * n
    e = _attitude()
    q = np.array([0.1, -0.4, 0.8, -0.3, 0.2, 0.5])
    x0 = np.r_[0.1, 0.2, 0.3, e, q, np.zeros(6 + n)]
    a = np.array([3e-4, -5e-4, 2e-4])
    x1 = tick(x0, np.zeros(n), a).full().ravel()
    np.testing.assert_allclose(x1[:3], x0[:3] + 0.5 * a * 0.01 ** 2, rtol=0, atol=1e-16)
    # The field in inertial axes; the satellite's velocity is in its own axes: Rᵀ a T.
    np.testing.assert_allclose(x1[7 + n:10 + n], quat_rotation(e).T @ a * 0.01, rtol=0, atol=1e-16)
    np.testing.assert_allclose(x1[3:7 + n], x0[3:7 + n], atol=1e-16)      # attitude and joints
    np.testing.assert_allclose(x1[10 + n:], 0.0, atol=1e-16)              # no rotation, no joint motion


def test_joint_torques_keep_a_unit_quaternion_and_zero_momentum(model, tick):
    n = model.n
    x = np.r_[0.0, 0.0, 0.0, _attitude(), np.array([0.1, -0.4, 0.8, -0.3, 0.2, 0.5]), np.zeros(6 + n)]
    u = np.array([0.2, -0.3, 0.15, 0.01, -0.005, 0.005])
    for _ in range(30):
        x = tick(x, u, np.zeros(3)).full().ravel()
        assert abs(np.linalg.norm(x[3:7]) - 1) < 1e-14
    rate = np.abs(x[13 + n:]).max()
    assert rate > 1e-2 and np.abs(x[10 + n:13 + n]).max() > 1e-4        # the arm moves, the satellite turns
    momentum = np.ravel(model.fn["full_momentum"](x[:7 + n], x[7 + n:]))
    arm = sum(link.body.mass for link in model.robot.links)
    assert np.abs(momentum).max() < 1e-10 * rate * arm


def test_the_nominal_plant_is_the_models_full_dynamics(model):
    n = model.n
    plant = spatial_plant_dynamics(model, _factors(model, 1.0))
    rng = np.random.default_rng(1)
    Q = np.r_[rng.normal(size=3), _attitude(), rng.uniform(-1, 1, n)]
    args = (Q, rng.normal(scale=0.1, size=6 + n), rng.normal(size=n), rng.normal(scale=1e-3, size=3))
    np.testing.assert_allclose(np.ravel(plant(*args).full()), np.ravel(model.fn["full_forward_dynamics"](*args)),
                               rtol=1e-10, atol=1e-13)


def test_doubled_masses_and_inertias_are_the_nominal_plant_under_half_the_torque(model):
    """Every mass and inertia x 2: the mass matrix, the velocity terms and the field's force double."""
    n = model.n
    doubled = spatial_plant_dynamics(model, _factors(model, 2.0))
    nominal = model.casadi("full_forward_dynamics")
    rng = np.random.default_rng(2)
    for _ in range(4):
        e = rng.normal(size=4)
        Q = np.r_[rng.normal(size=3), e / np.linalg.norm(e), rng.uniform(-1, 1, n)]
        dQ, u, a = rng.normal(scale=0.2, size=6 + n), rng.normal(size=n), rng.normal(scale=1e-3, size=3)
        np.testing.assert_allclose(doubled(Q, dQ, u, a).full(), nominal(Q, dQ, u / 2, a).full(), rtol=1e-8,
                                   atol=1e-12)
    robot = perturbed_robot(model.robot, _factors(model, 2.0))
    assert robot.satellite.mass == pytest.approx(2 * model.robot.satellite.mass)
    assert [link.joint for link in robot.links] == [link.joint for link in model.robot.links]


def test_each_body_is_scaled_by_its_own_factors(model):
    """Body 0 is the satellite (and the arm base bolted to it), bodies 1..n the links: masses by the mass
    factor, inertia matrices by the inertia factor, centres of mass and joints untouched."""
    n = model.n
    fm = tuple(1.0 + 0.01 * (k + 1) for k in range(n + 1))
    fi = tuple(1.0 - 0.02 * (k + 1) for k in range(n + 1))
    robot = perturbed_robot(model.robot, Disturbance(drift=(0.0, 0.0), mass_factors=fm, inertia_factors=fi))
    sat, nominal = robot.satellite, model.robot.satellite
    assert sat.mass == pytest.approx(fm[0] * nominal.mass, rel=1e-15)
    np.testing.assert_allclose(sat.inertia, fi[0] * np.array(nominal.inertia), rtol=1e-15)
    assert sat.base.mass == pytest.approx(fm[0] * nominal.base.mass, rel=1e-15)
    np.testing.assert_allclose(sat.base.inertia, fi[0] * np.array(nominal.base.inertia), rtol=1e-15)
    for k, (link, before) in enumerate(zip(robot.links, model.robot.links), start=1):
        assert link.body.mass == pytest.approx(fm[k] * before.body.mass, rel=1e-15), k
        np.testing.assert_allclose(link.body.inertia, fi[k] * np.array(before.body.inertia), rtol=1e-15)
        assert link.body.com == before.body.com and link.joint == before.joint
