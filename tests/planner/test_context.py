"""planner.context.PlanningContext on Scenario A: the fixed CoM puts the satellite at the origin at
the start, the margins of its checkers and validators (the scenario's; the search's extra margin,
cut to 90 % of the room the start leaves; the smoothing's), its pass-through properties and path
errors, the tolerance test at its boundary, and the invalid start, refused with a message naming
the file, the key, the margin and the link that touches.

The start's room is worked out independently of the checkers: an obstacle inflated by m per side
(a square in its own frame) first meets a segment at m = the smallest L∞ distance from the segment
to the obstacle, minimised along each link and each edge of the satellite box."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from modelgen.spec import SpecError
from planner.context import SEARCH_EXTRA_MARGIN, SMOOTHING_EXTRA_MARGIN, InvalidStartError, PlanningContext
from planner.kinematics import TipErrors
from planner.model import load_model
from planner.scenario import Start, load_scenario

SCENARIO_A = Path(__file__).resolve().parents[2] / "params" / "scenarios" / "scenario_a.toml"
BISECTION = SEARCH_EXTRA_MARGIN / 2 ** 12       # the width _start_slack's 12 halvings leave


@pytest.fixture(scope="module")
def setup():
    scenario = load_scenario(SCENARIO_A)
    return scenario, load_model(scenario.robot.path)


def start_room(scenario, model, com) -> dict[str, float]:
    """{body: the inflation at which the (single) obstacle first touches it} at the start."""
    (ob,) = scenario.obstacles
    c, s, half = np.cos(ob.angle), np.sin(ob.angle), np.array(ob.size) / 2

    def linf(p):
        d = p - np.array(ob.center)
        return max(abs(c * d[0] + s * d[1]) - half[0], abs(-s * d[0] + c * d[1]) - half[1])

    def along(a, b):
        return minimize_scalar(lambda t: linf(a + t * (b - a)), bounds=(0, 1), method="bounded",
                               options={"xatol": 1e-12}).fun

    sat, q = scenario.start.sat_angle, np.array(scenario.start.joints)
    pts = model.joint_positions(sat, q, com)
    room = {f"link {i}": along(pts[i], pts[i + 1]) for i in range(1, len(pts) - 1)}
    r = np.array([[np.cos(sat), -np.sin(sat)], [np.sin(sat), np.cos(sat)]])
    corners = [pts[0] + r @ (np.array(k) * scenario.robot.satellite.size / 2) for k in
               ((1, 1), (-1, 1), (-1, -1), (1, -1))]
    room["satellite"] = min(along(corners[i], corners[(i + 1) % 4]) for i in range(4))
    return room


def test_context_of_scenario_a_fixes_the_com_and_passes_the_scenario_through(setup):
    scenario, model = setup
    ctx = PlanningContext.build(scenario, model)
    # The inertial origin is the satellite CoM at the start.
    np.testing.assert_allclose(model.sat_position(ctx.sat0, ctx.start_q, ctx.com), [0.0, 0.0], atol=1e-15)
    assert ctx.start_q.tolist() == list(scenario.start.joints) and ctx.sat0 == scenario.start.sat_angle
    assert ctx.goal is scenario.goal and ctx.settings is scenario.settings
    assert ctx.reference.margin == ctx.checker.margin == scenario.margin
    assert ctx.validator.checker is ctx.checker and ctx.search_validator.checker is ctx.search_checker
    assert ctx.smoothing_validator.checker.margin == pytest.approx(scenario.margin + SMOOTHING_EXTRA_MARGIN,
                                                                   abs=1e-15)
    assert ctx.validator.resolution == scenario.settings.edge_resolution


def test_search_margin_keeps_ninety_percent_of_the_room_the_start_leaves(setup):
    scenario, model = setup
    ctx = PlanningContext.build(scenario, model)
    room = min(start_room(scenario, model, ctx.com).values()) - scenario.margin
    assert 0 < room < SEARCH_EXTRA_MARGIN          # Scenario A's start is close: the extra margin is cut
    extra = ctx.search_reference.margin - scenario.margin
    assert 0.9 * (room - BISECTION) <= extra <= 0.9 * room
    assert ctx.search_checker.margin == ctx.search_reference.margin


def test_search_margin_is_the_full_extra_where_the_start_allows_it(setup):
    scenario, model = setup
    com = PlanningContext.build(scenario, model).com
    roomy = dataclasses.replace(scenario, margin=min(start_room(scenario, model, com).values()) - 0.01)
    ctx = PlanningContext.build(roomy, model)
    assert ctx.search_reference.margin == roomy.margin + SEARCH_EXTRA_MARGIN


def test_an_invalid_start_names_file_key_margin_and_the_touching_link(setup):
    scenario, model = setup
    com = PlanningContext.build(scenario, model).com
    room = start_room(scenario, model, com)
    assert min(room, key=room.get) == "link 3" and sorted(room.values())[1] > room["link 3"] + 0.002
    tight = dataclasses.replace(scenario, margin=room["link 3"] + 0.001)    # only link 3 is in reach
    with pytest.raises(InvalidStartError) as info:
        PlanningContext.build(tight, model)
    error = info.value
    assert isinstance(error, SpecError) and error.key == "start.joints_deg" and error.path == str(SCENARIO_A)
    assert str(error) == (f"{SCENARIO_A}: key 'start.joints_deg': a collision-free start configuration within the "
                          f"margin ({tight.margin:g} m): link 3 touches obstacles[0] (inflated by the margin)")


def test_satellite_angles_and_path_errors_start_from_the_start_angle(setup):
    scenario, model = setup
    turned = dataclasses.replace(scenario, start=Start(sat_angle=0.05, joints=scenario.start.joints))
    ctx = PlanningContext.build(turned, model)
    q0 = ctx.start_q
    path = np.array([q0, q0 + [0.2, -0.1, 0.3], q0])            # out and back: the angle returns
    angles = ctx.satellite_angles(path)
    assert angles[0] == 0.05 and angles[1] != 0.05 and angles[2] == pytest.approx(0.05, abs=1e-14)
    errors = ctx.path_errors(path)
    assert errors == ctx.tip_errors(angles[-1], path[-1])
    assert errors.final_satellite_angle_rad == angles[-1]


def test_within_tolerance_includes_its_boundary(setup):
    scenario, model = setup
    ctx = PlanningContext.build(scenario, model)
    pos, ang = scenario.goal.position_tolerance, scenario.goal.angle_tolerance
    assert ctx.within_tolerance(TipErrors(pos, ang, 0.0))
    assert not ctx.within_tolerance(TipErrors(np.nextafter(pos, 1.0), ang, 0.0))
    assert not ctx.within_tolerance(TipErrors(pos, np.nextafter(ang, 4.0), 0.0))
