"""A sparse NLP assembled from blocks, with exact derivatives (for CasADi's ``nlpsol``/IPOPT).

Each constraint family is one small SX function of the few entries of x it touches (a
:class:`Block`: the function, the indices of x per instance, parameters per instance), mapped over
its instances; its Jacobian and Lagrangian Hessian are derived once on the small function and
scattered into the sparse global matrices, passed to ``nlpsol`` as ``jac_g`` and ``hess_lag``.
CasADi's generic derivatives of the whole problem cost more to build (SX: seconds) or to
evaluate (MX: ~30 ms per Hessian) than the solve itself.  The objective is a quadratic
½ (x − x_ref)ᵀ H (x − x_ref).

A block may also bring compiled functions of its residual and derivatives (the model's
satellite-angle and separation blocks, :mod:`modelgen.nlp_blocks`; those of a block with
parameters take them too), loaded from the model's library as CasADi
external functions and mapped over its instances: evaluated in compiled code instead of CasADi's
virtual machine, with no Python in the loop; they compute the same doubles as the SX functions
they were generated from.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from modelgen.nlp_blocks import BlockDerivatives, block_derivatives

__all__ = ["Block", "build_solver", "sparsity_from_triplets"]


@dataclass
class Block:
    fn: object                # casadi.Function (z, p) -> (m,) residuals
    idx: np.ndarray           # (N, nz) entries of x that are z, per instance
    par: np.ndarray           # (N, npar) parameters per instance
    curvature: bool = True    # False: its constraints' curvature is left out of the Lagrangian's Hessian
                              # (nearly linear constraints whose second derivatives cost more than they help)
    compiled: tuple | None = None   # (residual, Jacobian[, Hessian]): casadi.Functions of z (p, l), compiled
    derivatives: BlockDerivatives | None = None     # of fn, if the caller keeps them from one solve to the next


def sparsity_from_triplets(nrow, ncol, rows, cols):
    """Sparsity from unique triplets, and the order that sorts values into its nonzeros."""
    rows, cols = np.asarray(rows, dtype=np.int64), np.asarray(cols, dtype=np.int64)
    order = np.lexsort((rows, cols))
    colind = np.concatenate([[0], np.cumsum(np.bincount(cols, minlength=ncol))])
    return ca.Sparsity(int(nrow), int(ncol), colind.tolist(), rows[order].tolist()), order


def _summed(nrow, ncol, rows, cols, values):
    """The sparse matrix sum of triplets (rows, cols, MX values) with repeats, as an MX."""
    key = np.asarray(cols, dtype=np.int64) * nrow + np.asarray(rows, dtype=np.int64)
    unique, where = np.unique(key, return_inverse=True)
    sp, order = sparsity_from_triplets(nrow, ncol, unique % nrow, unique // nrow)
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    scatter = ca.DM(ca.Sparsity.triplet(len(unique), len(key), rank[where].tolist(), list(range(len(key)))),
                    1.0)
    return ca.sparsity_cast(ca.mtimes(scatter, values), sp)


def build_solver(blocks, nx, hess_obj, x_ref, opts):
    """nlpsol for  min ½ (x − x_ref)ᵀ H (x − x_ref)  s.t. the blocks' residuals, with grad_f,
    jac_g and hess_lag assembled from the blocks."""
    x, p = ca.MX.sym("x", nx), ca.MX.sym("p", 0)
    lam_f = ca.MX.sym("lam_f")
    m_total = sum(b.fn.size1_out(0) * len(b.idx) for b in blocks)
    lam_g = ca.MX.sym("lam_g", m_total)
    g_parts, g_fast, j_rows, j_cols, j_vals, h_rows, h_cols, h_vals = [], [], [], [], [], [], [], []
    row0 = 0
    for b in blocks:
        fn, N, nz = b.fn, len(b.idx), b.idx.shape[1]
        m = fn.size1_out(0)
        deriv = b.derivatives or block_derivatives(fn, b.curvature)
        jr, jc = deriv.jacobian_pattern
        hr, hc = deriv.hessian_pattern
        Z = ca.reshape(x[b.idx.ravel().tolist()], nz, N)
        Pm = ca.DM(b.par.T)
        L = ca.reshape(lam_g[row0:row0 + m * N], m, N)
        # The NLP's own g stays symbolic: CasADi derives the multipliers' function from it.  The g
        # that jac_g must also return is the compiled residual where there is one (the cheaper).
        g_sym = fn.map(N)(Z, Pm)
        if b.compiled is not None:
            # Compiled functions of z and l take the parameters too where fn has any; a block
            # without curvature has no compiled Hessian.
            if hr and len(b.compiled) < 3:
                raise ValueError(f"block {fn.name()}: its curvature is in the Hessian, but it has no compiled Hessian")
            residual, jacobian = (f.map(N) for f in b.compiled[:2])
            zp = (Z, Pm) if residual.n_in() == 2 else (Z,)
            g_vals, jac_vals = residual(*zp), jacobian(*zp)
            hess_vals = b.compiled[2].map(N)(*zp, L) if hr else None
        else:
            g_vals, jac_vals = g_sym, deriv.jacobian.map(N)(Z, Pm)
            hess_vals = deriv.hessian.map(N)(Z, Pm, L) if hr else None
        g_parts.append(ca.vec(g_sym))
        g_fast.append(ca.vec(g_vals))
        rows = row0 + np.arange(N)[:, None] * m + np.asarray(jr)[None, :]
        j_rows.append(rows.ravel())
        j_cols.append(b.idx[:, jc].ravel())
        j_vals.append(ca.vec(jac_vals))
        if hr:
            ga, gb = b.idx[:, hr], b.idx[:, hc]
            h_rows.append(np.minimum(ga, gb).ravel())
            h_cols.append(np.maximum(ga, gb).ravel())
            h_vals.append(ca.vec(hess_vals))
        row0 += m * N
    g, g_eval = ca.vertcat(*g_parts), ca.vertcat(*g_fast)
    jsp, jorder = sparsity_from_triplets(m_total, nx, np.concatenate(j_rows), np.concatenate(j_cols))
    jac_nz = ca.vertcat(*j_vals)[jorder.tolist()]
    hu = ca.triu(ca.DM(hess_obj))
    hr, hc = hu.sparsity().get_triplet()
    h_rows.append(np.asarray(hr))
    h_cols.append(np.asarray(hc))
    h_vals.append(lam_f * ca.DM(hu.nonzeros()))
    H = _summed(nx, nx, np.concatenate(h_rows), np.concatenate(h_cols), ca.vertcat(*h_vals))
    dx = x - ca.DM(x_ref)
    grad = ca.densify(ca.mtimes(ca.DM(hess_obj), dx))     # IPOPT takes the gradient dense
    f = 0.5 * ca.dot(dx, grad)
    fns = {"grad_f": ca.Function("grad_f", [x, p], [f, grad], ["x", "p"], ["f", "grad_f_x"]),
           "jac_g": ca.Function("jac_g", [x, p], [g_eval, ca.sparsity_cast(jac_nz, jsp)],
                                ["x", "p"], ["g", "jac_g_x"]),
           "hess_lag": ca.Function("hess_lag", [x, p, lam_f, lam_g], [H],
                                   ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])}
    solver = ca.nlpsol("refine", "ipopt", {"x": x, "f": f, "g": g}, {**opts, **fns})
    return solver, m_total
