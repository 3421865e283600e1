"""planner.io.atomic: a file appears whole or not at all (its exact text, shared permissions), a failed
write leaves the previous file and no temporary sibling, and JSON goes through planner.io.jsonable."""
from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest

from planner.io import atomic
from planner.io.atomic import TMP_SUFFIX, write_json_atomic, write_text_atomic


def debris(folder):
    """Temporary siblings a writer left behind."""
    return [p.name for p in folder.iterdir() if p.name.startswith(".") and p.name.endswith(TMP_SUFFIX)]


def test_write_text_atomic_writes_the_exact_bytes_into_a_new_folder(tmp_path):
    path = tmp_path / "a" / "b" / "notes.txt"
    text = "line 1\r\nline 2\nµ ∆ 🛰\n"            # CRLF kept as given, non-ASCII as UTF-8
    assert write_text_atomic(str(path), text) == path
    assert path.read_bytes() == text.encode("utf-8")
    assert debris(path.parent) == []


def test_write_text_atomic_makes_the_file_readable_by_everyone(tmp_path):
    path = write_text_atomic(tmp_path / "report.json", "{}")
    assert path.stat().st_mode & 0o777 == 0o644       # not mkstemp's private 0o600


def test_write_text_atomic_replaces_an_existing_file(tmp_path):
    path = tmp_path / "x.txt"
    path.write_text("old, and longer than the new text")
    write_text_atomic(path, "new")
    assert path.read_text() == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.txt"]


def test_the_temporary_sibling_is_hidden_in_the_same_folder_and_renamed_over_the_file(tmp_path, monkeypatch):
    seen = []
    real = os.replace

    def spy(src, dst):
        seen.append((os.path.dirname(src), os.path.basename(src), dst))
        real(src, dst)

    monkeypatch.setattr(atomic.os, "replace", spy)
    path = write_text_atomic(tmp_path / "runs.csv", "a,b\n")
    [(folder, name, dst)] = seen
    assert folder == str(tmp_path) and os.fspath(dst) == os.fspath(path)
    assert name.startswith(".runs.csv.") and name.endswith(".tmp")


@pytest.mark.parametrize("error", [OSError("disk full"), KeyboardInterrupt()], ids=["OSError", "Ctrl-C"])
def test_a_failed_write_keeps_the_previous_file_and_leaves_no_debris(tmp_path, monkeypatch, error):
    path = tmp_path / "tables.md"
    path.write_text("previous")

    def fail(src, dst):
        raise error

    monkeypatch.setattr(atomic.os, "replace", fail)
    with pytest.raises(type(error)):
        write_text_atomic(path, "new text")
    assert path.read_text() == "previous"
    assert debris(tmp_path) == []


def test_write_json_atomic_writes_non_finite_and_numpy_values_as_plain_json(tmp_path):
    data = {"a": np.float64(1.5), "b": [math.nan, math.inf, -math.inf], "c": np.arange(3), "d": (np.int64(7),)}
    path = write_json_atomic(tmp_path / "r.json", data)
    text = path.read_text()
    expected = {"a": 1.5, "b": [None, "inf", "-inf"], "c": [0, 1, 2], "d": [7]}
    assert json.loads(text) == expected
    assert text == json.dumps(expected, indent=1) + "\n"       # default indent 1, final newline
    assert write_json_atomic(tmp_path / "s.json", [1], indent=4).read_text() == "[\n    1\n]\n"
