"""modelgen.spatial_spec: URDF's rpy convention, the tuple helpers, every verdict of the inertia check,
the merge of inertials (parallel-axis theorem), and the SpatialRobot dataclass on the repository's UR5
robot and a random arm with a prismatic joint: total mass, the flat parameters (limits in degrees for
a revolute joint, metres for a prismatic one), a hash that ignores the notices, and no SymPy, CasADi
or URDF parser imported with the module."""
from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from spatial_models import write_random_robot

from modelgen.spatial_spec import URDFNotice, inertia_problem, merge_inertials, rpy_matrix, tuple3, tuple33
from modelgen.spec import load_robot

REPO = Path(__file__).resolve().parents[2]
UR5 = REPO / "params" / "robots" / "ur5_servicer_6dof.toml"


@pytest.fixture(scope="module")
def ur5():
    return load_robot(UR5)


def test_rpy_matrix_is_extrinsic_roll_pitch_yaw():
    np.testing.assert_allclose(rpy_matrix([0.0, 0.0, np.pi / 2]), [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-16)
    rng = np.random.default_rng(3)
    for rpy in rng.uniform(-3, 3, (5, 3)):
        # R = Rz(yaw) Ry(pitch) Rx(roll): rotations about the fixed x, y, z axes in that order.
        np.testing.assert_allclose(rpy_matrix(rpy), Rotation.from_euler("xyz", rpy).as_matrix(), atol=1e-15)


def test_tuple_helpers_give_plain_floats_of_the_right_shape():
    v = tuple3(np.array([1, 2, 3]))
    assert v == (1.0, 2.0, 3.0) and all(type(x) is float for x in v)
    m = tuple33(np.arange(9))                                  # nine numbers read row by row
    assert m == ((0.0, 1.0, 2.0), (3.0, 4.0, 5.0), (6.0, 7.0, 8.0)) and type(m[2][1]) is float
    with pytest.raises(ValueError):
        tuple3([1.0, 2.0])
    with pytest.raises(ValueError):
        tuple33(np.eye(2))


@pytest.mark.parametrize("matrix, allow_zero, reason", [
    (np.diag([1.0, 2.0, 2.5]), False, None),
    (np.diag([1.0, 2.0, 3.0]), False, None),                   # a flat plate: I1 + I2 = I3 exactly
    (np.diag([1.0, 1.0, 2.5]), False, "principal moments satisfying I1 + I2 >= I3"),
    (np.diag([1.0, 1.0, np.nan]), False, "finite entries"),
    (np.array([[1.0, 0.1, 0], [0, 1, 0], [0, 0, 1]]), False, "symmetric"),
    (np.diag([1.0, 1.0, 0.0]), False, "positive definite"),     # a thin rod
    (np.diag([1.0, 1.0, 0.0]), True, None),
    (np.zeros((3, 3)), True, None),                            # a massless link
    (np.zeros((3, 3)), False, "positive definite"),
    (np.diag([1.0, 1.0, -0.5]), True, "positive semi-definite"),
], ids=["box", "plate", "triangle violated", "nan", "asymmetric", "rod", "rod allowed", "zero allowed",
        "zero not allowed", "negative"])
def test_inertia_problem_names_what_is_wrong(matrix, allow_zero, reason):
    assert inertia_problem(matrix, allow_zero=allow_zero) == reason


def test_merge_inertials_by_the_parallel_axis_theorem():
    # 1 kg points at ±(1, 0, 0) and a 2 kg body with inertia diag(1, 2, 3) at (0, 0, 3).
    point = np.zeros((3, 3))
    mass, com, inertia = merge_inertials([(1.0, np.array([1.0, 0, 0]), point), (1.0, np.array([-1.0, 0, 0]), point),
                                          (2.0, np.array([0.0, 0, 3]), np.diag([1.0, 2.0, 3.0]))])
    assert mass == 4.0
    np.testing.assert_allclose(com, [0.0, 0.0, 1.5])
    # About (0, 0, 1.5), a point at d = (x, 0, z) adds m [[z², 0, -xz], [0, x² + z², 0], [-xz, 0, x²]]:
    # the two points (x = ±1, z = -1.5) diag(4.5, 6.5, 2); the body (z = 1.5) diag(1, 2, 3) + 2 diag(2.25, 2.25, 0).
    np.testing.assert_allclose(inertia, np.diag([10.0, 13.0, 5.0]), atol=1e-15)
    mass, com, inertia = merge_inertials([(0.0, np.ones(3), np.eye(3))])
    assert mass == 0.0 and not com.any() and not inertia.any()


def test_total_mass_is_the_satellite_and_every_urdf_link(ur5):
    urdf = ET.parse(REPO / "params" / "robots" / "urdf" / "ur5.urdf")
    arm = sum(float(m.get("value")) for m in urdf.iter("mass"))
    assert ur5.total_mass == pytest.approx(250.0 + arm, rel=1e-15)           # 250 kg: the robot file's satellite
    assert [link.mass for link in ur5.links] == [link.body.mass for link in ur5.links]
    assert ur5.n == 6 and ur5.kind == "spatial" and ur5.c_name == "ur5_servicer_6dof"


def test_parameters_give_revolute_limits_in_degrees_and_the_file_values(ur5):
    p = ur5.parameters()
    assert p["satellite.mass"] == 250.0 and p["satellite.mount_position"] == [0.6, 0.0, 0.2]
    assert p["tip_offset"] == [0.0, 0.0, 0.1] and p["tip_link"] == "tool0"
    for k in range(1, 7):                                      # the file narrows them to ±270 deg
        assert p[f"joints[joint{k}].limits_deg"] == pytest.approx([-270.0, 270.0], rel=1e-15)
        assert f"joints[joint{k}].limits" not in p


def test_parameters_give_prismatic_limits_in_metres(tmp_path):
    with pytest.warns(URDFNotice, match="meshes"):             # a notice is a UserWarning
        robot = load_robot(write_random_robot(tmp_path, "random-b"))
    assert issubclass(URDFNotice, UserWarning) and robot.notices
    p = robot.parameters()
    assert p["joints[joint3].type"] == "prismatic" and p["joints[joint3].limits"] == [-0.3, 0.3]
    assert "joints[joint3].limits_deg" not in p
    assert p["joints[joint1].limits_deg"] == pytest.approx([math.degrees(-2.5), math.degrees(2.4)], rel=1e-15)


def test_sha256_follows_the_parameters_and_ignores_the_notices(ur5):
    assert len(ur5.sha256) == 64 and int(ur5.sha256, 16) >= 0
    noted = dataclasses.replace(ur5, notices=("something left out",))
    assert noted == ur5 and noted.sha256 == ur5.sha256
    link = dataclasses.replace(ur5.links[2], max_torque=ur5.links[2].max_torque + 1.0)
    stronger = dataclasses.replace(ur5, links=ur5.links[:2] + (link,) + ur5.links[3:])
    assert stronger.sha256 != ur5.sha256
    assert {k for k, v in stronger.parameters().items() if ur5.parameters()[k] != v} == {"joints[joint3].max_torque"}
    with pytest.raises(dataclasses.FrozenInstanceError):
        ur5.name = "other"


def test_module_imports_without_sympy_casadi_or_a_urdf_parser():
    code = ("import sys, modelgen.spatial_spec; "
            "print(sorted({'sympy', 'casadi', 'yourdfpy', 'lxml'} & set(sys.modules)))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=REPO).stdout
    assert out.strip() == "[]"
