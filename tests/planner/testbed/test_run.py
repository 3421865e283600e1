"""The simulated air-bearing test bed (planner.testbed, spacerrt simulate).

Physics on a synthetic smooth joint trajectory (Scenario A's start, a straight joint-space move
timed like a plan, 10 s): the ideal PID run tracks the plan, drift adds exactly ½ a t², the full
plant conserves momentum, the tick integrator agrees with an adaptive one, parameter errors
change the outcome reproducibly.  The command line: the output files, parallel runs equal
serial ones, and bad input exits 2 without an output folder.
"""
from __future__ import annotations

import csv
import dataclasses
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from timed_moves import planar_move

from planner.cli import main
from planner.io.trajectory_csv import PlannedTrajectory, write_csv
from planner.io.trajectory_csv import read_csv as read_trajectory_csv
from planner.testbed.options import ENCODER_16BIT, SimulationOptions, draw_disturbance, run_generator
from planner.testbed.plant import plant_dynamics, tick_integrator
from planner.testbed.run import simulate_run

REPO = Path(__file__).resolve().parents[3]
SCENARIO_A = REPO / "params/scenarios/scenario_a.toml"
IDEAL = dict(drift=0.0, mass_error_percent=0.0, inertia_error_percent=0.0, encoder_resolution=0.0)
DURATION = 10.0


@pytest.fixture(scope="module")
def setup():
    # A straight joint-space move, timed like a plan (clamped spline, 100 Hz samples), collision-free throughout.
    scenario, model, _, traj = planar_move([0.3, 0.3, -0.3], 8, DURATION, 100.0)
    return scenario, model, traj, PlannedTrajectory.from_trajectory(traj)


def run(setup, index=1, seed=1, **options):
    scenario, model, _, planned = setup
    opts = SimulationOptions(**{**IDEAL, **options})
    return simulate_run(model, scenario, planned, opts, draw_disturbance(model.robot, opts, run_generator(seed, index)),
                        index)


@pytest.fixture(scope="module")
def ideal(setup):
    return run(setup)


def test_ideal_run_tracks_the_planned_final_tip_within_a_millimetre(setup, ideal):
    r = ideal.metrics["reference_error"]
    assert r["tip_position_m"] < 1e-3, r
    assert abs(r["tip_angle_rad"]) < 1e-3 and abs(r["sat_angle_rad"]) < 1e-3, r
    assert ideal.metrics["tracking"]["max_joint_error_rad"] < 0.01
    assert ideal.metrics["valid"] and not ideal.metrics["collision"]
    assert ideal.metrics["min_clearance_m"] >= setup[0].margin
    # The executed tip is the plan's at the start (the plant starts at rest on the first row).
    np.testing.assert_allclose(ideal.tip[0], setup[3].tip[0], atol=1e-12)
    assert len(ideal.t) == round(DURATION * 100) + 1


def test_feedforward_tracks_closer_than_pid_alone(setup, ideal):
    ff = run(setup, feedforward=True)
    assert ff.metrics["tracking"]["max_joint_error_rad"] < 0.5 * ideal.metrics["tracking"]["max_joint_error_rad"]


def test_drift_error_grows_with_drift_and_is_exactly_half_a_t_squared(setup, ideal):
    errors, finals = [], []
    for drift in (0.0, 1e-4, 4e-4):
        r = ideal if drift == 0 else run(setup, drift=drift, drift_direction_deg=135.0)
        errors.append(r.metrics["reference_error"]["tip_position_m"])
        finals.append(r.tip[-1])
    assert errors[0] < errors[1] < errors[2]
    # A uniform field moves the whole system and leaves the motion relative to it alone
    # (the equivalence principle; the joint controller sees only joint angles).
    direction = np.array([math.cos(math.radians(135)), math.sin(math.radians(135))])
    for drift, final in zip((1e-4, 4e-4), finals[1:]):
        np.testing.assert_allclose(final[:2] - finals[0][:2], 0.5 * drift * DURATION ** 2 * direction, atol=1e-9)
        assert abs(final[2] - finals[0][2]) < 1e-9


