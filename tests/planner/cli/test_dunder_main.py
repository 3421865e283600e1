"""planner.cli.__main__ (``python -m planner.cli``): it runs main() on the process's arguments and exits
with main()'s return code (through run(), which freezes the garbage collector's objects on the way out:
not in this test process, where that would keep every cycle alive)."""
from __future__ import annotations

import gc
import importlib
import runpy
import sys

import pytest

cli_main = importlib.import_module("planner.cli.main")


def run_module(monkeypatch, *argv):
    monkeypatch.setattr(sys, "argv", ["python -m planner.cli", *map(str, argv)])
    monkeypatch.setattr(gc, "freeze", lambda: None)
    with pytest.raises(SystemExit) as info:
        runpy.run_module("planner.cli", run_name="__main__", alter_sys=False)
    return info.value.code


@pytest.mark.parametrize("code", [0, 2, 3, 130])
def test_the_exit_code_is_mains_return_value(monkeypatch, code):
    monkeypatch.setattr(cli_main, "main", lambda argv=None: code)
    assert run_module(monkeypatch) == code


def test_the_process_arguments_reach_the_command(monkeypatch, tmp_path, capsys):
    robot = tmp_path / "nope.toml"
    assert run_module(monkeypatch, "modelgen", robot, "--out", tmp_path / "gen") == 2
    out, err = capsys.readouterr()
    assert out == "" and err.startswith(f"spacerrt: error: {robot}: key '<file>'") and len(err.splitlines()) == 1
    assert not (tmp_path / "gen").exists()


def test_help_prints_the_usage_and_exits_0(monkeypatch, capsys):
    assert run_module(monkeypatch, "--help") == 0
    assert capsys.readouterr().out.startswith("usage: spacerrt ")
