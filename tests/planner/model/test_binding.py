"""planner.model.CompiledFunction: single calls, batches, shared arguments, errors, aliasing.

The single-call path copies into buffers owned by the function object; these tests check that
it agrees with the batch path everywhere, that it never hands out (or keeps using) those
buffers, and that it stays correct with two models and two threads.
"""
from __future__ import annotations

import threading

import numpy as np
import pytest

from planner.model import CompiledFunction, load_model

N = 3   # the test robot used here (tests/models.py), the size of the shipped arm


@pytest.fixture(scope="module")
def model(models):
    return models[N]


def random_inputs(f: CompiledFunction, rng, count=None):
    """Plausible arguments for f: one item each (scalars as floats) or ``count`` items."""
    args = []
    for name, size in f.inputs:
        shape = (size,) if count is None else (count, size)
        a = rng.uniform(-1.0, 1.0, shape)
        if name in ("gains", "dt"):     # gains, time step, direction of time: positive is plausible
            a = rng.uniform(0.05, 0.3, shape)
        if size == 1:
            a = float(a[0]) if count is None else a[:, 0]
        args.append(a)
    return args


def as_tuple(out):
    return out if isinstance(out, tuple) else (out,)


def test_every_function_single_matches_batch(model):
    rng = np.random.default_rng(1)
    for kind, f in model.fn.items():
        batch_args = random_inputs(f, rng, count=5)
        batch_out = as_tuple(f.batch(*batch_args))
        for i in range(5):
            single = as_tuple(f(*[a[i] for a in batch_args]))
            assert len(single) == len(batch_out) == len(f.outputs), kind
            for s, b, (name, r, c) in zip(single, batch_out, f.outputs):
                expected_shape = () if r == c == 1 else (r,) if c == 1 else (r, c)
                assert np.shape(s) == expected_shape == b.shape[1:], (kind, name)
                np.testing.assert_allclose(s, b[i], rtol=1e-13, atol=1e-14, err_msg=f"{kind}.{name}")


def test_single_argument_forms_agree(model):
    """Floats, 0-d arrays, lists, integer arrays and non-contiguous views give the same answer."""
    f = model.fn["sat_velocity"]        # (sat_angle, q, dsat_angle, dq)
    q = np.array([0.3, -0.4, 0.5])
    dq = np.array([0.1, 0.2, -0.3])
    reference = f(0.2, q, 0.05, dq)
    wide = np.zeros((3, 2))
    wide[:, 0] = dq
    for args in [(np.float64(0.2), q, np.array(0.05), dq),
                 (0.2, q.tolist(), 0.05, tuple(dq)),
                 (np.array(0.2), q, 0.05, wide[:, 0])]:          # strided view
        np.testing.assert_array_equal(f(*args), reference)
    assert f(0, np.zeros(3, dtype=int), 0, [0, 0, 0]).tolist() == [0.0, 0.0]    # at rest


def test_matrix_outputs_come_out_row_major_with_the_model_geometry(model):
    """joint_positions is (n+2) x 2 (satellite CoM, joints, tip): with the satellite at the origin
    and all angles zero, joint 1 is at the mount, the arm lies along x and the steps between
    points are the link lengths.  A transposed column-major copy would fail this."""
    f = model.fn["joint_positions"]
    robot = model.robot
    zeros = np.zeros(N)
    pts = f(0.0, zeros, model.system_com(0.0, zeros))      # the system CoM that puts r_s at 0
    assert pts.shape == (N + 2, 2)
    assert pts.flags.c_contiguous
    mx, my = robot.satellite.mount
    np.testing.assert_allclose(pts[:2], [[0.0, 0.0], [mx, my]], atol=1e-12)
    np.testing.assert_allclose(pts[2:, 1], my, atol=1e-12)
    np.testing.assert_allclose(np.diff(pts[1:, 0]), [link.length for link in robot.links], rtol=1e-12)
    np.testing.assert_array_equal(pts, f.batch(0.0, zeros, model.system_com(0.0, zeros))[0])


