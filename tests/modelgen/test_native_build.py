"""The native build (modelgen.compile): the hot units compiled for this CPU, nothing else; a
portable build on request; a library from another CPU compiled again; and the same doubles
either way, for a planar search (with the PVM plain and in SIMD lanes), a spatial 6-joint PVM
extension and the 5-joint planar propagation and PVM extension (plain and in SIMD lanes)."""
from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from modelgen import compile as mc
from modelgen.settings import LIBRARY_FLAGS, NATIVE_FLAGS, PORTABLE_ENV

REPO = Path(__file__).resolve().parents[2]
PLANAR = SimpleNamespace(kind="planar", c_name="x")


@pytest.fixture
def units(tmp_path, monkeypatch):
    """Three tiny generated units, one per optimisation group; no kernels."""
    monkeypatch.setattr(mc, "kernel_sources", lambda robot: [])
    folder = tmp_path / "model"
    folder.mkdir()
    for suffix, value in (("", 1.0), ("_verify", 2.0), ("_other", 3.0)):
        (folder / f"x{suffix}.c").write_text(f"double x{suffix}_f(void) {{ return {value}; }}\n")
    return folder


def compiled_flags(units, monkeypatch):
    """{unit: the command line it was compiled with} of one compile_into."""
    calls, real_run = [], subprocess.run
    monkeypatch.setattr(subprocess, "run", lambda cmd, **kw: calls.append(cmd) or real_run(cmd, **kw))
    mc.compile_into(PLANAR, units, units / "build" / "libx.so")
    return {Path(c[c.index("-c") + 1]).name: c for c in calls if "-c" in c and "probe.c" not in c[-3]}


def test_only_the_hot_unit_is_compiled_for_this_cpu(units, monkeypatch):
    monkeypatch.delenv(PORTABLE_ENV, raising=False)
    if not mc.machine_flags():
        pytest.skip(f"the compiler '{mc.COMPILER}' does not accept {' '.join(NATIVE_FLAGS)}")
    cmds = compiled_flags(units, monkeypatch)
    native = {name for name, cmd in cmds.items() if all(f in cmd for f in NATIVE_FLAGS)}
    assert native == {"x.c"}
    # The library flags, where the compiler takes them, go to the same units and no others.
    assert {name for name, cmd in cmds.items() if set(LIBRARY_FLAGS) & set(cmd)} <= {"x.c"}
    stamp = json.loads((units / "build" / "stamp.json").read_text())
    assert stamp["native"] is True and stamp["cpu"] == mc.cpu_fingerprint()
    assert stamp["machine_flags"] == mc.machine_flags() and set(NATIVE_FLAGS) <= set(stamp["machine_flags"])


def test_a_portable_build_uses_no_native_flag_and_says_so(units, monkeypatch):
    monkeypatch.setenv(PORTABLE_ENV, "1")
    assert not set(NATIVE_FLAGS) & set(mc.machine_flags())
    cmds = compiled_flags(units, monkeypatch)
    assert not any(f in cmd for cmd in cmds.values() for f in NATIVE_FLAGS)
    stamp = json.loads((units / "build" / "stamp.json").read_text())
    assert (stamp["native"], stamp["cpu"]) == (False, None)
    assert not set(NATIVE_FLAGS) & set(stamp["machine_flags"])


