"""planner.libm: NumPy-shaped arccos and arctan2 that are libm's on every CPU.  Checked element by
element against Python's math (libm), for shapes, broadcasting, scalars and the special values,
and, where NumPy has an AVX-512 version of its own, that NumPy's differs and these do not."""
from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pytest

from planner.libm import arccos, arctan2
from planner.numerics import numerics_identity

RNG = np.random.default_rng(11)


def test_arccos_is_maths_acos_element_by_element_in_the_inputs_shape():
    x = np.concatenate([RNG.uniform(-1, 1, 4000), [-1.0, 0.0, 1.0, -0.0, 1e-300, np.nan]]).reshape(2, -1)
    got = arccos(x)
    assert got.shape == x.shape and got.dtype == float
    expected = [[math.acos(v) for v in row] for row in x]
    np.testing.assert_array_equal(got, expected)        # NaN where NaN


def test_arctan2_is_maths_atan2_broadcast_like_numpys():
    y = np.concatenate([RNG.normal(size=3000), [0.0, -0.0, np.inf, -np.inf, np.nan, 1e-310]])[:, None]
    x = np.array([[1.0, -1.0, 0.0, -0.0, np.inf, 3e-7]])
    got = arctan2(y, x)
    assert got.shape == np.broadcast_shapes(y.shape, x.shape)
    expected = [[math.atan2(a, b) for b in x[0]] for a in y[:, 0]]
    np.testing.assert_array_equal(got, expected)
    # And NumPy's to the last bit where NumPy runs libm's (within two units where it runs its own).
    np.testing.assert_allclose(got, np.arctan2(y, x), rtol=5e-16, atol=0)


def test_scalars_give_numpy_floats():
    assert type(arccos(0.5)) is np.float64 and arccos(0.5) == math.acos(0.5)
    assert type(arctan2(1.0, -2.0)) is np.float64 and arctan2(1.0, -2.0) == math.atan2(1.0, -2.0)


def test_arccos_outside_its_domain_says_so():
    with pytest.raises(ValueError):
        arccos([0.5, 1.0000000000000002])


SAMPLE = ("import planner, hashlib, numpy as np\nfrom planner.libm import arccos, arctan2\n"
          "r = np.random.default_rng(5); c = r.uniform(-1, 1, 50000); y, x = r.normal(size=(2, 50000))\n"
          "print(hashlib.sha256(arccos(c).tobytes() + arctan2(y, x).tobytes()).hexdigest(),"
          " hashlib.sha256(np.arccos(c).tobytes() + np.arctan2(y, x).tobytes()).hexdigest())")


def test_the_same_doubles_whether_numpy_runs_its_own_versions_or_not():
    from numpy.lib.introspect import opt_func_info
    own = {t["current"] for sigs in opt_func_info(func_name="^(arccos|arctan2)$", signature="float64").values()
           for t in sigs.values()} - {None}
    if all(t.startswith("baseline") for t in own):
        pytest.skip(f"NumPy runs libm's arccos and arctan2 here ({numerics_identity()['numpy simd']})")

    def hashes(**env):
        return subprocess.run([sys.executable, "-c", SAMPLE], env={**os.environ, **env}, check=True,
                              capture_output=True, text=True).stdout.split()

    dispatched = [t for t in numerics_identity()["numpy simd"].split(": ")[1].split() if not t.startswith("baseline")]
    ours, numpys = hashes()
    ours_baseline, numpys_baseline = hashes(NPY_DISABLE_CPU_FEATURES=" ".join(dispatched))
    assert numpys_baseline != numpys        # NumPy's own change with the CPU's SIMD ...
    assert ours_baseline == ours            # ... libm's do not


# NumPy's float64 functions with an AVX-512 version of NumPy's own that differs from libm's
# (measured: docs/reproducibility.md); sin, cos, sqrt and the arithmetic do not differ.
NUMPYS_OWN = {"arccos", "arcsin", "arctan", "arctan2", "angle", "tan", "exp", "exp2", "expm1", "log", "log2", "log10",
              "log1p", "power", "tanh", "sinh", "cosh", "cbrt", "arcsinh", "arccosh", "arctanh"}


def test_no_planner_module_computes_with_numpys_own_transcendental_functions():
    """What a plan computes takes planner.libm's (or math's) instead, so that a CPU with AVX-512
    computes the same plan.  The figures (planner/plots) may draw with NumPy's; np.exp of an
    imaginary argument (a complex number of modulus 1) is NumPy's complex loop, libm's cos and sin."""
    import ast
    from pathlib import Path
    root = Path(__file__).resolve().parents[2] / "planner"
    found = []
    for path in sorted(root.rglob("*.py")):
        if "plots" in path.parts or path.name == "libm.py":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if not (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                    and isinstance(node.func.value, ast.Name) and node.func.value.id == "np"
                    and node.func.attr in NUMPYS_OWN):
                continue
            imaginary = any(isinstance(c, ast.Constant) and isinstance(c.value, complex)
                            for arg in node.args for c in ast.walk(arg))
            if not (node.func.attr == "exp" and imaginary):
                found.append(f"{path.relative_to(root.parent)}:{node.lineno}: np.{node.func.attr}")
    assert not found, found