def test_full_plant_conserves_momentum_and_the_system_com(setup, ideal):
    _, model, traj, _ = setup
    n = model.n
    Q, dQ = ideal.states[:, :n + 3], ideal.states[:, n + 3:]
    momentum = model.fn["full_momentum"].batch(Q, dQ)
    scale = float(np.abs(traj.dq).max()) * sum(l.mass * l.length ** 2 for l in model.robot.links)
    assert np.abs(momentum).max() < 1e-9 * scale
    com = model.fn["full_com"].batch(Q)
    assert np.abs(com - com[0]).max() < 1e-10
    assert np.abs(dQ[:, 3:]).max() > 0.04       # it did move


def test_tick_integrator_agrees_with_an_adaptive_integrator(setup, ideal):
    """The CasADi RK4 ticks against DOP853 on the compiled C plant, the same held torques."""
    _, model, _, _ = setup
    n, size = model.n, model.n + 3
    fd, acc = model.fn["full_forward_dynamics"], np.array([3e-4, -2e-4])
    tick = tick_integrator(plant_dynamics(model, draw_disturbance(model.robot, SimulationOptions(**IDEAL),
                                                                  run_generator(0, 0))), n, 0.01, 2)
    x = x_ref = ideal.states[0]
    for k in range(0, 300):      # the first 3 s, where the joints accelerate
        u = ideal.torque[k]
        x = tick(x, u, acc).full().ravel()
        sol = solve_ivp(lambda t, y: np.concatenate([y[size:], fd(y[:size], y[size:], u, acc)]), (0.0, 0.01),
                        x_ref, method="DOP853", rtol=1e-12, atol=1e-12)
        x_ref = sol.y[:, -1]
    assert np.abs(x - x_ref).max() < 1e-9


def test_unperturbed_rederivation_is_the_nominal_plant(setup):
    _, model, _, _ = setup
    options = SimulationOptions(**{**IDEAL, "mass_error_percent": 1e-9})   # forces the derivation path
    d = draw_disturbance(model.robot, options, run_generator(0, 0))
    assert not d.nominal_parameters
    derived, nominal = plant_dynamics(model, d), model.casadi("full_forward_dynamics")
    rng = np.random.default_rng(0)
    for _ in range(5):
        args = (rng.normal(size=model.n + 3), rng.normal(size=model.n + 3), rng.normal(size=model.n),
                rng.normal(size=2))
        np.testing.assert_allclose(derived(*args).full(), nominal(*args).full(), rtol=1e-7, atol=1e-9)


def test_disturbance_draws(setup):
    robot = setup[1].robot
    a = draw_disturbance(robot, SimulationOptions(mass_error_percent=5, inertia_error_percent=10,
                                                  drift_direction_deg=None), run_generator(7, 3))
    b = draw_disturbance(robot, SimulationOptions(mass_error_percent=10, inertia_error_percent=20,
                                                  drift_direction_deg=None), run_generator(7, 3))
    assert all(abs(f - 1) <= 0.05 for f in a.mass_factors) and all(abs(f - 1) <= 0.10 for f in a.inertia_factors)
    # The same draws whatever the percentages: twice the percentage, twice the deviation.
    np.testing.assert_allclose(np.array(b.mass_factors) - 1, 2 * (np.array(a.mass_factors) - 1))
    assert a.drift == b.drift and math.hypot(*a.drift) == pytest.approx(1e-4)
    c = draw_disturbance(robot, SimulationOptions(drift_direction_deg=None), run_generator(7, 4))
    assert c.drift != a.drift
    fixed = draw_disturbance(robot, SimulationOptions(drift=2e-4), run_generator(7, 3))
    np.testing.assert_allclose(fixed.drift, 2e-4 * np.array([-1, 1]) / math.sqrt(2), rtol=1e-12)


def perturbed_robot(robot, disturbance):
    """The plant's robot file: masses and inertias scaled, geometry unchanged (re-derived by
    modelgen, an independent statement of the plant the test bed evaluates from parameters)."""
    mf, jf = disturbance.mass_factors, disturbance.inertia_factors
    sat = dataclasses.replace(robot.satellite, mass=robot.satellite.mass * mf[0],
                              inertia=robot.satellite.inertia * jf[0])
    links = tuple(dataclasses.replace(link, mass=link.mass * mf[i + 1], inertia=link.inertia * jf[i + 1])
                  for i, link in enumerate(robot.links))
    return dataclasses.replace(robot, satellite=sat, links=links, sha256="perturbed")