@pytest.mark.parametrize("avx512, portable, wide", [(True, False, True), (False, False, False), (True, True, False)])
def test_the_lane_unit_is_compiled_wide_too_on_an_avx512_cpu(units, monkeypatch, avx512, portable, wide):
    """A second build of the lane unit, WIDE_LANES wide, its functions renamed *_wide, with AVX-512
    allowed; none on a CPU without AVX-512 or in a portable build.  The stamp records it."""
    import ctypes

    from modelgen.settings import LANES, WIDE_DROP, WIDE_LANES

    monkeypatch.setattr(mc, "native_has_avx512", lambda: avx512)
    if portable:
        monkeypatch.setenv(PORTABLE_ENV, "1")
    else:
        monkeypatch.delenv(PORTABLE_ENV, raising=False)
    (units / "model_config.h").write_text(f"#ifndef SR_MODEL_CONFIG_H\n#define SR_MODEL_CONFIG_H\n"
                                          f"#define SR_LANES {LANES}\n#endif\n")
    (units / "x_lanes.c").write_text('#include "model_config.h"\nint x_rhs_lanes(void) { return SR_LANES; }\n')
    calls, real_run = [], subprocess.run
    monkeypatch.setattr(subprocess, "run", lambda cmd, **kw: calls.append(cmd) or real_run(cmd, **kw))
    mc.compile_into(PLANAR, units, units / "build" / "libx.so")
    lane_builds = [cmd for cmd in calls if "-c" in cmd and cmd[cmd.index("-c") + 1].endswith("x_lanes.c")]
    lib = ctypes.CDLL(str(units / "build" / "libx.so"))
    assert lib.x_rhs_lanes() == LANES
    stamp = json.loads((units / "build" / "stamp.json").read_text())
    if not wide:
        assert len(lane_builds) == 1 and not hasattr(lib, "x_rhs_lanes_wide") and stamp["wide_lanes"] is None
        return
    assert len(lane_builds) == 2 and lib.x_rhs_lanes_wide() == WIDE_LANES
    wide_cmd = next(cmd for cmd in lane_builds if str(mc.KERNELS / "lane_wide.h") in cmd)
    assert not set(WIDE_DROP) & set(wide_cmd) and "-ffp-contract=off" in wide_cmd
    assert stamp["wide_lanes"] == mc.wide_lane_flags(PLANAR) and mc.stamp_matches(PLANAR, units, stamp)
    # The flags are a record (they hold the checkout's path); another recipe (another width, say)
    # compiles the library again.
    assert mc.stamp_matches(PLANAR, units, stamp | {"wide_lanes": None})
    assert not mc.stamp_matches(PLANAR, units, stamp | {"wide_recipe": stamp["wide_recipe"] | {"lanes": 16}})


def test_a_library_from_another_cpu_or_build_mode_is_stale(units, monkeypatch):
    monkeypatch.delenv(PORTABLE_ENV, raising=False)
    now = mc.build_stamp(PLANAR, units)
    # What the compiler accepted is a record, not a condition: a compiler without -march=native
    # must not rebuild at every load.
    assert mc.stamp_matches(PLANAR, units, now | {"machine_flags": []})
    assert not mc.stamp_matches(PLANAR, units, now | {"cpu": "another cpu"})
    assert not mc.stamp_matches(PLANAR, units, now | {"requested_flags": list(NATIVE_FLAGS)})    # flags changed
    monkeypatch.setenv(PORTABLE_ENV, "1")
    assert not mc.stamp_matches(PLANAR, units, now)        # built native, a portable build asked for


def test_the_cpu_fingerprint_follows_the_feature_flags(monkeypatch, tmp_path):
    import builtins
    real_open = builtins.open

    def cpuinfo(flags):
        fake = tmp_path / f"cpuinfo-{len(flags)}"
        fake.write_text(f"processor\t: 0\nflags\t\t: {flags}\nprocessor\t: 1\nflags\t\t: {flags}\n")
        monkeypatch.setattr(builtins, "open", lambda p, *a, **k: real_open(fake if p == "/proc/cpuinfo" else p,
                                                                              *a, **k))
        return mc.cpu_fingerprint()

    assert cpuinfo("fpu sse2 avx2") == cpuinfo("fpu sse2 avx2")
    assert cpuinfo("fpu sse2 avx2") != cpuinfo("fpu sse2")


def built_with(model) -> set:
    """The machine flags a loaded model's library was compiled with (its build stamp)."""
    return set(json.loads((Path(model.library).parent / "stamp.json").read_text())["machine_flags"])


def copy_model(name: str, root: Path) -> None:
    """The committed generated sources of a repository robot, without its library."""
    shutil.copytree(REPO / "generated" / name, root / name, ignore=shutil.ignore_patterns("build", ".lock"))


def portable_build(native, stem: str, generated: str, tmp_path, monkeypatch):
    """The repository robot params/robots/<stem>.toml loaded from a portable build of its committed
    sources (generated/<generated>) in ``tmp_path``; skips the test unless ``native``, the same robot
    loaded from the repository, was built with the native flags."""
    from planner.model import load_model

    if not set(NATIVE_FLAGS) <= built_with(native):
        pytest.skip("the repository's library was not built with native flags")
    copy_model(generated, tmp_path)
    monkeypatch.setenv(PORTABLE_ENV, "1")
    return load_model(REPO / "params" / "robots" / f"{stem}.toml", tmp_path, log=lambda m: None)


