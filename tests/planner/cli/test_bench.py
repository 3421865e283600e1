"""planner.cli.bench: the integer lists, how options become a CampaignConfig (defaults, --quick, explicit
options winning, --dask), the canonical command recorded in tables.md (it reproduces the same
configuration), what is printed, the exit codes, and --tables-only.  The campaign and the tables are
replaced by recorders: their own tests are in tests/planner/campaign/."""
from __future__ import annotations

import os
import shlex
from pathlib import Path
from types import SimpleNamespace

import pytest
from cli_helpers import refused

from planner import registry
from planner.campaign.config import DEFAULT_ITERATIONS, QUICK_ITERATIONS, CampaignError
from planner.cli import main
from planner.cli.bench import parse_ints
from planner.errors import UserError

REPO = Path(__file__).resolve().parents[3]
SCENARIO_A = REPO / "params" / "scenarios" / "scenario_a.toml"
SCENARIO_B = REPO / "params" / "scenarios" / "scenario_b.toml"


def test_parse_ints_reads_comma_separated_integers_with_underscores():
    assert parse_ints("1_000, 25000 ,75_000", "--iterations") == (1000, 25000, 75000)
    assert parse_ints(" 7 ", "--runs") == (7,) and parse_ints("-3", "--x") == (-3,)     # the range is checked later


@pytest.mark.parametrize("text", ["", " ", "1,,2", "1,", "1.5", "ten", "0x10"])
def test_parse_ints_refuses_anything_else_naming_the_option_and_the_text(text):
    with pytest.raises(UserError) as info:
        parse_ints(text, "--iterations")
    assert str(info.value) == f"--iterations: comma-separated integers expected, got {text!r}"


@pytest.fixture
def bench(monkeypatch, tmp_path):
    """Run ``spacerrt bench`` with the campaign and the tables recorded, in an empty working folder."""
    monkeypatch.chdir(tmp_path)
    calls = {"campaign": [], "tables": []}
    outcome = {"failed": [], "error": None}

    def run_campaign(config, out, *, command):
        calls["campaign"].append((config, out, command))
        if outcome["error"]:
            raise outcome["error"]
        return SimpleNamespace(computed=["r1", "r2"], skipped=1, failed=outcome["failed"])

    def write_tables(out, *, command, plots):
        calls["tables"].append((out, command, plots))
        return {"reports": 3, "tables": out / "tables.md", "csv": out / "results.csv",
                "plots": ["a.png"] if plots else []}

    monkeypatch.setattr("planner.campaign.runner.run_campaign", run_campaign)
    monkeypatch.setattr("planner.campaign.tables.write_tables", write_tables)
    return SimpleNamespace(run=lambda *argv: main(["bench", *map(str, argv)]), calls=calls, outcome=outcome)


def test_the_defaults_are_the_papers_campaign_in_results_bench(bench):
    assert bench.run() == 0
    [(config, out, _)] = bench.calls["campaign"]
    assert config.scenario_files == (str(SCENARIO_A), str(SCENARIO_B))
    assert config.planners == registry.paper_planner_names() and config.iterations == DEFAULT_ITERATIONS
    assert (config.runs, config.seed_base, config.workers) == (20, 1, os.cpu_count())
    assert (config.verify, config.refine, config.overrides, config.grid, config.ompl_budget, config.dask) == (
        True, True, (), (), None, None)
    assert out == Path.cwd() / "results" / "bench"
    assert bench.calls["tables"][0][2] is True                  # plots


def test_quick_is_a_preset_that_explicit_options_override(bench):
    assert bench.run(SCENARIO_A, "--quick") == 0
    assert bench.run(SCENARIO_A, "--quick", "--runs", "5", "--iterations", "100") == 0
    (quick, out, _), (explicit, _, _) = bench.calls["campaign"]
    assert (quick.iterations, quick.runs, out) == (QUICK_ITERATIONS, 3, Path.cwd() / "results" / "bench-quick")
    assert (explicit.iterations, explicit.runs) == ((100,), 5)


def test_options_reach_the_configuration(bench, tmp_path):
    assert bench.run(SCENARIO_A, "--planners", " rrt-pvm, ,birrt-pvm", "--seed-base", "4", "--workers", "3",
                     "--no-verify", "--no-refine", "--set", "dt=0.4", "--grid", "gu=1,2", "--ompl-budget", "2.5",
                     "--out", tmp_path / "c", "--no-plots") == 0
    [(config, out, _)] = bench.calls["campaign"]
    assert config.planners == ("rrt-pvm", "birrt-pvm") and (config.seed_base, config.workers) == (4, 3)
    assert (config.verify, config.refine, config.overrides) == (False, False, ("dt=0.4",))
    assert config.grid == (("gu", ("1", "2")),) and config.ompl_budget == 2.5 and out == tmp_path / "c"
    assert bench.calls["tables"] == [(tmp_path / "c", bench.calls["campaign"][0][2], False)]


