"""planner.plots: the scene, the time histories and the animation are written, are valid
PNG/GIF files and show something (not one flat colour).

The result is a synthetic stand-in for :class:`planner.api.PlanResult` with the attributes the
plots read: the real CBK PAN model and Scenario A, a trajectory time-parametrised from a
straight joint path, and a bent "raw" path so that the raw tip path differs from the delivered.
"""
from __future__ import annotations

import itertools
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from figure_layout import assert_labels_inside
from PIL import Image

from planner.kinematics import TipErrors
from planner.model import load_model
from planner.path.timing import time_parametrise
from planner.plots import plan as plots
from planner.plots.plan_data import FIGURE_FILES, figure_names, plan_figure_data
from planner.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[3]


def _errors(tip, goal, sat_angle) -> dict:
    return {"tip_position_error_m": float(math.hypot(tip[0] - goal.tip_position[0], tip[1] - goal.tip_position[1])),
            "tip_angle_error_rad": abs(float(np.angle(np.exp(1j * (tip[2] - goal.tip_angle))))),
            "final_satellite_angle_rad": float(sat_angle)}


def synthetic_result(sample_rate: float = 20.0) -> SimpleNamespace:
    scenario = load_scenario(ROOT / "params/scenarios/scenario_a.toml")
    model = load_model(ROOT / "params/robots/cbk_pan_planar_3dof.toml")
    q0 = np.asarray(scenario.start.joints)
    q1 = q0 + np.radians([-40.0, 55.0, 10.0])
    com = model.system_com(scenario.start.sat_angle, q0)
    points = np.linspace(q0, q1, 20)
    traj = time_parametrise(model, com, scenario.start.sat_angle, points, scenario.duration, sample_rate)
    # A bent raw path: through a detour in joint space, so its tip path differs from the delivered one.
    raw_q = np.concatenate([np.linspace(q0, 0.5 * (q0 + q1) + np.radians([10.0, -10.0, 20.0]), 8),
                            np.linspace(0.5 * (q0 + q1) + np.radians([10.0, -10.0, 20.0]), q1, 8)[1:]])
    inc = model.fn["sat_angle_increment"].batch(raw_q[:-1], raw_q[1:])
    raw_sat = scenario.start.sat_angle + np.concatenate([[0.0], np.cumsum(inc)])
    raw_path = SimpleNamespace(q=raw_q, sat_angle=raw_sat, offset=np.zeros(3), split=7)
    report = SimpleNamespace(scenario=scenario.name, planner=scenario.settings.planner, success=False,
                             collision_free=True,
                             raw=TipErrors(**_errors(model.tip_pose(raw_sat[-1], raw_q[-1], com), scenario.goal,
                                                     raw_sat[-1])),
                             final=TipErrors(**_errors(traj.tip[-1], scenario.goal, traj.sat_angle[-1])))
    return SimpleNamespace(scenario=scenario, trajectory=traj, raw_path=raw_path, model=model, report=report,
                           peps=np.zeros((0, model.node_size)), search=None, delivered_q=points)


@pytest.fixture(scope="module")
def result():
    return synthetic_result()


@pytest.fixture(scope="module")
def written(result, tmp_path_factory):
    """The PNGs, drawn once for the module: write_plots(animate=False)."""
    return plots.write_plots(result, tmp_path_factory.mktemp("plots") / "out")


def _check_image(path: Path, fmt: str, min_size=(300, 300)) -> Image.Image:
    assert path.is_file() and path.stat().st_size > 1000
    img = Image.open(path)
    assert img.format == fmt
    assert img.size[0] >= min_size[0] and img.size[1] >= min_size[1]
    rgb = np.asarray(img.convert("RGB")).astype(np.uint32)
    colours = np.unique((rgb[..., 0] << 16) | (rgb[..., 1] << 8) | rgb[..., 2])
    assert len(colours) > 8, f"{path.name} is nearly one flat colour"
    return img


