"""modelgen.derive at the unit level, without compiling: the SymPy model of the 1-link test robot
against hand-derived values (positions, the CoM offset, the barycentric mass matrix of (Θ, θ)), the
SymPy-to-CasADi translation, the names of the generated functions, two contracts of the CasADi
functions (the node's dΘ entry is ignored; the satellite-angle increment of a reversed segment is
the negative), and the parametric full dynamics (build_parametric_functions): its own parameters
give the folded-in equations, a uniform field moves everything alike, scaling every mass, inertia
and torque changes nothing, and at rest it solves the hand-written 1-link mass matrix.

The compiled functions are tested against closed forms, SymPy and Pinocchio in the
test_derive_*.py files (which build the four test models)."""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
import sympy as sp
from models import LINKS, SATELLITE, rot, write_robot

from modelgen.derive import (
    FUNCTION_DOCS,
    PARAMETRIC_DOCS,
    _ToCasadi,
    build_functions,
    build_parametric_functions,
    derive_symbolic,
)
from modelgen.nlp_blocks import separation_docs
from modelgen.spec import load_robot

JR = np.array([[0.0, -1.0], [1.0, 0.0]])     # d R(a)/da = JR R(a)


@pytest.fixture(scope="module")
def one(tmp_path_factory):
    robot = load_robot(write_robot(tmp_path_factory.mktemp("robots"), 1))
    sym = derive_symbolic(robot)
    return robot, sym, {f.name()[len(robot.c_name) + 1:]: f for f in build_functions(robot, sym)}


@pytest.fixture(scope="module")
def two(tmp_path_factory):
    robot = load_robot(write_robot(tmp_path_factory.mktemp("robots"), 2))
    sym = derive_symbolic(robot)
    funcs = {f.name()[len(robot.c_name) + 1:]: f for f in build_functions(robot, sym)}
    (params,) = build_parametric_functions(robot, sym)
    return robot, funcs, params


def at(sym, expr, th, q):
    """A SymPy expression (or matrix) of the model at numbers."""
    subs = {sym.sat_angle: th, **dict(zip(sym.q, np.atleast_1d(q)))}
    return np.array(sp.N(sp.Matrix(expr).subs(subs)), dtype=float) if isinstance(expr, sp.MatrixBase) \
        else float(expr.subs(subs))


def test_positions_of_the_one_link_model_by_hand(one):
    _, sym, _ = one
    p, c, l = np.array(SATELLITE["mount"]), np.array(LINKS[0]["com"]), LINKS[0]["length"]
    m0, m1 = SATELLITE["mass"], LINKS[0]["mass"]
    th, q = 0.7, -1.1
    want_points = np.array([[0.0, 0.0], rot(th) @ p, rot(th) @ p + rot(th + q) @ [l, 0.0]])
    np.testing.assert_allclose(at(sym, sym.points_rel, th, q), want_points, atol=1e-14)
    link_com = rot(th) @ p + rot(th + q) @ c
    np.testing.assert_allclose(at(sym, sym.body_rel[1], th, q).ravel(), link_com, atol=1e-14)
    np.testing.assert_allclose(at(sym, sym.com_offset, th, q).ravel(), m1 * link_com / (m0 + m1), atol=1e-14)
    assert at(sym, sym.tip_angle, th, q) == pytest.approx(th + q, abs=1e-15)
    assert [at(sym, a, th, q) for a in sym.body_angle] == pytest.approx([th, th + q], abs=1e-15)