def test_dask_runs_the_campaign_with_one_local_worker_slot(bench):
    assert bench.run(SCENARIO_A, "--dask", "local:2") == 0
    [(config, _, command)] = bench.calls["campaign"]
    assert (config.dask, config.workers) == ("local:2", 1)
    assert "--dask local:2" in command and "--workers" not in command


def test_the_recorded_command_reproduces_the_configuration_from_the_checkout(bench, tmp_path, monkeypatch):
    (tmp_path / "work").mkdir()
    monkeypatch.chdir(tmp_path / "work")
    out = tmp_path / "my campaign"
    assert bench.run(SCENARIO_A, "--planners", "rrt-pvm", "--iterations", "1_000,300", "--runs", "2", "--grid",
                     "dt=0.2,0.4", "--set", "gu=2", "--ompl-budget", "1.5", "--no-verify", "--out", out) == 0
    first, _, command = bench.calls["campaign"][0]
    words = shlex.split(command)
    assert words[:3] == ["spacerrt", "bench", "params/scenarios/scenario_a.toml"]     # as the repository names it
    assert words[words.index("--out") + 1] == str(out)                               # outside both: absolute
    monkeypatch.chdir(REPO)                                 # nothing is written: the campaign is a recorder
    assert bench.run(*words[2:]) == 0
    again, _, command_again = bench.calls["campaign"][1]
    assert again == first and command_again == command


def test_what_a_campaign_prints(bench, capsys):
    assert bench.run(SCENARIO_A, "--out", "c") == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("bench: 2 runs computed, 1 already present, 0 failed, in ") and lines[0].endswith(" s")
    assert lines[1] == f"bench: 3 run reports -> {Path('c/tables.md')}, {Path('c/results.csv')}, 1 plots in c/plots"


def test_failed_runs_exit_1_and_say_a_restart_retries_them(bench, capsys):
    bench.outcome["failed"] = [("spec", "Traceback ...")]
    assert bench.run(SCENARIO_A) == 1
    assert capsys.readouterr().out.splitlines()[-1] == ("bench: 1 runs failed (see above); a restart with the same "
                                                        "--out retries them")


def test_a_campaign_error_exits_2(bench, capsys):
    bench.outcome["error"] = CampaignError("--out c: holds a different campaign")
    refused(capsys, ["bench", SCENARIO_A], "--out c: holds a different campaign")
    assert bench.calls["tables"] == []


@pytest.mark.parametrize("argv, fragment", [
    (["--runs", "2,3"], "--runs: one integer expected, got '2,3'"),
    (["--seed-base", "x"], "--seed-base: comma-separated integers expected, got 'x'"),
    (["--ompl-budget", "0"], "--ompl-budget: a positive number of seconds expected, got '0'"),
    (["--ompl-budget", "nan"], "--ompl-budget: a positive number of seconds expected, got 'nan'"),
    (["--ompl-budget", "1 s"], "--ompl-budget: a positive number of seconds expected, got '1 s'"),
    (["--dask", "local:2", "--workers", "2"], "--workers: not with --dask"),
], ids=["two runs", "seed base", "budget 0", "budget nan", "budget with unit", "dask and workers"])
def test_bad_options_exit_2_before_the_campaign(bench, capsys, argv, fragment):
    refused(capsys, ["bench", SCENARIO_A, *argv], fragment)
    assert bench.calls["campaign"] == []


def test_tables_only_rewrites_the_tables_of_an_existing_folder(bench, capsys, tmp_path):
    refused(capsys, ["bench", "--tables-only", "--out", tmp_path / "none"], f"--out {tmp_path / 'none'}: no such "
                                                                           "campaign folder")
    (tmp_path / "c").mkdir()
    assert bench.run("--tables-only", "--out", "c", "--no-plots") == 0
    assert bench.calls["tables"] == [(Path("c"), "spacerrt bench --tables-only --out c --no-plots", False)]
    assert bench.calls["campaign"] == []
    assert capsys.readouterr().out == f"bench: 3 run reports -> {Path('c/tables.md')}, {Path('c/results.csv')}\n"
