"""Exact derivatives of one small constraint function, as the refinement NLP assembles them
(``planner/refine/nlp.py``), and its satellite-angle block.

A constraint family of the NLP is one SX function ``(z, p) -> r`` of the few entries z of the
decision vector it touches; its Jacobian and the upper triangle of the Hessian of ``l · r`` are
derived here once, as vectors of their structural nonzeros with the (row, column) of each.  The
planner uses this for every block.  The generator uses it for the block every planar plan has,
the satellite-angle equality Θ_{k+1} − Θ_k − ∫ J_s(q) dq of one segment
(:func:`satellite_angle_residual`), and compiles it into the model: the Hessian of that
Gauss-Legendre integral costs about 6 ms per evaluation in CasADi's virtual machine over 200
segments, most of a refinement's function evaluations.  Both sides derive the same graph from
the same generated ``sat_angle_increment``, so the compiled code computes the same doubles.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from .settings import REFINE_KINDS

__all__ = ["BlockDerivatives", "block_derivatives", "satellite_angle_residual", "generated_refine_functions",
           "REFINE_KINDS"]


@dataclass(frozen=True)
class BlockDerivatives:
    jacobian: ca.Function           # (z, p) -> Jacobian nonzeros
    jacobian_pattern: tuple         # (rows, cols) of each nonzero
    hessian: ca.Function | None     # (z, p, l) -> nonzeros of the upper triangle of ∇²(l · r), None without curvature
    hessian_pattern: tuple          # (rows, cols) of each nonzero


def block_derivatives(fn: ca.Function, curvature: bool = True) -> BlockDerivatives:
    """The Jacobian of ``fn``'s residual in z and, with ``curvature``, the upper triangle of the
    Hessian of its multiplier-weighted sum, each as a function returning its nonzeros."""
    z = ca.SX.sym("z", fn.size1_in(0))
    p = ca.SX.sym("p", fn.size1_in(1))
    l = ca.SX.sym("l", fn.size1_out(0))
    out = fn(z, p)
    jac = ca.jacobian(out, z)
    jac_fn = ca.Function("block_jac", [z, p], [ca.vertcat(*jac.nonzeros())])
    hess_fn, hess_pattern = None, ([], [])
    if curvature:
        hess = ca.triu(ca.hessian(ca.dot(l, out), z)[0])
        hess_pattern = hess.sparsity().get_triplet()
        hess_fn = ca.Function("block_hess", [z, p, l], [ca.vertcat(*hess.nonzeros())])
    return BlockDerivatives(jac_fn, jac.sparsity().get_triplet(), hess_fn, hess_pattern)


def satellite_angle_residual(increment: ca.Function, n: int) -> ca.Function:
    """(q_k, Θ_k, q_k+1, Θ_k+1), no parameters -> Θ_k+1 − Θ_k − increment(q_k, q_k+1)."""
    z, p = ca.SX.sym("z", 2 * (n + 1)), ca.SX.sym("p", 0)
    inc = increment(z[:n], z[n + 1:2 * n + 1])
    return ca.Function("dynamics", [z, p], [z[2 * n + 1] - z[n] - inc])


def generated_refine_functions(prefix: str, increment: ca.Function, n: int) -> list[ca.Function]:
    """The compiled form of the satellite-angle block: ``<prefix>refine_sat_angle(z)``,
    ``..._jacobian(z)`` and ``..._hessian(z, l)``, the parameters (none) left out."""
    fn = satellite_angle_residual(increment, n)
    d = block_derivatives(fn)
    z, p, l = ca.SX.sym("z", fn.size1_in(0)), ca.SX.sym("p", 0), ca.SX.sym("l", 1)
    outs = (fn(z, p), d.jacobian(z, p), d.hessian(z, p, l))
    ins = ([z], [z], [z, l])
    names = (["z"], ["z"], ["z", "l"])
    # cse merges repeated subexpressions only, so the values are those of the uncompressed graph.
    return [ca.Function(prefix + kind, i, [ca.cse(ca.densify(o))], nm, ["values"])
            for kind, i, o, nm in zip(REFINE_KINDS, ins, outs, names)]
