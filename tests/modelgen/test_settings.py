"""modelgen.settings: which translation unit (optimisation group) each generated function goes to,
that no flag changes a result (the common and the native ones), that the committed models were split
and sized accordingly, and that the module loads without SymPy or CasADi (the cache key is computed
by commands that never derive)."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from modelgen.settings import (
    CFLAGS,
    NATIVE_FLAGS,
    NATIVE_UNITS,
    OPT_GROUPS,
    OTHER_KINDS,
    REFINE_KINDS,
    REFINE_OPT_MAX_JOINTS,
    RK4_SUBSTEPS,
    SEPARATION_PREFIX,
    UNIT_FLAGS,
    VERIFY_KINDS,
    opt_group,
)

REPO = Path(__file__).resolve().parents[2]
MANIFESTS = sorted((REPO / "generated").glob("*/manifest.json"))


def test_opt_group_sends_each_listed_kind_to_its_unit_and_the_rest_to_the_main_one():
    assert {opt_group(k, 3) for k in VERIFY_KINDS} == {"_verify"}
    assert {opt_group(k, 3) for k in OTHER_KINDS} == {"_other"}
    # What the search calls, and any kind the lists do not name, is compiled at the highest level.
    for kind in ("propagate", "extend_pvm", "sat_rate_map", "tip_pose", "no_such_kind", ""):
        assert opt_group(kind, 3) == ""
    assert dict(OPT_GROUPS) == {"": "-O2", "_verify": "-O1", "_other": "-O0", "_refine": "-O1", "_lanes": "-O2"}


def test_opt_group_sends_the_refinement_blocks_to_their_unit_up_to_the_joint_limit():
    # The satellite-angle and separation blocks at -O1 up to REFINE_OPT_MAX_JOINTS joints; beyond,
    # their C is too slow to optimise and they stay in the -O0 unit.
    blocks = [*REFINE_KINDS, SEPARATION_PREFIX + "link3_link1_hessian"]
    for joints in (1, REFINE_OPT_MAX_JOINTS):
        assert {opt_group(k, joints) for k in blocks} == {"_refine"}
    assert {opt_group(k, REFINE_OPT_MAX_JOINTS + 1) for k in blocks} == {"_other"}


def test_kind_lists_are_disjoint_and_name_real_planar_functions():
    # A misspelt kind would silently be compiled at -O2 instead of its level.
    kinds = set(json.loads((REPO / "generated/cbk-pan-planar-3dof/manifest.json").read_text())["functions"])
    assert not set(VERIFY_KINDS) & set(OTHER_KINDS)
    assert set(VERIFY_KINDS) | set(OTHER_KINDS) <= kinds


def test_common_flags_carry_no_optimisation_level():
    # The level is per unit (OPT_GROUPS); ISO C keeps every level's doubles the same.
    assert "-std=c99" in CFLAGS and not [f for f in CFLAGS if f.startswith("-O") or "fast-math" in f]


def test_native_flags_change_no_result_and_name_known_units():
    # Only the instruction set: no optimisation level, no contraction, no fast-math.
    assert not [f for f in NATIVE_FLAGS if f.startswith("-O") or "fast-math" in f or "fp-contract" in f]
    assert set(NATIVE_UNITS) <= {suffix for suffix, _ in OPT_GROUPS} | {"kernels"}
    assert "" in NATIVE_UNITS                                  # the search's own generated unit
    # No fused multiply-adds: GCC 12's vectoriser emits them under -ffp-contract=off (FMA on AVX2,
    # AVX512VL's own on AVX-512).
    assert {"-mno-fma", "-mno-avx512f"} <= set(NATIVE_FLAGS)


def test_unit_flags_change_no_value_and_name_known_units():
    # errno is not a value; these flags leave every double as it is.
    assert set(UNIT_FLAGS) <= {suffix for suffix, _ in OPT_GROUPS}
    assert {flag for extra in UNIT_FLAGS.values() for flag in extra} <= {"-fno-math-errno"}


@pytest.mark.parametrize("manifest", MANIFESTS, ids=[m.parent.name for m in MANIFESTS])
def test_committed_models_put_each_function_in_its_group_unit(manifest):
    folder, meta = manifest.parent, json.loads(manifest.read_text())
    prefix = meta["functions"]["propagate"]["c_name"][:-len("_propagate")]
    sources = {p.name: p.read_text() for p in folder.glob("*.c")}
    # Joints only matter for the refinement's blocks, which only planar models (propagate's x0: 2 + 2n) have.
    joints = (meta["functions"]["propagate"]["inputs"][0][1] - 2) // 2
    for kind, fn in meta["functions"].items():
        where = [name for name, text in sources.items() if f"int {fn['c_name']}_batch(casadi_int" in text]
        assert where == [f"{prefix}{opt_group(kind, joints)}.c"], (kind, where)


@pytest.mark.parametrize("manifest", MANIFESTS, ids=[m.parent.name for m in MANIFESTS])
def test_committed_propagation_returns_one_state_per_rk4_substep(manifest):
    meta = json.loads(manifest.read_text())
    assert meta["rk4_substeps"] == RK4_SUBSTEPS
    (_, rows, _), = meta["functions"]["propagate"]["outputs"]
    assert rows == RK4_SUBSTEPS


def test_module_imports_without_sympy_or_casadi():
    code = "import sys, modelgen.settings; print(sorted({'sympy', 'casadi', 'numpy'} & set(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=REPO).stdout
    assert out.strip() == "[]"
