"""planner.plots.testbed_spatial on runs written by hand, each off the plan by known amounts (tip 2i mm
and 0.01i rad, satellite 0.003i rad, joints 0.002i rad): one line per run and panel at those values in mm
and degrees, the planned attitude interpolated at the runs' ticks (held after the plan's end), the
legend naming the runs (none beyond ten), the PNG's size and the file written."""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from PIL import Image

from planner.plots import testbed_spatial
from planner.spatial.quaternion import quat_mul

N = 3


def _rot(axis, angle):
    """(K, 4) rotations by ``angle`` (K,) about a fixed axis."""
    angle = np.asarray(angle, float)
    return np.column_stack([np.cos(angle / 2), *(np.sin(angle / 2) * a for a in axis)])


@pytest.fixture(scope="module")
def planned():
    t = np.linspace(0.0, 4.0, 41)
    return SimpleNamespace(t=t, attitude=_rot((0, 0, 1), 0.1 * t))          # turning about z at 0.1 rad/s


def _runs(planned, count):
    # Ticks at the plan's samples and half-way between (where the planned attitude is interpolated:
    # normalised linear interpolation of two turns about one axis is exact half-way), and 0.5 s beyond.
    t = 0.05 * np.arange(91)
    held = _rot((0, 0, 1), 0.1 * np.minimum(t, 4.0))
    planned_tip = np.column_stack([np.column_stack([t, -t, 0 * t]), held])
    runs = []
    for i in range(1, count + 1):
        tip = np.column_stack([planned_tip[:, :3] + [0.002 * i, 0.0, 0.0],
                               quat_mul(planned_tip[:, 3:], _rot((1, 0, 0), np.full(len(t), 0.01 * i)))])
        states = np.zeros((len(t), 13 + 2 * N))
        states[:, 3:7] = quat_mul(held, _rot((0, 1, 0), np.full(len(t), 0.003 * i)))
        states[:, 7:7 + N] = [0.001 * i, -0.002 * i, 0.0]
        runs.append(SimpleNamespace(index=i, t=t, tip=tip, planned_tip=planned_tip, states=states,
                                    reference_q=np.zeros((len(t), N))))
    return runs


def test_each_panel_has_a_line_per_run_at_its_deviation(planned, figures, tmp_path):
    runs = _runs(planned, 3)
    out = testbed_spatial.plot_spatial_deviations(planned, runs, tmp_path / "d.png", title="handle")
    with Image.open(out) as img:
        assert img.format == "PNG" and img.size == (990, 990)
    axes = figures[0].axes
    assert len(axes) == 4 and all(len(ax.lines) == 3 for ax in axes)
    for i, r in enumerate(runs, start=1):
        np.testing.assert_allclose(axes[0].lines[i - 1].get_xdata(), r.t)
        for ax, value in zip(axes, (2.0 * i, math.degrees(0.01 * i), math.degrees(0.003 * i),
                                    math.degrees(0.002 * i))):
            np.testing.assert_allclose(ax.lines[i - 1].get_ydata(), value, rtol=1e-6, atol=1e-9)
    assert [ax.get_ylabel() for ax in axes] == ["tip position (mm)", "tip attitude (deg)", "satellite attitude (deg)",
                                                "max joint error (deg)"]
    assert axes[-1].get_xlabel() == "t (s)" and axes[0].get_title() == "handle\nexecuted minus planned"
    assert [t.get_text() for t in axes[0].get_legend().get_texts()] == ["run 1", "run 2", "run 3"]


def test_more_than_ten_runs_have_no_legend(planned, figures, tmp_path):
    testbed_spatial.plot_spatial_deviations(planned, _runs(planned, 11), tmp_path / "d.png", dpi=30)
    axes = figures[0].axes
    assert axes[0].get_legend() is None and len(axes[0].lines) == 11
    assert axes[0].get_title() == "executed minus planned"


def test_write_spatial_testbed_plots_writes_deviations_png(planned, tmp_path):
    written = testbed_spatial.write_spatial_testbed_plots(planned, _runs(planned, 1), tmp_path, title="t")
    assert written == [tmp_path / "deviations.png"]
    with Image.open(written[0]) as img:
        assert img.format == "PNG"
