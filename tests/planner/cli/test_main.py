"""planner.cli.main: the parser's commands, and main()'s contract with the shell: each kind of error
becomes its exit code and one line on stderr, SIGTERM and SIGHUP take Ctrl-C's path (exit 130) while a
command runs (SIGHUP unless it is ignored, as under nohup) and the previous handlers are back
afterwards, and a closed pipe ends quietly; a command imports only the heavy libraries it uses."""
from __future__ import annotations

import argparse
import importlib
import io
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from modelgen.build import BuildError, FolderInUse
from modelgen.spec import SpecError
from planner.cli.main import build_parser, main
from planner.errors import UserError
from planner.io.results_folder import OutputFolderError

cli_main = importlib.import_module("planner.cli.main")      # planner.cli.main the module, not the function


def test_the_parser_has_every_command_and_requires_one(capsys):
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    assert set(sub.choices) == {"modelgen", "bench-model", "bench-plan", "plan", "demo", "bench", "simulate"}
    with pytest.raises(SystemExit) as info:
        build_parser().parse_args([])
    assert info.value.code == 2 and "the following arguments are required: command" in capsys.readouterr().err


def run_with(monkeypatch, func, argv=("go",)):
    """main() on a parser whose one command calls ``func(args)``."""
    def parser():
        p = argparse.ArgumentParser(prog="spacerrt")
        p.add_subparsers(dest="command", required=True).add_parser("go").set_defaults(func=func)
        return p
    monkeypatch.setattr(cli_main, "build_parser", parser)
    return main(list(argv))


def raising(error):
    def func(args):
        raise error
    return func


@pytest.mark.parametrize("error, line", [
    (SpecError("r.toml", "links[0].mass", "a positive number"), "spacerrt: error: r.toml: key 'links[0].mass': "
                                                                "a positive number"),
    (UserError("--runs: an integer >= 1"), "spacerrt: error: --runs: an integer >= 1"),
    (OutputFolderError("--out", "/x", "a new folder"), "spacerrt: error: --out /x: a new folder"),
    (FolderInUse("generated/r is being built"), "spacerrt: error: generated/r is being built"),
], ids=["SpecError", "UserError", "OutputFolderError", "FolderInUse"])
def test_user_errors_exit_2_with_one_line(monkeypatch, capsys, error, line):
    assert run_with(monkeypatch, raising(error)) == 2
    out, err = capsys.readouterr()
    assert out == "" and err == line + "\n"


def test_a_failed_build_exits_1(monkeypatch, capsys):
    assert run_with(monkeypatch, raising(BuildError("cc failed"))) == 1
    assert capsys.readouterr().err == "spacerrt: model build failed: cc failed\n"


def test_ctrl_c_exits_130(monkeypatch, capsys):
    assert run_with(monkeypatch, raising(KeyboardInterrupt())) == 130
    assert capsys.readouterr().err == "spacerrt: interrupted\n"


def test_the_commands_own_exit_code_is_returned(monkeypatch):
    assert run_with(monkeypatch, lambda args: 3) == 3
    assert run_with(monkeypatch, lambda args: 0) == 0


@pytest.mark.skipif(not hasattr(signal, "SIGHUP"), reason="no SIGHUP here")
def test_sighup_is_an_interrupt_unless_it_is_ignored_and_the_old_disposition_returns(monkeypatch, capsys):
    old = signal.signal(signal.SIGHUP, signal.SIG_DFL)
    try:
        def command(args):
            os.kill(os.getpid(), signal.SIGHUP)
            time.sleep(5)                               # interrupted by the handler long before this ends
            return 0

        assert run_with(monkeypatch, command) == 130
        assert capsys.readouterr().err == "spacerrt: interrupted\n"
        assert signal.getsignal(signal.SIGHUP) is signal.SIG_DFL
        signal.signal(signal.SIGHUP, signal.SIG_IGN)    # as nohup leaves it: the command runs on
        seen = []
        assert run_with(monkeypatch, lambda args: seen.append(signal.getsignal(signal.SIGHUP)) or 0) == 0
        assert seen == [signal.SIG_IGN] and signal.getsignal(signal.SIGHUP) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGHUP, old)


def test_other_exceptions_are_not_swallowed(monkeypatch):
    with pytest.raises(ZeroDivisionError):
        run_with(monkeypatch, lambda args: 1 / 0)