def test_barycentric_mass_matrix_of_one_link_by_hand(one):
    """M_red = [[h_s, h_m], [h_m, I1 + μ|c|²]] with μ = m0 m1 / M, a = p + R(θ) c,
    h_s = I0 + I1 + μ|a|², h_m = I1 + μ (|c|² + p·R(θ)c) (the kinetic energy about the fixed CoM)."""
    _, sym, _ = one
    p, c = np.array(SATELLITE["mount"]), np.array(LINKS[0]["com"])
    m0, m1, i0, i1 = SATELLITE["mass"], LINKS[0]["mass"], SATELLITE["inertia"], LINKS[0]["inertia"]
    mu = m0 * m1 / (m0 + m1)
    for q in (-2.0, 0.0, 0.4, 2.5):
        a = p + rot(q) @ c
        h_s, h_m = i0 + i1 + mu * a @ a, i1 + mu * (c @ c + p @ rot(q) @ c)
        want = np.array([[h_s, h_m], [h_m, i1 + mu * c @ c]])
        np.testing.assert_allclose(at(sym, sym.mass_red, 1.3, q), want, rtol=1e-13)


def test_to_casadi_translates_powers_functions_and_numbers():
    x, y = sp.symbols("x y")
    sx, sy = ca.SX.sym("x"), ca.SX.sym("y")
    conv = _ToCasadi({x: sx, y: sy})
    expr = x ** 2 + 1 / y + x ** 3 * sp.sin(y) - sp.Rational(3, 2) * sp.cos(x * y) + y ** -2
    f = ca.Function("f", [sx, sy], [conv(expr)])
    for xv, yv in ((0.3, 1.7), (-2.0, 0.5)):
        assert float(f(xv, yv)) == pytest.approx(float(expr.subs({x: xv, y: yv})), rel=1e-14)
    m = conv(sp.Matrix([[x, 2], [y, x * y]]))
    assert m.shape == (2, 2)
    np.testing.assert_array_equal(ca.Function("m", [sx, sy], [m])(3.0, 5.0).full(), [[3.0, 2.0], [5.0, 15.0]])


def test_models_beyond_the_refinement_joint_limit_get_no_separation_blocks(two, monkeypatch):
    """Their C would grow too fast (modelgen.settings.SEPARATION_MAX_JOINTS): the limit lowered
    below the 2-link robot's joints, it gets the satellite-angle block and no separation block."""
    import modelgen.derive as derive

    monkeypatch.setattr(derive, "SEPARATION_MAX_JOINTS", 1)
    kinds = {f.name()[len(two[0].c_name) + 1:] for f in build_functions(two[0])}
    assert kinds == set(FUNCTION_DOCS)
    assert set(two[1]) - kinds == set(separation_docs(2))


def test_to_casadi_shares_repeated_subtrees_and_refuses_unknown_functions():
    x = sp.Symbol("x")
    conv = _ToCasadi({x: ca.SX.sym("x")})
    assert conv(sp.sin(x)) is conv(sp.sin(x))               # one node per subexpression
    with pytest.raises(NotImplementedError, match="no CasADi translation for tan"):
        conv(sp.tan(x))


def test_every_documented_function_is_built_and_named_after_the_robot(one, two):
    for robot, funcs in ((one[0], one[2]), (two[0], two[1])):
        # The documented functions, and the separation blocks of this joint count (nlp_blocks' docs).
        assert list(funcs) and set(funcs) == set(FUNCTION_DOCS) | set(separation_docs(robot.n))
        assert all(f.name() == f"{robot.c_name}_{kind}" for kind, f in funcs.items())
    assert [f.name() for f in build_parametric_functions(two[0])] == [f"{two[0].c_name}_{k}" for k in PARAMETRIC_DOCS]


def test_propagate_ignores_the_nodes_satellite_rate_and_fills_it_in(two):
    _, funcs, _ = two
    x0 = np.array([0.3, 0.5, -0.4, 99.0, 0.2, -0.1])        # (Θ, q1, q2, dΘ, dq1, dq2)
    u, dt = np.array([0.4, -0.2]), 0.3
    states = funcs["propagate"](x0, u, dt).full()
    other = x0.copy()
    other[3] = -7.0
    np.testing.assert_array_equal(funcs["propagate"](other, u, dt).full(), states)
    # dt = 0: every substep is the start, with dΘ = J_s(q) dq.
    still = funcs["propagate"](x0, u, 0.0).full()
    rate = float(funcs["sat_rate"](x0[1:3], x0[4:]))
    np.testing.assert_array_equal(still, np.tile(np.r_[x0[:3], rate, x0[4:]], (len(still), 1)))


