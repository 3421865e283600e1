"""planner.search.extend: the PVM extender's gains in the generated function's order (docs/design.md 3.4), its edge
as propagate over the tree's signed dt, the direction convention (from rest both directions push with the same
torque toward the seed), the lane propagator against propagate, and the torque-permutation extender's 3^n
combinations and its choice, against a one-by-one search over them."""
from __future__ import annotations

import dataclasses
import itertools
from pathlib import Path

import numpy as np
import pytest

from planner.model import load_model
from planner.scenario import load_scenario
from planner.search.extend import LanePropagator, PVMExtender, PVMLaneExtender, TorquePermutationExtender, make_extender
from planner.search.space import StateSpace

ROOT = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="module")
def setup():
    sc = load_scenario(ROOT / "params" / "scenarios" / "scenario_a.toml")
    return sc, load_model(sc.robot.path), StateSpace.for_scenario(sc)


def _nodes(model, space, count, seed):
    """Random nodes whose satellite rate is the one the joint rates give (as every stored node's)."""
    n = model.n
    x = space.sample(np.random.default_rng(seed), count)
    x[:, n + 1] = model.fn["sat_rate"].batch(x[:, 1:n + 1], x[:, n + 2:])
    return x


def test_pvm_gains_follow_the_settings_in_the_documented_order(setup):
    sc, model, _ = setup
    s = dataclasses.replace(sc.settings, g1=0.7, gu=2.5, dt=0.25, joint_rate_bound=0.3)
    # (G1, Gu, dt, direction, vmax, inertia scaling 1/0)
    np.testing.assert_array_equal(PVMExtender(model, s, -1).gains, [0.7, 2.5, 0.25, -1.0, 0.3, 1.0])
    plain = dataclasses.replace(s, torque_scaling="none")
    np.testing.assert_array_equal(PVMExtender(model, plain, +1).gains, [0.7, 2.5, 0.25, 1.0, 0.3, 0.0])


@pytest.mark.parametrize("direction", [+1, -1])
def test_a_pvm_edge_is_propagate_over_the_signed_dt_and_ignores_the_seed_rates(setup, direction):
    sc, model, space = setup
    n = model.n
    ext = PVMExtender(model, sc.settings, direction)
    near, seeds = _nodes(model, space, 6, 1), _nodes(model, space, 6, 2)
    states, torques = ext(near, seeds)
    assert states.shape == (6, 4, space.dim) and torques.shape == (6, n)
    for k in range(6):
        np.testing.assert_allclose(states[k], model.propagate(near[k], torques[k], direction * sc.settings.dt),
                                   rtol=0, atol=1e-13)
    other = seeds.copy()
    other[:, n + 1:] = -other[:, n + 1:]                  # only (Θ, θ) of a seed steers the extension
    again = ext(near, other)
    assert np.array_equal(again[0], states) and np.array_equal(again[1], torques)


def test_from_rest_both_directions_push_toward_the_seed_with_the_same_torque(setup):
    """Direction −1 flips both the pseudo-velocity and the torque (3.5): from rest the torque is unchanged, and
    run backward in time it still moves the joints toward the seed, with the opposite velocity."""
    sc, model, space = setup
    n = model.n
    near = np.r_[0.0, sc.start.joints, np.zeros(n + 1)][None, :]
    seed = near.copy()
    seed[0, 1:n + 1] += [0.05, -0.04, 0.03]              # close: neither the rate cap nor the torque limit bites
    fwd_states, fwd_u = PVMExtender(model, sc.settings, +1)(near, seed)
    bwd_states, bwd_u = PVMExtender(model, sc.settings, -1)(near, seed)
    np.testing.assert_allclose(bwd_u, fwd_u, rtol=1e-12)
    limits = np.array([link.max_torque for link in model.robot.links])
    assert np.all(np.abs(fwd_u) < limits)
    gap = lambda s: np.abs(s[0, -1, 1:n + 1] - seed[0, 1:n + 1]).max()      # noqa: E731
    assert gap(fwd_states) < gap(near[None]) and gap(bwd_states) < gap(near[None])
    np.testing.assert_allclose(bwd_states[0, -1, n + 2:], -fwd_states[0, -1, n + 2:], rtol=0.05)


@pytest.mark.parametrize("direction", [+1, -1])
def test_torque_permutation_keeps_the_combination_closest_to_the_seed(setup, direction):
    sc, model, space = setup
    n, level = model.n, 0.5
    s = dataclasses.replace(sc.settings, torque_permutation_level=level)
    ext = TorquePermutationExtender(model, s, space, direction)
    umax = np.array([link.max_torque for link in model.robot.links]) * level
    expected = {tuple(np.array(c) * umax) for c in itertools.product((-1.0, 0.0, 1.0), repeat=n)}
    assert len(ext.combos) == 3 ** n and {tuple(c) for c in ext.combos} == expected
    near, seeds = _nodes(model, space, 4, 3), _nodes(model, space, 4, 4)
    states, torques = ext(near, seeds)
    for k in range(4):
        ends = [model.propagate(near[k], u, direction * s.dt) for u in ext.combos]
        best = int(np.argmin([space.distance(e[-1], seeds[k]) for e in ends]))
        np.testing.assert_array_equal(torques[k], ext.combos[best])
        np.testing.assert_allclose(states[k], ends[best], rtol=0, atol=1e-13)


def test_the_lane_propagator_is_propagate_to_rounding_for_any_number_of_torques(setup):
    sc, model, space = setup
    lanes = LanePropagator(model)
    node = _nodes(model, space, 1, 5)[0]
    torques = np.random.default_rng(6).uniform(-1, 1, (7, model.n))
    states = lanes(node, torques, -sc.settings.dt)
    assert states.shape == (7, 4, space.dim)
    for u, got in zip(torques, states):
        np.testing.assert_allclose(got, model.propagate(node, u, -sc.settings.dt), rtol=0, atol=1e-13)
    assert np.array_equal(lanes(node, torques[2:3], -sc.settings.dt)[0], states[2])
    with pytest.raises(ValueError, match=r"torques of shape \(count, 3\) expected, got \(8,\) and \(7, 2\)"):
        lanes(node, torques[:, :2], 0.3)


def test_make_extender_picks_the_kind_and_direction(setup):
    sc, model, space = setup
    torque = make_extender("torque", model, sc.settings, space, -1)
    assert isinstance(torque, TorquePermutationExtender) and torque.dt == -sc.settings.dt
    # PVMLaneExtender is a PVMExtender: the type itself tells the two arithmetics apart.
    pvm = make_extender("pvm", model, sc.settings, space, -1)
    assert type(pvm) is PVMLaneExtender and pvm.gains[3] == -1.0 and sc.settings.pvm_arithmetic == "lanes"
    scalar = make_extender("pvm", model, sc.settings.replace(pvm_arithmetic="scalar"), space, -1)
    assert type(scalar) is PVMExtender and np.array_equal(scalar.gains, pvm.gains)
