"""planner.scenario_spatial, planner.validity.spatial and planner.search.pep_spatial on the Panda
reference robot: spatial scenario files load (every error names the file and key), the checker
finds the contacts it should (independently placed bodies), the allowed-collision list holds the
pairs that always touch, and the spatial PEPs put the tip at the goal pose."""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from modelgen.spec import SpecError
from planner.scenario_spatial import SpatialScenario, load_spatial_scenario, quaternion_angle, quaternion_from_matrix
from planner.search.pep_spatial import find_spatial_peps, sample_attitudes
from planner.validity.spatial import SpatialChecker, allowed_collisions, quat_rotation

REPO = Path(__file__).resolve().parents[2]
PANDA = REPO / "params" / "robots" / "panda_servicer_7dof.toml"
SCENARIO = f"""name = "spatial-test"
robot = "{PANDA.as_posix()}"
duration = 60.0
[start]
satellite_rpy_deg = [0.0, 0.0, 0.0]
joints_deg = [0.0, -30.0, 0.0, -120.0, 0.0, 90.0, 45.0]
[goal]
tip_position = [1.048, 0.0, 0.775]
tip_rpy_deg = [180.0, 0.0, -45.0]
position_tolerance = 0.05
angle_tolerance_deg = 5.0
satellite_max_tilt_deg = 15.0
[collision]
margin = 0.02
[[obstacles]]
center = [1.05, 0.0, 0.53]
size = [0.3, 0.3, 0.3]
rpy_deg = [0.0, 0.0, 10.0]
[[obstacles]]
center = [0.9, -0.6, 1.3]
radius = 0.1
"""


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    from planner.model.spatial import load_spatial_model
    path = tmp_path_factory.mktemp("spatial") / "scenario.toml"
    path.write_text(SCENARIO)
    sc = load_spatial_scenario(path)
    sm = load_spatial_model(sc.robot.path)
    e0, q0 = np.array(sc.start.sat_quat), np.array(sc.start.joints)
    com = sm.system_com(e0, q0)
    allowed = allowed_collisions(sc.robot, lambda q: sm.fn["joint_positions"].batch(np.tile(e0, (len(q), 1)), q, com))
    return sc, sm, e0, q0, com, allowed


def test_quaternions_match_scipy():
    rng = np.random.default_rng(3)
    for _ in range(200):
        r = Rotation.random(random_state=int(rng.integers(1 << 30)))
        x, y, z, w = r.as_quat()
        ref = np.array([w, x, y, z]) * (1 if w >= 0 else -1)
        np.testing.assert_allclose(quaternion_from_matrix(r.as_matrix()), ref, atol=1e-14)
        np.testing.assert_allclose(quat_rotation(ref), r.as_matrix(), atol=1e-14)


def test_attitude_samples_stay_in_the_tilt_ball():
    rng = np.random.default_rng(1)
    center = quaternion_from_matrix(Rotation.from_euler("xyz", [10, 20, 30], degrees=True).as_matrix())
    att = sample_attitudes(center, math.radians(15), 500, rng)
    tilt = quaternion_angle(att, center)
    assert np.allclose(np.linalg.norm(att, axis=1), 1) and tilt[0] < 1e-12 and tilt.max() <= math.radians(15) + 1e-12
    assert np.median(tilt) > math.radians(10)       # uniform in the ball: most of its volume is near the rim


def test_the_scenario_loads_and_bad_files_name_the_key(setup, tmp_path):
    sc = setup[0]
    assert sc.robot.kind == "spatial" and len(sc.obstacles) == 2 and sc.goal.satellite_max_tilt == math.radians(15)
    assert quaternion_angle(sc.goal.tip_quat, quaternion_from_matrix(
        Rotation.from_euler("xyz", [180, 0, -45], degrees=True).as_matrix())) < 1e-12
    cases = {"tip_rpy_deg = [180.0, 0.0, -45.0]": ("tip_rpy_deg = [180.0, 0.0]", "goal.tip_rpy_deg"),
             "radius = 0.1": ("radius = -0.1", "obstacles[1].radius"),
             "satellite_max_tilt_deg = 15.0": ("satellite_max_tilt_deg = 200.0", "goal.satellite_max_tilt_deg"),
             'name = "spatial-test"': ('name = "../x"', "name"),
             "joints_deg = [0.0, -30.0, 0.0, -120.0, 0.0, 90.0, 45.0]": ("joints_deg = [0.0, 0.0]", "start.joints_deg")}
    for old, (new, key) in cases.items():
        path = tmp_path / "bad.toml"
        path.write_text(SCENARIO.replace(old, new))
        with pytest.raises(SpecError) as err:
            load_spatial_scenario(path)
        assert err.value.key == key and str(path) in str(err.value), (key, str(err.value))
    planar = tmp_path / "planar.toml"
    planar.write_text(SCENARIO.replace(PANDA.as_posix(), (REPO / "params/robots/cbk_pan_planar_3dof.toml").as_posix()))
    with pytest.raises(SpecError, match="a spatial robot file"):
        load_spatial_scenario(planar)


