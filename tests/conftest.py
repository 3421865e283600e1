"""Shared fixtures: the standard test robots (tests/models.py), built once per session.

Generating and compiling a model takes a few seconds, so the four test robots are built
together on first use into one session temporary folder.  Models of robot files outside
params/robots/ go to the user cache: the tests point it at a temporary folder (inherited by the
commands they run), so a test run never writes into the home folder.
"""
from __future__ import annotations

import os
import shutil
import tempfile
from concurrent.futures import ThreadPoolExecutor

import pytest
from models import write_robot  # tests/ is on sys.path (pytest's default rootdir-based import)

from modelgen.spec import load_robot

LINK_COUNTS = (1, 2, 3, 4)
os.environ["XDG_CACHE_HOME"] = _CACHE = tempfile.mkdtemp(prefix="spacerrt-test-cache-")


def pytest_sessionfinish(session, exitstatus):
    shutil.rmtree(_CACHE, ignore_errors=True)


def pytest_collection_modifyitems(items):
    """Tests of the four freshly built test models are slow (about 20 s to build them)."""
    for item in items:
        if "models" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.slow)


@pytest.fixture(scope="session")
def robot_files(tmp_path_factory):
    """{n: path of the n-link test robot file}."""
    folder = tmp_path_factory.mktemp("robots")
    return {n: write_robot(folder, n) for n in LINK_COUNTS}


@pytest.fixture(scope="session")
def robots(robot_files):
    """{n: Robot}."""
    return {n: load_robot(p) for n, p in robot_files.items()}


@pytest.fixture(scope="session")
def models(robots, robot_files, tmp_path_factory):
    """{n: planner.model.Model} of the test robots, generated and compiled into a session
    temporary folder.  Generation (SymPy, CasADi) runs in this thread, one model after the
    other; only the C compilations (subprocesses) run two at a time."""
    from modelgen.build import compile_library, generate
    from planner.model import load_model

    root = tmp_path_factory.mktemp("generated")
    for n in LINK_COUNTS:
        generate(robots[n], root)
    with ThreadPoolExecutor(max_workers=2) as pool:
        # Largest first: the 4-link model is the slowest to compile.
        list(pool.map(lambda n: compile_library(robots[n], root), reversed(LINK_COUNTS)))
    messages = []
    built = {n: load_model(robot_files[n], root, log=messages.append) for n in LINK_COUNTS}
    assert not messages, f"the freshly built test models were rebuilt on loading: {messages}"
    return built


@pytest.fixture(scope="session")
def planar_models(models):
    """{key: Model} for every key of ``models.PLANAR_ROBOTS``: the test robots (``models``) and the
    repository's planar robots, loaded from the committed generated/ folder (compiled there if
    needed)."""
    from pathlib import Path

    from models import REPOSITORY_PLANAR

    from planner.model import load_model

    params = Path(__file__).resolve().parents[1] / "params" / "robots"
    return {**models, **{stem: load_model(params / f"{stem}.toml") for stem in REPOSITORY_PLANAR}}


@pytest.fixture(scope="session")
def no_lane_model(robot_files, tmp_path_factory):
    """The 1-link test robot built as a model without the lane unit (LANE_MAX_JOINTS lowered to 0
    while it is generated, as for robots of more joints than the limit)."""
    from modelgen import build
    from modelgen.spec import load_robot as load
    from planner.model import load_model

    root = tmp_path_factory.mktemp("no_lanes")
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(build, "LANE_MAX_JOINTS", 0)
        robot = load(robot_files[1])
        build.generate(robot, root)
        build.compile_library(robot, root)
        model = load_model(robot_files[1], root, log=lambda m: None)   # under the same limit: no rebuild
    folder = model.library.parent.parent
    assert not list(folder.glob("*_lanes.c")) and "#define SR_HAS_LANES 0" in (folder / "model_config.h").read_text()
    return model


@pytest.fixture(scope="session")
def repository_models():
    """Every robot of params/robots/, built into the repository's generated/ folder if it is not
    already.  Command-line tests that read a command's stderr use it: in a fresh clone the first
    command to load a model prints its compile message, which is not the output under test."""
    from pathlib import Path

    from planner.model import load_model

    params = Path(__file__).resolve().parents[1] / "params" / "robots"
    return {path.stem: load_model(path) for path in sorted(params.glob("*.toml"))}


# --- Spatial test models (tests/spatial_models.py), built once per session ----------------------

@pytest.fixture(scope="session")
def spatial_models(tmp_path_factory):
    """{name: planner.model.spatial.SpatialModel}: the random test robots and the reference robots
    of params/robots/, generated and compiled into a session temporary folder (two compilations
    at a time)."""
    import warnings
    from pathlib import Path

    from spatial_models import RANDOM_ROBOTS, SPATIAL_REFERENCE, write_random_robot

    from modelgen.build import compile_library, generate
    from planner.model.spatial import load_spatial_model

    folder = tmp_path_factory.mktemp("spatial_robots")
    params = Path(__file__).resolve().parents[1] / "params" / "robots"
    files = {name: write_random_robot(folder, name) for name in RANDOM_ROBOTS}
    files.update({p.stem: p for p in (params / f for f in SPATIAL_REFERENCE)})
    root = tmp_path_factory.mktemp("spatial_generated")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")             # the random URDFs name meshes on purpose
        robots = {name: load_robot(path) for name, path in files.items()}
    for robot in robots.values():
        generate(robot, root)
    with ThreadPoolExecutor(max_workers=2) as pool:
        list(pool.map(lambda r: compile_library(r, root), robots.values()))
    messages = []
    built = {name: load_spatial_model(robot, root, log=messages.append) for name, robot in robots.items()}
    assert not messages, f"the freshly built spatial models were rebuilt on loading: {messages}"
    return built
