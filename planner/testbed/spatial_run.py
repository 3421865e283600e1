"""One spatial test-bed run: a planned joint trajectory of a spatial robot executed by the joint
PID controllers (:class:`~planner.testbed.controller.JointPID`, the same as the planar test bed)
on the full, unreduced (6+n)-DoF dynamics (:mod:`planner.testbed.spatial_plant`), the loops
inertia-decoupled with the nominal H*(q) (see the controller's module for why a spatial arm needs it).

Disturbances as in the planar test bed: a uniform field acceleration (the drift; it lies in the
inertial x-y plane at the disturbance's direction, as a tilted table gives it), every body's mass
and inertia off by its factor (body 0: the satellite with the links bolted to it), encoder
quantisation.  The controller knows only the nominal robot.  The executed bodies are placed by the
plant's own satellite position (drift and parameter errors break the nominal CoM reconstruction).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..io.spatial_csv import SpatialPlannedTrajectory
from ..model import Model
from ..spatial.context import start_allowed_collisions
from ..spatial.quaternion import interp_quaternions, quat_angle
from ..validity.spatial import SpatialChecker
from .controller import JointPID
from .options import Disturbance, SimulationOptions
from .plant import triple_pole_gains
from .spatial_plant import spatial_plant_dynamics, spatial_tick_integrator
from .ticks import control_reference, run_figures, run_ticks

__all__ = ["SpatialRunResult", "decoupled_gains", "spatial_bodies", "scenario_checker", "obstacle_clearance",
           "simulate_spatial_run"]


@dataclass(frozen=True)
class SpatialRunResult:
    """One executed spatial run: recorded states at the control ticks and its figures."""
    index: int
    t: np.ndarray               # (K+1,)
    states: np.ndarray          # (K+1, 13+2n): r0, ε, q, then v0, ω0 (satellite axes), dq
    torque: np.ndarray          # (K+1, n) applied (saturated) torque from each tick on
    reference_q: np.ndarray     # (K+1, n)
    tip: np.ndarray             # (K+1, 7) executed tip position and quaternion
    planned_tip: np.ndarray     # (K+1, 7) the plan's tip at the same times
    metrics: dict


def decoupled_gains(n: int, bandwidth: float):
    """(Kp, Ki, Kd) per joint of the inertia-decoupled loops: with the torque H*(q) times the PID
    output, each joint is a unit inertia, and the closed-loop poles sit at s = -bandwidth (triple)."""
    return triple_pole_gains(np.ones(n), bandwidth)


def spatial_bodies(model: Model, attitude, q, sat_position):
    """(points (K, n+1, 3), tips (K, 7)): joint origins and tip point, and the tip pose, of states
    placed by their satellite CoM position (geometry is never perturbed)."""
    e, q = np.ascontiguousarray(attitude, dtype=float), np.ascontiguousarray(q, dtype=float)
    zero = np.zeros(3)
    shift = np.asarray(sat_position, dtype=float) - model.fn["sat_position"].batch(e, q, zero)
    points = model.fn["joint_positions"].batch(e, q, zero) + shift[:, None, :]
    tip = model.fn["tip_pose"].batch(e, q, zero)
    tip[:, :3] += shift
    return points, tip


def scenario_checker(model: Model, scenario) -> SpatialChecker:
    """The planner's NumPy checker at the scenario's margin, with the allowed-collision list a plan
    computes for the same start."""
    return SpatialChecker(scenario.robot, scenario.obstacles, scenario.margin,
                          start_allowed_collisions(scenario, model))


def obstacle_clearance(checker: SpatialChecker, attitude, sat_position, points) -> np.ndarray:
    """(K,) each state's smallest distance of a link capsule to an obstacle (inf without obstacles)."""
    d = checker.distances(attitude, sat_position, points)
    kinds = [d[k].reshape(len(points), -1).min(axis=1) for k in ("obstacle", "sphere") if k in d]
    return np.min(kinds, axis=0) if kinds else np.full(len(points), np.inf)


def _planned_tip_at(planned: SpatialPlannedTrajectory, times: np.ndarray) -> np.ndarray:
    inside = np.minimum(times, planned.t[-1])
    position = np.column_stack([np.interp(inside, planned.t, planned.tip[:, k]) for k in range(3)])
    return np.column_stack([position, interp_quaternions(times, planned.t, planned.tip[:, 3:])])


