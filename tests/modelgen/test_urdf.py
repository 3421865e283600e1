"""modelgen.urdf: spatial robot files (TOML + URDF) into validated dataclasses.

Closed-form checks of what the loader makes of a URDF (fixed links merged into the body that
carries them by the parallel-axis theorem, base links joining the satellite, fixed joints folded
into the next joint's origin, defaults, overrides), the parameter hash (comment edits keep it,
inertial edits change it and the changed keys are named by parameters()), and every error: a file,
an element or key, and what was expected, exit 2 from the CLI.
"""
from __future__ import annotations

import re
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from spatial_models import ARM, TOML, write_random_robot, write_urdf_robot

from modelgen.spatial_spec import URDFNotice, rpy_matrix
from modelgen.spec import SpecError, load_robot, parameter_changes

REPO = Path(__file__).resolve().parents[2]

def _top(extra: str) -> str:
    """TOML with top-level keys added (before the first table)."""
    return TOML.replace('base_link = "base"\n', 'base_link = "base"\n' + extra)


def test_fixed_links_merge_and_fold(tmp_path):
    robot = load_robot(write_urdf_robot(tmp_path))
    assert robot.kind == "spatial" and robot.n == 2 and robot.name == "arm"
    assert [l.joint for l in robot.links] == ["joint1", "joint2"] and robot.tip_link == "link2"
    # base (4 kg) rides with the satellite; world (upstream, massless) is not part of the system.
    assert robot.satellite.base.mass == 4.0 and robot.satellite.base.merged == ("base",)
    assert robot.total_mass == pytest.approx(100 + 4 + 2 + 1 + 1.5)
    # link1 + sensor (1 kg at (0.2, 0, 0.1)): CoM and parallel-axis inertia in link1's frame.
    b = robot.links[0].body
    assert b.merged == ("link1", "sensor") and b.mass == 3.0
    np.testing.assert_allclose(b.com, [0.2 / 3, 0, 0.1], atol=1e-15)
    d1, d2 = np.array([0, 0, 0.1]) - b.com, np.array([0.2, 0, 0.1]) - b.com
    want = (np.diag([0.01, 0.01, 0.004]) + 2 * (d1 @ d1 * np.eye(3) - np.outer(d1, d1))
            + np.diag([0.001] * 3) + (d2 @ d2 * np.eye(3) - np.outer(d2, d2)))
    np.testing.assert_allclose(b.inertia, want, atol=1e-15)
    # joint2's origin: the fixed sensor joint folded in, in link1's frame.
    j2 = robot.links[1]
    np.testing.assert_allclose(j2.origin_position, [0.2, 0, 0.15], atol=1e-15)
    np.testing.assert_allclose(j2.origin_rotation, rpy_matrix([np.pi / 2, 0, 0]), atol=1e-15)
    assert j2.joint_type == "revolute" and j2.joint_limits == pytest.approx(np.radians([-90, 120]))
    assert robot.links[0].joint_limits == (-2.0, 2.0) and robot.links[0].max_torque == 20.0
    assert robot.links[0].capsule_radius == 0.04 and robot.tip_position == (0.0, 0.0, 0.0)
    np.testing.assert_allclose(robot.satellite.mount_rotation, rpy_matrix(np.radians([0, 90, 0])), atol=1e-15)


def test_tip_link_offset_and_capsules(tmp_path):
    toml = (_top('tip_link = "tool"\ntip_offset = [0.0, 0.0, 0.02]\ncapsule_radius = 0.07\n')
            + '[capsules]\nlink2 = 0.03\n')
    toml = toml.replace('[joints.joint2]', '[joints.joint2]\nmax_torque = 3.0')
    robot = load_robot(write_urdf_robot(tmp_path, toml=toml))
    assert robot.tip_link == "tool" and robot.tip_position == pytest.approx((0.3, 0.0, 0.02))
    assert [l.capsule_radius for l in robot.links] == [0.07, 0.03] and robot.links[1].max_torque == 3.0


def test_parameters_hash_ignores_comments_and_names_inertial_edits(tmp_path):
    a = load_robot(write_urdf_robot(tmp_path))
    params = a.parameters()
    assert params["links[link1].mass"] == 3.0 and params["joints[joint2].limits_deg"] == pytest.approx([-90, 120])
    assert params["links[base].mass"] == 4.0 and "satellite.inertia" in params
    (tmp_path / "arm.urdf").write_text(ARM.replace("<robot name=\"arm\">",
                                                   "<robot name=\"arm\"><!-- re-identified -->"))
    (tmp_path / "arm.toml").write_text("# a comment\n" + TOML)
    assert load_robot(tmp_path / "arm.toml").sha256 == a.sha256
    (tmp_path / "arm.urdf").write_text(ARM.replace('<mass value="1.5"/>', '<mass value="1.6"/>'))
    b = load_robot(tmp_path / "arm.toml")
    assert b.sha256 != a.sha256
    changed = sorted(k for k in params if params[k] != b.parameters()[k])
    assert changed == ["links[link2].mass"]
    assert parameter_changes(params, b.parameters()) == ["links[link2].mass 1.5 -> 1.6"]


def test_reference_and_random_robots_load():
    for name in ("panda_servicer_7dof", "ur5_servicer_6dof"):
        robot = load_robot(REPO / "params" / "robots" / f"{name}.toml")
        assert robot.n == int(re.search(r"(\d)dof", name).group(1))
        assert all(l.body.mass > 0 and l.max_torque > 0 for l in robot.links)
    assert load_robot(REPO / "params" / "robots" / "cbk_pan_planar_3dof.toml").kind == "planar"