@pytest.mark.slow
def test_a_portable_planar_build_grows_the_same_trees(repository_models, tmp_path, monkeypatch):
    from planner.pipeline import plan

    native = repository_models["cbk_pan_planar_3dof"]
    portable = portable_build(native, "cbk_pan_planar_3dof", "cbk-pan-planar-3dof", tmp_path, monkeypatch)
    assert not set(NATIVE_FLAGS) & built_with(portable)
    for settings in ({"pvm_arithmetic": "scalar"}, {}):   # the PVM in lanes (the default): AVX2's 4 doubles
                                                            # against SSE2's 2
        runs = [plan(REPO / "params" / "scenarios" / "scenario_a.toml", iterations=3000, seed=4, model=m,
                     smooth=False, refine=False, verify=False, settings=settings) for m in (native, portable)]
        a, b = (r.search for r in runs)
        assert a.pair == b.pair and a.distance == b.distance
        for ta, tb in zip(a.trees, b.trees):
            assert ta.count == tb.count
            assert np.array_equal(ta.nodes[:ta.count], tb.nodes[:tb.count])
            assert np.array_equal(ta.torques[:ta.count], tb.torques[:tb.count])


@pytest.mark.slow
def test_a_portable_spatial_build_extends_to_the_same_doubles(repository_models, tmp_path, monkeypatch):
    native = repository_models["ur5_servicer_6dof"]
    portable = portable_build(native, "ur5_servicer_6dof", "ur5-servicer-6dof", tmp_path, monkeypatch)
    rng = np.random.default_rng(5)
    count, n = 200, native.n
    quat = rng.normal(size=(count, 4))
    x0 = np.zeros((count, 7 + 2 * n))
    x0[:, :4] = quat / np.linalg.norm(quat, axis=1, keepdims=True)
    x0[:, 4:4 + n] = rng.uniform(-2, 2, (count, n))
    x0[:, 7 + n:] = rng.uniform(-0.3, 0.3, (count, n))
    seed = np.c_[x0[::-1, :4], rng.uniform(-2, 2, (count, n))]
    gains = np.tile([1.0, 2.0, 0.3, 1.0, 0.4, 1.0], (count, 1))
    for kind, args in (("extend_pvm", (x0, seed, gains)), ("propagate", (x0, gains[:, :n] * 0.1, gains[:, 2]))):
        want, got = (m.fn[kind].batch(*args) for m in (native, portable))
        want, got = (out if isinstance(out, tuple) else (out,) for out in (want, got))
        assert len(want) == len(got) and all(np.array_equal(w, g) for w, g in zip(want, got)), kind


@pytest.mark.slow
def test_a_portable_5_joint_planar_build_propagates_to_the_same_doubles(repository_models, tmp_path, monkeypatch):
    """The 5-joint model is where GCC 12 fused a multiply-add under -march=native without -mno-fma
    (11 of 300 random propagations differed); its lane propagation too."""
    from planner.scenario import PlannerSettings
    from planner.search.extend import PVMLaneExtender, TorquePermutationExtender

    native = repository_models["servicer_planar_5dof"]
    portable = portable_build(native, "servicer_planar_5dof", "servicer-planar-5dof", tmp_path, monkeypatch)
    rng = np.random.default_rng(6)
    count, n = 300, native.n
    x0 = rng.uniform(-1, 1, (count, 2 + 2 * n))
    u = rng.uniform(-2, 2, (count, n))
    seeds = rng.uniform(-1, 1, (count, 1 + n))
    gains = np.array([1.0, 2.0, 0.3, 1.0, 0.4, 1.0])
    for kind, args in (("propagate", (x0, u, 0.3)), ("extend_pvm", (x0, seeds, gains))):
        want, got = (m.fn[kind].batch(*args) for m in (native, portable))
        want, got = (out if isinstance(out, tuple) else (out,) for out in (want, got))
        assert len(want) == len(got) and all(np.array_equal(w, g) for w, g in zip(want, got)), kind
    settings = SimpleNamespace(torque_permutation_level=1.0, dt=0.3)
    extenders = [TorquePermutationExtender(m, settings, None, +1) for m in (native, portable)]   # no space: no choice
    for node in x0[:40]:
        assert np.array_equal(extenders[0].propagate(node), extenders[1].propagate(node))
    for direction in (+1, -1):
        want, got = (PVMLaneExtender(m, PlannerSettings(), direction)(x0, seeds) for m in (native, portable))
        assert np.array_equal(want[0], got[0]) and np.array_equal(want[1], got[1])