def simulate_spatial_run(model: Model, scenario, planned: SpatialPlannedTrajectory, options: SimulationOptions,
                         disturbance: Disturbance, index: int = 0, plant=None, checker=None) -> SpatialRunResult:
    """Execute ``planned`` once on the plant that ``disturbance`` describes (``plant``: a ready
    :func:`spatial_tick_integrator` for it; ``checker``: a ready :func:`scenario_checker`)."""
    t_wall = time.perf_counter()
    n, robot = model.n, model.robot
    period = 1.0 / options.control_rate
    times, q_ref, dq_ref, feedforward = control_reference(model, planned, options)
    u_max = np.array([link.max_torque for link in robot.links])
    pid = JointPID(decoupled_gains(n, options.bandwidth), u_max, options, planned.q[0],
                   inertia=model.fn["reduced_inertia"])

    t_build = time.perf_counter()
    if plant is None:
        plant = spatial_tick_integrator(spatial_plant_dynamics(model, disturbance), n, period, options.substeps)
    build_s = time.perf_counter() - t_build

    x = np.concatenate([planned.sat_position[0], planned.attitude[0], planned.q[0], np.zeros(6 + n)])
    acc = np.r_[np.asarray(disturbance.drift, dtype=float), 0.0]
    states, torque, loop_s = run_ticks(plant, pid, x, slice(7, 7 + n), q_ref, dq_ref, feedforward, acc, times,
                                       index)

    attitude, q = states[:, 3:7], states[:, 7:7 + n]
    points, tip = spatial_bodies(model, attitude, q, states[:, :3])
    planned_tip = _planned_tip_at(planned, times)
    checker = checker or scenario_checker(model, scenario)
    clearance = obstacle_clearance(checker, attitude, states[:, :3], points)
    valid = bool(np.all(checker.valid_states(attitude, states[:, :3], points, q)))
    metrics = _metrics(scenario, planned, disturbance, states, tip, planned_tip, clearance, q_ref,
                       pid.saturated_ticks / len(times))
    metrics["valid"] = valid
    metrics.update(index=int(index), plant_build_s=build_s, loop_s=loop_s, wall_time_s=time.perf_counter() - t_wall)
    return SpatialRunResult(index=int(index), t=times, states=states, torque=torque, reference_q=q_ref, tip=tip,
                            planned_tip=planned_tip, metrics=metrics)


def _metrics(scenario, planned, disturbance, states, tip, planned_tip, clearance, q_ref, saturated_fraction) -> dict:
    n, goal = q_ref.shape[1], scenario.goal
    start = np.asarray(scenario.start.sat_quat, float)
    final_tip, final_att = tip[-1], states[-1, 3:7]
    plan_tip, plan_att = planned.tip[-1], planned.attitude[-1]
    tilt = float(quat_angle(start, final_att))
    position_error = math.hypot(*(final_tip[:3] - np.asarray(goal.tip_position)))
    angle_error = float(quat_angle(np.asarray(goal.tip_quat, float), final_tip[3:]))
    joint_error = states[:, 7:7 + n] - q_ref
    return {
        "final": {"tip_position_m": final_tip[:3].tolist(), "tip_quat": final_tip[3:].tolist(),
                  "sat_quat": final_att.tolist(), "sat_position_m": states[-1, :3].tolist(),
                  "sat_tilt_rad": tilt},
        "goal_error": {"tip_position_m": position_error,
                       "tip_dx_m": float(final_tip[0] - goal.tip_position[0]),
                       "tip_dy_m": float(final_tip[1] - goal.tip_position[1]),
                       "tip_dz_m": float(final_tip[2] - goal.tip_position[2]),
                       "tip_angle_rad": angle_error,
                       "sat_tilt_in_range": bool(tilt <= goal.satellite_max_tilt),
                       "within_tolerance": bool(position_error <= goal.position_tolerance
                                                and angle_error <= goal.angle_tolerance
                                                and tilt <= goal.satellite_max_tilt)},
        "reference_error": {"tip_position_m": math.hypot(*(final_tip[:3] - plan_tip[:3])),
                            "tip_angle_rad": float(quat_angle(plan_tip[3:], final_tip[3:])),
                            "sat_attitude_rad": float(quat_angle(plan_att, final_att)),
                            "max_tip_deviation_m": float(np.linalg.norm(tip[:, :3] - planned_tip[:, :3], axis=1).max()),
                            "max_tip_angle_deviation_rad": float(quat_angle(planned_tip[:, 3:], tip[:, 3:]).max())},
        **run_figures(clearance, scenario.margin, joint_error, saturated_fraction, [*disturbance.drift, 0.0],
                      disturbance),
    }

