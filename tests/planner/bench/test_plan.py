"""spacerrt bench-plan's arithmetic: the floor is two batched extensions (one lane group of four
with the PVM in lanes), measured from the runs' own tree nodes and from the start at rest, and the
ratios are the search's µs per iteration over them (figures, so only their consistency is checked,
never a speed)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from planner.bench.plan import FLOOR_NODES, _one, run_plan_benchmark
from planner.scenario import apply_overrides, load_scenario
from planner.stages import STAGES

SCENARIO_A = Path(__file__).resolve().parents[3] / "params" / "scenarios" / "scenario_a.toml"


@pytest.mark.slow
def test_a_run_hands_back_a_sample_of_its_tree_nodes():
    row = _one((str(SCENARIO_A), 300, 1, None, False, [], False))
    assert list(row["stages"]) == [*STAGES, "output"] and all(v >= 0 for v in row["stages"].values())
    assert sum(row["stages"].values()) <= row["total_s"] and row["plan_s"] <= row["total_s"]
    nodes = row["floor_nodes"]
    assert nodes.shape == (FLOOR_NODES, 8) and np.isfinite(nodes).all()
    # Nodes of both trees: tree 1 starts at the start, tree 2 at the PEPs; most have moved.
    assert (np.abs(nodes[:, 4:]) > 0).any(axis=1).mean() > 0.5


@pytest.mark.slow
def test_summary_ratios_are_the_search_time_over_the_floors():
    lines = []
    summary = run_plan_benchmark(SCENARIO_A, iterations=300, seeds=2, workers=1, smooth=False, out=lines.append)
    assert summary["runs"] == 2 and len(lines) == 6       # per run: result and stage seconds; the totals
    assert list(summary["stage_seconds_total"]) == [*STAGES, "output"]
    assert lines[1].startswith("  seconds: context") and lines[4].startswith("stages over 2 runs")
    us = summary["us_per_iteration_mean"]
    assert summary["ratio_to_floor"] == pytest.approx(us / summary["kernel_floor_us"])
    assert summary["ratio_to_floor_at_start"] == pytest.approx(us / summary["kernel_floor_at_start_us"])
    assert "ratio" in lines[-1] and "from the start at rest" in lines[-1]


@pytest.mark.parametrize("overrides, extensions", [(["pvm_arithmetic=scalar"], 2), ((), 4)])
def test_the_floor_is_the_cost_of_an_iterations_extensions_as_the_search_calls_them(monkeypatch, overrides,
                                                                                   extensions):
    """Two extend_pvm with the scalar PVM; in lanes (the default) one group of SR_LANES (4)
    extensions, the cost the search pays for its two.  The timer is replaced: the arithmetic is checked, not a speed."""
    from planner.bench import plan as bench_plan

    calls, made = [], []
    monkeypatch.setattr(bench_plan, "_timed", lambda fn: (calls.append(fn()), 1.0)[1])
    for name in ("PVMExtender", "PVMLaneExtender"):
        cls = getattr(bench_plan, name)
        monkeypatch.setattr(bench_plan, name, lambda *a, _cls=cls, _name=name: (made.append(_name), _cls(*a))[1])
    runs_scenario = apply_overrides(load_scenario(SCENARIO_A), list(overrides))
    assert bench_plan._kernel_floor_us(runs_scenario) == pytest.approx(
        extensions / FLOOR_NODES * 1e6)
    states, torques = calls[0]
    assert states.shape == (FLOOR_NODES, 4, 8) and torques.shape == (FLOOR_NODES, 3)
    assert made == ["PVMExtender" if overrides else "PVMLaneExtender"]


@pytest.mark.slow
def test_a_spatial_scenario_prints_its_stages_and_no_kernel_floor(tmp_path):
    """A spatial plan is timed stage by stage like a planar one; its search has no compiled loop,
    so there is no floor to compare it with.  Without --iterations the scenario's own count runs."""
    scenario = tmp_path / "spatial.toml"
    text = (SCENARIO_A.parent / "spatial_handle.toml").read_text()
    assert "iterations = 4000" in text
    scenario.write_text(text.replace("iterations = 4000", "iterations = 200").replace(
        'robot = "../robots/', f'robot = "{(SCENARIO_A.parents[1] / "robots").as_posix()}/'))
    lines = []
    summary = run_plan_benchmark(scenario, iterations=None, seeds=1, workers=1, smooth=False, out=lines.append)
    assert summary["runs"] == 1 and "kernel_floor_us" not in summary and len(lines) == 4
    assert list(summary["stage_seconds_total"]) == [*STAGES, "output"]
    assert all(v >= 0 for v in summary["stage_seconds_total"].values())
    assert lines[1].startswith("  seconds: context") and lines[2].startswith("stages over 1 runs")
    assert " proper at 200 iterations; " in lines[3]
    assert lines[3].endswith("no kernel floor (the spatial search extends one node per generated extend_pvm call)")


def test_a_spatial_scenario_with_a_planar_only_planner_is_refused_before_any_plan():
    from modelgen.spec import SpecError

    lines = []
    with pytest.raises(SpecError, match=r"'planner\.planner': a planner with a spatial search .*got 'birrt-torque'"):
        run_plan_benchmark(SCENARIO_A.parent / "spatial_handle.toml", iterations=None, seeds=1, workers=1,
                           planner="birrt-torque", out=lines.append)
    assert lines == []
