"""planner.cli.simulate: the option parsers (their bounds and messages), options_from_args (the
controller options, SimulationOptions' own checks as a UserError), default_out_dir (the trajectory
folder's name made safe, the hash of the options that differ from their defaults), and run_simulate on a
trajectory that holds Scenario A's start: --dask with --workers refused before anything is written, and
an ideal run of it that stays exactly at rest."""
from __future__ import annotations

import json
import re
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from cli_helpers import refused

from planner.cli import build_parser, main
from planner.cli.simulate import default_out_dir, options_from_args
from planner.errors import UserError
from planner.io.trajectory_csv import write_csv
from planner.model import load_model
from planner.scenario import load_scenario
from planner.testbed.options import SimulationOptions

REPO = Path(__file__).resolve().parents[3]
SCENARIO_A = REPO / "params" / "scenarios" / "scenario_a.toml"


def parse(*argv):
    return build_parser().parse_args(["simulate", "s.toml", "t.csv", *argv])


BAD_VALUES = [
    (["--runs", "1.5"], "argument --runs: expected an integer >= 1, got '1.5'"),
    (["--seed", "-1"], "argument --seed: expected an integer >= 0, got '-1'"),
    (["--workers", "0"], "argument --workers: expected an integer >= 1, got '0'"),
    (["--drift", "nan"], "argument --drift: expected a non-negative number (m/s^2), got 'nan'"),
    (["--encoder-resolution", "inf"], "argument --encoder-resolution: expected a non-negative number (rad), got 'inf'"),
    (["--inertia-error", "-0.1"], "argument --inertia-error: expected a percentage in [0, 100), got '-0.1'"),
    (["--bandwidth", "0"], "argument --bandwidth: expected a positive number (rad/s), got '0'"),
    (["--control-rate", "-100"], "argument --control-rate: expected a positive number (Hz), got '-100'"),
    (["--substeps", "0"], "argument --substeps: expected an integer in [1, 1000], got '0'"),
    (["--drift-direction", "inf"], "argument --drift-direction: expected an angle in degrees or 'random', got 'inf'"),
]


@pytest.mark.parametrize("argv, message", BAD_VALUES, ids=[" ".join(argv) for argv, _ in BAD_VALUES])
def test_option_values_outside_their_bounds_are_refused_by_the_parser(capsys, argv, message):
    with pytest.raises(SystemExit) as info:
        parse(*argv)
    assert info.value.code == 2 and message in capsys.readouterr().err


def test_option_values_at_their_bounds_are_taken():
    args = parse("--runs", "1", "--seed", "0", "--settle", "0", "--drift", "0", "--encoder-resolution", "0",
                 "--mass-error", "99.9", "--substeps", "1000", "--drift-direction", " Random ")
    assert (args.runs, args.seed, args.settle, args.drift, args.encoder_resolution) == (1, 0, 0.0, 0.0, 0.0)
    assert (args.mass_error, args.substeps, args.drift_direction) == (99.9, 1000, None)
    assert parse("--drift-direction", "-45").drift_direction == -45.0


def test_options_from_args_passes_the_controller_options():
    o = options_from_args(parse("--bandwidth", "5", "--control-rate", "50", "--feedforward", "--settle", "1.5",
                                "--substeps", "4", "--drift-direction", "90", "--inertia-error", "1"))
    assert (o.bandwidth, o.control_rate, o.feedforward, o.settle, o.substeps) == (5.0, 50.0, True, 1.5, 4)
    assert (o.drift_direction_deg, o.inertia_error_percent) == (90.0, 1.0)
    assert (o.drift, o.mass_error_percent) == (SimulationOptions().drift, SimulationOptions().mass_error_percent)


def test_options_from_args_turns_the_options_own_checks_into_a_user_error():
    args = vars(parse())
    args["drift"] = -1.0                                     # what the parser would refuse, given from Python
    with pytest.raises(UserError, match=r"^spacerrt simulate: SimulationOptions.drift: expected a non-negative"):
        options_from_args(SimpleNamespace(**args))


