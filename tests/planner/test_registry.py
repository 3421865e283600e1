"""planner.registry: the paper's planners always run; a peer whose optional package is missing
is refused with the reason and the install hint."""
from __future__ import annotations

import sys

import pytest

from planner import registry
from planner.search import ompl_search


def test_the_paper_planners_run_everywhere_and_are_the_default():
    assert registry.paper_planner_names() == ("birrt-pvm", "birrt-torque", "rrt-pvm")
    for name in registry.paper_planner_names():
        assert registry.unavailable(name) is None and name in registry.available_planner_names()
    assert registry.get("birrt-pvm").needs_peps and not registry.get("rrt-pvm").needs_peps
    assert registry.get("ompl-rrt").needs_peps and not registry.get("ompl-kpiece1").needs_peps
    assert all(registry.get(n).budgeted for n in ompl_search.OMPL_CLASSES)


def test_without_ompl_its_planners_say_how_to_get_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "ompl", None)        # "import ompl" raises ImportError
    for name in ompl_search.OMPL_CLASSES:
        reason = ompl_search.unavailable(registry.get(name))
        assert reason.startswith("the optional package ompl is not installed") and 'spacerrt[ompl]' in reason


def test_every_spatial_planner_names_a_spatial_search_that_resolves():
    from planner.spatial.search import run_spatial_birrt

    assert registry.spatial_planner_names() == ("birrt-pvm", "birrt-connect", "birrt-bias")
    for name in registry.spatial_planner_names():
        assert registry.get(name).spatial_search_function() is run_spatial_birrt
    with pytest.raises(ValueError, match="'birrt-torque' has no spatial search"):
        registry.get("birrt-torque").spatial_search_function()


def test_the_spatial_pipeline_runs_the_registrys_spatial_search(monkeypatch):
    """A planner entry's spatial search is what plan_spatial calls (no list of searches elsewhere), with the
    context, the scenario's space, the PEP nodes, a generator of the run's seed and the overridden iterations.
    The PEPs (about 2 s of inverse kinematics) are stood in for: only what the search is handed matters."""
    import dataclasses
    from pathlib import Path
    from types import SimpleNamespace

    import numpy as np

    from planner.spatial import pipeline
    from planner.spatial.context import SpatialContext

    class Called(Exception):
        pass

    peps = SimpleNamespace(nodes=np.arange(6.0).reshape(2, 3))

    def fake_search(ctx, space, nodes, rng, *, entry, iterations, progress):
        raise Called(ctx, space, nodes, rng, entry.name, iterations, progress)

    monkeypatch.setattr(sys.modules[__name__], "fake_search", fake_search, raising=False)
    monkeypatch.setattr(pipeline, "find_spatial_peps", lambda *args, **kwargs: peps)
    entry = dataclasses.replace(registry.get("birrt-bias"), spatial_search=f"{__name__}:fake_search")
    monkeypatch.setitem(registry.PLANNERS, "birrt-bias", entry)
    scenario = Path(__file__).resolve().parents[2] / "params" / "scenarios" / "spatial_handle.toml"
    with pytest.raises(Called) as call:
        pipeline.plan_spatial(scenario, iterations=7, seed=5, planner="birrt-bias")
    ctx, space, nodes, rng, name, iterations, progress = call.value.args
    assert (name, iterations, progress) == ("birrt-bias", 7, None)
    assert isinstance(ctx, SpatialContext) and ctx.scenario.settings.planner == "birrt-bias"
    assert nodes is peps.nodes
    # The scenario's own space: its joint limits and its start attitude as the centre of the tilt ball.
    np.testing.assert_array_equal(space.q_low, [link.joint_limits[0] for link in ctx.scenario.robot.links])
    np.testing.assert_array_equal(space.center, ctx.scenario.start.sat_quat)
    # The generator of seed 5: its next draws are a fresh default_rng(5)'s.
    np.testing.assert_array_equal(rng.random(4), np.random.default_rng(5).random(4))
