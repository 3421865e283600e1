"""``<robot>_configuration_clearance`` (modelgen/kernels/collision.c), what the shortcut's
certificates rest on: its validity is the check's, its distances are those of the geometry (the
NumPy distance functions, and a brute-force sampling of the bodies' outlines), its radius bounds
every body point, and a rotation about the system CoM that the clearance allows keeps a
configuration valid."""
from __future__ import annotations

import ctypes
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree

from planner.model import load_model
from planner.scenario import load_scenario
from planner.validity import CompiledChecker
from planner.validity.geometry import box_box_distance, box_corners, point_segment_distance, segment_box_distance
from planner.validity.reference import CollisionChecker

ROOT = Path(__file__).resolve().parents[3]
MARGIN = 1e-6      # the certificates' margin (PP_CERT_MARGIN in postprocess.c)


@pytest.fixture(scope="module")
def model():
    return load_model(load_scenario(ROOT / "params" / "scenarios" / "scenario_a.toml").robot.path)


@pytest.fixture(scope="module", params=["a", "b"])
def setup(request, model):
    sc = load_scenario(ROOT / "params" / "scenarios" / f"scenario_{request.param}.toml")
    ref = CollisionChecker(sc.robot, sc.obstacles, sc.margin)
    com = model.system_com(sc.start.sat_angle, np.array(sc.start.joints))
    return ref, CompiledChecker(model, ref), com


def clearance(model, compiled, com, cfg) -> np.ndarray:
    """(valid, obstacle clearance, clearance between the robot's own bodies, radius) of one configuration."""
    fn = model.lib[f"{model.robot.c_name}_configuration_clearance"]
    fn.argtypes = [ctypes.c_void_p] * 4 + [ctypes.c_longlong] + [ctypes.c_void_p] * 2
    fn.restype = ctypes.c_int
    cfg, com = np.ascontiguousarray(cfg, dtype=float), np.ascontiguousarray(com, dtype=float)
    out = np.empty(4)
    args = [cfg, com, compiled.limits, np.ascontiguousarray(compiled.obstacles), compiled.sat_half, out]
    addr = [a.ctypes.data for a in args]
    assert fn(*addr[:4], len(compiled.obstacles), *addr[4:]) == 0
    return out


def random_configurations(model, ref, rng, count):
    return np.column_stack([rng.uniform(-math.pi, math.pi, count),
                            rng.uniform(ref.joint_lower - 0.1, ref.joint_upper + 0.1, (count, model.n))])


def numpy_figures(model, ref, com, cfg):
    """The same four figures from planner.validity.geometry, at the inflated obstacles."""
    n, sat = model.n, cfg[0]
    pts = model.joint_positions(np.array([sat]), cfg[None, 1:], com)[0]      # (n + 2, 2)
    p0, p1, centre = pts[1:n + 1], pts[2:n + 2], pts[0]
    c, s = math.cos(sat), math.sin(sat)
    oc, ocos, osin, oh = ref.obstacle_center, ref.obstacle_cos, ref.obstacle_sin, ref.inflated_half
    obstacle = min([segment_box_distance(p0[:, None], p1[:, None], oc, ocos, osin, oh).min(initial=np.inf),
                    box_box_distance(centre[None], c, s, ref.satellite_half, oc, ocos, osin, oh).min(initial=np.inf)])
    own = segment_box_distance(p0[1:], p1[1:], centre, c, s, ref.satellite_half).min(initial=np.inf)
    for i in range(n):
        for j in range(i + 2, n):
            ends = [point_segment_distance(p0[i], p0[j], p1[j]), point_segment_distance(p1[i], p0[j], p1[j]),
                    point_segment_distance(p0[j], p0[i], p1[i]), point_segment_distance(p1[j], p0[i], p1[i])]
            own = min(own, min(ends))
    corners = box_corners(centre, c, s, ref.satellite_half)
    radius = np.linalg.norm(np.vstack([pts[1:], corners]) - com, axis=1).max()
    return obstacle, own, radius, pts, corners


def test_validity_and_distances_are_the_geometrys(model, setup):
    ref, compiled, com = setup
    rng = np.random.default_rng(11)
    cfg = random_configurations(model, ref, rng, 1500)
    valid = compiled.valid_config_rows(model, cfg, com)
    assert 0.2 < valid.mean() < 0.9
    for row, ok in zip(cfg, valid):
        out = clearance(model, compiled, com, row)
        assert out[0] == float(ok)
        if not ok:
            assert np.isnan(out[1:]).all()
            continue
        obstacle, own, radius, _, _ = numpy_figures(model, ref, com, row)
        np.testing.assert_allclose(out[1:], [obstacle, own, radius], rtol=1e-12, atol=1e-13)


def _outline(points: np.ndarray, closed: bool, step: float) -> np.ndarray:
    """Points along a polyline every ``step`` or closer."""
    ends = np.vstack([points, points[:1]]) if closed else points
    parts = [np.linspace(a, b, max(2, int(np.ceil(np.linalg.norm(b - a) / step)) + 1))
             for a, b in zip(ends[:-1], ends[1:])]
    return np.vstack(parts)


def test_the_obstacle_clearance_is_the_sampled_outlines_distance(model, setup):
    """Brute force: the least distance between points every 0.5 mm along the links, the satellite
    box's outline and the inflated obstacles' outlines."""
    ref, compiled, com = setup
    rng = np.random.default_rng(12)
    checked, step = 0, 5e-4
    for row in random_configurations(model, ref, rng, 200):
        out = clearance(model, compiled, com, row)
        if out[0] < 0.5 or not len(ref.obstacle_center):
            continue
        _, _, _, pts, corners = numpy_figures(model, ref, com, row)
        body = np.vstack([_outline(pts[1:], False, step), _outline(corners, True, step)])
        obstacles = np.vstack([_outline(box_corners(c, co, si, h), True, step) for c, co, si, h in
                               zip(ref.obstacle_center, ref.obstacle_cos, ref.obstacle_sin, ref.inflated_half)])
        sampled = cKDTree(obstacles).query(body)[0].min()
        assert out[1] - 1e-12 <= sampled <= out[1] + step
        checked += 1
        if checked == 12:
            break
    assert checked == 12


def test_a_rotation_the_clearance_allows_keeps_the_configuration_valid(model, setup):
    """Turning Θ by d with the CoM fixed rotates the system: the joints' limits and the robot's own
    distances stay, the obstacle clearance falls by at most radius |d|, and the check agrees."""
    ref, compiled, com = setup
    rng = np.random.default_rng(13)
    cfg = random_configurations(model, ref, rng, 3000)
    turned = 0
    for row in cfg[compiled.valid_config_rows(model, cfg, com)]:
        out = clearance(model, compiled, com, row)
        if not (out[2] > MARGIN and np.isfinite(out[1]) and out[1] > MARGIN):
            continue
        d = rng.choice([-1.0, 1.0]) * rng.uniform(0.0, 1.0) * (out[1] - MARGIN) / out[3]
        after = clearance(model, compiled, com, np.concatenate([[row[0] + d], row[1:]]))
        assert after[0] == 1.0
        assert after[1] >= out[1] - out[3] * abs(d) - 1e-12
        np.testing.assert_allclose(after[2:], out[2:], rtol=1e-12, atol=1e-13)
        turned += 1
    assert turned > 300
