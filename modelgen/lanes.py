"""Emit C that evaluates a CasADi SX function for :data:`modelgen.settings.LANES` inputs at once.

CasADi's C evaluates one input per call, with libm's scalar ``sin`` and ``cos``.  Here the
function's instructions, in CasADi's order and with CasADi's operations, are the body of one loop
over the lanes (``#pragma omp simd``): the compiler turns each into one vector operation and keeps
the temporaries in vector registers.  ``sin`` and ``cos`` go to ``lane_math.h``
(``modelgen/kernels/``), which vectorises too.  With ``SR_LANE_LIBM`` defined the lanes call libm
instead and compute CasADi's doubles bit for bit (the tests hold them to that).

Arguments and results are laid out ``[nonzero][lane]``: ``x[k * LANES + l]`` is nonzero k of
lane l.  Only dense inputs and outputs and the operations of :data:`BINARY`, :data:`UNARY` and
:data:`CALLS` are supported; a function with anything else is refused (a ValueError naming it).
"""
from __future__ import annotations

import math

import casadi as ca

__all__ = ["BINARY", "UNARY", "CALLS", "LANE_KINDS", "lane_function", "lane_declaration", "propagation_parts",
           "lane_source"]

BINARY = {ca.OP_ADD: "{0} + {1}", ca.OP_SUB: "{0} - {1}", ca.OP_MUL: "{0} * {1}", ca.OP_DIV: "{0} / {1}"}
"""Two-argument operations, written as CasADi's C writes them.  (fmin and fmax are left out: GCC
does not vectorise C99's NaN rules for them, so one would keep the whole loop scalar.)"""
UNARY = {ca.OP_ASSIGN: "{0}", ca.OP_NEG: "-{0}", ca.OP_SQ: "{0} * {0}", ca.OP_TWICE: "2. * {0}",
         ca.OP_INV: "1. / {0}", ca.OP_SQRT: "sqrt({0})", ca.OP_FABS: "fabs({0})"}
"""One-argument operations done in the lane loop (sqrt and fabs are single instructions)."""
CALLS = {ca.OP_SIN: "SR_LANE_SIN", ca.OP_COS: "SR_LANE_COS"}
"""Operations done by lane_math.h (its vectorisable sine and cosine, or libm's with SR_LANE_LIBM)."""

_NAMES = {getattr(ca, name): name for name in dir(ca) if name.startswith("OP_")}


def lane_declaration(name: str, f: ca.Function) -> str:
    """The C prototype of the lane version of ``f`` (inputs, then outputs, each ``[nonzero][lane]``)."""
    args = [f"const double* restrict {_arg(f, i)}" for i in range(f.n_in())]
    args += [f"double* restrict {_res(f, i)}" for i in range(f.n_out())]
    return f"int {name}({', '.join(args)})"


def lane_function(name: str, f: ca.Function) -> str:
    """C source of ``name``: ``f`` evaluated for SR_LANES inputs at once (SR_LANES is defined by
    the including unit).  The body is CasADi's, lane by lane, inside one ``#pragma omp simd`` loop,
    so the compiler keeps its temporaries in vector registers.  It returns 1 if a sine or cosine
    had an argument beyond lane_math.h's range (or not finite): the caller then recomputes those
    lanes with libm (lanes.c falls back to the generated propagate); else 0."""
    if not f.is_a("SXFunction"):
        raise ValueError(f"lane code: {f.name()} is not an SX function")
    for i in range(f.n_in()):
        if not f.sparsity_in(i).is_dense():
            raise ValueError(f"lane code: input {f.name_in(i)} of {f.name()} is not dense")
    for i in range(f.n_out()):
        if not f.sparsity_out(i).is_dense():
            raise ValueError(f"lane code: output {f.name_out(i)} of {f.name()} is not dense")
    work = max(f.sz_w(), 1)
    names = ", ".join(f"w{i}" for i in range(work))
    body = "".join(_instruction(f, k) for k in range(f.n_instructions()))
    return (f"/* {f.name()} for SR_LANES inputs at once ({f.n_instructions()} instructions). */\n"
            f"{lane_declaration(name, f)} {{\n"
            # Each lane keeps its own flag (GCC 12 cannot vectorise an OR reduction of 64-bit lanes).
            "  sr_bits_t flags[SR_LANES], far = 0;\n  int l;\n#pragma omp simd\n"
            "  for (l = 0; l < SR_LANES; ++l) {\n"
            f"    sr_bits_t far_lane = 0;\n    double {names};\n" + body +
            "    flags[l] = far_lane;\n  }\n  for (l = 0; l < SR_LANES; ++l) far |= flags[l];\n"
            "  return far != 0;\n}\n")


