"""planner.plots.plan_data: a plan's figure inputs as plain arrays, the model's own kinematics
evaluated once, that pickle (they travel to the plot workers) and need no matplotlib."""
from __future__ import annotations

import pickle
import subprocess
import sys
from types import SimpleNamespace

import numpy as np

from planner.plots.plan_data import TRAJECTORY_FIELDS, PlanFigureData, figure_names, plan_figure_data

from .test_plan import synthetic_result


def test_points_are_the_models_joint_positions_about_the_start_com():
    result = synthetic_result(sample_rate=5.0)
    data = plan_figure_data(result)
    sc, traj, model = result.scenario, result.trajectory, result.model
    com = model.system_com(sc.start.sat_angle, np.asarray(sc.start.joints))
    assert np.array_equal(data.com, com)
    k = len(traj.t) // 2
    # One sample by the scalar function: satellite CoM, joints and tip; the tip is the trajectory's tip.
    one = np.asarray(model.fn["joint_positions"](traj.sat_angle[k], traj.q[k], com)).reshape(-1, 2)
    assert data.points.shape == (len(traj.t), model.n + 2, 2)
    assert np.allclose(data.points[k], one, rtol=0, atol=1e-12)
    assert np.allclose(data.points[:, -1], traj.tip[:, :2], rtol=0, atol=1e-9)
    raw = result.raw_path
    assert data.raw_tip.shape == (len(raw.q), 2)
    assert np.allclose(data.raw_tip[-1], model.tip_pose(raw.sat_angle[-1], raw.q[-1], com)[:2], rtol=0, atol=1e-12)
    assert sorted(vars(data.trajectory)) == sorted(TRAJECTORY_FIELDS)


def test_an_empty_raw_path_has_no_raw_tip_and_figure_data_is_returned_as_it_is():
    result = synthetic_result(sample_rate=5.0)
    result.raw_path = SimpleNamespace(q=np.zeros((0, 3)), sat_angle=np.zeros(0))
    data = plan_figure_data(result)
    assert data.raw_tip.shape == (0, 2)
    assert plan_figure_data(data) is data


def test_figure_data_pickles_without_the_model():
    data = plan_figure_data(synthetic_result(sample_rate=5.0))
    back = pickle.loads(pickle.dumps(data))
    assert isinstance(back, PlanFigureData) and not hasattr(back, "model")
    assert np.array_equal(back.points, data.points) and back.scenario == data.scenario


def test_figure_names_and_the_module_import_no_matplotlib():
    assert figure_names(False) == ["time_histories.png", "scene.png"]
    code = "import sys, planner.plots.plan_data, planner.io.plan_result; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"
