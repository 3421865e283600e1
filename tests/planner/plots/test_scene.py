"""planner.plots.scene: rectangle corners worked out by hand, the environment drawn for Scenario B (each
obstacle filled at its corners, its margin dashed at the inflated corners, the goal's marker, arrow and
tolerance circle, one legend entry each), the view box holding everything drawn, figure sizes that fit
the box, and the Agg figures themselves (a PNG of the stated size)."""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from PIL import Image

from planner.plots.scene import (
    GOAL,
    MARGIN,
    OBSTACLE,
    SCENE_MARGINS,
    apply_box,
    circle,
    draw_environment,
    margins_in_inches,
    new_figure,
    rectangle,
    scene_box,
    scene_figure,
)
from planner.scenario import load_scenario

SCENARIO_B = Path(__file__).resolve().parents[3] / "params" / "scenarios" / "scenario_b.toml"


@pytest.fixture(scope="module")
def scenario_b():
    return load_scenario(SCENARIO_B)


def _area(corners) -> float:
    x, y = np.asarray(corners).T
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))     # shoelace: > 0 counter-clockwise


def test_rectangle_corners_counter_clockwise():
    np.testing.assert_allclose(rectangle((1.0, 2.0), (2.0, 1.0), 0.0), [[2, 2.5], [0, 2.5], [0, 1.5], [2, 1.5]])
    # A quarter turn: the local corner (1, 0.5) goes to (-0.5, 1) about the centre.
    turned = rectangle((1.0, 2.0), (2.0, 1.0), math.pi / 2)
    np.testing.assert_allclose(turned, [[0.5, 3.0], [0.5, 1.0], [1.5, 1.0], [1.5, 3.0]], atol=1e-15)
    for corners in (turned, rectangle((0, 0), (0.3, 0.1), 0.7)):
        assert _area(corners) > 0
    assert _area(rectangle((0, 0), (0.3, 0.1), 0.7)) == pytest.approx(0.03)


def test_circle_is_a_closed_dotted_outline_of_the_radius():
    patch = circle(1.0, -2.0, 0.05)
    xy = patch.get_xy()
    np.testing.assert_allclose(np.hypot(xy[:, 0] - 1.0, xy[:, 1] + 2.0), 0.05, rtol=1e-12)
    assert len(xy) >= 73 and not patch.get_fill() and patch.get_linestyle() == ":"


def test_the_environment_draws_every_obstacle_its_margin_and_the_goal(scenario_b):
    fig = new_figure(6.0, 5.0)
    ax = fig.add_subplot()
    draw_environment(ax, SimpleNamespace(scenario=scenario_b))
    sc, m = scenario_b, scenario_b.margin
    filled = [p for p in ax.patches if p.get_fill()]
    dashed = [p for p in ax.patches if not p.get_fill() and p.get_linestyle() == "--"]
    assert len(filled) == len(dashed) == len(sc.obstacles) == 4
    for ob, body, margin in zip(sc.obstacles, filled, dashed):
        np.testing.assert_allclose(body.get_xy()[:4], rectangle(ob.center, ob.size, ob.angle), atol=1e-12)
        inflated = rectangle(ob.center, (ob.size[0] + 2 * m, ob.size[1] + 2 * m), ob.angle)
        np.testing.assert_allclose(margin.get_xy()[:4], inflated, atol=1e-12)
        assert body.get_facecolor()[:3] == pytest.approx(tuple(int(OBSTACLE[i:i + 2], 16) / 255 for i in (1, 3, 5)))
        assert margin.get_edgecolor()[:3] == pytest.approx(tuple(int(MARGIN[i:i + 2], 16) / 255 for i in (1, 3, 5)))
    # The tolerance circle around the goal, the goal's star and its direction arrow.
    g = sc.goal
    ring = [p for p in ax.patches if p.get_linestyle() == ":"]
    assert len(ring) == 1
    np.testing.assert_allclose(np.hypot(*(ring[0].get_xy() - g.tip_position).T), g.position_tolerance, rtol=1e-12)
    star = [line for line in ax.lines if line.get_marker() == "*"]
    assert len(star) == 1 and star[0].get_xydata().tolist() == [list(g.tip_position)]
    assert star[0].get_color() == GOAL
    (arrow,) = ax.texts
    direction = np.subtract(arrow.xy, arrow.xyann)
    assert math.atan2(direction[1], direction[0]) == pytest.approx(g.tip_angle)        # 120°
    np.testing.assert_allclose(arrow.xyann, g.tip_position)
    labels = [h.get_label() for h in ax.get_legend_handles_labels()[0]]
    assert labels == ["obstacle", "margin 2 cm", "goal (120°)"]


def test_without_a_margin_no_inflated_outline_is_drawn(scenario_b):
    ax = new_figure(4.0, 4.0).add_subplot()
    draw_environment(ax, SimpleNamespace(scenario=dataclasses.replace(scenario_b, margin=0.0)))
    assert len(ax.patches) == 4 + 1                           # the obstacles and the tolerance circle
    assert "margin" not in " ".join(ax.get_legend_handles_labels()[1])


