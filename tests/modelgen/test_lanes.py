"""modelgen.lanes: the lane code of an SX function computes CasADi's doubles (bit for bit with
libm's sines, within an ulp of each sine with lane_math.h's), flags the lanes whose angles are
beyond lane_math.h's range, and refuses what it cannot translate."""
from __future__ import annotations

import ctypes

import casadi as ca
import numpy as np
import pytest
from lane_build import build, vectorised_loops

from modelgen.lanes import LANE_KINDS, lane_declaration, lane_function, lane_source, propagation_parts
from modelgen.settings import LANES

X, Y = ca.SX.sym("x", 3), ca.SX.sym("y", 2)
# Every operation the translation supports, in expressions CasADi keeps as they are.
OUTPUTS = [X[0] * Y[0] + X[1] / Y[1] - X[2], -X[0], X[1] ** 2, 2 * X[2], 1 / Y[0], ca.sqrt(ca.fabs(X[0])),
           ca.sin(X[0] + X[1]) * ca.cos(X[2]), ca.cos(X[0] - Y[1]) + 0.25]
TRIG = 6                   # the outputs from here on have a sine or cosine
FUNCTION = ca.Function("f", [X, Y], [ca.vertcat(*OUTPUTS)], ["x", "y"], ["out"])


def lane_library(tmp, f, *, libm: bool, vector: bool = True):
    source = tmp / f"{f.name()}_lanes_{int(libm)}{int(vector)}.c"
    source.write_text(f"#define SR_LANES {LANES}\n#include \"lane_math.h\"\n" + lane_function("f_lanes", f))
    lib = build(tmp, source.stem, [source], libm=libm, vector=vector)
    fn = lib.f_lanes
    fn.argtypes, fn.restype = [ctypes.c_void_p] * (f.n_in() + f.n_out()), ctypes.c_int
    return fn


def evaluate(fn, f, inputs):
    """The lane function on LANES columns of inputs: (its flag, outputs as [nonzero][lane])."""
    args = [np.ascontiguousarray(a, dtype=float) for a in inputs]
    outs = [np.empty((f.nnz_out(i), LANES)) for i in range(f.n_out())]
    flag = fn(*[a.ctypes.data for a in args], *[o.ctypes.data for o in outs])
    return flag, outs


def casadi_values(f, inputs):
    """CasADi's own evaluation of f, lane by lane (its virtual machine calls libm too)."""
    return np.column_stack([np.asarray(f(*[a[:, l] for a in inputs])).ravel() for l in range(LANES)])


def random_inputs(f, rng, count):
    for _ in range(count):
        yield [rng.uniform(-3, 3, (f.nnz_in(i), LANES)) for i in range(f.n_in())]


def test_with_libms_sines_the_lanes_compute_casadis_doubles(tmp_path):
    fn = lane_library(tmp_path, FUNCTION, libm=True)
    for inputs in random_inputs(FUNCTION, np.random.default_rng(1), 200):
        flag, (out,) = evaluate(fn, FUNCTION, inputs)
        assert flag == 0
        assert np.array_equal(out, casadi_values(FUNCTION, inputs))


def test_with_lane_maths_sines_the_lanes_agree_to_rounding(tmp_path):
    fn = lane_library(tmp_path, FUNCTION, libm=False)
    scalar = lane_library(tmp_path, FUNCTION, libm=False, vector=False)
    for inputs in random_inputs(FUNCTION, np.random.default_rng(2), 200):
        flag, (out,) = evaluate(fn, FUNCTION, inputs)
        expected = casadi_values(FUNCTION, inputs)
        assert flag == 0
        assert np.array_equal(out[:TRIG], expected[:TRIG])      # no sine or cosine: the same doubles
        assert np.allclose(out[TRIG:], expected[TRIG:], rtol=0, atol=8e-16)
        assert np.array_equal(out, evaluate(scalar, FUNCTION, inputs)[1][0])


def test_a_lane_whose_angle_is_beyond_the_range_is_flagged(tmp_path):
    fn = lane_library(tmp_path, FUNCTION, libm=False)
    inputs = [np.ones((3, LANES)), np.ones((2, LANES))]
    assert evaluate(fn, FUNCTION, inputs)[0] == 0
    inputs[0][2, LANES - 1] = 3e5            # the argument of cos(x[2]) in the last lane
    assert evaluate(fn, FUNCTION, inputs)[0] == 1
    inputs[0][2, LANES - 1] = np.nan
    assert evaluate(fn, FUNCTION, inputs)[0] == 1


def test_the_lane_loop_is_vectorised(tmp_path):
    source = tmp_path / "f_lanes.c"
    source.write_text(f"#define SR_LANES {LANES}\n#include \"lane_math.h\"\n" + lane_function("f_lanes", FUNCTION))
    assert len(vectorised_loops(tmp_path, source)) == 1


def test_constants_without_a_number_are_written_as_maths_macros(tmp_path):
    f = ca.Function("c", [X], [ca.vertcat(X[0] + ca.inf, X[1] - ca.inf, X[2] * float("nan"))])
    assert "= INFINITY;" in lane_function("c_lanes", f) and "= NAN;" in lane_function("c_lanes", f)
    fn = lane_library(tmp_path, f, libm=True)
    flag, (out,) = evaluate(fn, f, [np.ones((3, LANES))])
    assert flag == 0 and np.isposinf(out[0]).all() and np.isneginf(out[1]).all() and np.isnan(out[2]).all()


def test_unsupported_operations_and_sparse_arguments_are_refused():
    with pytest.raises(ValueError, match="lane code: g uses OP_TAN, which has no lane version"):
        lane_function("g_lanes", ca.Function("g", [X], [ca.tan(X[0])]))
    with pytest.raises(ValueError, match="lane code: g2 uses OP_FMIN, which has no lane version"):
        lane_function("g2_lanes", ca.Function("g2", [X], [ca.fmin(X[0], X[1])]))
    sparse = ca.SX(3, 1)
    sparse[1] = X[0]
    with pytest.raises(ValueError, match="output o0 of h is not dense"):
        lane_function("h_lanes", ca.Function("h", [X], [sparse]))
    mx = ca.MX.sym("m")
    with pytest.raises(ValueError, match="m2 is not an SX function"):
        lane_function("m2_lanes", ca.Function("m2", [mx], [2 * mx]))


def test_the_declaration_names_inputs_then_outputs():
    assert lane_declaration("f_lanes", FUNCTION) == (
        "int f_lanes(const double* restrict in_x, const double* restrict in_y, double* restrict out_out)")


def test_a_planar_models_propagation_parts_are_found_and_emitted(models):
    from modelgen.derive import build_functions
    robot = models[2].robot
    funcs = build_functions(robot)
    parts = propagation_parts(robot.c_name, funcs)
    assert list(parts) == list(LANE_KINDS)
    assert parts["rhs"].size_in(0) == (1 + 2 * robot.n, 1) and parts["rate"].size_out(0) == (1, 1)
    text, declarations = lane_source(robot.c_name, funcs, "/* head */\n")
    assert text.startswith('/* head */\n#include "model_config.h"\n#include "lane_math.h"\n')
    for kind in LANE_KINDS:
        assert f"int {robot.c_name}_{kind}_lanes(" in text and f"{robot.c_name}_{kind}_lanes(" in declarations
    with pytest.raises(ValueError, match="no function x_propagate"):
        propagation_parts("x", funcs)
