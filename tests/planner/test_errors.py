"""planner.errors: UserError is a ValueError whose message the command line prints before exiting 2;
it pickles (worker processes raise it to their parent) and the command line's error module re-exports
the same class."""
from __future__ import annotations

import pickle

from planner.errors import UserError


def test_user_error_is_a_value_error_and_pickles_with_its_message():
    error = UserError("--batch: an integer >= 1 expected, got 0")
    back = pickle.loads(pickle.dumps(error))
    assert isinstance(back, ValueError) and type(back) is UserError
    assert str(back) == "--batch: an integer >= 1 expected, got 0"


def test_command_line_errors_module_names_the_same_class():
    from planner.cli import errors as cli_errors
    assert cli_errors.UserError is UserError
    assert cli_errors.EXIT_USAGE == 2


def test_a_user_error_exits_2_with_its_message_on_one_line(monkeypatch, capsys):
    import planner.cli.model as cli_model
    from planner.cli import main

    def fail(*args, **kwargs):
        raise UserError("--out: a folder expected")

    monkeypatch.setattr(cli_model, "ensure_built", fail)
    assert main(["modelgen", "any.toml"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err == "spacerrt: error: --out: a folder expected\n"
