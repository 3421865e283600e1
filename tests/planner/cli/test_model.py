"""planner.cli.model: ``spacerrt modelgen`` (what it asks the builder for and what it prints),
``bench-model`` and ``bench-plan`` (their defaults and how each option reaches the benchmark)."""
from __future__ import annotations

import importlib
from pathlib import Path

import pytest

from modelgen.spec import load_robot
from planner.cli import build_parser, main

REPO = Path(__file__).resolve().parents[3]
ROBOT = REPO / "params" / "robots" / "cbk_pan_planar_3dof.toml"
cli_model = importlib.import_module("planner.cli.model")


@pytest.mark.usefixtures("repository_models")
def test_modelgen_if_stale_keeps_a_current_model_and_names_its_folders(capsys):
    assert main(["modelgen", str(ROBOT), "--if-stale"]) == 0
    out, err = capsys.readouterr()
    folder = REPO / "generated" / "cbk-pan-planar-3dof"
    library = folder / "build" / "libcbk_pan_planar_3dof.so"
    assert out == f"cbk-pan-planar-3dof: sources in {folder}, library {library}\n"
    assert err == ""                                        # nothing was regenerated or recompiled
    assert library.is_file()


@pytest.mark.parametrize("argv, root, force", [([], None, True), (["--if-stale"], None, False),
                                               (["--out", "gen-root"], Path("gen-root"), True)])
def test_modelgen_asks_for_a_rebuild_unless_if_stale(monkeypatch, capsys, argv, root, force):
    calls = []

    def ensure_built(robot, root=None, *, force=False):
        calls.append((robot, root, force))
        return load_robot(robot), Path("/lib/x.so")

    monkeypatch.setattr(cli_model, "ensure_built", ensure_built)
    assert main(["modelgen", str(ROBOT), *argv]) == 0
    assert calls == [(str(ROBOT), root, force)]
    where = "gen-root/cbk-pan-planar-3dof" if root else str(REPO / "generated" / "cbk-pan-planar-3dof")
    assert capsys.readouterr().out == f"cbk-pan-planar-3dof: sources in {where}, library /lib/x.so\n"


def test_bench_model_defaults_to_the_repositorys_robot():
    args = build_parser().parse_args(["bench-model"])
    assert (Path(args.robot), args.batch, args.repeat) == (ROBOT, 1000, 5)


def test_bench_model_passes_its_options(monkeypatch):
    calls = []
    monkeypatch.setattr("planner.bench.model.run_model_benchmark", lambda robot, **kw: calls.append((robot, kw)))
    assert main(["bench-model", "other.toml", "--batch", "7", "--repeat", "2"]) == 0
    assert calls == [("other.toml", {"batch": 7, "repeat": 2})]


def test_bench_plan_passes_every_option(monkeypatch):
    calls = []
    monkeypatch.setattr("planner.bench.plan.run_plan_benchmark", lambda scenario, **kw: calls.append((scenario, kw)))
    assert main(["bench-plan", "s.toml", "--iterations", "300", "--seeds", "2", "--first-seed", "5", "--planner",
                 "rrt-pvm", "--workers", "1", "--no-smooth", "--plots", "--set", "dt=0.4", "--set", "gu=2"]) == 0
    assert main(["bench-plan", "t.toml"]) == 0
    assert calls == [
        ("s.toml", dict(iterations=300, seeds=2, first_seed=5, planner="rrt-pvm", workers=1, smooth=False,
                        overrides=["dt=0.4", "gu=2"], plots=True)),
        ("t.toml", dict(iterations=None, seeds=20, first_seed=1, planner=None, workers=None, smooth=True,
                        overrides=[], plots=False))]


def test_bench_plan_offers_only_the_registrys_planners(capsys):
    with pytest.raises(SystemExit) as info:
        build_parser().parse_args(["bench-plan", "s.toml", "--planner", "rrt"])
    assert info.value.code == 2 and "argument --planner: invalid choice: 'rrt'" in capsys.readouterr().err
