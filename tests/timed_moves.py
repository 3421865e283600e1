"""A scenario's start and straight joint moves from it timed like a plan, for the tests that need a
model at a scenario's start or a plan-like trajectory without planning.

:func:`planar_start` and :func:`spatial_start` load a scenario, its robot's model and the system
CoM at the start; :func:`planar_move` and :func:`spatial_move` time a straight joint move from the
start through evenly spaced points (a clamped spline, as a plan's delivered path is timed).
:func:`initial_full_state` is the planar full-equations state at a trajectory's first sample, at rest.
:func:`spatial_stand_in` stands in for a spatial plan's result (what the figures read).
"""
from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from planner.model import load_model
from planner.path.timing import time_parametrise
from planner.scenario import load_scenario
from planner.scenario_spatial import load_spatial_scenario
from planner.spatial.timing import time_parametrise_spatial

__all__ = ["SCENARIOS", "SCENARIO_A", "SPATIAL_HANDLE", "SPATIAL_HINGE", "planar_start", "planar_move",
           "initial_full_state", "spatial_start", "spatial_move", "spatial_stand_in"]

SCENARIOS = Path(__file__).resolve().parents[1] / "params" / "scenarios"
SCENARIO_A = SCENARIOS / "scenario_a.toml"
SPATIAL_HANDLE = SCENARIOS / "spatial_handle.toml"
SPATIAL_HINGE = SCENARIOS / "spatial_hinge.toml"


def planar_start(path=SCENARIO_A):
    """(scenario, model, start joints, system CoM at the start) of a planar scenario (Scenario A)."""
    scenario = load_scenario(path)
    model = load_model(scenario.robot.path)
    q0 = np.array(scenario.start.joints)
    return scenario, model, q0, model.system_com(scenario.start.sat_angle, q0)


def planar_move(move, count, duration, rate, path=SCENARIO_A):
    """(scenario, model, com, trajectory): the straight joint move from the start to start + ``move``
    through ``count`` points, timed over ``duration`` s at ``rate`` Hz from the start's satellite angle."""
    scenario, model, q0, com = planar_start(path)
    points = np.linspace(q0, q0 + np.asarray(move), count)
    return scenario, model, com, time_parametrise(model, com, scenario.start.sat_angle, points, duration, rate)


def initial_full_state(traj, n):
    """The full equations' state at the trajectory's first sample: satellite position and angle,
    the n joints, every velocity zero."""
    return np.concatenate([traj.sat_position[0], [traj.sat_angle[0]], traj.q[0], np.zeros(n + 3)])


def spatial_start(path):
    """(scenario, model, start attitude e0, start joints q0, system CoM at the start) of a spatial scenario."""
    scenario = load_spatial_scenario(path)
    model = load_model(scenario.robot.path)
    e0, q0 = np.asarray(scenario.start.sat_quat, float), np.asarray(scenario.start.joints, float)
    return scenario, model, e0, q0, model.fn["system_com"](e0, q0)


def spatial_move(path, move, count, duration, rate):
    """(scenario, model, com, trajectory): the straight joint move from the spatial scenario's start to
    start + ``move`` through ``count`` points, timed over ``duration`` s at ``rate`` Hz."""
    scenario, model, e0, q0, com = spatial_start(path)
    points = np.linspace(q0, q0 + np.asarray(move), count)
    return scenario, model, com, time_parametrise_spatial(model, com, e0, points, duration, rate)


def spatial_stand_in(path=SPATIAL_HANDLE):
    """A stand-in for a spatial plan's result: the scenario's robot on a straight timed joint move
    of 0.3 rad per joint (4 points, 2 s at 5 Hz: 11 samples), a proper status and small final errors."""
    from planner.report import PlanStatus
    from planner.spatial.context import SpatialTipErrors

    scenario, model, com, traj = spatial_move(path, 0.3, 4, 2.0, 5.0)
    report = SimpleNamespace(scenario=scenario.name, planner="birrt-pvm", seed=2, status=PlanStatus.PROPER,
                             final=SpatialTipErrors(0.001, math.radians(0.5), math.radians(1.25)))
    return SimpleNamespace(scenario=scenario, model=model, context=SimpleNamespace(com=com), trajectory=traj,
                           report=report)