def test_meshes_are_ignored_with_a_notice(tmp_path):
    with pytest.warns(URDFNotice, match="meshes"):
        robot = load_robot(write_random_robot(tmp_path, "random-a"))
    assert robot.satellite.base.merged == ("base", "sensor")
    assert robot.links[1].body.merged == ("link2", "camera") and robot.links[-1].body.merged[-1] == "tool"


# --- errors: (URDF edit or None, TOML edit or None, file that is named, element/key, words expected) ---
BRANCH = ARM.replace("</robot>", """<link name="finger"><inertial><mass value="0.1"/>
  <inertia ixx="1e-5" iyy="1e-5" izz="1e-5" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="finger_joint" type="prismatic"><parent link="link1"/><child link="finger"/>
  <axis xyz="1 0 0"/><limit lower="0" upper="0.04" effort="5" velocity="1"/></joint></robot>""")
ERRORS = {
    "branch": (BRANCH, None, "arm.urdf", "joint[finger_joint]", "branch"),
    "continuous without limits": (None, TOML.replace('[joints.joint2]\nlimits_deg = [-90.0, 120.0]\n', ''),
                                  "arm.toml", "joints.joint2.limits_deg", "continuous"),
    "massless moving body": (ARM.replace('<mass value="1.5"/>', '<mass value="0.0"/>').replace(
        'ixx="0.002" iyy="0.01" izz="0.01"', 'ixx="0" iyy="0" izz="0"'), None, "arm.urdf",
        "link[link2]/inertial", "mass > 0"),
    "missing mass": (ARM.replace('<mass value="1.5"/>', ''), None, "arm.urdf", "link[link2]/inertial/mass", "mass"),
    "unphysical inertia": (ARM.replace('ixx="0.002" iyy="0.01" izz="0.01"', 'ixx="0.002" iyy="0.01" izz="0.05"'),
                           None, "arm.urdf", "link[link2]/inertial/inertia", "physical"),
    "no limit": (ARM.replace('<limit lower="-2" upper="2" effort="20" velocity="1"/>', ''), None, "arm.urdf",
                 "joint[joint1]/limit", "lower"),
    "no effort": (ARM.replace('effort="20"', ''), None, "arm.urdf", "joint[joint1]/limit", "effort"),
    "bad xml": (ARM.replace("</robot>", ""), None, "arm.urdf", "<file>", "well-formed XML"),
    "unknown link in joint": (ARM.replace('<child link="tool"/>', '<child link="toool"/>'), None, "arm.urdf",
                              "joint[tool_fixed]", "naming links"),
    "floating joint": (ARM.replace('type="continuous"', 'type="floating"'), None, "arm.urdf", "joint[joint2]",
                       "revolute, continuous, prismatic or fixed"),
    "unknown TOML key": (None, _top("colour = 3\n"), "arm.toml", "colour", "unknown key"),
    "unknown joint override": (None, TOML + "[joints.joint9]\nmax_torque = 1.0\n", "arm.toml", "joints.joint9",
                               "moving joint"),
    "missing urdf file": (None, TOML.replace('urdf = "arm.urdf"', 'urdf = "nope.urdf"'), "arm.toml", "urdf",
                          "not found"),
    "bad base_link": (None, TOML.replace('base_link = "base"', 'base_link = "basis"'), "arm.toml", "base_link",
                      "a link"),
    "tip upstream": (None, _top('tip_link = "world"\n'), "arm.toml", "tip_link", "below base_link"),
    "bad satellite inertia": (None, TOML.replace("inertia = [10.0, 9.0, 8.0]", "inertia = [1.0, 1.0, 5.0]"),
                              "arm.toml", "satellite.inertia", "physical"),
    "prismatic key on revolute": (None, TOML.replace("limits_deg = [-90.0, 120.0]", "limits = [-1.0, 1.0]"),
                                  "arm.toml", "joints.joint2.limits", "limits_deg"),
    "limits beyond a turn (override)": (None, TOML.replace("limits_deg = [-90.0, 120.0]",
                                                           "limits_deg = [-400.0, 120.0]"),
                                        "arm.toml", "joints.joint2.limits_deg", "within [-360, 360] deg"),
    "limits beyond a turn (URDF)": (ARM.replace('lower="-2" upper="2"', 'lower="-7" upper="2"'), None, "arm.urdf",
                                    "joint[joint1]/limit", "within [-360, 360] deg"),
}


@pytest.mark.parametrize("case", ERRORS)
def test_errors_name_file_element_and_expectation(tmp_path, case):
    urdf, toml, file, key, words = ERRORS[case]
    path = write_urdf_robot(tmp_path, urdf or ARM, toml or TOML)
    with pytest.raises(SpecError) as info:
        load_robot(path)
    err = info.value
    assert Path(err.path).name == file and err.key == key, str(err)
    assert words in err.expected, str(err)


def test_cli_exits_2_on_a_bad_urdf(tmp_path):
    path = write_urdf_robot(tmp_path, BRANCH)
    proc = subprocess.run([sys.executable, "-m", "planner.cli", "modelgen", str(path)], capture_output=True,
                          text=True, cwd=REPO, env={"PYTHONPATH": str(REPO), "PATH": "/usr/bin:/bin"})
    assert proc.returncode == 2, proc.stderr
    assert "arm.urdf" in proc.stderr and "finger_joint" in proc.stderr and "Traceback" not in proc.stderr


def test_no_notice_without_geometry(tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_robot(write_urdf_robot(tmp_path))
