"""planner.campaign.config: the checks of a campaign's configuration not covered by the campaign tests
(OMPL budget, --set ompl_budget, --dask, unavailable and repeated planners, non-integer counts), loading
its scenarios (overrides, clashing names, spatial scenarios), the order of its run grid, the names of
swept values and run folders, and which files count as finished runs."""
from __future__ import annotations

import math
from pathlib import Path

import pytest

from modelgen.spec import SpecError
from planner import registry
from planner.campaign.config import (
    CampaignConfig,
    CampaignError,
    RunSpec,
    finished_runs,
    grid_folder,
    load_scenarios,
    parse_grid,
    run_grid,
    run_path,
    value_text,
)

REPO = Path(__file__).resolve().parents[3]
SCENARIO_A = str(REPO / "params" / "scenarios" / "scenario_a.toml")
HANDLE = str(REPO / "params" / "scenarios" / "spatial_handle.toml")


def config(**kwargs) -> CampaignConfig:
    return CampaignConfig((SCENARIO_A,), **kwargs)


def test_the_default_configuration_passes_its_check():
    config().check()
    config(ompl_budget=2.5, dask="local:2", planners=("birrt-pvm", "rrt-pvm"), overrides=("dt=0.4",)).check()
    config(ompl_budget=3).check()                           # an int is a number of seconds too


@pytest.mark.parametrize("budget", [0.0, -1.0, math.nan, math.inf, True, "10"])
def test_a_bad_ompl_budget_is_refused(budget):
    with pytest.raises(CampaignError, match=r"^--ompl-budget: a positive number of seconds expected"):
        config(ompl_budget=budget).check()


@pytest.mark.parametrize("item", ["ompl_budget=3", "planner.ompl_budget = 3"])
def test_the_ompl_budget_cannot_be_set_as_a_planner_setting(item):
    with pytest.raises(CampaignError, match=r"^--set ompl_budget: a campaign's OMPL budget is --ompl-budget$"):
        config(overrides=(item,)).check()


def test_a_bad_dask_target_is_a_campaign_error():
    with pytest.raises(CampaignError, match="local:N with N an integer >= 1"):
        config(dask="local:0").check()


def test_a_planner_that_cannot_run_here_is_refused_with_the_reason():
    reason = registry.unavailable("ompl-sst")           # SST has no Python constructor; or no ompl at all
    assert reason
    with pytest.raises(CampaignError) as info:
        config(planners=("birrt-pvm", "ompl-sst")).check()
    assert str(info.value) == f"--planners: ompl-sst cannot run here: {reason}"


def test_a_planner_listed_twice_is_refused():
    with pytest.raises(CampaignError, match="listed twice: rrt-pvm, birrt-pvm, rrt-pvm"):
        config(planners=("rrt-pvm", "birrt-pvm", "rrt-pvm")).check()


@pytest.mark.parametrize("kwargs, fragment", [
    (dict(iterations=(True,)), "--iterations: positive integers expected, got True"),
    (dict(iterations=(2.5,)), "--iterations: positive integers expected, got 2.5"),
    (dict(runs=True), "--runs: an integer >= 1 expected, got True"),
    (dict(workers=1.0), "--workers: an integer >= 1 expected, got 1.0"),
    (dict(seed_base=None), "--seed-base: an integer >= 0 expected, got None"),
], ids=["bool iterations", "float iterations", "bool runs", "float workers", "no seed base"])
def test_counts_must_be_integers_not_bools_or_floats(kwargs, fragment):
    with pytest.raises(CampaignError) as info:
        config(**kwargs).check()
    assert str(info.value) == fragment


def test_a_campaign_needs_a_scenario():
    with pytest.raises(CampaignError, match="at least one scenario file"):
        CampaignConfig(()).check()


def test_load_scenarios_applies_the_overrides_to_every_scenario():
    scenarios = load_scenarios(config(overrides=("dt=0.4", "planner.connect_every=7")))
    assert list(scenarios) == ["scenario-a"]
    assert (scenarios["scenario-a"].settings.dt, scenarios["scenario-a"].settings.connect_every) == (0.4, 7)
    with pytest.raises(SpecError, match="planner.dt"):
        load_scenarios(config(overrides=("dt=-1",)))


