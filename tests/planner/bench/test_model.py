"""planner.bench.model (``spacerrt bench-model``): its options are checked before anything is loaded, it
generates and compiles the robot into a temporary folder that it removes, and it times every generated
function of the robot's model, printing one line each and the propagation kernel's floor per
iteration.  Generation and compilation are replaced by recorders here (their cost is not under test);
the timed functions are those of the committed model."""
from __future__ import annotations

import math
import re
import tempfile
from pathlib import Path

import pytest

from planner.bench import model as bench_model
from planner.bench.model import run_model_benchmark
from planner.errors import UserError
from planner.model import load_model

REPO = Path(__file__).resolve().parents[3]
ROBOT = REPO / "params" / "robots" / "cbk_pan_planar_3dof.toml"


@pytest.mark.parametrize("kwargs, message", [
    (dict(batch=0), "--batch: an integer >= 1 expected, got 0"),
    (dict(batch=True), "--batch: an integer >= 1 expected, got True"),
    (dict(batch=2.0), "--batch: an integer >= 1 expected, got 2.0"),
    (dict(repeat=0), "--repeat: an integer >= 1 expected, got 0"),
    (dict(repeat=False), "--repeat: an integer >= 1 expected, got False"),
], ids=["batch 0", "batch True", "batch 2.0", "repeat 0", "repeat False"])
def test_bad_options_are_refused_before_the_robot_is_read(kwargs, message):
    with pytest.raises(UserError) as info:
        run_model_benchmark("no/such/robot.toml", **kwargs)
    assert str(info.value) == message


@pytest.fixture(scope="module")
def benchmark(tmp_path_factory):
    """One benchmark of the committed 3-joint model, small batches, its build steps recorded (and the
    system's temporary folder pointed into this test's)."""
    calls, lines, tmp = [], [], tmp_path_factory.mktemp("system-tmp")
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(tempfile, "tempdir", str(tmp))
        mp.setattr(bench_model, "generate", lambda robot, root: calls.append(("generate", robot.name, root)))
        mp.setattr(bench_model, "compile_library", lambda robot, root: calls.append(("compile", robot.name, root)))
        figures = run_model_benchmark(ROBOT, batch=3, repeat=1, out=lines.append)
    return figures, lines, calls, tmp


def test_the_robot_is_generated_and_compiled_in_a_temporary_folder_that_is_removed(benchmark):
    _, _, calls, tmp = benchmark
    assert [c[:2] for c in calls] == [("generate", "cbk-pan-planar-3dof"), ("compile", "cbk-pan-planar-3dof")]
    folder = calls[0][2]
    assert calls[1][2] == folder and folder.parent == tmp     # a fresh temporary folder, not the checkout's
    assert not folder.exists() and list(tmp.iterdir()) == []


def test_every_function_of_the_model_gets_two_timings_in_microseconds(benchmark):
    figures = benchmark[0].functions
    assert list(figures) == list(load_model(ROBOT).fn)
    for kind, (single, batched) in figures.items():
        # In us: a call from Python through ctypes costs far more than 0.01 us on any machine (a figure in
        # seconds would be about 1e-6), and a batch of 3 carries that call's overhead over 3 items.
        assert 0.01 < single < 1e5 and 0.01 < batched < 1e5, (kind, single, batched)


def test_the_printout_has_a_line_per_function_the_kernels_floor_and_the_lane_costs(benchmark):
    measured, lines = benchmark[:2]
    figures = measured.functions
    assert lines[0].startswith("model cbk-pan-planar-3dof (3 joints), library ")
    assert lines[1].startswith("modelgen: generate ") and "load from cache" in lines[1]
    assert lines[2].endswith("(batch of 3)")
    rows = lines[3:-3]
    assert [row.split()[0] for row in rows] == list(figures)
    for row, (single, batched) in zip(rows, figures.values()):
        assert math.isclose(float(row.split()[1]), single, abs_tol=0.005)
        assert math.isclose(float(row.split()[2]), batched, abs_tol=0.0005)
    floor = re.fullmatch(r"propagation kernel \(extend_pvm, batched\): ([\d.]+) us per extension; floor for one "
                         r"BiRRT iteration \(2 extensions\): ([\d.]+) us", lines[-3])
    per_extension = figures["extend_pvm"][1]
    assert floor and math.isclose(float(floor[1]), per_extension, abs_tol=0.0005)
    assert math.isclose(float(floor[2]), 2 * per_extension, abs_tol=0.0005)
    lanes = re.fullmatch(r"torque permutation, 27 propagations per extension: propagate batched ([\d.]+) us, "
                         r"in SIMD lanes \(groups of (8 and 4|4)\) ([\d.]+) us per propagation \(([\d.]+)x\)",
                         lines[-2])
    scalar, vector = measured.lanes
    assert lanes and math.isclose(float(lanes[1]), scalar, abs_tol=0.0005)
    model = load_model(ROBOT)
    wide = model.lib[f"{model.robot.c_name}_lanes_wide_active"]() == 1          # the groups it says it ran
    assert lanes[2] == ("8 and 4" if wide else "4")
    assert math.isclose(float(lanes[3]), vector, abs_tol=0.0005)
    assert math.isclose(float(lanes[4]), scalar / vector, abs_tol=0.05)
    pvm = re.fullmatch(r"PVM extension, batched: extend_pvm ([\d.]+) us, in SIMD lanes ([\d.]+) us per extension "
                       r"\(([\d.]+)x\); floor for one BiRRT iteration with pvm_arithmetic = lanes \(its 2 extensions "
                       r"in one group of 4\): at most ([\d.]+) us", lines[-1])
    scalar, vector = measured.pvm_lanes
    assert pvm and math.isclose(float(pvm[1]), scalar, abs_tol=0.0005)
    assert math.isclose(float(pvm[2]), vector, abs_tol=0.0005)
    assert math.isclose(float(pvm[3]), scalar / vector, abs_tol=0.05)
    assert math.isclose(float(pvm[4]), 4 * vector, abs_tol=0.0005)