def _arg(f: ca.Function, i: int) -> str:
    return f"in_{f.name_in(i)}"


def _res(f: ca.Function, i: int) -> str:
    return f"out_{f.name_out(i)}"


def _literal(value: float) -> str:
    """A double as an exact C literal (hexadecimal; math.h's macros where there is no number)."""
    if math.isnan(value):
        return "NAN"
    if math.isinf(value):
        return "INFINITY" if value > 0 else "-INFINITY"
    return value.hex()


def _instruction(f: ca.Function, k: int) -> str:
    op, ins, outs = f.instruction_id(k), f.instruction_input(k), f.instruction_output(k)
    if op == ca.OP_CONST:
        return f"    w{outs[0]} = {_literal(float(f.instruction_constant(k)))};\n"
    if op == ca.OP_INPUT:
        return f"    w{outs[0]} = {_arg(f, ins[0])}[{ins[1]} * SR_LANES + l];\n"
    if op == ca.OP_OUTPUT:
        return f"    {_res(f, outs[0])}[{outs[1]} * SR_LANES + l] = w{ins[0]};\n"
    if op in BINARY:
        return f"    w{outs[0]} = " + BINARY[op].format(f"w{ins[0]}", f"w{ins[1]}") + ";\n"
    if op in UNARY:
        return f"    w{outs[0]} = " + UNARY[op].format(f"w{ins[0]}") + ";\n"
    if op in CALLS:
        return f"    far_lane |= SR_LANE_FAR(w{ins[0]});\n    w{outs[0]} = {CALLS[op]}(w{ins[0]});\n"
    raise ValueError(f"lane code: {f.name()} uses {_NAMES.get(op, op)}, which has no lane version")


LANE_KINDS = ("rhs", "rate")
"""The SX functions of a planar model's propagation (its RK4's right-hand side and satellite
rate) that get lane versions, ``<prefix>_<kind>_lanes``, for the torque permutation."""


def propagation_parts(prefix: str, funcs: list[ca.Function]) -> dict[str, ca.Function]:
    """{kind: the SX function ``<prefix>_<kind>`` that the model's propagate calls}, for LANE_KINDS."""
    propagate = next((g for g in funcs if g.name() == f"{prefix}_propagate"), None)
    if propagate is None:
        raise ValueError(f"lane code: no function {prefix}_propagate among {[g.name() for g in funcs]}")
    called = {g.name(): g for g in propagate.find_functions()}
    missing = [kind for kind in LANE_KINDS if f"{prefix}_{kind}" not in called]
    if missing:
        raise ValueError(f"lane code: {prefix}_propagate calls no {', '.join(prefix + '_' + k for k in missing)}")
    return {kind: called[f"{prefix}_{kind}"] for kind in LANE_KINDS}


def lane_source(prefix: str, funcs: list[ca.Function], head: str) -> tuple[str, str]:
    """The lane unit ``<prefix>_lanes.c`` (its text) and the declarations it adds to ``<prefix>.h``."""
    parts = propagation_parts(prefix, funcs)
    body = "\n".join(lane_function(f"{prefix}_{kind}_lanes", f) for kind, f in parts.items())
    declarations = "".join(f"\n{lane_declaration(f'{prefix}_{kind}_lanes', f)};\n" for kind, f in parts.items())
    return head + '#include "model_config.h"\n#include "lane_math.h"\n\n' + body, declarations