def test_the_view_box_holds_everything_drawn(scenario_b):
    rng = np.random.default_rng(0)
    points = rng.uniform(-0.3, 0.6, (20, 5, 2))                 # (samples, bodies, xy); body 0 the satellite
    extra = [np.array([[2.2, -1.4], [2.3, -1.3]])]
    lo, hi = scene_box(SimpleNamespace(scenario=scenario_b), points, extra)
    reach = 0.5 * math.hypot(*scenario_b.robot.satellite.size)   # a turned satellite box stays inside this
    m = scenario_b.margin
    held = [points.reshape(-1, 2), points[:, 0] + reach, points[:, 0] - reach, extra[0],
            np.atleast_2d(scenario_b.goal.tip_position)]
    held += [rectangle(o.center, (o.size[0] + 2 * m, o.size[1] + 2 * m), o.angle) for o in scenario_b.obstacles]
    everything = np.concatenate(held)
    assert np.all(lo < everything.min(axis=0)) and np.all(hi > everything.max(axis=0))
    extent = everything.max(axis=0) - everything.min(axis=0)
    assert np.all(hi - lo < 1.2 * extent.max() + 0.2)            # padded, not lost in white space


def test_scene_figures_fit_the_box_and_apply_box_sets_the_view():
    # A 2 m x 1 m view in axes 6 in wide: 3 in high, plus the side panel and the label margins.
    left, right, bottom, top = SCENE_MARGINS
    fig = scene_figure((np.zeros(2), np.array([2.0, 1.0])), 6.0, 2.0)
    assert tuple(fig.get_size_inches()) == pytest.approx((6.0 + 2.0 + left + right, 3.0 + bottom + top))
    tall = scene_figure((np.zeros(2), np.array([1.0, 10.0])), 6.0, 0.0)
    flat = scene_figure((np.zeros(2), np.array([10.0, 0.1])), 6.0, 0.0)
    assert tall.get_size_inches()[1] == pytest.approx(9.0 + bottom + top)
    assert flat.get_size_inches()[1] == pytest.approx(2.5 + bottom + top)
    ax = fig.add_subplot()
    # The axes are the 6 in x 3 in the view asked for, at the margins (left, bottom).
    x0, y0, w, h = ax.get_position().bounds
    width, height = fig.get_size_inches()
    assert (x0 * width, y0 * height, w * width, h * height) == pytest.approx((left, bottom, 6.0, 3.0))
    apply_box(ax, (np.array([-1.0, 0.5]), np.array([2.0, 1.5])))
    assert ax.get_xlim() == (-1.0, 2.0) and ax.get_ylim() == (0.5, 1.5) and ax.get_aspect() == 1.0


def test_margins_in_inches_places_a_grid_of_axes_with_the_gaps_given():
    fig = new_figure(10.0, 8.0)
    axes = fig.subplots(2, 3)
    margins_in_inches(fig, left=1.0, right=0.5, bottom=0.6, top=0.4, columns=3, rows=2, column_gap=0.75,
                      row_gap=1.0)
    boxes = np.array([[a.get_position().x0 * 10.0, a.get_position().y0 * 8.0, a.get_position().width * 10.0,
                       a.get_position().height * 8.0] for a in axes.flat])
    # Three columns of (10 - 1.5 - 1.5) / 3 in and two rows of (8 - 1.0 - 1.0) / 2 in.
    assert boxes[:, 2] == pytest.approx(np.full(6, 7.0 / 3)) and boxes[:, 3] == pytest.approx(np.full(6, 3.0))
    assert boxes[:3, 0] == pytest.approx([1.0, 1.0 + 7.0 / 3 + 0.75, 1.0 + 2 * (7.0 / 3 + 0.75)])
    assert boxes[3:, 1] == pytest.approx(np.full(3, 0.6)) and boxes[:3, 1] == pytest.approx(np.full(3, 4.6))


def test_new_figure_is_an_agg_figure_that_saves_a_png_of_its_size(tmp_path):
    fig = new_figure(4.0, 3.0, dpi=50)
    assert isinstance(fig.canvas, FigureCanvasAgg)
    fig.add_subplot().plot([0, 1], [1, 0])
    fig.savefig(tmp_path / "f.png")
    with Image.open(tmp_path / "f.png") as img:
        assert img.format == "PNG" and img.size == (200, 150)


def test_png_bytes_are_what_savefig_writes(tmp_path):
    from planner.plots.scene import new_figure, png_bytes
    fig = new_figure(2.0, 1.5)
    fig.add_subplot().plot([0, 1], [1, 0])
    fig.savefig(tmp_path / "f.png", dpi=50)
    assert png_bytes(fig, 50) == (tmp_path / "f.png").read_bytes() and png_bytes(fig, 50)[:8] == b"\x89PNG\r\n\x1a\n"
