"""modelgen.build: when a model is rebuilt and what it says, where models live, and that a build
can be stopped without leaving half a model.  (The golden test is tests/modelgen/test_golden.py.)"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from models import robot_toml, write_robot
from processes import as_in_a_terminal

from modelgen.build import BuildError, ensure_built, model_dir, user_cache_root
from modelgen.spec import MAX_PLANAR_JOINTS, SpecError, load_robot

REPO = Path(__file__).resolve().parents[2]

pytestmark = pytest.mark.slow          # each test generates and compiles a model (a few seconds)


def build(path, root, messages):
    return ensure_built(path, root, log=messages.append)


def test_a_changed_parameter_is_named_and_a_comment_edit_rebuilds_nothing(tmp_path):
    path = write_robot(tmp_path, 2)
    root = tmp_path / "generated"
    messages = []
    build(path, root, messages)
    assert any("no generated code yet" in m for m in messages)
    messages.clear()
    path.write_text("# re-identified on the table, 2026-12-15\n" + path.read_text().replace("\n\n", "\n\n# a\n", 1))
    build(path, root, messages)
    assert messages == [], messages                         # comments and layout change no parameter
    path.write_text(path.read_text().replace("mass = 2.2", "mass = 2.3"))
    build(path, root, messages)
    assert any("links[1].mass 2.2 -> 2.3" in m for m in messages), messages


def test_two_robot_files_of_one_name_do_not_share_a_folder(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir(), b.mkdir()
    first, second = write_robot(a, 1), write_robot(b, 1)
    second.write_text(second.read_text().replace("mass = 3.0", "mass = 3.5"))
    root = tmp_path / "generated"
    build(first, root, [])
    with pytest.raises(BuildError, match="cannot share a model folder"):
        build(second, root, [])
    # Without an explicit root, robot files outside params/robots/ live in the user cache, keyed by
    # their parameters: both build, side by side, and neither rebuilds the other.
    ra, rb = load_robot(first), load_robot(second)
    assert model_dir(ra) != model_dir(rb) and model_dir(ra).parent == user_cache_root()
    messages = []
    for path in (first, second, first, second):
        build(path, None, messages)
    assert sum("regenerating" in m for m in messages) == 2, messages


def test_robots_beyond_the_joint_limit_are_refused_with_the_limit():
    text = robot_toml(4)
    link = text[text.index("[[links]]"):text.index("[[links]]", text.index("[[links]]") + 1)]
    many = text + "\n" + link * (MAX_PLANAR_JOINTS - 3)
    path = Path(os.environ["XDG_CACHE_HOME"]) / "many.toml"
    path.write_text(many)
    with pytest.raises(SpecError, match=f"at most {MAX_PLANAR_JOINTS} links"):
        load_robot(path)


@pytest.mark.parametrize("stop", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_ctrl_c_stops_a_generation_promptly_and_leaves_no_model(tmp_path, stop):
    """A 10-link robot takes far longer than this test waits: Ctrl-C (or SIGTERM, a batch
    system's stop) during its generation must end it within seconds, the generator child too, with
    no model folder and no temporary left."""
    text = robot_toml(4)
    first = text.index("[[links]]")
    second = text.index("[[links]]", first + 1)
    path = tmp_path / "big.toml"
    path.write_text(text + "\n" + text[first:] + text[first:second] * 2)
    root = tmp_path / "generated"
    proc = subprocess.Popen([sys.executable, "-m", "planner.cli", "modelgen", str(path), "--out", str(root)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=as_in_a_terminal)
    deadline = time.monotonic() + 60
    while not any(p.name.endswith(".tmp") for p in root.glob(".*")) and time.monotonic() < deadline:
        time.sleep(0.1)
    time.sleep(0.3)                     # the child is deriving
    assert proc.poll() is None, proc.communicate()
    sent = time.monotonic()
    children = _children(proc.pid)
    proc.send_signal(stop)
    _, err = proc.communicate(timeout=30)
    waited = time.monotonic() - sent
    assert proc.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    assert waited < 5, waited
    assert not (root / "test-4link").exists() and not [p for p in root.iterdir() if p.name.endswith(".tmp")]
    time.sleep(0.5)
    assert children and not [c for c in children if Path(f"/proc/{c}").exists()
                             and "zombie" not in Path(f"/proc/{c}/status").read_text().lower()], children


def test_a_script_without_a_main_guard_builds_its_model_once(tmp_path):
    """A user's script that loads a model at its top level (no ``if __name__ == "__main__"``): the
    generation's child must not run the script again (a multiprocessing "spawn" child did, and its
    load_model waited for the lock its parent held, for ever)."""
    robot = write_robot(tmp_path, 1)
    marks = tmp_path / "runs.txt"
    script = tmp_path / "user_script.py"
    script.write_text("from pathlib import Path\nfrom planner.model import load_model\n"
                      f"with open({str(marks)!r}, 'a') as fh:\n    fh.write('run\\n')\n"
                      f"model = load_model({str(robot)!r}, Path({str(tmp_path / 'generated')!r}))\n"
                      "print('loaded', model.robot.name)\n")
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=240,
                          cwd=tmp_path, env=dict(os.environ, PYTHONPATH=str(REPO)))
    assert proc.returncode == 0 and proc.stdout == "loaded test-1link\n", proc.stderr
    assert marks.read_text() == "run\n"                  # the script ran once
    assert "regenerating the model" in proc.stderr and "compiled in" in proc.stderr


def _children(pid: int) -> list[int]:
    """The live child processes of ``pid`` (Linux /proc)."""
    try:
        return [int(c) for c in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    except OSError:
        return []


def test_a_users_folder_at_a_models_place_is_left_intact(tmp_path, capsys):
    """``modelgen --out ROOT`` where ROOT/<robot-name>/ is a user's folder: refused (exit 2), the
    folder byte for byte as it was."""
    from planner.cli import main
    mine = tmp_path / "root" / "cbk-pan-planar-3dof"
    mine.mkdir(parents=True)
    (mine / "notes.txt").write_text("my notes")
    code = main(["modelgen", str(REPO / "params" / "robots" / "cbk_pan_planar_3dof.toml"), "--out",
                 str(tmp_path / "root")])
    err = capsys.readouterr().err
    assert code == 2 and "is not a generated model folder" in err and "notes.txt" in err, err
    assert [p.name for p in mine.iterdir()] == ["notes.txt"] and (mine / "notes.txt").read_text() == "my notes"
    assert [p.name for p in (tmp_path / "root").iterdir()] == ["cbk-pan-planar-3dof"]        # no lock file either
