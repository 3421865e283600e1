"""Emit C source strings for a robot's CasADi functions (no file system access here)."""
from __future__ import annotations

import json
import tempfile
from pathlib import Path

import casadi as ca

from .lanes import lane_source
from .settings import LANES, OPT_GROUPS, opt_group

__all__ = ["emit_sources", "manifest_text", "signature"]


_BATCH_TEMPLATE = """
/* {name}_batch: evaluate {name} for n items.  arg[i] points at n * stride[i] numbers
   (stride 0: one value shared by every item); res[j] receives n * nnz_out[j] numbers. */
CASADI_SYMBOL_EXPORT int {name}_batch(casadi_int n, const casadi_real** arg,
                                      const casadi_int* stride, casadi_real** res) {{
  const casadi_real* a[{sz_arg}];
  casadi_real* r[{sz_res}];
  casadi_int iw[{sz_iw}];
  casadi_real w[{sz_w}];
  static const casadi_int nnz_out[{n_out}] = {{{nnz_out}}};
  casadi_int k, i;
  for (i = 0; i < {sz_arg}; ++i) a[i] = 0;
  for (i = 0; i < {sz_res}; ++i) r[i] = 0;
  for (k = 0; k < n; ++k) {{
    for (i = 0; i < {n_in}; ++i) a[i] = arg[i] + k * stride[i];
    for (i = 0; i < {n_out}; ++i) r[i] = res[i] + k * nnz_out[i];
    if ({name}(a, r, iw, w, 0)) return 1;
  }}
  return 0;
}}
"""


def signature(f: ca.Function) -> dict:
    """Names and shapes of a function's inputs and outputs, for the manifest and the binding."""
    return {
        "inputs": [[f.name_in(i), f.size1_in(i), f.size2_in(i)] for i in range(f.n_in())],
        "outputs": [[f.name_out(i), f.size1_out(i), f.size2_out(i)] for i in range(f.n_out())],
    }


def emit_sources(prefix: str, funcs: list[ca.Function], header_comment: str, *, joints: int,
                 lanes: bool = False) -> dict[str, str]:
    """Return {file name: text} for ``<prefix><group>.c`` (one per optimisation group of
    :data:`modelgen.settings.OPT_GROUPS` that has functions; with ``lanes``, also the lane unit
    ``<prefix>_lanes.c`` of :mod:`modelgen.lanes`), ``<prefix>.h`` (every function's
    declarations) and ``model_config.h``.

    Only generated code: the hand-written kernels (``modelgen/kernels/``) are compiled beside it
    as their own translation units and find this robot's names and sizes in model_config.h."""
    head = "/* " + header_comment.replace("*/", "* /") + " */\n"
    files, headers = {}, []
    for suffix, _ in OPT_GROUPS:
        group = [f for f in funcs if opt_group(f.name()[len(prefix) + 1:], joints) == suffix]
        if not group:
            continue
        c_text, h_text = _generate(prefix + suffix, group)
        files[f"{prefix}{suffix}.c"] = head + c_text
        headers.append(h_text)
    if lanes:
        files[f"{prefix}_lanes.c"], declarations = lane_source(prefix, funcs, head)
        headers.append(declarations)
    files[f"{prefix}.h"] = head + "".join(headers)
    files["model_config.h"] = _model_config(prefix, funcs, head, joints, lanes)
    return files


def _generate(name: str, funcs: list[ca.Function]) -> tuple[str, str]:
    """CasADi's C and header of ``funcs`` (static helpers prefixed ``name``), with a
    ``<function>_batch`` wrapper each."""
    cg = ca.CodeGenerator(name, {"with_header": True, "casadi_int": "long long int"})
    for f in funcs:
        cg.add(f)
    with tempfile.TemporaryDirectory() as tmp:
        cg.generate(tmp + "/")
        c_text = (Path(tmp) / f"{name}.c").read_text()
        h_text = (Path(tmp) / f"{name}.h").read_text()
    for f in funcs:
        c_text += _BATCH_TEMPLATE.format(
            name=f.name(), sz_arg=max(f.sz_arg(), 1), sz_res=max(f.sz_res(), 1), sz_iw=max(f.sz_iw(), 1),
            sz_w=max(f.sz_w(), 1), n_in=f.n_in(), n_out=f.n_out(),
            nnz_out=", ".join(str(f.nnz_out(i)) for i in range(f.n_out())))
        h_text += (f"\nint {f.name()}_batch(casadi_int n, const casadi_real** arg, "
                   f"const casadi_int* stride, casadi_real** res);\n")
    return c_text, h_text


def _model_config(prefix: str, funcs: list[ca.Function], head: str, n: int, lanes: bool) -> str:
    """model_config.h: what the hand-written kernels (modelgen/kernels/) need to know of this
    robot's generated code: its function names, their work-array sizes, joints and substeps."""
    propagate = next((g for g in funcs if g.name() == f"{prefix}_propagate"), None)
    if propagate is None:       # the kernels step the search through it: every model has one
        raise ValueError(f"emit: no function {prefix}_propagate among {[g.name() for g in funcs]}")
    return head + f"""#ifndef SR_MODEL_CONFIG_H
#define SR_MODEL_CONFIG_H
#include "{prefix}.h"

#define SR_NJ {n}                         /* joints */
#define SR_SUBSTEPS {propagate.size1_out(0)}                   /* states per propagation (RK4 substeps) */
#define SR_LANES {LANES}                      /* propagations per lane call (modelgen/lanes.py) */
#define SR_HAS_LANES {int(lanes)}                  /* whether the model has the lane unit <prefix>_lanes.c */
#define SR_CAT_(a, b) a##_##b
#define SR_CAT(a, b) SR_CAT_(a, b)
#define SR_FN(kind) SR_CAT({prefix}, kind)   /* the robot's function of that kind */
#define SR_SZ_(fn, what) fn##_SZ_##what
#define SR_SZ0(fn, what) SR_SZ_(fn, what)
/* A generated function's work-array size (at least 1: C has no empty arrays). */
#define SR_SZ(kind, what) SR_MAX(SR_SZ0(SR_FN(kind), what), 1)

#endif
"""


def manifest_text(key: dict, funcs: list[ca.Function], kinds: list[str], docs: dict[str, str]) -> str:
    body = dict(key)
    body["functions"] = {kind: {"c_name": f.name(), "doc": docs[kind], **signature(f)}
                         for kind, f in zip(kinds, funcs)}
    return json.dumps(body, indent=2, ensure_ascii=False) + "\n"
