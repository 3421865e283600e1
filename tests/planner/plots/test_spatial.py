"""planner.plots.spatial on a stand-in spatial result (the Panda of spatial-handle with a straight timed
joint move; the scenario's boxes and a sphere as obstacles): the scene's arm snapshots are the model's
joint points at the sampled instants, the tip path and goal are drawn, each box obstacle is 12 edges of
its side lengths, the view is cubic; the time histories' attitude lines are the roll, pitch and yaw of a
composed rotation and the tilt, one line per joint; the animation has a frame per sample (at most 120),
and the files written."""
from __future__ import annotations

import dataclasses
import itertools
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from PIL import Image
from timed_moves import SPATIAL_HANDLE, spatial_move

from planner.plots import spatial as plots
from planner.report import PlanStatus
from planner.scenario_spatial import SphereObstacle
from planner.spatial.context import SpatialTipErrors
from planner.spatial.quaternion import quat_mul


@pytest.fixture(scope="module")
def result():
    scenario, model, com, traj = spatial_move(SPATIAL_HANDLE, 0.3, 4, 2.0, 5.0)                  # 11 samples
    scenario = dataclasses.replace(scenario, obstacles=scenario.obstacles + (SphereObstacle((0.5, -0.5, 0.8), 0.1),))
    report = SimpleNamespace(scenario=scenario.name, planner="birrt-pvm", seed=2, status=PlanStatus.PROPER,
                             final=SpatialTipErrors(0.001, math.radians(0.5), math.radians(1.25)))
    return SimpleNamespace(scenario=scenario, model=model, context=SimpleNamespace(com=com), trajectory=traj,
                           report=report)


def _lines3d(ax):
    return [np.column_stack(line.get_data_3d()) for line in ax.lines]


def test_the_scene_shows_the_arm_at_five_instants_the_tip_path_the_goal_and_the_obstacles(result, figures, tmp_path):
    out = plots.plot_spatial_scene(result, tmp_path / "scene.png")
    with Image.open(out) as img:
        assert img.format == "PNG" and img.size == (960, 840)                    # 8 x 7 in at 120 dpi
    (ax,) = figures[0].axes
    lines, traj, model = _lines3d(ax), result.trajectory, result.model
    for k in (0, 2, 5, 8, 10):                                                   # 11 samples, 5 snapshots
        arm = model.fn["joint_positions"](traj.attitude[k], traj.q[k], result.context.com)
        assert sum(d.shape == arm.shape and np.allclose(d, arm) for d in lines) == 1, k
    assert sum(d.shape == traj.tip[:, :3].shape and np.allclose(d, traj.tip[:, :3]) for d in lines) == 1
    goal = [c for c in ax.collections if c.get_label() == "goal"]
    np.testing.assert_allclose(np.column_stack(goal[0]._offsets3d), [result.scenario.goal.tip_position])
    # Each box obstacle: 12 edges between its corners, four of each side length.
    edges = [d for d in lines if d.shape == (2, 3)]
    for box in result.scenario.obstacles[:2]:
        corners = np.array([np.asarray(box.center) + np.asarray(box.rotation) @ (np.array(s) * box.size) / 2
                            for s in itertools.product((-1, 1), repeat=3)])
        on_box = [d for d in edges if all(np.abs(corners - p).sum(axis=1).min() < 1e-9 for p in d)]
        lengths = sorted(float(np.linalg.norm(d[1] - d[0])) for d in on_box)
        assert lengths == pytest.approx(sorted(list(box.size) * 4)), box
    assert len(ax.collections) == 2                                   # the goal and the sphere's wireframe
    spans = [np.diff(lim)[0] for lim in (ax.get_xlim(), ax.get_ylim(), ax.get_zlim())]
    assert spans == pytest.approx([spans[0]] * 3)
    assert (ax.get_xlabel(), ax.get_ylabel(), ax.get_zlabel()) == ("x (m)", "y (m)", "z (m)")
    assert ax.get_title() == "spatial-handle · birrt-pvm · seed 2 · proper · final tip 1.000 mm, 0.500° · tilt 1.25°"