def test_the_plant_with_parameter_errors_is_the_rederived_robot(setup):
    """The generated function with masses and inertias as inputs equals the full dynamics derived
    (SymPy, folded parameters) for the perturbed robot file."""
    from modelgen.derive import build_functions
    model = setup[1]
    d = draw_disturbance(model.robot, SimulationOptions(drift_direction_deg=None), run_generator(11, 2))
    plant = plant_dynamics(model, d)
    folded = next(f for f in build_functions(perturbed_robot(model.robot, d))
                  if f.name().endswith("_full_forward_dynamics"))
    rng = np.random.default_rng(4)
    n = model.n
    worst = 0.0
    for _ in range(50):
        Q, dQ = rng.uniform(-1, 1, n + 3), rng.uniform(-0.5, 0.5, n + 3)
        u, acc = rng.uniform(-1, 1, n), rng.uniform(-1e-3, 1e-3, 2)
        a = np.asarray(plant(Q, dQ, u, acc)).ravel()
        b = np.asarray(folded(Q, dQ, u, acc)).ravel()
        worst = max(worst, float(np.abs(a - b).max() / np.abs(b).max()))
    print(f"parametric plant vs re-derived perturbed robot: {worst:.2e} relative")
    assert worst < 1e-10


def test_mass_errors_change_the_outcome_and_the_same_seed_reproduces_it(setup, ideal):
    errors = dict(mass_error_percent=5.0, inertia_error_percent=10.0)
    first, again, other = run(setup, 1, 3, **errors), run(setup, 1, 3, **errors), run(setup, 2, 3, **errors)
    key = lambda r: r.metrics["reference_error"]["tip_position_m"]
    assert key(first) == key(again)
    np.testing.assert_array_equal(first.states, again.states)
    assert abs(key(first) - key(other)) > 1e-6 and abs(key(first) - key(ideal)) > 1e-5
    assert first.metrics["disturbance"]["mass_factors"] != other.metrics["disturbance"]["mass_factors"]
    # The perturbed plant conserves its own momentum.
    from modelgen.derive import build_functions
    d = draw_disturbance(setup[1].robot, SimulationOptions(**{**IDEAL, **errors}), run_generator(3, 1))
    robot = perturbed_robot(setup[1].robot, d)
    momentum = next(f for f in build_functions(robot) if f.name().endswith("_full_momentum"))
    n = robot.n
    worst = max(float(np.abs(momentum(s[:n + 3], s[n + 3:]).full()).max()) for s in first.states[::50])
    assert worst < 1e-10


def test_encoder_quantisation_leaves_a_bounded_final_joint_error(setup, ideal):
    coarse = run(setup, encoder_resolution=2 * math.pi / 4096)
    final = np.array(coarse.metrics["tracking"]["final_joint_error_rad"])
    assert np.all(final <= 3 * 2 * math.pi / 4096)
    assert coarse.metrics["reference_error"]["tip_position_m"] != ideal.metrics["reference_error"]["tip_position_m"]
    assert SimulationOptions().encoder_resolution == ENCODER_16BIT


# --------------------------------------------------------------------------------------------
# The command line.

@pytest.fixture(scope="module")
def csv_file(setup, tmp_path_factory):
    path = tmp_path_factory.mktemp("plan") / "trajectory.csv"
    write_csv(setup[2], path)
    return path


