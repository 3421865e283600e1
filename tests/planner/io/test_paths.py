"""planner.io.paths: where the checkout is, and how results name paths (relative to the checkout, else to
the current directory, else absolute), and where default result folders go."""
from __future__ import annotations

import os
from pathlib import Path

from planner.io.paths import REPOSITORY, display_path, results_root

# This file is tests/planner/io/test_paths.py in the checkout.
CHECKOUT = Path(__file__).resolve().parents[3]


def test_repository_is_the_checkout_holding_planner_and_params():
    assert REPOSITORY == CHECKOUT
    assert (REPOSITORY / "planner" / "io" / "paths.py").is_file() and (REPOSITORY / "params").is_dir()


def test_a_path_inside_the_checkout_is_named_relative_to_it(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)                 # wherever the command runs
    assert display_path(CHECKOUT / "params" / "scenarios" / "scenario_a.toml") == "params/scenarios/scenario_a.toml"
    assert display_path(str(CHECKOUT / "params" / "x" / ".." / "robots")) == "params/robots"    # normalised


def test_the_checkout_wins_over_the_current_directory(monkeypatch):
    monkeypatch.chdir(CHECKOUT / "params")
    assert display_path("scenarios/scenario_a.toml") == "params/scenarios/scenario_a.toml"


def test_a_path_outside_the_checkout_is_relative_to_the_current_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert display_path(Path.cwd() / "results" / "plan") == "results/plan"
    assert display_path("results/../other/f.csv") == "other/f.csv"     # need not exist


def test_a_path_elsewhere_is_absolute(tmp_path, monkeypatch):
    (tmp_path / "work").mkdir()
    monkeypatch.chdir(tmp_path / "work")
    assert display_path("../elsewhere/f.csv") == str(Path.cwd().parent / "elsewhere" / "f.csv")


def test_display_path_expands_the_home_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("HOME", str(Path.cwd() / "home"))
    assert display_path("~/runs/seed-1.json") == os.path.join("home", "runs", "seed-1.json")


def test_results_root_follows_the_current_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert results_root() == Path.cwd() / "results" and results_root().parent.samefile(tmp_path)
    assert not (tmp_path / "results").exists()          # naming it creates nothing