def test_two_scenarios_of_one_name_are_refused():
    with pytest.raises(CampaignError, match="scenario name 'scenario-a' is also the name of .*scenario_a.toml"):
        load_scenarios(CampaignConfig((SCENARIO_A, SCENARIO_A)))


def test_a_spatial_scenario_refuses_planners_without_a_spatial_search():
    with pytest.raises(CampaignError) as info:
        load_scenarios(CampaignConfig((HANDLE,), planners=("birrt-pvm", "rrt-pvm", "birrt-torque")))
    message = str(info.value)
    assert message.startswith(f"{HANDLE}: a spatial scenario; --planners rrt-pvm, birrt-torque have no spatial")
    assert "(spatial: birrt-pvm, birrt-connect, birrt-bias)" in message


def test_a_spatial_scenario_refuses_the_pvm_in_lanes_as_an_override_and_as_a_swept_value():
    with pytest.raises(SpecError, match="planner.pvm_arithmetic.*'scalar' for a spatial robot"):
        load_scenarios(CampaignConfig((HANDLE,), overrides=("pvm_arithmetic=lanes",)))
    both = CampaignConfig((SCENARIO_A, HANDLE), planners=("birrt-pvm",),
                          grid=parse_grid(["pvm_arithmetic=scalar,lanes"]))
    with pytest.raises(CampaignError, match="pvm_arithmetic.*'scalar' for a spatial robot"):
        run_grid(both, load_scenarios(both))


def test_run_grid_nests_planners_iterations_swept_values_and_seeds_in_that_order():
    c = config(planners=("rrt-pvm", "birrt-pvm"), iterations=(20, 10), runs=2, seed_base=7,
               grid=parse_grid(["dt=0.4,0.2"]))
    specs = run_grid(c, load_scenarios(c))
    expected = [(p, it, (("dt", dt),), seed) for p in ("rrt-pvm", "birrt-pvm") for it in (20, 10)
                for dt in (0.4, 0.2) for seed in (7, 8)]
    assert [(s.planner, s.iterations, s.grid, s.seed) for s in specs] == expected
    assert {(s.scenario, s.scenario_file) for s in specs} == {("scenario-a", str(Path(SCENARIO_A).resolve()))}


def test_swept_values_are_named_by_their_coerced_value():
    assert value_text(0.3) == "0.3" and value_text(float("0.30")) == "0.3" and value_text(1e-5) == "1e-05"
    assert value_text(3) == "3" and value_text("inertia") == "inertia" and value_text(True) == "True"
    assert grid_folder(()) == ""
    assert grid_folder((("dt", 0.25), ("connect_every", 3), ("torque_scaling", "none"))) == \
        "dt=0.25,connect_every=3,torque_scaling=none"


def test_a_run_without_a_sweep_has_no_grid_folder():
    spec = RunSpec("scenario-b", "/s.toml", "birrt-torque", 75000, 20)
    assert run_path(Path("/c"), spec) == Path("/c/runs/scenario-b/birrt-torque/75000/seed-20.json")


def test_finished_runs_are_the_seed_files_at_both_depths_and_nothing_else(tmp_path):
    assert finished_runs(tmp_path) == []                      # no runs/ folder yet
    files = ["runs/s/p/100/seed-1.json", "runs/s/p/100/seed-10.json", "runs/s/p/100/dt=0.2/seed-2.json",
             "runs/s/q/200/seed-3.json"]
    ignored = ["runs/s/p/100/.seed-4.json.1234.tmp", "runs/s/p/100/notes.json", "runs/s/p/seed-5.json",
               "runs/s/p/100/a/b/seed-6.json", "runs/s/p/100/seed-7.json.bak"]
    for f in files + ignored:
        (tmp_path / f).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / f).write_text("{}")
    assert finished_runs(tmp_path) == sorted(tmp_path / f for f in files)