def test_write_plots_names(written):
    assert [p.name for p in written] == ["scene.png", "time_histories.png"]
    assert not (written[0].parent / "animation.gif").exists()


def test_plot_scene(written):
    img = _check_image(written[0], "PNG", (600, 600))
    rgb = np.asarray(img.convert("RGB")).astype(int)
    # The delivered tip path is drawn in its own red: some pixels are close to it.
    red = np.array([0xd6, 0x27, 0x28])
    assert (np.abs(rgb - red).sum(axis=-1) < 40).sum() > 50


def test_plot_time_histories(written):
    _check_image(written[1], "PNG", (900, 800))


def test_animate(result, tmp_path):
    out = plots.animate(result, tmp_path / "animation.gif", fps=5)
    img = _check_image(out, "GIF")
    assert 2 <= img.n_frames <= plots.MAX_FRAMES
    # Frames differ: the arm moves.
    img.seek(0)
    first = np.asarray(img.convert("RGB")).astype(int)
    img.seek(img.n_frames - 1)
    last = np.asarray(img.convert("RGB")).astype(int)
    assert np.abs(first - last).sum() > 0


def test_animation_frame_count_is_bounded():
    assert len(plots._frame_indices(3001, 20)) <= plots.MAX_FRAMES
    assert len(plots._frame_indices(3001, 1000)) == plots.MAX_FRAMES
    assert len(plots._frame_indices(5, 20)) == 5
    with pytest.raises(ValueError, match="fps"):
        plots.animate(SimpleNamespace(), "unused.gif", fps=0)


def test_write_plots_animation_wiring(result, tmp_path, monkeypatch):
    """animate=True adds animation.gif (the GIF writer itself is tested above; stubbed here)."""
    calls = []
    monkeypatch.setattr(plots, "plot_scene", lambda r, p: p)
    monkeypatch.setattr(plots, "plot_time_histories", lambda r, p: p)
    monkeypatch.setattr(plots, "_write_gif", lambda r, p, fps: calls.append((p.name, fps)) or p)
    out = plots.write_plots(result, tmp_path, animate=True)
    assert [p.name for p in out] == ["scene.png", "time_histories.png", "animation.gif"]
    assert calls == [("animation.gif", 20)]


@pytest.mark.parametrize("draw", [plots.draw_scene, plots.draw_time_histories])
def test_the_fixed_margins_keep_every_label_inside_the_figure_and_off_the_other_axes(result, draw):
    assert_labels_inside(draw(result))


def test_write_figure_writes_each_figure_file_by_name(result, tmp_path):
    assert tuple(plots.FIGURES) == FIGURE_FILES
    assert figure_names(animate=False) == ["time_histories.png", "scene.png"]
    assert figure_names(animate=True) == [*FIGURE_FILES]
    data = plan_figure_data(result)
    for name in figure_names(animate=False):
        assert plots.write_figure(data, tmp_path, name) == tmp_path / name
        _check_image(tmp_path / name, "PNG")


@pytest.mark.parametrize("steps", [0, 1, 13, None])     # of prepare_ticks made before the data (None: all)
def test_the_time_histories_drawn_into_a_frame_made_in_advance_are_the_same_png(result, tmp_path, steps):
    data = plan_figure_data(result)
    expected = plots.figure_png(data, "time_histories.png")
    frame = plots.FRAMES["time_histories.png"]()
    for _ in itertools.islice(plots.prepare_ticks(frame), steps):
        pass
    axes = [axis for ax in frame[1].flat for axis in (ax.xaxis, ax.yaxis)]
    if steps is None:
        assert {len(axis.majorTicks) for axis in axes} == {plots._PREPARED_TICKS}
    assert plots.write_figure(data, tmp_path, "time_histories.png", frame) == tmp_path / "time_histories.png"
    assert (tmp_path / "time_histories.png").read_bytes() == expected
