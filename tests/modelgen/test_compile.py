"""modelgen.compile: which sources make a model's library (the generated units that exist, the
kernels of the robot's kind), each unit compiled at its group's optimisation level, the library
swapped into place only when complete, the build stamp's hashes, the portable-build switch, and the
errors of a missing compiler, a unit that does not compile and objects that do not link.

The compilations here are of tiny hand-written units (the kernels left out), so they take a
fraction of a second; the real models' builds are tested in test_build.py."""
from __future__ import annotations

import ctypes
import hashlib
import json
import os
import subprocess
from pathlib import Path
from types import SimpleNamespace

import pytest

from modelgen import compile as mc
from modelgen.errors import BuildError
from modelgen.settings import PORTABLE_ENV

PLANAR = SimpleNamespace(kind="planar", c_name="x")
SPATIAL = SimpleNamespace(kind="spatial", c_name="x")


def sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_kernel_sources_per_kind_exist_and_cover_every_kernel():
    planar, spatial = mc.kernel_sources(PLANAR), mc.kernel_sources(SPATIAL)
    assert [p.name for p in planar] == ["collision.c", "search.c", "verify.c", "postprocess.c", "shoot.c",
                                        "lanes.c", "separation.c"]
    assert [p.name for p in spatial] == ["collision3d.c", "path3d.c", "verify3d.c", "nearest3d.c"]
    # No kernel file is left uncompiled by both kinds.
    assert {p.name for p in planar + spatial} == {p.name for p in mc.KERNELS.glob("*.c")}


def test_generated_sources_lists_the_existing_units_in_group_order(tmp_path):
    for name in ("x_other.c", "x.c", "y.c", "x_verify.h", "x_extra.c"):
        (tmp_path / name).write_text("")
    assert mc.generated_sources(PLANAR, tmp_path) == [tmp_path / "x.c", tmp_path / "x_other.c"]


def test_flags_are_the_settings_and_json_round_trip():
    want = {"common": ["-fPIC", "-std=c99", "-fopenmp-simd"], "kernels": "-O2",
            "generated": {"": "-O2", "_verify": "-O1", "_other": "-O0", "_refine": "-O1", "_lanes": "-O2"},
            "units": {"_lanes": ["-fno-math-errno"]}}
    assert mc.flags() == want and json.loads(json.dumps(mc.flags())) == want


@pytest.fixture
def units(tmp_path, monkeypatch):
    """A model folder with three tiny generated units and a header; no kernels compiled."""
    monkeypatch.setattr(mc, "kernel_sources", lambda robot: [])
    folder = tmp_path / "model"
    folder.mkdir()
    (folder / "x.c").write_text("double x_main(void) { return 1.5; }\n")
    (folder / "x_verify.c").write_text("double x_verify(void) { return 2.5; }\n")
    (folder / "x_other.c").write_text("double x_other(void) { return -4.0; }\n")
    (folder / "x.h").write_text("double x_main(void);\n")
    return folder


def test_compile_into_builds_each_unit_at_its_level_and_stamps_the_sources(units, monkeypatch):
    calls, real_run = [], subprocess.run
    monkeypatch.setattr(subprocess, "run", lambda cmd, **kw: calls.append(cmd) or real_run(cmd, **kw))
    lib = units / "build" / "libx.so"
    assert mc.compile_into(PLANAR, units, lib) == lib
    # The units' compilations (not the probe of the compiler's native flags, test_native_build.py).
    level = {Path(c[c.index("-c") + 1]).name: c[1] for c in calls if "-c" in c and "probe.c" not in c[-3]}
    assert level == {"x.c": "-O2", "x_verify.c": "-O1", "x_other.c": "-O0"}
    loaded = ctypes.CDLL(str(lib))
    for name, value in (("x_main", 1.5), ("x_verify", 2.5), ("x_other", -4.0)):
        fn = getattr(loaded, name)
        fn.restype = ctypes.c_double
        assert fn() == value
    stamp = json.loads((lib.parent / "stamp.json").read_text())
    assert stamp["compiler"] == "cc" and stamp["cflags"] == mc.flags()
    want = {name: sha(units / name) for name in ("x.c", "x_verify.c", "x_other.c", "x.h")}
    headers = [f for f in os.listdir(mc.KERNELS) if f.endswith(".h")]
    assert "kd_distance.h" in headers and "quaternion.h" in headers
    assert stamp["sources_sha256"] == want | {name: sha(mc.KERNELS / name) for name in headers}
    # Nothing else is left in build/: the objects' temporary folder and the stamp's temporary are gone.
    assert sorted(p.name for p in lib.parent.iterdir()) == ["libx.so", "stamp.json"]


def test_build_stamp_follows_a_source_edit_and_skips_missing_files(units):
    before = mc.build_stamp(PLANAR, units)["sources_sha256"]
    assert "model_config.h" not in before and "x.h" in before
    (units / "x_other.c").write_text("double x_other(void) { return 4.0; }\n")
    after = mc.build_stamp(PLANAR, units)["sources_sha256"]
    assert {k for k in before if before[k] != after[k]} == {"x_other.c"}


def test_a_unit_that_does_not_compile_names_it_and_keeps_the_old_library(units):
    (units / "x_verify.c").write_text("double x_verify(void) { return 2.5 }\n")     # missing ';'
    lib = units / "build" / "libx.so"
    lib.parent.mkdir()
    lib.write_bytes(b"the previous library")
    with pytest.raises(BuildError, match=r"compiling .*x_verify\.c failed") as info:
        mc.compile_into(PLANAR, units, lib)
    assert "error" in str(info.value)                   # the compiler's own message follows
    assert lib.read_bytes() == b"the previous library"
    assert [p.name for p in lib.parent.iterdir()] == ["libx.so"]     # no stamp, no temporaries


def test_objects_that_do_not_link_name_the_library(units):
    (units / "x_other.c").write_text("double x_main(void) { return 3.0; }\n")     # defined twice
    lib = units / "build" / "libx.so"
    with pytest.raises(BuildError, match=r"linking libx\.so failed"):
        mc.compile_into(PLANAR, units, lib)
    assert not lib.exists() and list(lib.parent.iterdir()) == []


@pytest.mark.parametrize("value, native", [(None, True), ("", True), ("0", True), ("no", True), ("1", False),
                                           ("true", False), (" Yes ", False), ("ON", False)])
def test_native_build_unless_the_portable_variable_says_so(monkeypatch, value, native):
    if value is None:
        monkeypatch.delenv(PORTABLE_ENV, raising=False)
    else:
        monkeypatch.setenv(PORTABLE_ENV, value)
    assert mc.native_requested() is native
    if not native:
        assert "-march=native" not in mc.machine_flags() and mc.build_stamp(PLANAR, mc.KERNELS)["cpu"] is None


def test_no_compiler_on_path_is_a_build_error_naming_it(units, monkeypatch):
    monkeypatch.setattr(mc, "COMPILER", "no-such-compiler-here")
    with pytest.raises(BuildError, match="no C compiler: 'no-such-compiler-here' is not on PATH"):
        mc.compile_into(PLANAR, units, units / "build" / "libx.so")


def test_the_flag_probe_asks_the_compiler_in_use(monkeypatch):
    """The probe's answers are per compiler: one that is not there accepts nothing (and a later
    compile says it is missing), whatever the system compiler answered before."""
    monkeypatch.delenv(mc.PORTABLE_ENV, raising=False)
    mc.machine_flags()                                  # the system compiler's answers, cached
    monkeypatch.setattr(mc, "COMPILER", "no-such-compiler-here")
    assert mc.machine_flags() == []