def test_the_checker_finds_contacts(setup):
    sc, sm, e0, q0, com, allowed = setup
    checker = SpatialChecker(sc.robot, sc.obstacles, sc.margin, allowed)
    pts, sat = sm.joint_positions(e0, q0, com), sm.sat_position(e0, q0, com)
    assert checker.valid_states(e0, sat, pts, q0)[0]
    # A sphere put on the elbow, a box around the tip, a box touching the satellite's +y wing.
    from planner.scenario_spatial import BoxObstacle, SphereObstacle
    for obstacle in (SphereObstacle(tuple(pts[3]), 0.01), BoxObstacle(tuple(pts[-1]), (0.05, 0.05, 0.05),
                                                                        tuple(map(tuple, np.eye(3))))):
        assert not SpatialChecker(sc.robot, [obstacle], sc.margin, allowed).valid_states(e0, sat, pts)[0]
    wing = sat + quat_rotation(e0) @ np.array([0.0, 1.6, 0.04])          # just above the wing's top face
    near = SpatialChecker(sc.robot, [SphereObstacle(tuple(wing), 0.015)], sc.margin, allowed)
    assert not near.valid_states(e0, sat, pts)[0]
    far = SpatialChecker(sc.robot, [SphereObstacle(tuple(wing + [0, 0, 0.1]), 0.015)], sc.margin, allowed)
    assert far.valid_states(e0, sat, pts)[0]
    # Joint limits.
    q_bad = q0.copy()
    q_bad[3] = sc.robot.links[3].joint_limits[1] + 0.1
    assert not checker.valid_states(e0, sat, pts, q_bad)[0]


def test_pairs_that_always_touch_are_allowed(setup):
    sc, sm, e0, _, com, _ = setup
    points = lambda q: sm.fn["joint_positions"].batch(np.tile(e0, (len(q), 1)), q, com)  # noqa: E731
    allowed = allowed_collisions(sc.robot, points, samples=500)
    checker = SpatialChecker(sc.robot, [], 0.0, allowed)
    assert all((i, j) not in checker.pairs for i, j in allowed)
    # Each allowed pair touches in every one of fresh samples; the checked ones do not always.
    rng = np.random.default_rng(9)
    lo, hi = checker.lower, checker.upper
    pts = points(rng.uniform(lo, hi, (300, sc.robot.n)))
    d = SpatialChecker(sc.robot, [], 0.0).distances(np.tile(e0, (300, 1)), np.zeros((300, 3)), pts)["self"]
    every = SpatialChecker(sc.robot, [], 0.0).pairs
    for k, pair in enumerate(every):
        if pair in allowed:
            assert np.all(d[:, k] <= 0)


def test_spatial_peps_reach_the_goal_pose(setup):
    sc, sm, _, _, com, allowed = setup
    checker = SpatialChecker(sc.robot, sc.obstacles, sc.margin, allowed)
    peps = find_spatial_peps(sm.model, sc, checker, com, attitudes=6, starts=16)
    assert len(peps.nodes) >= 2
    n = sc.robot.n
    for node in peps.nodes:
        e, q = node[:4], node[4:4 + n]
        tip = sm.tip_pose(e, q, com)
        assert np.linalg.norm(tip[:3] - sc.goal.tip_position) < 1e-9
        assert quaternion_angle(tip[3:], sc.goal.tip_quat) < 1e-6
        assert quaternion_angle(e, sc.start.sat_quat) <= sc.goal.satellite_max_tilt + 1e-12
        assert checker.valid_states(e, sm.sat_position(e, q, com), sm.joint_positions(e, q, com), q)[0]
        assert np.all(node[4 + n:] == 0)


def test_a_spatial_scenario_takes_the_scalar_pvm_by_default_and_a_planar_one_the_lanes(setup, tmp_path):
    """The PVM in SIMD lanes is the default where there is lane code (planar models); a spatial
    extension has none, so a spatial scenario's default (and only value) is the scalar one, with
    a [planner] table or without."""
    from planner.scenario import load_scenario

    assert setup[0].settings.pvm_arithmetic == "scalar"
    with_table = tmp_path / "with_table.toml"
    with_table.write_text(SCENARIO.replace("[start]", "[planner]\niterations = 500\n[start]", 1))
    assert load_spatial_scenario(with_table).settings.pvm_arithmetic == "scalar"
    assert load_scenario(REPO / "params" / "scenarios" / "scenario_a.toml").settings.pvm_arithmetic == "lanes"
    # A SpatialScenario made in code without settings gets the scalar one too.
    field = next(f for f in dataclasses.fields(SpatialScenario) if f.name == "settings")
    assert field.default.pvm_arithmetic == "scalar"
