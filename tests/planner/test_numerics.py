"""planner.numerics: the machine's numerics, as a campaign folder and a Dask cluster compare them.
Each setting the identity reads is checked twice, in fresh interpreters: it changes the identity,
and it changes the doubles of a computation in the library it names (so the identity tracks what
changes results, not a cosmetic part of the machine)."""
from __future__ import annotations

import json
import os
import platform
import subprocess
import sys

import pytest

from planner.numerics import numerics_identity

IDENTITY = ("import planner, json; from planner.numerics import numerics_identity; "
            "print(json.dumps(numerics_identity()))")

# Doubles of each library, hashed: values spread over the ranges the planner's angles and lengths take.
LIBM_DOUBLES = ("import math, hashlib, struct; h = hashlib.sha256(); xs = [i * 0.000666 - 20.0 for i in range(60000)]\n"
                "for x in xs: h.update(struct.pack('4d', math.sin(x), math.exp(x / 20), math.atan2(x, 1.3), "
                "math.acos(x / 20.1)))\nprint(h.hexdigest())")
NUMPY_DOUBLES = ("import planner, numpy as np, hashlib; x = np.linspace(-20, 20, 200001); h = hashlib.sha256()\n"
                 "for f in (np.exp(x / 20), np.log(abs(x) + 1e-3), np.arctan2(x, 1.3), np.arccos(x / 20.1), "
                 "np.tanh(x), np.power(abs(x), 1.7)): h.update(f.tobytes())\nprint(h.hexdigest())")
BLAS_DOUBLES = ("import planner, numpy as np, hashlib; r = np.random.default_rng(1); a = r.normal(size=(300, 37)); "
                "b = r.normal(size=(37, 53)); m = r.normal(size=(40, 7, 7)) + 7 * np.eye(7)\n"
                "x = np.linalg.solve(m, np.ones((40, 7, 1)))\n"
                "print(hashlib.sha256((a @ b).tobytes() + x.tobytes()).hexdigest())")


def run(code: str, **env) -> str:
    """``code``'s output in a fresh interpreter with this one's environment and ``env`` (which may
    already pin a library, e.g. OPENBLAS_CORETYPE: the baseline is then the pinned one)."""
    return subprocess.run([sys.executable, "-c", code], env={**os.environ, **env}, check=True, capture_output=True,
                          text=True).stdout.strip()


def identity(**env) -> dict:
    return json.loads(run(IDENTITY, **env))


def test_the_identity_names_the_machine_and_each_librarys_variant():
    mine = numerics_identity()
    assert set(mine) == {"machine", "numpy simd", "blas", "libm"}
    assert all(isinstance(v, str) and v for v in mine.values())
    assert mine["machine"] == platform.machine()
    import numpy
    assert mine["numpy simd"].startswith(f"numpy {numpy.__version__}: ")
    mine["blas"] = "changed by a caller"
    assert numerics_identity()["blas"] != "changed by a caller"     # each call's own dict


def test_a_fresh_interpreter_finds_the_same_identity_whatever_it_imported_first():
    # SciPy brings a BLAS of its own; NumPy's is the one named, loaded before or after it.
    assert identity() == identity() == json.loads(run("import scipy.linalg, numpy; " + IDENTITY))
    assert identity() == numerics_identity()


def test_libm_without_fma_is_another_identity_and_other_doubles():
    mine = numerics_identity()["libm"]
    if not mine.startswith("glibc") or not mine.endswith(" fma"):
        pytest.skip(f"needs glibc's FMA variant of libm on x86-64 (here {mine})")
    masked = {"GLIBC_TUNABLES": "glibc.cpu.hwcaps=-AVX2,-FMA,-AVX"}
    assert identity(**masked)["libm"] == mine.removesuffix(" fma") + " sse2"
    assert run(LIBM_DOUBLES, **masked) != run(LIBM_DOUBLES)


def test_a_mask_glibc_ignores_is_ignored_here_too():
    # glibc matches the names case and all: "-fma" masks nothing, and neither the identity nor the
    # doubles change.
    mine = numerics_identity()["libm"]
    if not mine.startswith("glibc") or not mine.endswith(" fma"):
        pytest.skip(f"needs glibc's FMA variant of libm on x86-64 (here {mine})")
    ignored = {"GLIBC_TUNABLES": "glibc.cpu.hwcaps=-fma,-avx2"}
    assert identity(**ignored)["libm"] == mine
    assert run(LIBM_DOUBLES, **ignored) == run(LIBM_DOUBLES)


def test_numpy_without_its_dispatch_targets_is_another_identity_and_other_doubles():
    mine = numerics_identity()["numpy simd"]
    targets = mine.split(": ")[1].split()
    dispatched = [t for t in targets if not t.startswith("baseline")]
    if not dispatched:
        pytest.skip(f"this CPU runs no dispatch target of NumPy's ({mine})")
    baseline = {"NPY_DISABLE_CPU_FEATURES": " ".join(dispatched)}
    assert identity(**baseline)["numpy simd"] == mine.split(": ")[0] + ": " + " ".join(
        t for t in targets if t.startswith("baseline"))
    assert run(NUMPY_DOUBLES, **baseline) != run(NUMPY_DOUBLES)


def test_openblas_on_other_kernels_is_another_identity_and_other_doubles():
    mine = numerics_identity()["blas"]
    if not mine.startswith("openblas") or mine.endswith(("Prescott", "Katmai")) or platform.machine() != "x86_64":
        pytest.skip(f"needs OpenBLAS on x86-64 with kernels newer than Prescott's (here {mine})")
    generic = {"OPENBLAS_CORETYPE": "Prescott"}
    assert identity(**generic)["blas"] != mine
    assert run(BLAS_DOUBLES, **generic) != run(BLAS_DOUBLES)
