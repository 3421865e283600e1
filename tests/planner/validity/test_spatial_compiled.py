"""The compiled spatial checker (modelgen/kernels/collision3d.c) gives the NumPy reference's
verdict (planner/validity/spatial.py) on random configurations of the Panda reference robot, among
obstacle boxes and spheres placed where the arm and the satellite's boxes reach them; the only
allowed disagreements are states whose clearance is within 1e-9 m of the threshold; its clearances are the
reference's least distances."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from planner.scenario_spatial import BoxObstacle, SphereObstacle
from planner.validity.spatial import SpatialChecker, allowed_collisions
from planner.validity.spatial_compiled import CompiledSpatialChecker

REPO = Path(__file__).resolve().parents[3]
PANDA = REPO / "params" / "robots" / "panda_servicer_7dof.toml"


@pytest.fixture(scope="module")
def panda():
    from modelgen.spec import load_robot
    from planner.model.spatial import load_spatial_model
    robot = load_robot(PANDA)
    sm = load_spatial_model(PANDA)
    return robot, sm


def _obstacles(rng):
    out = []
    for _ in range(3):
        rot = Rotation.random(random_state=int(rng.integers(1 << 30))).as_matrix()
        out.append(BoxObstacle(tuple(rng.uniform([0.3, -0.8, 0.0], [1.3, 0.8, 1.4])), tuple(rng.uniform(0.05, 0.25, 3)),
                               tuple(map(tuple, rot))))
    out.append(BoxObstacle((0.0, 2.95, 0.0), (0.3, 0.3, 0.3), tuple(map(tuple, np.eye(3)))))   # beyond a wing tip
    out.append(BoxObstacle((0.95, 0.0, -0.2), (0.3, 0.3, 0.3), tuple(map(tuple, np.eye(3)))))  # off the +x face
    for _ in range(2):
        out.append(SphereObstacle(tuple(rng.uniform([0.3, -0.8, 0.0], [1.3, 0.8, 1.4])), float(rng.uniform(0.03, 0.1))))
    out.append(SphereObstacle((0.0, -2.9, 0.0), 0.25))                                          # beyond the other wing
    return out


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_compiled_spatial_checker_matches_the_reference(panda, seed):
    robot, sm = panda
    rng = np.random.default_rng(seed)
    n, count = robot.n, 4000
    q0 = np.zeros(n)
    com = sm.system_com(np.array([1.0, 0, 0, 0]), q0)
    allowed = allowed_collisions(robot, lambda q: sm.fn["joint_positions"].batch(
        np.tile([1.0, 0, 0, 0], (len(q), 1)), q, com), samples=500)
    lo = np.array([link.joint_limits[0] for link in robot.links])
    hi = np.array([link.joint_limits[1] for link in robot.links])
    q = rng.uniform(lo, hi, (count, n))
    q[::10] += rng.uniform(-0.2, 0.2, (len(q[::10]), n))             # some beyond the limits
    tilt = Rotation.from_rotvec(rng.normal(size=(count, 3)) * 0.3).as_quat()
    e = np.column_stack([tilt[:, 3], tilt[:, :3]])
    e[::2] = [1.0, 0, 0, 0]
    margin = float(rng.uniform(0.0, 0.05))
    reference = SpatialChecker(robot, _obstacles(rng), margin, allowed)
    compiled = CompiledSpatialChecker(sm.model, reference)
    got = compiled.valid_configs(np.column_stack([e, q]), com)
    points = sm.fn["joint_positions"].batch(e, q, com)
    sat = sm.fn["sat_position"].batch(e, q, com)
    want = reference.valid_states(e, sat, points, q)
    assert 0.05 < want.mean() < 0.95, want.mean()                         # both verdicts well represented
    differ = np.flatnonzero(got != want)
    if len(differ):
        d = reference.distances(e[differ], sat[differ], points[differ])
        slack = [min(np.min(np.abs(v[k] - (0.0 if kind == "self" else margin))) for kind, v in d.items())
                 for k in range(len(differ))]
        assert max(slack) < 1e-9, (len(differ), max(slack))


def test_compiled_spatial_checker_without_obstacles(panda):
    robot, sm = panda
    com = sm.system_com(np.array([1.0, 0, 0, 0]), np.zeros(robot.n))
    reference = SpatialChecker(robot, [], 0.02, [])
    compiled = CompiledSpatialChecker(sm.model, reference)
    rng = np.random.default_rng(5)
    q = rng.uniform(-2, 2, (500, robot.n))
    e = np.tile([1.0, 0, 0, 0], (500, 1))
    sat, points = sm.fn["sat_position"].batch(e, q, com), sm.fn["joint_positions"].batch(e, q, com)
    want = reference.valid_states(e, sat, points, q)
    np.testing.assert_array_equal(compiled.valid_configs(np.column_stack([e, q]), com), want)


def test_configurations_not_finite_are_invalid_as_in_the_reference(panda):
    """A configuration whose attitude or joints are not finite is invalid in the compiled checker
    (its pre-tests included: fmin and fmax pass over a NaN) as in the reference."""
    robot, sm = panda
    rng = np.random.default_rng(9)
    com = sm.system_com(np.array([1.0, 0, 0, 0]), np.zeros(robot.n))
    reference = SpatialChecker(robot, _obstacles(rng), 0.02, [])
    compiled = CompiledSpatialChecker(sm.model, reference)
    q = np.zeros((6, robot.n))
    q[5, -1] = np.nan
    e = np.array([[1.0, 0, 0, 0], [np.nan, 0, 0, 0], [0, 1e200, 0, 0], [1.0, np.inf, 0, 0], [0.5, 0.5, 0.5, 0.5],
                  [1.0, 0, 0, 0]])
    with np.errstate(invalid="ignore", over="ignore"):
        sat, points = sm.fn["sat_position"].batch(e, q, com), sm.fn["joint_positions"].batch(e, q, com)
        want = reference.valid_states(e, sat, points, q)
    got = compiled.valid_configs(np.column_stack([e, q]), com)
    np.testing.assert_array_equal(got, want)
    assert not got[1:4].any() and not got[5]


@pytest.mark.parametrize("seed", [0, 3])
def test_compiled_clearances_are_the_references_least_distances(panda, seed):
    """clearances: per configuration, the least of the reference's obstacle, sphere and satellite
    distances (not the links' own pairs), within 1e-13 m; negative where a link meets an obstacle;
    NaN for a configuration that is not finite."""
    robot, sm = panda
    rng = np.random.default_rng(seed)
    n, count = robot.n, 3000
    com = sm.system_com(np.array([1.0, 0, 0, 0]), np.zeros(n))
    lo = np.array([link.joint_limits[0] for link in robot.links])
    hi = np.array([link.joint_limits[1] for link in robot.links])
    q = rng.uniform(lo, hi, (count, n))
    tilt = Rotation.from_rotvec(rng.normal(size=(count, 3)) * 0.3).as_quat()
    e = np.column_stack([tilt[:, 3], tilt[:, :3]])
    reference = SpatialChecker(robot, _obstacles(rng), 0.02, [])
    got = CompiledSpatialChecker(sm.model, reference).clearances(np.column_stack([e, q]), com)
    d = reference.distances(e, sm.fn["sat_position"].batch(e, q, com), sm.fn["joint_positions"].batch(e, q, com))
    want = np.min(np.column_stack([d[k].reshape(count, -1) for k in ("obstacle", "sphere", "satellite")]), axis=1)
    assert (want < 0).mean() > 0.05 and (want > 0.05).mean() > 0.05          # meeting and clear both represented
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-13)
    bad = np.column_stack([e[:2], q[:2]])
    bad[1, 5] = np.nan
    out = CompiledSpatialChecker(sm.model, reference).clearances(bad, com)
    assert np.isfinite(out[0]) and np.isnan(out[1])


def test_wrong_shapes_are_refused(panda):
    robot, sm = panda
    com = sm.system_com(np.array([1.0, 0, 0, 0]), np.zeros(robot.n))
    compiled = CompiledSpatialChecker(sm.model, SpatialChecker(robot, [], 0.02, []))
    rows = np.tile(np.r_[1.0, 0, 0, 0, np.zeros(robot.n)], (3, 1))
    for method in (compiled.valid_configs, compiled.clearances):
        with pytest.raises(ValueError, match="CoM of 3 numbers"):
            method(rows, com[:2])
        with pytest.raises(ValueError, match=f"{4 + robot.n} numbers each"):
            method(rows[:, :-1], com)
    assert compiled.valid_configs(rows.reshape(3, 1, -1), com).shape == (3,)      # leading axes are rows


def _turned(e: np.ndarray, axes: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Attitudes e (N, 4) turned on the left by the rotations of ``angles`` about unit ``axes``."""
    turn = Rotation.from_rotvec(axes * angles[:, None]).as_quat()
    t = np.column_stack([turn[:, 3], turn[:, :3]])
    w = t[:, 0] * e[:, 0] - np.sum(t[:, 1:] * e[:, 1:], axis=1)
    v = t[:, :1] * e[:, 1:] + e[:, :1] * t[:, 1:] + np.cross(t[:, 1:], e[:, 1:])
    out = np.column_stack([w, v])
    return out / np.linalg.norm(out, axis=1, keepdims=True)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_configuration_turned_about_the_com_within_its_allowance_stays_valid(panda, seed):
    """turn_allowances: valid configurations among obstacle boxes and spheres (a margin, the links'
    pairs checked), each turned about the system CoM by its allowance about 24 random axes, stay
    valid; turned by three times the allowance, some do not (the allowance is not vacuous); a
    configuration in collision, or not finite, allows nothing (joint limits are not looked at: a
    turn leaves the joints).  The turned configuration's points are the
    old ones rotated about the CoM (the property the allowance rests on)."""
    robot, sm = panda
    rng = np.random.default_rng(seed + 20)
    n, count = robot.n, 3000
    com = sm.system_com(np.array([1.0, 0, 0, 0]), np.zeros(n))
    allowed = allowed_collisions(robot, lambda q: sm.fn["joint_positions"].batch(
        np.tile([1.0, 0, 0, 0], (len(q), 1)), q, com), samples=500)
    lo = np.array([link.joint_limits[0] for link in robot.links])
    hi = np.array([link.joint_limits[1] for link in robot.links])
    q = rng.uniform(lo, hi, (count, n))
    tilt = Rotation.from_rotvec(rng.normal(size=(count, 3)) * 0.3).as_quat()
    e = np.column_stack([tilt[:, 3], tilt[:, :3]])
    compiled = CompiledSpatialChecker(sm.model, SpatialChecker(robot, _obstacles(rng), 0.02, allowed))
    cfg = np.column_stack([e, q])
    valid = compiled.valid_configs(cfg, com)
    allow = compiled.turn_allowances(cfg[valid], com)
    assert (allow > 0).mean() > 0.5 and (allow[allow > 0] < 0.05).sum() > 20   # close calls among them
    keep = cfg[valid][allow > 0]
    allow = allow[allow > 0]
    reps = 24
    axes = rng.normal(size=(len(keep) * reps, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    rows = np.repeat(keep, reps, axis=0)
    turned = np.column_stack([_turned(rows[:, :4], axes, np.repeat(allow, reps)), rows[:, 4:]])
    assert compiled.valid_configs(turned, com).all()
    further = np.column_stack([_turned(rows[:, :4], axes, 3 * np.repeat(allow, reps)), rows[:, 4:]])
    assert not compiled.valid_configs(further, com).all()
    points = sm.fn["joint_positions"].batch(rows[:8, :4], rows[:8, 4:], com)
    moved = sm.fn["joint_positions"].batch(turned[:8, :4], turned[:8, 4:], com)
    rotations = Rotation.from_rotvec(axes[:8] * np.repeat(allow, reps)[:8, None])
    for k in range(8):
        np.testing.assert_allclose(moved[k], rotations[k].apply(points[k] - com) + com, atol=1e-12)
    invalid = cfg[~valid][:50]
    assert (compiled.turn_allowances(invalid, com) == -1).all()
    bad = keep[:2].copy()
    bad[1, 6] = np.nan
    assert compiled.turn_allowances(bad, com)[1] == -1
