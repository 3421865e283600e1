"""modelgen.errors: the build errors' types, that they cross process boundaries, that the module loads
without SymPy or CasADi, and how the command line treats each (FolderInUse is bad input, exit 2; any
other BuildError is a failed build, exit 1)."""
from __future__ import annotations

import pickle
import subprocess
import sys
from pathlib import Path

import pytest

from modelgen.errors import BuildError, FolderInUse


def test_folder_in_use_is_a_build_error_and_both_are_runtime_errors():
    # `except BuildError` in modelgen.build's callers must also catch FolderInUse.
    assert issubclass(FolderInUse, BuildError) and issubclass(BuildError, RuntimeError)
    assert not issubclass(BuildError, ValueError)       # not a user error (SpecError is a ValueError)


@pytest.mark.parametrize("cls", [BuildError, FolderInUse])
def test_errors_pickle_with_their_type_and_message(cls):
    error = cls("compiling x.c failed:\nx.c:1: error")
    back = pickle.loads(pickle.dumps(error))
    assert type(back) is cls and str(back) == "compiling x.c failed:\nx.c:1: error"


def test_module_imports_without_sympy_or_casadi():
    # The command line imports it on every start; SymPy and CasADi cost seconds to import.
    code = "import sys, modelgen.errors; print(sorted({'sympy', 'casadi'} & set(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         cwd=Path(__file__).resolve().parents[2]).stdout
    assert out.strip() == "[]"


@pytest.mark.parametrize("error, code, prefix", [
    (FolderInUse("/x/robot is not a generated model folder"), 2, "spacerrt: error: "),
    (BuildError("linking libx.so failed"), 1, "spacerrt: model build failed: ")],
    ids=["folder in use: bad input", "build error: failed"])
def test_command_line_exit_code_and_message_per_error(monkeypatch, capsys, error, code, prefix):
    import planner.cli.model as cli_model
    from planner.cli import main

    def fail(*args, **kwargs):
        raise error

    monkeypatch.setattr(cli_model, "ensure_built", fail)
    assert main(["modelgen", "any.toml"]) == code
    assert capsys.readouterr().err == prefix + str(error) + "\n"