def test_shared_arguments_broadcast_over_the_batch(model):
    """An argument with one item's numbers is used for every item (stride 0)."""
    rng = np.random.default_rng(2)
    f = model.fn["tip_pose"]            # (sat_angle, q, com)
    qs = rng.uniform(-1.0, 1.0, (6, N))
    com = np.array([0.05, -0.02])
    out = f.batch(0.3, qs, com)
    assert out.shape == (6, 3)
    for i in range(6):
        np.testing.assert_allclose(out[i], f(0.3, qs[i], com), rtol=1e-13)
    # Batching a different argument; __call__ with any batched argument is a batch too.
    angles = rng.uniform(-1.0, 1.0, 4)
    out = f(angles, qs[0], com)
    assert out.shape == (4, 3)
    for i in range(4):
        np.testing.assert_allclose(out[i], f(angles[i], qs[0], com), rtol=1e-13)
    # A size-1 input given as a 1-d array is a batch (of one item here).
    assert f(np.array([0.3]), qs[0], com).shape == (1, 3)
    assert f.batch(0.3, qs[0], com).shape == (1, 3)


def test_two_outputs_single_and_batch(model):
    f = model.fn["extend_pvm"]          # (x0, seed, gains) -> (states, u)
    rng = np.random.default_rng(3)
    x0s = rng.uniform(-0.5, 0.5, (3, 2 + 2 * N))
    seed = rng.uniform(-0.5, 0.5, 1 + N)
    gains = np.full(dict(f.inputs)["gains"], 0.2)
    states, u = f(x0s, seed, gains)
    for i in range(3):
        s_i, u_i = f(x0s[i], seed, gains)
        np.testing.assert_allclose(s_i, states[i], rtol=1e-13)
        np.testing.assert_allclose(u_i, u[i], rtol=1e-13)


@pytest.mark.parametrize("call", ["__call__", "batch"])
def test_wrong_argument_count_names_the_arguments(model, call):
    f = model.fn["sat_rate"]
    for args in [(), (np.zeros(N),), (np.zeros(N), np.zeros(N), 1.0)]:
        with pytest.raises(TypeError, match=r"sat_rate takes 2 arguments \(q, dq\), got %d" % len(args)):
            getattr(f, call)(*args)


@pytest.mark.parametrize("call", ["__call__", "batch"])
def test_wrong_sizes_name_the_argument(model, call):
    f = getattr(model.fn["sat_position"], call)    # (sat_angle, q, com)
    q, com = np.zeros(N), np.zeros(2)
    with pytest.raises(ValueError, match=r"argument 'q' needs 3 numbers, got shape \(2,\)"):
        f(0.0, np.zeros(2), com)
    with pytest.raises(ValueError, match=r"argument 'com' needs 2 numbers, got shape \(\)"):
        f(0.0, q, 1.0)
    with pytest.raises(ValueError, match=r"argument 'q' needs 3 numbers per item, got shape \(4, 2\)"):
        f(0.0, np.zeros((4, 2)), com)
    with pytest.raises(ValueError, match=r"argument 'q' has 4 items, others 5"):
        f(np.zeros(5), np.zeros((4, N)), com)
    with pytest.raises(ValueError, match=r"argument 'q' needs 3 numbers per item, got shape \(0, 3\)"):
        f(0.0, np.zeros((0, N)), com)
    with pytest.raises(TypeError, match=r"argument 'sat_angle' must be 1 number\(s\) per item, got str"):
        f("zero", q, com)


def test_results_are_not_aliased_between_calls(model):
    rng = np.random.default_rng(4)
    for kind, f in model.fn.items():
        a1, a2 = random_inputs(f, rng), random_inputs(f, rng)
        first = as_tuple(f(*a1))
        kept = [np.array(r, copy=True) for r in first]
        second = as_tuple(f(*a2))
        for r, k, s in zip(first, kept, second):
            np.testing.assert_array_equal(r, k, err_msg=f"{kind}: a later call changed an earlier result")
            assert not np.shares_memory(r, s), kind
            if isinstance(r, np.ndarray) and r.ndim:
                r[...] = np.nan         # scribbling on a result must not reach the next call
        np.testing.assert_array_equal(np.concatenate([np.ravel(x) for x in as_tuple(f(*a2))]),
                                      np.concatenate([np.ravel(x) for x in second]), err_msg=kind)