def _quat(axis, angle):
    return np.column_stack([np.cos(angle / 2), *(np.sin(angle / 2) * a for a in axis)])


def test_time_histories_show_roll_pitch_yaw_tilt_joints_torques_and_the_goal_distance(result, figures, tmp_path):
    t = np.linspace(0.0, 4.0, 21)
    roll, pitch, yaw = 0.05 * t, -0.03 * t, 0.1 * t
    # R = Rz(yaw) Ry(pitch) Rx(roll): the quaternion product in that order.
    attitude = quat_mul(quat_mul(_quat((0, 0, 1), yaw), _quat((0, 1, 0), pitch)), _quat((1, 0, 0), roll))
    q = np.column_stack([np.sin(t), np.cos(t), t])
    goal = np.asarray(result.scenario.goal.tip_position)
    tip = np.column_stack([goal + np.outer(t, [0.3, 0.4, 0.0]), np.tile([1.0, 0, 0, 0], (len(t), 1))])
    traj = SimpleNamespace(t=t, attitude=attitude, q=q, torque=2 * q, tip=tip)
    stand_in = SimpleNamespace(scenario=result.scenario, trajectory=traj, report=result.report)
    out = plots.plot_spatial_time_histories(stand_in, tmp_path / "th.png")
    with Image.open(out) as img:
        assert img.size == (880, 990)                                  # 8 x 9 in at 110 dpi
    sat, joints, torques, distance = figures[0].axes
    for line, expected in zip(sat.lines[:3], (roll, pitch, yaw)):
        np.testing.assert_allclose(line.get_ydata(), np.degrees(expected), atol=1e-9)
    # The angle of the rotation from the start's attitude, 2 acos |<e0, e>| (not quat_angle's atan2 form).
    cosine = np.abs(attitude @ np.asarray(result.scenario.start.sat_quat, float))
    tilt = np.degrees(2 * np.arccos(np.clip(cosine, 0.0, 1.0)))
    assert tilt[-1] > 10.0                                          # the check can fail: the satellite does turn
    np.testing.assert_allclose(sat.lines[3].get_ydata(), tilt, atol=1e-9)
    assert [line.get_label() for line in sat.lines[:4]] == ["roll", "pitch", "yaw", "tilt"]
    assert sat.lines[4].get_ydata()[0] == pytest.approx(10.0)        # the tilt bound, 10 deg
    for j in range(3):
        np.testing.assert_allclose(joints.lines[j].get_ydata(), np.degrees(q[:, j]))
        np.testing.assert_allclose(torques.lines[j].get_ydata(), 2 * q[:, j])
    np.testing.assert_allclose(distance.lines[0].get_ydata(), 0.5 * t, atol=1e-12)      # 3-4-5
    assert [ax.get_ylabel() for ax in figures[0].axes] == ["satellite (deg)", "joints (deg)", "torques (N m)",
                                                           "tip to goal (m)"]


@pytest.mark.slow
def test_the_animation_has_a_frame_per_sample_and_the_arm_moves(result, tmp_path):
    out = plots.animate_spatial(result, tmp_path / "a.gif", fps=5, dpi=40)
    with Image.open(out) as img:
        assert img.format == "GIF" and img.n_frames == len(result.trajectory.t) == 11
        img.seek(0)
        first = np.asarray(img.convert("RGB"), dtype=int)
        img.seek(img.n_frames - 1)
        assert np.abs(np.asarray(img.convert("RGB"), dtype=int) - first).sum() > 0


def test_write_spatial_plots_names_the_files_and_adds_the_animation_on_request(result, tmp_path, monkeypatch):
    calls = []
    for name in ("plot_spatial_scene", "plot_spatial_time_histories", "animate_spatial"):
        monkeypatch.setattr(plots, name, lambda r, path, name=name: calls.append(name) or Path(path))
    assert [p.name for p in plots.write_spatial_plots(result, tmp_path)] == ["scene.png", "time_histories.png"]
    assert [p.name for p in plots.write_spatial_plots(result, tmp_path, animate=True)] == [
        "scene.png", "time_histories.png", "animation.gif"]
    assert calls.count("animate_spatial") == 1
