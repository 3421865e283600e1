"""modelgen.errors: the build errors' types, that they cross process boundaries and that the module loads
without SymPy or CasADi.  (How the command line treats each, FolderInUse as bad input with exit 2 and any
other BuildError as a failed build with exit 1, is tests/planner/cli/test_main.py's.)"""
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