@pytest.mark.slow
def test_cli_writes_the_campaign_and_parallel_runs_equal_serial_ones(setup, csv_file, tmp_path):
    out = tmp_path / "sim"
    proc = subprocess.run([sys.executable, "-m", "planner.cli", "simulate", SCENARIO_A, csv_file, "--runs", "2",
                           "--workers", "2", "--seed", "5", "--out", out], capture_output=True, text=True,
                          timeout=300, cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    assert {p.name for p in out.iterdir()} == {"simulation.json", "runs.csv", "table.md", "tip_paths.png",
                                               "tip_errors.png"}
    report = json.loads((out / "simulation.json").read_text())
    assert report["runs"] == 2 and len(report["per_run"]) == 2 and report["seed"] == 5
    assert report["options"]["drift"] == 1e-4 and report["options"]["mass_error_percent"] == 5.0
    for stat in ("min", "mean", "max"):
        assert stat in report["summary"]["goal_tip_position_error_m"]
    with open(out / "runs.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["run"] for r in rows] == ["1", "2"]
    table = (out / "table.md").read_text()
    assert "| plan (reference) |" in table and "| **mean** |" in table
    # Run 2 of seed 5 in this process gives the worker's numbers.
    scenario, model = setup[:2]
    planned = read_trajectory_csv(csv_file, model.n)
    opts = SimulationOptions(**report["options"])
    direct = simulate_run(model, scenario, planned, opts, draw_disturbance(model.robot, opts, run_generator(5, 2)), 2)
    assert float(rows[1]["goal_tip_position_error_m"]) == pytest.approx(
        direct.metrics["goal_error"]["tip_position_m"], rel=1e-9)
    assert report["per_run"][1]["final"] == direct.metrics["final"]
    assert report["per_run"][1]["disturbance"] == direct.metrics["disturbance"]


def test_cli_options_ideal_zeroes_the_disturbances_and_given_options_win():
    from planner.cli import build_parser as _build_parser
    from planner.cli.simulate import options_from_args

    parse = lambda *a: options_from_args(_build_parser().parse_args(["simulate", "s.toml", "t.csv", *a]))
    assert parse() == SimulationOptions()
    ideal = parse("--ideal", "--mass-error", "2", "--drift-direction", "random")
    assert (ideal.drift, ideal.inertia_error_percent, ideal.encoder_resolution) == (0.0, 0.0, 0.0)
    assert ideal.mass_error_percent == 2.0 and ideal.drift_direction_deg is None


def _rewrite(csv_file, tmp_path, edit) -> Path:
    with open(csv_file, newline="") as fh:
        rows = list(csv.reader(fh))
    rows = edit(rows)
    path = tmp_path / "bad.csv"
    with open(path, "w", newline="") as fh:
        csv.writer(fh).writerows(rows)
    return path


def _drop_q3(rows):
    k = rows[0].index("q3")
    return [r[:k] + r[k + 1:] for r in rows]


def _shift_tip_x(rows):
    k = rows[0].index("tip_x")
    return [rows[0]] + [r[:k] + [str(float(r[k]) + 0.1)] + r[k + 1:] for r in rows[1:]]


BAD = {
    "missing csv": (lambda c, t: t / "nope.csv", [], ("nope.csv", "readable")),
    "missing scenario": (lambda c, t: c, [], ("missing.toml",)),
    "wrong header": (lambda c, t: _rewrite(c, t, lambda r: [["time"] + r[0][1:]] + r[1:]), [], ("bad.csv", "header")),
    "joint count": (lambda c, t: _rewrite(c, t, _drop_q3), [], ("bad.csv", "3 joint columns", "got 2")),
    "not a number": (lambda c, t: _rewrite(c, t, lambda r: r[:5] + [["x"] + r[5][1:]] + r[6:]), [],
                     ("bad.csv", "line 6", "numbers")),
    "time not increasing": (lambda c, t: _rewrite(c, t, lambda r: r[:3] + [r[2]] + r[3:]), [],
                            ("bad.csv", "strictly increasing")),
    "another robot": (lambda c, t: _rewrite(c, t, _shift_tip_x), [], ("bad.csv", "kinematics")),
    "another scenario": (lambda c, t: c, [], ("trajectory.csv", "start configuration", "scenario_b.toml")),
    "empty file": (lambda c, t: _rewrite(c, t, lambda r: []), [], ("bad.csv", "empty")),
    "negative runs": (lambda c, t: c, ["--runs", "-3"], ("--runs", "integer >= 1")),
    "mass error of 100 %": (lambda c, t: c, ["--mass-error", "100"], ("--mass-error", "[0, 100)")),
    "negative drift": (lambda c, t: c, ["--drift=-1e-4"], ("--drift", "non-negative")),
    "bad direction": (lambda c, t: c, ["--drift-direction", "north"], ("--drift-direction", "'random'")),
    "too many substeps": (lambda c, t: c, ["--substeps", "1001"], ("--substeps", "[1, 1000]")),
}


@pytest.mark.parametrize("case", BAD, ids=list(BAD))
def test_cli_bad_input_exits_2_without_an_output_folder(case, csv_file, tmp_path, capsys):
    make, extra, fragments = BAD[case]
    trajectory = make(csv_file, tmp_path)
    scenario = {"missing scenario": tmp_path / "missing.toml",
                "another scenario": REPO / "params/scenarios/scenario_b.toml"}.get(case, SCENARIO_A)
    out = tmp_path / "out"
    try:
        code = main(["simulate", str(scenario), str(trajectory), "--out", str(out), *extra])
    except SystemExit as exc:     # argparse's own errors
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err
    for fragment in fragments:
        assert fragment in err, err
    assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".out")]
