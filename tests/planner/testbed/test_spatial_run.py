"""The spatial test bed (planner.testbed.spatial_run, spacerrt simulate on a spatial scenario).

Physics on a synthetic smooth joint trajectory of the Panda (spatial-handle's start, a straight
joint-space move timed like a plan, 10 s): the ideal run reproduces the plan, the full plant
conserves momentum and the system CoM, drift adds exactly ½ a t² and leaves everything else
alone, a plant with parameter errors conserves its own momentum (not the nominal robot's), and
the loops stay stable with the inertia decoupling.  The command line: the output files, and a
spatial trajectory file that is not one is refused before anything is written.
"""
from __future__ import annotations

import csv
import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest
from cli_helpers import refused
from timed_moves import spatial_move

from modelgen.spatial import build_spatial_functions, full_forward_dynamics_function
from planner.cli import main
from planner.io.spatial_csv import SpatialPlannedTrajectory, read_spatial_csv, write_spatial_csv
from planner.spatial.quaternion import quat_angle
from planner.testbed.options import SimulationOptions, draw_disturbance, run_generator
from planner.testbed.spatial_plant import perturbed_robot, spatial_plant_dynamics
from planner.testbed.spatial_run import simulate_spatial_run

REPO = Path(__file__).resolve().parents[3]
HANDLE = REPO / "params/scenarios/spatial_handle.toml"
IDEAL = dict(drift=0.0, mass_error_percent=0.0, inertia_error_percent=0.0, encoder_resolution=0.0)
DURATION = 10.0
pytestmark = pytest.mark.usefixtures("repository_models")


@pytest.fixture(scope="module")
def setup():
    move = np.array([0.25, 0.2, -0.2, 0.25, 0.3, -0.2, 0.3])      # every joint, about 15 deg
    scenario, model, _, traj = spatial_move(HANDLE, move, 8, DURATION, 100.0)
    return scenario, model, traj, SpatialPlannedTrajectory.from_trajectory(traj)


def run(setup, index=1, seed=1, **options):
    scenario, model, _, planned = setup
    opts = SimulationOptions(**{**IDEAL, **options})
    return simulate_spatial_run(model, scenario, planned, opts,
                                draw_disturbance(model.robot, opts, run_generator(seed, index)), index)


@pytest.fixture(scope="module")
def ideal(setup):
    return run(setup, feedforward=True)


def test_ideal_run_reproduces_the_plan(setup, ideal):
    r = ideal.metrics["reference_error"]
    assert r["max_tip_deviation_m"] < 1e-4 and r["tip_position_m"] < 1e-5, r
    assert r["tip_angle_rad"] < 1e-4 and r["sat_attitude_rad"] < 1e-4, r
    assert ideal.metrics["tracking"]["max_joint_error_rad"] < 1e-3
    assert ideal.metrics["tracking"]["saturated_fraction"] == 0.0
    np.testing.assert_allclose(ideal.tip[0], setup[3].tip[0], atol=1e-12)
    assert len(ideal.t) == round(DURATION * 100) + 1
    # The satellite did turn (a plan's attitude change, reproduced): not a vacuous match.
    assert quat_angle(setup[3].attitude[0], setup[3].attitude[-1]) > 1e-3


def test_pid_alone_tracks_within_a_milliradian_with_the_inertia_decoupling(setup):
    r = run(setup)
    assert r.metrics["tracking"]["max_joint_error_rad"] < 1e-3
    assert r.metrics["reference_error"]["tip_position_m"] < 1e-3


def test_full_plant_conserves_momentum_and_the_system_com(setup, ideal):
    _, model, traj, _ = setup
    n = model.n
    Q, dQ = np.ascontiguousarray(ideal.states[:, :7 + n]), np.ascontiguousarray(ideal.states[:, 7 + n:])
    momentum = model.fn["full_momentum"].batch(Q, dQ)
    scale = float(np.abs(traj.dq).max()) * sum(link.body.mass for link in model.robot.links)
    assert np.abs(momentum).max() < 1e-10 * scale
    com = model.fn["full_com"].batch(Q)
    assert np.abs(com - com[0]).max() < 1e-10
    assert np.abs(dQ[:, 6:]).max() > 0.02       # it did move