def test_default_out_dir_names_scenario_trajectory_folder_seed_and_runs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    out = default_out_dir("scenario-a", "results/my-plan/trajectory.csv", 3, 5)
    assert out == Path.cwd() / "results" / "scenario-a-simulate-my-plan-seed3-runs5"
    assert default_out_dir("scenario-a", "results/my-plan/trajectory.csv", 3, 5, SimulationOptions()) == out


@pytest.mark.parametrize("trajectory, folder", [("a/my plan (v2)/t.csv", "my_plan_v2_"), ("a/.hidden/t.csv", "hidden"),
                                                ("a/ünï/t.csv", "_n_"), ("/t.csv", "trajectory"),
                                                ("a/.../t.csv", "trajectory")])
def test_the_trajectory_folders_name_is_made_safe(trajectory, folder):
    assert default_out_dir("s", trajectory, 1, 2).name == f"s-simulate-{folder}-seed1-runs2"


def test_options_that_differ_from_their_defaults_add_a_hash_of_them():
    name = lambda o: default_out_dir("s", "p/t.csv", 1, 1, o).name
    drift0 = name(SimulationOptions(drift=0.0))
    assert re.fullmatch(r"s-simulate-p-seed1-runs1-set[0-9a-f]{8}", drift0), drift0
    assert name(SimulationOptions(drift=0.0)) == drift0
    assert name(SimulationOptions(drift=0.0, settle=1.0)) not in (drift0, name(SimulationOptions(settle=1.0)))
    assert name(SimulationOptions(drift=SimulationOptions().drift)) == "s-simulate-p-seed1-runs1"   # a default


@pytest.fixture(scope="module")
def at_rest(tmp_path_factory):
    """A 1 s trajectory that holds Scenario A's start (its tip columns from the robot's kinematics)."""
    scenario = load_scenario(SCENARIO_A)
    model = load_model(scenario.robot.path)
    sat, q = scenario.start.sat_angle, np.asarray(scenario.start.joints)
    tip = model.tip_pose(sat, q, model.system_com(sat, q))
    samples, n = 3, model.n
    traj = SimpleNamespace(t=np.linspace(0.0, 1.0, samples), sat_angle=np.full(samples, sat),
                           q=np.tile(q, (samples, 1)), sat_position=np.zeros((samples, 2)),
                           tip=np.tile(tip, (samples, 1)), sat_rate=np.zeros(samples), dq=np.zeros((samples, n)),
                           torque=np.zeros((samples, n)))
    path = tmp_path_factory.mktemp("at-rest") / "trajectory.csv"
    write_csv(traj, path)
    return path, tip


def test_dask_with_workers_is_refused_before_anything_is_written(at_rest, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    refused(capsys, ["simulate", SCENARIO_A, at_rest[0], "--dask", "local:2", "--workers", "2"],
            "--workers: not with --dask")
    assert list(tmp_path.iterdir()) == []


def test_an_ideal_run_of_a_trajectory_at_rest_stays_at_rest(at_rest, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path, tip = at_rest
    assert main(["simulate", str(SCENARIO_A), str(path), "--ideal", "--runs", "1", "--workers", "1", "--no-plots"]) == 0
    [out] = (tmp_path / "results").iterdir()                 # one folder, named with the hash of --ideal
    assert re.fullmatch(r"scenario-a-simulate-at-rest\d*-seed1-runs1-set[0-9a-f]{8}", out.name), out.name
    assert capsys.readouterr().out.splitlines()[-1] == f"  results in {out}"
    assert sorted(p.name for p in out.iterdir()) == ["runs.csv", "simulation.json", "table.md"]
    report = json.loads((out / "simulation.json").read_text())
    [run] = report["per_run"]
    # No torque, no drift, exact encoders: the system at rest stays at rest, the tip where it was (to the
    # file's 10 significant digits; the default drift alone would move it by 1/2 1e-4 m/s^2 (1 s)^2 = 5e-5 m).
    assert run["final"]["tip_x_m"] == pytest.approx(tip[0], abs=1e-9)
    assert run["final"]["tip_y_m"] == pytest.approx(tip[1], abs=1e-9)
    assert run["reference_error"]["tip_position_m"] < 1e-9
    assert report["options"]["drift"] == 0.0 and report["options"]["mass_error_percent"] == 0.0
