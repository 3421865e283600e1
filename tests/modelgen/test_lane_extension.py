"""The PVM extension in SIMD lanes (modelgen/kernels/lanes.c, extend_pvm_lanes) against the generated
extend_pvm: bit for bit with libm's sines, to rounding with lane_math.h's; the very torque of
extend_pvm; the same doubles from a scalar build; each extension's result independent of the others
in its call; extend_pvm's answer for a state beyond lane_math.h's range; one at a time in a model
without the lane unit."""
from __future__ import annotations

import numpy as np
import pytest
from lane_build import build

from modelgen.compile import KERNELS
from planner.scenario import PlannerSettings
from planner.search.extend import PVMExtender, PVMLaneExtender

ROBOTS = ("cbk_pan_planar_3dof", "servicer_planar_5dof")


@pytest.fixture(scope="module", params=ROBOTS)
def model(request, planar_models):
    return planar_models[request.param]


def settings(direction_scaling: str = "inertia") -> PlannerSettings:
    return PlannerSettings(torque_scaling=direction_scaling)


def cases(model, seed, count=37):
    """Random nodes (rates up to 1.5 rad/s) and seeds around them, of both trees' directions and both
    torque scalings."""
    rng = np.random.default_rng(seed)
    for direction in (+1, -1):
        for scaling in ("inertia", "none"):
            near = rng.uniform(-1.5, 1.5, (count, model.node_size))
            seeds = near + rng.uniform(-1.0, 1.0, (count, model.node_size))
            yield settings(scaling), direction, near, seeds


def own_build(tmp, model, **kind):
    """The lane unit, the generated unit (extend_pvm, pvm_torque, propagate) and lanes.c, compiled here."""
    folder = model.library.parent.parent
    c = model.robot.c_name
    sources = [folder / f"{c}_lanes.c", folder / f"{c}.c", KERNELS / "lanes.c"]
    return build(tmp, f"{c}_ext_{'_'.join(f'{k}{v}' for k, v in kind.items())}", sources, include=[folder], **kind)


def test_the_lane_extension_agrees_with_extend_pvm_to_rounding_and_has_its_torque(model):
    # The sines differ by an ulp at most; 16 right-hand sides amplify that (as for propagate_lanes,
    # tests/modelgen/test_lane_propagation.py).  The torque is computed before any lane sine.
    for s, direction, near, seeds in cases(model, 1):
        want_states, want_u = PVMExtender(model, s, direction)(near, seeds)
        got_states, got_u = PVMLaneExtender(model, s, direction)(near, seeds)
        assert np.array_equal(got_u, want_u)
        assert np.all(np.abs(got_states - want_states) <= 1e-11 * (1 + np.abs(want_states)))
        assert not np.array_equal(got_states, want_states)      # lane_math.h's sines, not libm's


def test_with_libms_sines_it_is_extend_pvm_bit_for_bit(model, tmp_path):
    lib = own_build(tmp_path, model, libm=True)
    for s, direction, near, seeds in cases(model, 2):
        want = PVMExtender(model, s, direction)(near, seeds)
        got = PVMLaneExtender(model, s, direction, lib=lib)(near, seeds)
        assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])


def test_a_scalar_build_computes_the_same_doubles(model, tmp_path):
    lib = own_build(tmp_path, model, vector=False)
    for s, direction, near, seeds in cases(model, 3, count=13):
        scalar = PVMLaneExtender(model, s, direction, lib=lib)(near, seeds)
        vector = PVMLaneExtender(model, s, direction)(near, seeds)
        assert np.array_equal(scalar[0], vector[0]) and np.array_equal(scalar[1], vector[1])


def test_each_extension_gets_its_own_result_whatever_its_call(model):
    """The search extends two nodes per call and the Python reference one: a lane's result must not
    depend on the others (nor on a short last group, which repeats its last extension)."""
    s, direction, near, seeds = next(cases(model, 4, count=11))
    lanes = PVMLaneExtender(model, s, direction)
    full = lanes(near, seeds)
    for count in (1, 2, 3, 5, 8):
        part = lanes(near[:count], seeds[:count])
        assert np.array_equal(part[0], full[0][:count]) and np.array_equal(part[1], full[1][:count])
    one = [lanes(near[i:i + 1], seeds[i:i + 1]) for i in range(len(near))]
    assert np.array_equal(np.concatenate([o[0] for o in one]), full[0])
    reverse = lanes(near[::-1], seeds[::-1])
    assert np.array_equal(reverse[0], full[0][::-1])


def test_an_angle_beyond_the_lane_range_gets_extend_pvms_answer(model):
    s, direction, near, seeds = next(cases(model, 5, count=3))
    near[1, model.n] = 3e5                      # the last joint angle of the second extension
    want = PVMExtender(model, s, direction)(near, seeds)
    got = PVMLaneExtender(model, s, direction)(near, seeds)
    # The whole group goes to extend_pvm: its other extensions get libm's sines too.
    assert np.array_equal(got[0], want[0], equal_nan=True) and np.array_equal(got[1], want[1])


def test_bad_shapes_are_refused(model):
    lanes = PVMLaneExtender(model, settings(), +1)
    with pytest.raises(ValueError, match="PVM lane extension"):
        lanes(np.zeros((2, model.node_size + 1)), np.zeros((2, model.node_size)))
    with pytest.raises(ValueError, match="PVM lane extension"):
        lanes(np.zeros((2, model.node_size)), np.zeros((3, model.node_size)))


def test_a_model_without_the_lane_unit_extends_one_at_a_time(no_lane_model):
    """Robots with more joints than LANE_MAX_JOINTS get no lane unit (here: the limit lowered to 0
    for the 1-link test robot, tests/conftest.py); their extend_pvm_lanes is the generated extend_pvm."""
    small = no_lane_model
    for s, direction, near, seeds in cases(small, 6, count=5):
        want = PVMExtender(small, s, direction)(near, seeds)
        got = PVMLaneExtender(small, s, direction)(near, seeds)
        # (the batched generated function gives a 1-joint robot's torques as a vector)
        assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], np.reshape(want[1], got[1].shape))


def test_each_extension_of_a_call_has_its_own_gains(model):
    """The search puts tree 1 (+dt) and tree 2 (-dt) in one call: every extension of a call is
    computed with its own gains row (direction, dt, torque scaling and gains mixed here)."""
    rng = np.random.default_rng(7)
    lanes = PVMLaneExtender(model, settings(), +1)
    for count in (2, 5, 8):
        near = rng.uniform(-1.5, 1.5, (count, model.node_size))
        seeds = np.ascontiguousarray((near + rng.uniform(-1.0, 1.0, near.shape))[:, :model.n + 1])
        gains = np.column_stack([rng.uniform(0.2, 1.0, count), rng.uniform(0.5, 3.0, count),
                                 rng.uniform(0.1, 0.5, count), rng.choice([1.0, -1.0], count),
                                 rng.uniform(0.2, 0.6, count), rng.choice([0.0, 1.0], count)])
        states = np.empty((count, model.substeps, model.node_size))
        torques = np.empty((count, model.n))
        assert lanes.lane_fn(count, near.ctypes.data, seeds.ctypes.data, gains.ctypes.data, states.ctypes.data,
                             torques.ctypes.data) == 0
        for e in range(count):
            want_states, want_u = model.fn["extend_pvm"](near[e], seeds[e], gains[e])
            assert np.array_equal(torques[e], np.ravel(want_u))
            want = np.asarray(want_states).reshape(model.substeps, model.node_size)
            assert np.all(np.abs(states[e] - want) <= 1e-11 * (1 + np.abs(want)))