def test_drift_moves_everything_by_half_a_t_squared_and_changes_nothing_else(setup, ideal):
    drift = 4e-4
    r = run(setup, feedforward=True, drift=drift, drift_direction_deg=135.0)
    a = drift * np.array([math.cos(math.radians(135)), math.sin(math.radians(135)), 0.0])
    shift = 0.5 * (r.t - r.t[0])[:, None] ** 2 * a
    n = setup[1].n
    np.testing.assert_allclose(r.states[:, :3] - ideal.states[:, :3], shift, atol=1e-9)
    np.testing.assert_allclose(r.states[:, 3:7 + n], ideal.states[:, 3:7 + n], atol=1e-9)
    np.testing.assert_allclose(r.tip[:, :3] - ideal.tip[:, :3], shift, atol=1e-9)
    assert r.metrics["goal_error"]["tip_position_m"] > 0.5 * np.linalg.norm(shift[-1])


def test_a_plant_with_parameter_errors_conserves_its_own_momentum(setup):
    scenario, model, traj, _ = setup
    r = run(setup, mass_error_percent=5.0, inertia_error_percent=10.0)
    d = r.metrics["disturbance"]
    assert max(abs(f - 1) for f in d["mass_factors"]) > 0.01
    n = model.n
    disturbance = draw_disturbance(model.robot, SimulationOptions(**{**IDEAL, "mass_error_percent": 5.0,
                                                                     "inertia_error_percent": 10.0}),
                                   run_generator(1, 1))
    plant_robot = perturbed_robot(model.robot, disturbance)
    momentum_fn = next(f for f in build_spatial_functions(plant_robot) if f.name().endswith("_full_momentum"))
    Q, dQ = r.states[::50, :7 + n], r.states[::50, 7 + n:]
    own = np.array([np.asarray(momentum_fn(Qk, dQk)).ravel() for Qk, dQk in zip(Q, dQ)])
    nominal = model.fn["full_momentum"].batch(np.ascontiguousarray(Q), np.ascontiguousarray(dQ))
    scale = float(np.abs(traj.dq).max()) * sum(link.body.mass for link in model.robot.links)
    assert np.abs(own).max() < 1e-10 * scale
    assert np.abs(nominal).max() > 1e3 * np.abs(own).max()
    # The executed motion differs from the nominal plant's, reproducibly.
    again = run(setup, mass_error_percent=5.0, inertia_error_percent=10.0)
    assert np.array_equal(again.states, r.states)
    assert r.metrics["reference_error"]["sat_attitude_rad"] > 1e-6


def test_unperturbed_rebuild_is_the_nominal_plant(setup):
    _, model, _, _ = setup
    ones = draw_disturbance(model.robot, SimulationOptions(**IDEAL), run_generator(0, 0))
    assert ones.nominal_parameters and perturbed_robot(model.robot, ones) == model.robot
    rebuilt, nominal = full_forward_dynamics_function(model.robot), spatial_plant_dynamics(model, ones)
    rng = np.random.default_rng(0)
    for _ in range(5):
        Q = rng.normal(size=7 + model.n)
        Q[3:7] /= np.linalg.norm(Q[3:7])
        args = (Q, rng.normal(size=6 + model.n), rng.normal(size=model.n), rng.normal(size=3))
        np.testing.assert_allclose(rebuilt(*args).full(), nominal(*args).full(), rtol=1e-12, atol=1e-12)


