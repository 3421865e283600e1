"""modelgen.nlp_blocks: the derivatives a refinement block needs (patterns by hand), and the
satellite-angle block compiled into planar models: the same doubles as the SX functions the
planner would otherwise evaluate, the residual of the model's own sat_angle_increment, and
derivatives that agree with finite differences."""
from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from modelgen.nlp_blocks import block_derivatives, satellite_angle_residual
from modelgen.settings import REFINE_KINDS

REPO = Path(__file__).resolve().parents[2]


def test_the_patterns_of_a_hand_made_block():
    z, p = ca.SX.sym("z", 3), ca.SX.sym("p", 1)
    fn = ca.Function("f", [z, p], [ca.vertcat(z[0] * z[1], p[0] * ca.sin(z[2]))])
    d = block_derivatives(fn)
    # r0 = z0 z1 depends on z0, z1; r1 = p sin z2 on z2: three Jacobian nonzeros.
    assert sorted(zip(*d.jacobian_pattern)) == [(0, 0), (0, 1), (1, 2)]
    # l0 z0 z1 + l1 p sin z2: upper triangle nonzeros (0, 1) and (2, 2).
    assert sorted(zip(*d.hessian_pattern)) == [(0, 1), (2, 2)]
    jac = np.asarray(d.jacobian([2.0, 3.0, 0.5], [4.0])).ravel()
    want = {(0, 0): 3.0, (0, 1): 2.0, (1, 2): 4.0 * np.cos(0.5)}
    assert np.allclose(jac, [want[rc] for rc in zip(*d.jacobian_pattern)], rtol=0, atol=1e-15)
    hess = np.asarray(d.hessian([2.0, 3.0, 0.5], [4.0], [5.0, 7.0])).ravel()
    want = {(0, 1): 5.0, (2, 2): -7.0 * 4.0 * np.sin(0.5)}
    assert np.allclose(hess, [want[rc] for rc in zip(*d.hessian_pattern)], rtol=0, atol=1e-14)
    without = block_derivatives(fn, curvature=False)
    assert without.hessian is None and without.hessian_pattern == ([], [])


@pytest.fixture(scope="module")
def planar():
    from planner.model import load_model
    return load_model(REPO / "params" / "robots" / "servicer_planar_4dof.toml")


def random_z(model, count, seed):
    rng = np.random.default_rng(seed)
    n = model.n
    q0 = rng.uniform(-1.5, 1.5, (count, n))
    q1 = q0 + rng.uniform(-0.2, 0.2, (count, n))
    return np.column_stack([q0, rng.uniform(-3, 3, count), q1, rng.uniform(-3, 3, count)])


def test_the_compiled_block_computes_the_doubles_of_the_symbolic_one(planar):
    n = planar.n
    fn = satellite_angle_residual(planar.casadi("sat_angle_increment"), n)
    d = block_derivatives(fn)
    z = random_z(planar, 40, 1)
    lam = np.random.default_rng(2).normal(size=40)
    residual, jacobian, hessian = (planar.fn[k] for k in REFINE_KINDS)
    none = np.zeros(0)
    for k in range(len(z)):
        assert residual(z[k]) == float(fn(z[k], none))
        assert np.array_equal(jacobian(z[k]), np.asarray(d.jacobian(z[k], none)).ravel())
        assert np.array_equal(hessian(z[k], lam[k]), np.asarray(d.hessian(z[k], none, lam[k])).ravel())
    # The batch wrapper, as the NLP calls it: every instance in one call.
    assert np.array_equal(hessian.batch(z, lam), np.array([hessian(z[k], lam[k]) for k in range(len(z))]))


def test_the_residual_is_the_models_own_satellite_angle_step(planar):
    n = planar.n
    z = random_z(planar, 20, 3)
    increment = planar.fn["sat_angle_increment"].batch(z[:, :n], z[:, n + 1:2 * n + 1])
    want = z[:, 2 * n + 1] - z[:, n] - increment
    assert np.allclose(planar.fn["refine_sat_angle"].batch(z), want, rtol=0, atol=1e-15)


def test_the_compiled_derivatives_agree_with_finite_differences(planar):
    n = planar.n
    fn = satellite_angle_residual(planar.casadi("sat_angle_increment"), n)
    d = block_derivatives(fn)
    rows, cols = (np.asarray(v) for v in d.jacobian_pattern)
    hr, hc = (np.asarray(v) for v in d.hessian_pattern)
    residual, jacobian, hessian = (planar.fn[k] for k in REFINE_KINDS)
    z0 = random_z(planar, 1, 4)[0]
    h = 1e-6
    dense_jac = np.zeros(len(z0))
    dense_jac[cols] = jacobian(z0)
    hess_triu = np.zeros((len(z0), len(z0)))
    hess_triu[hr, hc] = hessian(z0, 1.0)
    hess = hess_triu + np.triu(hess_triu, 1).T
    for i in range(len(z0)):
        e = np.zeros(len(z0))
        e[i] = h
        fd = (residual(z0 + e) - residual(z0 - e)) / (2 * h)
        assert abs(fd - dense_jac[i]) < 1e-8, i
        col_plus, col_minus = np.zeros(len(z0)), np.zeros(len(z0))
        col_plus[cols], col_minus[cols] = jacobian(z0 + e), jacobian(z0 - e)
        col = (col_plus - col_minus) / (2 * h)
        assert np.allclose(col, hess[:, i], rtol=0, atol=1e-6), i
    assert set(rows) == {0}
    # Θ enters linearly: no Hessian entry involves Θ_k or Θ_k+1.
    assert not {n, 2 * n + 1} & (set(hr) | set(hc))
