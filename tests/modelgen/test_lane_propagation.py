"""The lane propagation (modelgen/kernels/lanes.c) against the generated propagate: bit for bit with
libm's sines, to rounding with lane_math.h's; the same doubles from a scalar build, and with or
without the wide lane unit of AVX-512 CPUs; libm's answer for a state whose angles are beyond
lane_math.h's range; any number of torques."""
from __future__ import annotations

import json
import shutil
import subprocess

import numpy as np
import pytest
from lane_build import build, vectorised_loops

from modelgen.compile import KERNELS, wide_lane_flags
from planner.search.extend import LanePropagator

ROBOTS = ("cbk_pan_planar_3dof", "servicer_planar_5dof")


def generated(model, x0, u, dt):
    return np.stack([model.fn["propagate"](x0, row, dt) for row in u]).reshape(len(u), -1, len(x0))


def cases(model, seed, count=40, torques=9):
    rng = np.random.default_rng(seed)
    umax = np.array([link.max_torque for link in model.robot.links])
    for _ in range(count):
        yield (rng.uniform(-1.5, 1.5, model.node_size), rng.uniform(-1, 1, (torques, model.n)) * umax,
               float(rng.choice([0.3, -0.3])))


@pytest.fixture(scope="module", params=ROBOTS)
def model(request, planar_models):
    return planar_models[request.param]


def own_build(tmp, model, wide=False, wide_extra=(), **kind):
    """The lane unit, the generated unit with propagate (the fallback) and lanes.c, compiled here;
    with ``wide``, the lane unit's wide build too (with ``wide_extra`` flags)."""
    return LanePropagator(model, own_library(tmp, model, wide, wide_extra, **kind))


def own_library(tmp, model, wide=False, wide_extra=(), **kind):
    folder = model.library.parent.parent
    c = model.robot.c_name
    sources = [folder / f"{c}_lanes.c", folder / f"{c}.c", KERNELS / "lanes.c"]
    name = f"{c}_{'_'.join(f'{k}{v}' for k, v in kind.items())}{'_wide' * wide}{len(wide_extra)}"
    return build(tmp, name, sources, include=[folder], **kind,
                 wide=(model.robot, sources[0], tuple(wide_extra)) if wide else None)


def wide_active(model, lib=None) -> bool:
    """Whether a build's propagate_lanes runs wide groups (lanes.c's check passed)."""
    return (lib or model.lib)[f"{model.robot.c_name}_lanes_wide_active"]() == 1


def mixed_case(model, narrow):
    """A node and 8 torques of which the 5th, and no other, takes an angle beyond lane_math.h's
    range: in 4-lane groups the first group gets lane_math.h's sines and the second libm's (its
    fallback), so a wide group that fell back any other way would show."""
    umax = np.array([link.max_torque for link in model.robot.links])
    rng = np.random.default_rng(5)
    for delta in (0.03, 0.1, 0.3):
        x0 = np.zeros(model.node_size)
        x0[1:3] = 0.7, -0.4
        x0[model.n] = 1e5 - delta                   # the last joint just inside the range
        u = rng.uniform(-1, 1, (200, model.n)) * umax
        libm = [np.array_equal(narrow(x0, u[i:i + 1], 0.3), generated(model, x0, u[i:i + 1], 0.3)) for i in range(200)]
        inside = [i for i in range(200) if not libm[i]]           # lane_math.h's sines: inside the range
        for far in (i for i in range(200) if libm[i]):
            if len(inside) < 7:
                break
            uu = u[[*inside[:4], far, *inside[4:7]]]
            got, want = narrow(x0, uu, 0.3), generated(model, x0, uu, 0.3)
            if np.array_equal(got[4:], want[4:]) and not np.array_equal(got[:4], want[:4]):
                return x0, uu
    pytest.fail("no node with one torque beyond the range among 200")


def has_wide_unit(model) -> bool:
    """Whether the model's library was built with the wide lane unit (its build stamp)."""
    return bool(json.loads((model.library.parent / "stamp.json").read_text()).get("wide_lanes"))


needs_wide = pytest.mark.skipif(not wide_lane_flags(type("R", (), {"c_name": "x"})()),
                                reason="no wide lane unit here: the CPU has no AVX-512 (or the build is portable)")


def test_the_models_lane_propagation_agrees_with_propagate_to_rounding(model):
    # The sines differ by an ulp at most; 16 right-hand sides amplify that, the 5-joint arm's
    # (random states up to 1.5 rad/s) to 1e-12 relative (measured), the 3-joint arm's to 1e-15.
    lanes = LanePropagator(model)
    for x0, u, dt in cases(model, 1):
        want = generated(model, x0, u, dt)
        assert np.all(np.abs(lanes(x0, u, dt) - want) <= 1e-11 * (1 + np.abs(want)))


def test_with_libms_sines_it_is_propagate_bit_for_bit(model, tmp_path):
    lanes = own_build(tmp_path, model, libm=True)
    for x0, u, dt in cases(model, 2):
        assert np.array_equal(lanes(x0, u, dt), generated(model, x0, u, dt))


def test_a_scalar_build_computes_the_same_doubles(model, tmp_path):
    scalar, vector = own_build(tmp_path, model, vector=False), LanePropagator(model)
    for x0, u, dt in cases(model, 3, count=20):
        assert np.array_equal(scalar(x0, u, dt), vector(x0, u, dt))