def test_satellite_angle_increment_of_a_reversed_segment_is_the_negative(two):
    _, funcs, _ = two
    inc = funcs["sat_angle_increment"]
    q0, q1 = np.array([0.2, -1.0]), np.array([1.1, 0.4])
    forward, backward = float(inc(q0, q1)), float(inc(q1, q0))
    assert forward != 0.0 and backward == pytest.approx(-forward, rel=1e-14)
    assert float(inc(q0, q0)) == 0.0


def random_states(rng, n, count):
    for _ in range(count):
        yield (np.r_[rng.normal(size=2), rng.uniform(-np.pi, np.pi, 1 + n)], rng.normal(size=3 + n),
               rng.normal(size=n), rng.normal(size=2))


def parameters(robot):
    return (np.array([robot.satellite.mass, *[l.mass for l in robot.links]]),
            np.array([robot.satellite.inertia, *[l.inertia for l in robot.links]]))


def test_parametric_dynamics_with_the_robots_parameters_is_the_folded_in_one(two):
    robot, funcs, params = two
    mass, inertia = parameters(robot)
    for Q, dQ, u, acc in random_states(np.random.default_rng(1), robot.n, 5):
        want = funcs["full_forward_dynamics"](Q, dQ, u, acc).full()
        np.testing.assert_allclose(params(Q, dQ, u, acc, mass, inertia).full(), want, rtol=1e-11, atol=1e-11)


def test_parametric_dynamics_field_moves_everything_alike_and_scaling_changes_nothing(two):
    robot, _, params = two
    mass, inertia = parameters(robot)
    other_mass, other_inertia = mass * [1.3, 0.7, 1.9], inertia * [0.6, 1.4, 2.0]
    rng = np.random.default_rng(2)
    for Q, dQ, u, acc in random_states(rng, robot.n, 4):
        # At rest without torques a uniform field accelerates the satellite (and all) by acc only.
        rest = params(Q, np.zeros(3 + robot.n), np.zeros(robot.n), acc, other_mass, other_inertia).full().ravel()
        np.testing.assert_allclose(rest, np.r_[acc, np.zeros(1 + robot.n)], atol=1e-10)   # rounding of the solve
        # Every mass, inertia and torque times k: the same accelerations.
        base = params(Q, dQ, u, acc, other_mass, other_inertia).full()
        np.testing.assert_allclose(params(Q, dQ, 3.5 * u, acc, 3.5 * other_mass, 3.5 * other_inertia).full(), base,
                                   rtol=1e-11, atol=1e-12)


def test_parametric_dynamics_at_rest_solves_the_hand_mass_matrix(one):
    robot, _, _ = one
    (params,) = build_parametric_functions(robot)
    p, c = np.array(SATELLITE["mount"]), np.array(LINKS[0]["com"])
    m0, m1, i0, i1 = 40.0, 5.0, 2.5, 0.2                    # not the file's values
    th, q, u = 0.6, -0.9, 0.7
    # Link CoM r_s + R(Θ)p + R(Θ+θ)c: its Jacobian in (x_s, y_s, Θ, θ); angles Θ and Θ+θ.
    jac = np.c_[np.eye(2), JR @ (rot(th) @ p + rot(th + q) @ c), JR @ rot(th + q) @ c]
    e0, e1 = np.array([0.0, 0, 1, 0]), np.array([0.0, 0, 1, 1])
    mass = m0 * np.diag([1.0, 1, 0, 0]) + i0 * np.outer(e0, e0) + m1 * jac.T @ jac + i1 * np.outer(e1, e1)
    want = np.linalg.solve(mass, [0.0, 0.0, 0.0, u])
    got = params([1.0, -2.0, th, q], np.zeros(4), u, np.zeros(2), [m0, m1], [i0, i1]).full().ravel()
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-14)
