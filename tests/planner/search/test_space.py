"""planner.search.space.StateSpace: the sampling box of a scenario (widened to the start's satellite angle), the
√ζ scaling of the Eq. 21 metric against the equation written out, and the seed stream (each row takes the
generator's next dim (+ extra) numbers, so a stream drawn in blocks is the stream drawn at once)."""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from planner.scenario import load_scenario
from planner.search.space import StateSpace

ROOT = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="module")
def scenario():
    return load_scenario(ROOT / "params" / "scenarios" / "scenario_a.toml")


def test_the_box_is_the_goal_range_the_joint_limits_and_the_rate_bounds(scenario):
    space = StateSpace.for_scenario(scenario)
    limits = np.array([link.joint_limits for link in scenario.robot.links])
    n = scenario.robot.n
    assert space.n == n == 3 and space.dim == 2 + 2 * n
    # Scenario A: Θ range [-20°, 20°] holds the start (0), rates 0.05 and 0.4 rad/s by default.
    np.testing.assert_allclose(space.q_low, np.r_[math.radians(-20), limits[:, 0]])
    np.testing.assert_allclose(space.q_high, np.r_[math.radians(20), limits[:, 1]])
    np.testing.assert_allclose(space.rate_bound, [0.05, 0.4, 0.4, 0.4])
    np.testing.assert_array_equal(space.scale, np.ones(space.dim))


@pytest.mark.parametrize("start_deg", [30.0, -45.0])
def test_the_satellite_angle_range_widens_to_hold_the_start(scenario, start_deg):
    start = dataclasses.replace(scenario.start, sat_angle=math.radians(start_deg))
    space = StateSpace.for_scenario(dataclasses.replace(scenario, start=start))
    lo, hi = (math.radians(start_deg), math.radians(20)) if start_deg < 0 else (math.radians(-20),
                                                                                  math.radians(start_deg))
    assert space.q_low[0] == pytest.approx(lo) and space.q_high[0] == pytest.approx(hi)


def test_distance_is_eq_21_with_its_weights(scenario):
    z1, z2, z3, z4 = 4.0, 9.0, 16.0, 25.0       # ζ1 (Θ̇), ζ2 (θ̇), ζ3 (Θ), ζ4 (θ)
    space = StateSpace.for_scenario(scenario, zeta=(z1, z2, z3, z4))
    np.testing.assert_array_equal(space.scale, [4.0, 5.0, 5.0, 5.0, 2.0, 3.0, 3.0, 3.0])
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(3, 1, 8)), rng.normal(size=(1, 4, 8))
    d = a - b
    expected = np.sqrt(z1 * d[..., 4] ** 2 + z2 * (d[..., 5:] ** 2).sum(-1) + z3 * d[..., 0] ** 2
                       + z4 * (d[..., 1:4] ** 2).sum(-1))
    np.testing.assert_allclose(space.distance(a, b), expected, rtol=1e-14)
    # Stored scaled, nodes are compared by the plain Euclidean distance.
    np.testing.assert_allclose(np.linalg.norm(space.scaled(a) - space.scaled(b), axis=-1), expected, rtol=1e-14)


def test_samples_fill_the_box(scenario):
    space = StateSpace.for_scenario(scenario)
    samples = space.sample(np.random.default_rng(1), 20000)
    low, high = np.r_[space.q_low, -space.rate_bound], np.r_[space.q_high, space.rate_bound]
    assert samples.shape == (20000, space.dim)
    assert np.all(samples >= low) and np.all(samples < high)
    # Uniform: every coordinate reaches within 0.1 % of both ends, and its mean is the box centre.
    width = high - low
    assert np.all(samples.min(axis=0) - low < 1e-3 * width) and np.all(high - samples.max(axis=0) < 1e-3 * width)
    np.testing.assert_allclose(samples.mean(axis=0), (low + high) / 2, atol=0.01 * width.max())
    assert space.sample(np.random.default_rng(1), 0).shape == (0, space.dim)


def test_a_stream_drawn_in_blocks_is_the_stream_drawn_at_once(scenario):
    space = StateSpace.for_scenario(scenario)
    rng_a, rng_b = np.random.default_rng(7), np.random.default_rng(7)
    blocks = np.concatenate([space.sample(rng_a, 3), space.sample(rng_a, 5), space.sample(rng_a, 1)])
    np.testing.assert_array_equal(blocks, space.sample(rng_b, 9))


def test_extra_uniforms_come_beside_each_row_and_take_their_numbers(scenario):
    space = StateSpace.for_scenario(scenario)
    rng_a, rng_b = np.random.default_rng(5), np.random.default_rng(5)
    samples, extra = space.sample(rng_a, 4, extra=2)
    raw = rng_b.random((4, space.dim + 2))          # the generator's numbers, row by row
    assert samples.shape == (4, space.dim) and extra.shape == (4, 2)
    np.testing.assert_array_equal(extra, raw[:, space.dim:])
    low, high = np.r_[space.q_low, -space.rate_bound], np.r_[space.q_high, space.rate_bound]
    np.testing.assert_allclose(samples, low + (high - low) * raw[:, :space.dim], rtol=1e-15)
    # Both generators have used the same count of numbers: their next draws agree.
    assert rng_a.random() == rng_b.random()