def test_angles_beyond_the_lane_range_get_propagates_answer(model):
    lanes = LanePropagator(model)
    x0, u, dt = next(cases(model, 4))
    x0[model.n] = 3e5                                # the last joint angle: beyond at the first sine
    assert np.array_equal(lanes(x0, u, dt), generated(model, x0, u, dt))
    # From 0 at 1e6 rad/s the angle passes 1e5 during the second substep, after the first row was
    # written: the group's rows are all rewritten.  (A lane's answer then depends on its group:
    # the three others get libm's sines too.)
    # (At such rates the arm's dynamics blow up to NaN by the last rows, in both.)
    x0[model.n], x0[-1] = 0.0, 1e6
    got = lanes(x0, u, dt)
    assert np.isfinite(got[:, 0]).all() and np.array_equal(got, generated(model, x0, u, dt), equal_nan=True)


def test_the_committed_lane_units_are_vectorised(model, tmp_path):
    """One vectorised loop per lane function (a branch in the body, such as an errno check of sqrt,
    would leave the loop scalar without failing anything else)."""
    folder = model.library.parent.parent
    assert len(vectorised_loops(tmp_path, folder / f"{model.robot.c_name}_lanes.c", include=[folder])) == 2


def test_any_number_of_torques_gives_each_its_own_propagation(model):
    lanes = LanePropagator(model)
    x0, u, dt = next(cases(model, 5, torques=11))
    full = lanes(x0, u, dt)
    for count in (1, 3, 4, 5, 8):
        assert np.array_equal(lanes(x0, u[:count], dt), full[:count])
    assert np.array_equal(lanes(x0, u[::-1], dt), full[::-1])     # a torque's lane does not matter


def test_a_model_without_the_lane_unit_propagates_torque_by_torque(no_lane_model):
    """Robots with more joints than LANE_MAX_JOINTS get no lane unit (here: the limit lowered to 0
    for the 1-link test robot, tests/conftest.py); their propagate_lanes is the generated propagate."""
    lanes = LanePropagator(no_lane_model)
    for x0, u, dt in cases(no_lane_model, 6, count=10, torques=3):
        assert np.array_equal(lanes(x0, u, dt), generated(no_lane_model, x0, u, dt))


def test_the_wide_groups_give_the_narrow_groups_doubles(model, tmp_path):
    """With the wide unit (built here on any CPU) every propagation is what it is without it, for any
    number of torques, where every angle is beyond lane_math.h's range, and where one torque's is."""
    lib = own_library(tmp_path, model, wide=True)
    assert wide_active(model, lib)
    wide, narrow = LanePropagator(model, lib), own_build(tmp_path, model)
    for x0, u, dt in cases(model, 7, count=10, torques=27):
        for count in (27, 5, 8, 9, 12, 13):
            assert np.array_equal(wide(x0, u[:count], dt), narrow(x0, u[:count], dt))
    x0, u, dt = next(cases(model, 8, torques=27))
    x0[model.n] = 3e5                                # beyond the range: the wide groups are done again
    assert np.array_equal(wide(x0, u, dt), narrow(x0, u, dt))
    x0[model.n], x0[-1] = 0.0, 1e6
    assert np.array_equal(wide(x0, u, dt), narrow(x0, u, dt), equal_nan=True)
    x0, u = mixed_case(model, narrow)
    assert np.array_equal(wide(x0, u, 0.3), narrow(x0, u, 0.3))


def test_a_wide_unit_that_computes_other_doubles_is_not_used(model, tmp_path):
    """lanes.c checks the wide unit against the narrow one at its first call: one with libm's sines
    (other doubles than the narrow unit's lane_math.h) is left unused, and the answers are narrow."""
    lib = own_library(tmp_path, model, wide=True, wide_extra=("-DSR_LANE_LIBM",))
    assert not wide_active(model, lib)
    x0, u, dt = next(cases(model, 10, torques=27))
    assert np.array_equal(LanePropagator(model, lib)(x0, u, dt), own_build(tmp_path, model)(x0, u, dt))


def test_with_libms_sines_the_wide_groups_are_propagate_bit_for_bit(model, tmp_path):
    lib = own_library(tmp_path, model, wide=True, libm=True)
    assert wide_active(model, lib)
    lanes = LanePropagator(model, lib)
    for x0, u, dt in cases(model, 9, count=20, torques=27):
        assert np.array_equal(lanes(x0, u, dt), generated(model, x0, u, dt))


@needs_wide
def test_the_models_wide_unit_is_in_use_and_gives_the_narrow_doubles(model, tmp_path):
    assert has_wide_unit(model) and wide_active(model)
    wide, narrow = LanePropagator(model), own_build(tmp_path, model)
    for x0, u, dt in cases(model, 11, count=10, torques=27):
        assert np.array_equal(wide(x0, u, dt), narrow(x0, u, dt))


@needs_wide
def test_the_wide_unit_is_vectorised_without_fused_multiply_adds(model, tmp_path):
    """AVX-512 has fused multiply-adds of its own (-mno-fma does not forbid them): none may appear in
    the wide unit, whose doubles must be the narrow unit's."""
    folder = model.library.parent.parent
    unit = folder / f"{model.robot.c_name}_lanes.c"
    # Both lane loops and their two reductions of the range flags (which 4 lanes leave scalar),
    # in 512-bit vectors.
    report = vectorised_loops(tmp_path, unit, include=[folder], flags=wide_lane_flags(model.robot))
    assert len(report) == 4 and all("64 byte vectors" in line for line in report)
    if shutil.which("objdump") is None:
        pytest.skip("no objdump to read the library's instructions")
    asm = subprocess.run(["objdump", "-d", "--no-show-raw-insn", str(model.library)], check=True,
                         capture_output=True, text=True).stdout
    for fn in ("rhs_lanes_wide", "rate_lanes_wide"):
        body = asm.split(f"<{model.robot.c_name}_{fn}>:\n", 1)[1].split("\n\n", 1)[0]
        assert "zmm" in body, fn
        assert not any(op in body for op in ("vfmadd", "vfmsub", "vfnmadd", "vfnmsub")), fn
