"""planner.refine.nlp, the block assembly of sparse NLPs: sparsity from triplets against a dense matrix, a small
problem solved to its hand-worked optimum and multiplier, and the assembled derivatives (objective gradient,
constraint Jacobian, upper-triangular Lagrangian Hessian with repeated entries summed, curvature left out where
asked, a block whose instances name the larger index first) against the derivatives written out by hand, by the
SX functions and by a block's compiled functions (functions of z alone, mapped over its instances)."""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from planner.refine.nlp import Block, build_solver, sparsity_from_triplets

OPTS = {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes"}}


def _blocks(curvature: bool = True):
    """x0² + x1² − 1 <= 0 (one instance), and z0 − z1 − p = 0 mapped over (x2, x0; p = 0) and (x3, x1; p = 0.5)."""
    z, p = ca.SX.sym("z", 2), ca.SX.sym("p", 1)
    circle = ca.Function("circle", [z, p], [z[0] ** 2 + z[1] ** 2 - p[0]])
    tie = ca.Function("tie", [z, p], [z[0] - z[1] - p[0]])
    return [Block(circle, np.array([[0, 1]]), np.array([[1.0]]), curvature),
            Block(tie, np.array([[2, 0], [3, 1]]), np.array([[0.0], [0.5]]))]


def _jacobian(x):
    return np.array([[2 * x[0], 2 * x[1], 0, 0], [-1, 0, 1, 0], [0, -1, 0, 1]], dtype=float)


def test_sparsity_from_triplets_places_every_value():
    rng = np.random.default_rng(0)
    flat = rng.choice(5 * 4, size=9, replace=False)
    rows, cols = flat % 5, flat // 5
    values = rng.normal(size=9)
    sp, order = sparsity_from_triplets(5, 4, rows, cols)
    assert sp.size1() == 5 and sp.size2() == 4 and sp.nnz() == 9
    dense = np.zeros((5, 4))
    dense[rows, cols] = values
    np.testing.assert_array_equal(np.array(ca.DM(sp, values[order])), dense)


def test_a_small_problem_reaches_its_hand_worked_optimum():
    # min ½|x − (2, 2, 0, 0)|² with x2 = x0, x3 = x1 + 0.5, x0² + x1² <= 1.  Unconstrained x = (1, 0.75) lies
    # outside the circle; on it, x0 = 1/(1 + λ), x1 = 0.75/(1 + λ) and 1.5625/(1 + λ)² = 1: λ = 0.25.
    solver, m = build_solver(_blocks(), 4, ca.DM.eye(4), np.array([2.0, 2.0, 0.0, 0.0]), OPTS)
    assert m == 3
    sol = solver(x0=np.zeros(4), lbg=[-np.inf, 0.0, 0.0], ubg=[0.0, 0.0, 0.0])
    assert solver.stats()["return_status"] == "Solve_Succeeded"
    np.testing.assert_allclose(np.array(sol["x"]).ravel(), [0.8, 0.6, 0.8, 1.1], atol=1e-8)
    assert float(sol["lam_g"][0]) == pytest.approx(0.25, abs=1e-8)
    assert float(sol["f"]) == pytest.approx(0.5 * (1.2 ** 2 + 1.4 ** 2 + 0.8 ** 2 + 1.1 ** 2), abs=1e-8)


@pytest.mark.parametrize("curvature", [True, False])
def test_the_assembled_derivatives_are_the_hand_written_ones(curvature):
    # A tridiagonal objective Hessian (off-diagonal entries) around x_ref.
    h = 2.0 * np.eye(4) - np.eye(4, k=1) - np.eye(4, k=-1)
    x_ref = np.array([0.3, -0.1, 0.2, 0.5])
    solver, m = build_solver(_blocks(curvature), 4, ca.sparsify(ca.DM(h)), x_ref, OPTS)
    rng = np.random.default_rng(1)
    x, lam_f, lam_g = rng.normal(size=4), 0.7, rng.normal(size=3)
    f, grad = solver.get_function("nlp_grad_f")(x, [])
    np.testing.assert_allclose(float(f), 0.5 * (x - x_ref) @ h @ (x - x_ref), rtol=1e-14)
    np.testing.assert_allclose(np.array(grad).ravel(), h @ (x - x_ref), rtol=1e-14)
    g, jac = solver.get_function("nlp_jac_g")(x, [])
    np.testing.assert_allclose(np.array(g).ravel(), [x[0] ** 2 + x[1] ** 2 - 1, x[2] - x[0], x[3] - x[1] - 0.5],
                               rtol=1e-14)
    np.testing.assert_allclose(np.array(ca.densify(jac)), _jacobian(x), rtol=1e-14)
    # λ_f H + λ_1 ∇²(x0² + x1²), the objective's and the circle's (0, 0) and (1, 1) entries summed; upper triangle.
    hess = np.array(ca.densify(solver.get_function("nlp_hess_l")(x, [], lam_f, lam_g)))
    expected = lam_f * h + (lam_g[0] * np.diag([2.0, 2.0, 0.0, 0.0]) if curvature else 0.0)
    np.testing.assert_allclose(hess, np.triu(expected), rtol=1e-14)


@pytest.mark.parametrize("compiled", [False, True], ids=["SX", "compiled"])
def test_a_block_over_reversed_index_pairs_fills_the_upper_triangle(compiled):
    # r = z0 z1 over (x3, x0) and (x2, x1): g = (x3 x0, x2 x1); ∇²(λ0 x3 x0 + λ1 x2 x1) has (0, 3) = λ0 and
    # (1, 2) = λ1, which the upper triangle must hold although each instance names the larger index first.
    z, p = ca.SX.sym("z", 2), ca.SX.sym("p", 1)
    prod = ca.Function("prod", [z, p], [z[0] * z[1]])
    stubs = None
    if compiled:
        # The compiled residual, Jacobian (nonzeros (0, 0), (0, 1)) and Hessian (nonzero (0, 1)), written out.
        zc, lc = ca.SX.sym("zc", 2), ca.SX.sym("lc", 1)
        stubs = (ca.Function("r", [zc], [zc[0] * zc[1]]), ca.Function("j", [zc], [ca.vertcat(zc[1], zc[0])]),
                 ca.Function("h", [zc, lc], [lc]))
    block = Block(prod, np.array([[3, 0], [2, 1]]), np.zeros((2, 1)), compiled=stubs)
    h = np.diag([1.0, 2.0, 3.0, 4.0])
    solver, m = build_solver([block], 4, ca.sparsify(ca.DM(h)), np.zeros(4), OPTS)
    assert m == 2
    x, lam_f, lam_g = np.array([0.3, -1.2, 0.7, 2.0]), 0.5, np.array([1.5, -2.5])
    g, jac = solver.get_function("nlp_jac_g")(x, [])
    np.testing.assert_allclose(np.array(g).ravel(), [x[3] * x[0], x[2] * x[1]], rtol=1e-14)
    np.testing.assert_allclose(np.array(ca.densify(jac)), [[x[3], 0, 0, x[0]], [0, x[2], x[1], 0]], rtol=1e-14)
    hess = np.array(ca.densify(solver.get_function("nlp_hess_l")(x, [], lam_f, lam_g)))
    expected = lam_f * h
    expected[0, 3], expected[1, 2] = lam_g
    np.testing.assert_allclose(hess, expected, rtol=1e-14)


def test_a_compiled_pair_serves_a_block_without_curvature_and_is_refused_for_one_with_it():
    z, p = ca.SX.sym("z", 2), ca.SX.sym("p", 1)
    prod = ca.Function("prod", [z, p], [z[0] * z[1]])
    zc = ca.SX.sym("zc", 2)
    pair = (ca.Function("r", [zc], [zc[0] * zc[1]]), ca.Function("j", [zc], [ca.vertcat(zc[1], zc[0])]))
    idx, par = np.array([[3, 0], [2, 1]]), np.zeros((2, 1))
    h = ca.sparsify(ca.DM(np.diag([1.0, 2.0, 3.0, 4.0])))
    solver, _ = build_solver([Block(prod, idx, par, curvature=False, compiled=pair)], 4, h, np.zeros(4), OPTS)
    x = np.array([0.3, -1.2, 0.7, 2.0])
    _, jac = solver.get_function("nlp_jac_g")(x, [])
    np.testing.assert_allclose(np.array(ca.densify(jac)), [[x[3], 0, 0, x[0]], [0, x[2], x[1], 0]], rtol=1e-14)
    with pytest.raises(ValueError, match="block prod: its curvature is in the Hessian, but it has no compiled Hessian"):
        build_solver([Block(prod, idx, par, compiled=pair)], 4, h, np.zeros(4), OPTS)
