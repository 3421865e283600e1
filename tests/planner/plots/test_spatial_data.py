"""planner.plots.spatial_data: a spatial plan's figure inputs as plain arrays, the model's joint
points evaluated once, that pickle (they travel to the plot worker) and need no matplotlib."""
from __future__ import annotations

import pickle
import subprocess
import sys

import numpy as np
import pytest
from timed_moves import spatial_stand_in

from planner.plots.spatial_data import SPATIAL_TRAJECTORY_FIELDS, SpatialFigureData, spatial_figure_data
from planner.report import PlanStatus


@pytest.fixture(scope="module")
def result():
    return spatial_stand_in()


def test_points_are_the_models_joint_points_and_the_tip_is_the_trajectorys(result):
    data = spatial_figure_data(result)
    traj, model, com = result.trajectory, result.model, result.context.com
    assert data.points.shape == (len(traj.t), model.n + 1, 3)
    for k in (0, len(traj.t) // 2, len(traj.t) - 1):
        np.testing.assert_array_equal(data.points[k], model.fn["joint_positions"](traj.attitude[k], traj.q[k], com))
    np.testing.assert_allclose(data.points[:, -1], traj.tip[:, :3], rtol=0, atol=1e-12)
    assert sorted(vars(data.trajectory)) == sorted(SPATIAL_TRAJECTORY_FIELDS)
    assert spatial_figure_data(data) is data


def test_figure_data_pickles_without_the_model(result):
    data = spatial_figure_data(result)
    back = pickle.loads(pickle.dumps(data))
    assert isinstance(back, SpatialFigureData) and not hasattr(back, "model")
    assert np.array_equal(back.points, data.points) and back.scenario == data.scenario
    assert back.report.status is PlanStatus.PROPER


def test_the_module_imports_no_matplotlib():
    code = "import sys, planner.plots.spatial_data; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"
