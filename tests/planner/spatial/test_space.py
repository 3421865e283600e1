"""planner.spatial.space: the spatial state space read from a scenario, the Eq. 21 metric with the
geodesic attitude angle (hand-computed distances, the q / −q symmetry, broadcasting) and the seeds
(attitudes Haar-uniform in the tilt ball, joints within their limits, rates within their bounds)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from planner.scenario_spatial import load_spatial_scenario
from planner.spatial.space import SpatialSpace

HINGE = Path(__file__).resolve().parents[3] / "params" / "scenarios" / "spatial_hinge.toml"


def _rot(axis, angle) -> np.ndarray:
    """The unit quaternion (w, x, y, z) of a rotation by ``angle`` about ``axis``."""
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    return np.r_[math.cos(angle / 2), math.sin(angle / 2) * axis]


def _space(n=2, tilt=0.3, center=(1.0, 0.0, 0.0, 0.0)) -> SpatialSpace:
    return SpatialSpace(n=n, q_low=np.array([-1.0, 0.5])[:n], q_high=np.array([2.0, 0.7])[:n],
                        rate_bound=np.r_[np.full(3, 0.05), np.full(n, 0.4)], center=np.asarray(center, float),
                        max_tilt=tilt)


def test_for_scenario_reads_limits_bounds_start_attitude_and_tilt():
    sc = load_spatial_scenario(HINGE)
    space = SpatialSpace.for_scenario(sc)
    n = sc.robot.n
    assert space.n == n == 7 and space.dim == 4 + 7 + 3 + 7
    np.testing.assert_array_equal(space.q_low, [link.joint_limits[0] for link in sc.robot.links])
    np.testing.assert_array_equal(space.q_high, [link.joint_limits[1] for link in sc.robot.links])
    # The file keeps the default bounds: 0.05 rad/s for the satellite's rates, 0.4 rad/s for the joints'.
    np.testing.assert_array_equal(space.rate_bound, [0.05] * 3 + [0.4] * n)
    np.testing.assert_allclose(space.center, [1.0, 0.0, 0.0, 0.0], atol=1e-15)     # satellite_rpy_deg = 0
    assert space.max_tilt == pytest.approx(math.radians(10.0))                     # satellite_max_tilt_deg


def test_distance_is_eq21_with_the_geodesic_angle():
    space = _space()
    a = np.zeros(space.dim)
    a[:4] = [1.0, 0.0, 0.0, 0.0]
    b = a.copy()
    b[:4] = _rot([0, 0, 1], 0.3)            # a 0.3 rad turn: the geodesic angle is 0.3
    b[4] += 0.1                             # q1
    b[4 + 2 + 1] -= 0.2                     # ω_y
    b[-1] += 0.05                           # q̇2
    expected = math.sqrt(0.3 ** 2 + 0.1 ** 2 + 0.2 ** 2 + 0.05 ** 2)
    assert float(space.distance(a, b)) == pytest.approx(expected, rel=1e-12)
    assert float(space.distance(b, a)) == pytest.approx(expected, rel=1e-12)
    flipped = b.copy()
    flipped[:4] *= -1                       # −ε is the same attitude
    assert float(space.distance(a, flipped)) == pytest.approx(expected, rel=1e-12)
    assert float(space.distance(a, a)) == 0.0


def test_distance_broadcasts_over_leading_axes():
    space = _space()
    rng = np.random.default_rng(0)
    rows = rng.normal(size=(2, 3, space.dim))
    rows[..., :4] /= np.linalg.norm(rows[..., :4], axis=-1, keepdims=True)
    x = rows[1, 2]
    d = space.distance(rows, x)
    assert d.shape == (2, 3)
    for i in range(2):
        for j in range(3):
            angle = 2 * math.acos(min(1.0, abs(float(rows[i, j, :4] @ x[:4]))))
            rest = float(np.sum((rows[i, j, 4:] - x[4:]) ** 2))
            assert d[i, j] == pytest.approx(math.sqrt(angle ** 2 + rest), rel=1e-9, abs=1e-7)


def test_samples_lie_in_the_box_and_the_tilt_ball_around_the_center():
    center = _rot([1, 2, -1], 0.7)          # not the identity: the ball is around the start attitude
    space = _space(tilt=0.3, center=center)
    rng = np.random.default_rng(4)
    s = space.sample(rng, 4000)
    assert s.shape == (4000, space.dim)
    np.testing.assert_allclose(np.linalg.norm(s[:, :4], axis=1), 1.0, atol=1e-12)
    angle = 2 * np.arccos(np.clip(np.abs(s[:, :4] @ center), 0, 1))
    assert angle.max() <= 0.3 + 1e-9 and angle.min() > 0    # the center itself is not a seed
    q, rates = s[:, 4:6], s[:, 6:]
    assert np.all(q >= space.q_low) and np.all(q <= space.q_high)
    assert np.all(np.abs(rates) <= space.rate_bound)
    # Uniform: every coordinate reaches within 1 % of both ends of its interval.
    lo, hi = np.r_[space.q_low, -space.rate_bound], np.r_[space.q_high, space.rate_bound]
    span = hi - lo
    np.testing.assert_array_less(np.c_[q, rates].min(axis=0) - lo, 0.01 * span)
    np.testing.assert_array_less(hi - np.c_[q, rates].max(axis=0), 0.01 * span)


def test_sampled_attitudes_are_haar_uniform_in_the_ball():
    """The rotation angle of a Haar-uniform rotation has density (1 - cos θ)/π, so within a ball of
    radius T the fraction within T/2 is (T/2 - sin(T/2)) / (T - sin T) (about 1/8 for small T); the
    rotation axes are isotropic (mean 0, second moment I/3)."""
    tilt = 0.5
    space = _space(tilt=tilt)
    s = space.sample(np.random.default_rng(7), 6000)
    e = s[:, :4] * np.sign(s[:, :1])
    angle = 2 * np.arccos(np.clip(e[:, 0], 0, 1))
    expected = (tilt / 2 - math.sin(tilt / 2)) / (tilt - math.sin(tilt))
    assert abs(np.mean(angle <= tilt / 2) - expected) < 0.015          # ~3.5 standard errors
    axes = e[:, 1:] / np.linalg.norm(e[:, 1:], axis=1, keepdims=True)
    assert np.abs(axes.mean(axis=0)).max() < 0.05
    np.testing.assert_allclose(axes.T @ axes / len(axes), np.eye(3) / 3, atol=0.03)


def test_samples_are_reproducible_from_the_generator():
    space = _space()
    a = space.sample(np.random.default_rng(11), 50)
    b = space.sample(np.random.default_rng(11), 50)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, space.sample(np.random.default_rng(12), 50))
