"""planner.plots.spatial_data: a spatial plan's figure inputs as plain arrays, the model's joint
points evaluated once, that pickle (they travel to the plot worker) and need no matplotlib."""
from __future__ import annotations

import math
import pickle
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest
from timed_moves import SPATIAL_HANDLE, spatial_move

from planner.plots.spatial_data import SPATIAL_TRAJECTORY_FIELDS, SpatialFigureData, spatial_figure_data
from planner.report import PlanStatus
from planner.spatial.context import SpatialTipErrors


@pytest.fixture(scope="module")
def result():
    scenario, model, com, traj = spatial_move(SPATIAL_HANDLE, 0.3, 4, 2.0, 5.0)
    report = SimpleNamespace(scenario=scenario.name, planner="birrt-pvm", seed=2, status=PlanStatus.PROPER,
                             final=SpatialTipErrors(0.001, math.radians(0.5), math.radians(1.25)))
    return SimpleNamespace(scenario=scenario, model=model, context=SimpleNamespace(com=com), trajectory=traj,
                           report=report)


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