def test_spatial_simulate_writes_its_files(setup, tmp_path, monkeypatch, capsys):
    scenario, model, traj, _ = setup
    monkeypatch.chdir(tmp_path)
    write_spatial_csv(traj, tmp_path / "trajectory.csv")
    assert read_spatial_csv(tmp_path / "trajectory.csv", model.n).q.shape == traj.q.shape
    code = main(["simulate", str(HANDLE), str(tmp_path / "trajectory.csv"), "--runs", "2", "--workers", "1",
                 "--out", str(tmp_path / "sim")])
    out, _ = capsys.readouterr()
    assert code == 0 and "spatial test-bed runs" in out
    assert sorted(p.name for p in (tmp_path / "sim").iterdir()) == ["deviations.png", "runs.csv", "simulation.json",
                                                                    "table.md"]
    report = json.loads((tmp_path / "sim" / "simulation.json").read_text())
    assert report["kind"] == "spatial" and [m["index"] for m in report["per_run"]] == [1, 2]
    with open(tmp_path / "sim" / "runs.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 2 and "drift_z_m_s2" in rows[0]
    # The drift of the default disturbances dominates the error to the plan: ½ a t² over the 10 s.
    assert float(rows[0]["reference_tip_position_error_m"]) == pytest.approx(report["drift_displacement_at_end_m"],
                                                                         rel=0.2)
    # Its own earlier result is replaced (the plot's name is on the command's list).
    assert main(["simulate", str(HANDLE), str(tmp_path / "trajectory.csv"), "--runs", "1", "--workers", "1",
                 "--out", str(tmp_path / "sim"), "--no-plots"]) == 0
    assert sorted(p.name for p in (tmp_path / "sim").iterdir()) == ["runs.csv", "simulation.json", "table.md"]


@pytest.mark.parametrize("edit, key", [
    (lambda rows: rows[1].__setitem__(1, "0.5"), "columns sat_qw..sat_qz"),
    (lambda rows: rows[3].__setitem__(18, "0.5"), "line 4, columns tip_qw..tip_qz"),
    (lambda rows: rows[1].__setitem__(8, "0.3"), "planned for another scenario"),
    (lambda rows: [r.pop(14) for r in rows], "7 joint columns q1..q7"),
], ids=["not a unit quaternion", "tip quaternion", "another start", "joint count"])
def test_a_bad_spatial_trajectory_is_refused(setup, tmp_path, monkeypatch, capsys, edit, key):
    _, model, traj, _ = setup
    monkeypatch.chdir(tmp_path)
    path = tmp_path / "trajectory.csv"
    write_spatial_csv(dataclasses.replace(traj, t=traj.t[:50], attitude=traj.attitude[:50], q=traj.q[:50],
                                          sat_position=traj.sat_position[:50], tip=traj.tip[:50]), path)
    with open(path) as fh:
        rows = list(csv.reader(fh))
    edit(rows)
    with open(path, "w", newline="") as fh:
        csv.writer(fh).writerows(rows)
    refused(capsys, ["simulate", HANDLE, path], str(path), key)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["trajectory.csv"]


def test_the_reader_makes_quaternions_sign_continuous(setup, tmp_path):
    _, model, traj, _ = setup
    path = tmp_path / "trajectory.csv"
    write_spatial_csv(traj, path)
    with open(path) as fh:
        rows = list(csv.reader(fh))
    for k in list(range(1, 5)) + list(range(18, 22)):      # row 10's satellite and tip quaternions, negated
        rows[10][k] = repr(-float(rows[10][k]))
    with open(path, "w", newline="") as fh:
        csv.writer(fh).writerows(rows)
    planned = read_spatial_csv(path, model.n)
    np.testing.assert_allclose(planned.attitude, traj.attitude, atol=1e-9)
    np.testing.assert_allclose(planned.tip[:, 3:], traj.tip[:, 3:], atol=1e-9)


def test_perturbed_robot_scales_each_body_by_its_factors(setup):
    robot = setup[1].robot
    d = draw_disturbance(robot, SimulationOptions(), run_generator(4, 2))
    plant = perturbed_robot(robot, d)
    assert plant.satellite.mass == pytest.approx(robot.satellite.mass * d.mass_factors[0])
    assert plant.satellite.base.mass == pytest.approx(robot.satellite.base.mass * d.mass_factors[0])
    np.testing.assert_allclose(plant.satellite.inertia, np.asarray(robot.satellite.inertia) * d.inertia_factors[0])
    for k, (a, b) in enumerate(zip(robot.links, plant.links), start=1):
        assert b.body.mass == pytest.approx(a.body.mass * d.mass_factors[k])
        np.testing.assert_allclose(b.body.inertia, np.asarray(a.body.inertia) * d.inertia_factors[k])
        assert b.body.com == a.body.com and b.joint_limits == a.joint_limits
    assert len({round(f, 12) for f in d.mass_factors}) == len(d.mass_factors)     # every body its own factor


def test_decoupled_anti_windup_holds_the_integrals_while_a_torque_saturates():
    from planner.testbed.controller import JointPID
    options = SimulationOptions(**IDEAL)
    inertia = np.array([[2.0, 1.0], [1.0, 2.0]])
    pid = JointPID((np.full(2, 300.0), np.full(2, 1000.0), np.full(2, 30.0)), [1.0, 100.0], options, np.zeros(2),
                   inertia=lambda q: inertia)
    u = pid.torque(np.zeros(2), np.array([0.1, 0.1]), np.zeros(2), np.zeros(2))
    assert u[0] == 1.0 and u[1] < 100.0                     # joint 1 saturates, joint 2 does not
    np.testing.assert_array_equal(pid.integral, [0.0, 0.0])  # both held: the loops are coupled through H
    u = pid.torque(np.zeros(2), np.array([1e-4, 1e-4]), np.zeros(2), np.zeros(2))
    assert not np.any(np.abs(u) >= [1.0, 100.0]) and np.all(pid.integral > 0)   # unsaturated: both integrate
