"""planner.resources: byte formatting, the memory budget (a fraction of the physical memory, a default
where the system does not say), the plan estimate against the README's figures, how it scales with
the PEP angles (planar) or the fixed attitudes (spatial), and each refusal: the documented count
limits at their boundary, the PEP total, the sample count (NaN included) and the memory budget,
each a ResourceError naming the key that makes the plan too big."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from modelgen.spec import SpecError
from planner import resources
from planner.resources import (
    LIMITS,
    ResourceError,
    check_plan_resources,
    check_samples,
    estimate_plan_bytes,
    format_bytes,
    memory_budget,
)
from planner.scenario import load_scenario, with_settings
from planner.scenario_spatial import load_spatial_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "params" / "scenarios"
GIB = 2 ** 30


@pytest.fixture(scope="module")
def scenario_a():
    return load_scenario(SCENARIOS / "scenario_a.toml")


@pytest.mark.parametrize("n, text", [(0, "0 B"), (1000, "1e+03 B"), (1023, "1.02e+03 B"), (1024, "1 KiB"),
                                     (1536, "1.5 KiB"), (3.3 * GIB, "3.3 GiB"), (-2048, "-2 KiB"),
                                     (5000 * 2 ** 50, "5e+03 PiB")])
def test_format_bytes_uses_binary_units_up_to_pib(n, text):
    assert format_bytes(n) == text


def test_memory_budget_is_three_quarters_of_the_physical_memory(monkeypatch):
    sizes = {"SC_PHYS_PAGES": 1000, "SC_PAGE_SIZE": 4096}
    monkeypatch.setattr(resources.os, "sysconf", lambda name: sizes[name])
    assert memory_budget() == 3_072_000                        # 0.75 x 1000 x 4096

    def unknown(name):
        raise ValueError(name)

    monkeypatch.setattr(resources.os, "sysconf", unknown)
    assert memory_budget() == 6 * GIB                          # 0.75 x the 8 GiB assumed


def test_estimate_at_a_million_iterations_is_the_readmes_and_above_the_measured_growth(scenario_a):
    """README: the estimate is deliberately high, 3.3 GiB at 1,000,000 iterations; memory was measured
    to grow by about 610 bytes per iteration."""
    big = estimate_plan_bytes(with_settings(scenario_a, {"iterations": 1_000_000}))
    assert 3.25 <= sum(big.values()) / GIB < 3.35
    small = estimate_plan_bytes(with_settings(scenario_a, {"iterations": 10_000}))
    assert (big["iterations"] - small["iterations"]) / 990_000 > 610
    assert {k: v for k, v in big.items() if k != "iterations"} == {k: v for k, v in small.items() if k != "iterations"}


def test_pep_estimate_follows_the_sampled_angles_planar_and_the_fixed_attitudes_spatial(scenario_a):
    # Planar: a 40 deg satellite-angle range in 1 deg steps is floor(40/1) + 2 = 42 angles, in 3 deg 15.
    fine, coarse = (estimate_plan_bytes(with_settings(scenario_a, {"pep_angle_step_deg": d}))["pep_starts"]
                    for d in (1.0, 3.0))
    assert fine / coarse == pytest.approx(42 / 15, rel=1e-15)
    spatial = load_spatial_scenario(SCENARIOS / "spatial_handle.toml")
    a, b = (estimate_plan_bytes(with_settings(spatial, {"pep_angle_step_deg": d}))["pep_starts"] for d in (1.0, 3.0))
    assert a == b
    double = estimate_plan_bytes(with_settings(spatial, {"pep_starts": 2 * spatial.settings.pep_starts}))
    assert double["pep_starts"] == 2 * a


@pytest.mark.parametrize("key", ["refine_max_points", "smooth_points", "pep_starts"])
def test_count_limits_hold_at_the_limit_and_refuse_one_more(scenario_a, monkeypatch, key):
    monkeypatch.setattr(resources, "memory_budget", lambda: 10 ** 18)     # only the counts matter here
    check_plan_resources(with_settings(scenario_a, {key: LIMITS[key]}))
    with pytest.raises(ResourceError, match=rf"key 'planner\.{key}': at most {LIMITS[key]:,}, got "
                                            rf"{LIMITS[key] + 1:,}"):
        check_plan_resources(with_settings(scenario_a, {key: LIMITS[key] + 1}))


def test_pep_starts_times_sampled_angles_is_limited(scenario_a, monkeypatch):
    monkeypatch.setattr(resources, "memory_budget", lambda: 10 ** 18)
    # 0.1 deg steps over 40 deg: floor(400) + 2 = 402 angles; 24,875 x 402 = 9,999,750 <= 10,000,000.
    fine = with_settings(scenario_a, {"pep_angle_step_deg": 0.1})
    check_plan_resources(with_settings(fine, {"pep_starts": 24_875}))
    with pytest.raises(ResourceError, match=r"key 'planner\.pep_starts': .*at most 10,000,000; got 10,000,152"):
        check_plan_resources(with_settings(fine, {"pep_starts": 24_876}))


def test_sample_count_is_limited_and_nan_is_refused():
    check_samples("t.csv", "rows", LIMITS["samples"], "rows")
    for count in (LIMITS["samples"] + 1, float("nan"), float("inf")):
        with pytest.raises(ResourceError, match=r"t\.csv: key 'rows': at most 100,000,000 rows; this gives"):
            check_samples("t.csv", "rows", count, "rows")


def test_a_plan_too_long_to_sample_names_the_duration(scenario_a):
    long = dataclasses.replace(scenario_a, duration=1.2e6)        # 1.2e6 s x 100 Hz = 1.2e8 samples
    with pytest.raises(ResourceError, match=r"key 'duration': at most 100,000,000 trajectory samples \(duration "
                                            r"1\.2e\+06 s x sample_rate 100 Hz\); this gives 1\.2e\+08"):
        check_plan_resources(long)


def test_a_plan_beyond_the_memory_budget_names_its_largest_part(scenario_a, monkeypatch):
    monkeypatch.setattr(resources, "memory_budget", lambda: 1000)
    with pytest.raises(ResourceError, match=r"key 'planner\.iterations': settings whose memory fits this machine: "
                                            r".* from iterations\), more than the 1e\+03 B allowed \(75% of"):
        check_plan_resources(scenario_a)
    # 1e5 s at 100 Hz (1e7 samples, within the count limit) makes the trajectory the largest part.
    with pytest.raises(ResourceError, match=r"key 'duration': settings whose memory .* from duration\)") as info:
        check_plan_resources(dataclasses.replace(scenario_a, duration=1e5))
    assert isinstance(info.value, SpecError) and info.value.path == scenario_a.path