def test_inputs_are_read_not_kept(model):
    f = model.fn["tip_pose"]
    q = np.array([0.1, 0.2, 0.3])
    before = f(0.0, q, np.zeros(2))
    q_copy = q.copy()
    q[:] = 9.0                          # changing the caller's array afterwards changes nothing
    np.testing.assert_array_equal(q_copy, [0.1, 0.2, 0.3])
    after = f(0.0, q_copy, np.zeros(2))
    np.testing.assert_array_equal(before, after)


def test_two_models_of_one_library_interleave(model, robot_files):
    """A second Model of the same compiled library has its own buffers: interleaved calls agree."""
    other = load_model(robot_files[N], model.library.parents[2], log=lambda msg: None)
    assert other.fn["tip_pose"] is not model.fn["tip_pose"]
    rng = np.random.default_rng(5)
    qs = rng.uniform(-1.0, 1.0, (20, N))
    expected = model.fn["tip_pose"].batch(0.1, qs, np.zeros(2))
    got_a, got_b = [], []
    for i in range(0, 20, 2):
        got_a.append(model.tip_pose(0.1, qs[i], np.zeros(2)))
        got_b.append(other.tip_pose(0.1, qs[i + 1], np.zeros(2)))
    np.testing.assert_allclose(got_a, expected[0::2], rtol=1e-13)
    np.testing.assert_allclose(got_b, expected[1::2], rtol=1e-13)


def test_reentrant_call_from_an_argument_conversion(model):
    """An argument whose conversion calls the same function finds the buffers busy; both the
    inner and the outer call still get their own answers."""
    f = model.fn["tip_pose"]
    q_outer, q_inner = np.array([0.3, -0.2, 0.1]), np.array([-0.5, 0.4, 0.2])
    inner_results = []

    class Sneaky:
        def __array__(self, dtype=None, copy=None):
            inner_results.append(f(0.0, q_inner, np.zeros(2)))
            return np.zeros(2)

    outer = f(0.0, q_outer, Sneaky())
    np.testing.assert_allclose(outer, f.batch(0.0, q_outer, np.zeros(2))[0], rtol=1e-13)
    assert inner_results
    for r in inner_results:
        np.testing.assert_allclose(r, f.batch(0.0, q_inner, np.zeros(2))[0], rtol=1e-13)


def test_threads_calling_one_function_get_their_own_results(model):
    """ctypes releases the GIL during the C call, so two threads really do overlap."""
    f = model.fn["forward_dynamics"]
    rng = np.random.default_rng(6)
    inputs = [rng.uniform(-1.0, 1.0, (400, N)) for _ in range(3)]
    expected = f.batch(*inputs)
    results = [None, None]

    def work(slot, order):
        results[slot] = [(i, f(inputs[0][i], inputs[1][i], inputs[2][i])) for i in order]

    threads = [threading.Thread(target=work, args=(0, range(400))),
               threading.Thread(target=work, args=(1, range(399, -1, -1)))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for slot in results:
        for i, r in slot:
            np.testing.assert_allclose(r, expected[i], rtol=1e-13)


def test_substeps_are_the_rows_of_a_propagation(model):
    from modelgen.settings import RK4_SUBSTEPS
    states = model.propagate(np.zeros(model.node_size), np.zeros(model.n), 0.3)
    assert model.substeps == RK4_SUBSTEPS == states.shape[0]


def test_kernel_layout_checks_the_mirrored_structs_and_returns_the_extra_sizes(model):
    import ctypes

    from planner.path.postprocess_kernel import _Checker, _Shortcut

    (certificate,) = model.kernel_layout("postprocess", (_Checker, _Shortcut), extra=1)
    assert certificate > 0

    class Short(ctypes.Structure):
        _fields_ = [("x", ctypes.c_double)]
    with pytest.raises(RuntimeError, match="the postprocess kernel's Short has .* bytes, its binding 8: rebuild"):
        model.kernel_layout("postprocess", (_Checker, Short))


def test_array_address_is_the_first_elements():
    import ctypes

    from planner.model import array_address
    a = np.arange(6.0)
    assert array_address(a) == a.ctypes.data and array_address(a[2:]) == a.ctypes.data + 2 * 8
    assert ctypes.c_double.from_address(array_address(a[3:])).value == 3.0