def test_sigterm_while_a_command_runs_is_an_interrupt_and_the_old_handler_returns(monkeypatch, capsys):
    def previous(signum, frame):
        raise AssertionError("the previous handler ran")

    old = signal.signal(signal.SIGTERM, previous)
    try:
        seen = []

        def command(args):
            seen.append(signal.getsignal(signal.SIGTERM))
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(5)                               # interrupted by the handler long before this ends
            return 0

        assert run_with(monkeypatch, command) == 130
        assert seen[0] is not previous
        assert capsys.readouterr().err == "spacerrt: interrupted\n"
        assert signal.getsignal(signal.SIGTERM) is previous
    finally:
        signal.signal(signal.SIGTERM, old)


def test_outside_the_main_thread_signals_are_left_alone(monkeypatch):
    before = signal.getsignal(signal.SIGTERM)
    seen, codes = [], []

    def command(args):
        seen.append(signal.getsignal(signal.SIGTERM))
        return 0

    thread = threading.Thread(target=lambda: codes.append(run_with(monkeypatch, command)))
    thread.start()
    thread.join(30)
    assert codes == [0] and seen == [before] and signal.getsignal(signal.SIGTERM) is before


def test_a_closed_pipe_exits_1_quietly(monkeypatch):
    stderr = io.StringIO()
    monkeypatch.setattr("sys.stderr", stderr)
    assert run_with(monkeypatch, raising(BrokenPipeError())) == 1
    assert stderr.closed                 # nothing more is written, not even at interpreter exit



_HEAVY = ("scipy", "matplotlib", "casadi", "sympy", "dask", "ompl")
_IMPORTED_AFTER = """
import sys
from planner.cli.main import main
if sys.argv[1:]:
    main(sys.argv[1:])
print(sorted(m for m in {heavy!r} if m in sys.modules))
"""
ROOT = Path(__file__).resolve().parents[3]


@pytest.mark.parametrize("scenario, plan_options, expected", [
    (None, None, []),                                   # the command line itself
    ("scenario_a", ["--no-refine", "--no-plots"], []),  # a planar plan needs no SciPy (its spline and k-d tree
    ("scenario_c", ["--no-refine", "--no-plots"], []),  # are ours), even with hundreds of PEPs (C has 504)
    ("scenario_a", [], ["casadi"]),                     # the refinement adds CasADi; the plots are drawn by the
                                                        # worker: no matplotlib in the command
    ("spatial_hinge", ["--no-refine", "--no-plots"], []),   # nor a spatial plan (its close pairs are ours, and
])                                                          # its model's cache key needs no CasADi)
def test_a_command_imports_only_what_it_uses(scenario, plan_options, expected, tmp_path):
    seed = "2"
    if scenario == "spatial_hinge":
        # A URDF's first parse imports yourdfpy (and through trimesh SciPy); later ones read the user
        # cache, which this fills.  Seed 2's spatial path takes seconds to shortcut.
        from planner.scenario_spatial import load_spatial_scenario
        load_spatial_scenario(ROOT / "params/scenarios/spatial_hinge.toml")
        seed = "1"
    command = [] if plan_options is None else [
        "plan", str(ROOT / f"params/scenarios/{scenario}.toml"), "--iterations", "300", "--seed", seed,
        "--out", str(tmp_path / "out"), *plan_options]
    proc = subprocess.run([sys.executable, "-c", _IMPORTED_AFTER.format(heavy=_HEAVY), *command], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.splitlines()[-1] == repr(expected)


@pytest.mark.parametrize("code", [0, 2, 3])
def test_run_exits_with_mains_code_and_freezes_the_collector_only_once_main_has_returned(monkeypatch, code):
    import gc
    calls = []
    monkeypatch.setattr(cli_main, "main", lambda: calls.append("main") or code)
    monkeypatch.setattr(gc, "freeze", lambda: calls.append("freeze"))
    with pytest.raises(SystemExit) as info:
        cli_main.run()
    assert info.value.code == code and calls == ["main", "freeze"]


def test_the_console_script_is_run():
    import tomllib
    with open(Path(__file__).parents[3] / "pyproject.toml", "rb") as fh:
        scripts = tomllib.load(fh)["project"]["scripts"]
    assert scripts == {"spacerrt": "planner.cli:run"}
