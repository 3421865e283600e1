"""planner.search.batch_linalg: stacked products and SPD solves in a fixed order of elementwise
operations.  Checked against NumPy's BLAS and LAPACK (to rounding), for what the potential end
positions rely on (each row's doubles its own; NaN instead of a wrong answer), and for the point
of it: the same doubles with OpenBLAS's kernels for another CPU, where @ and np.linalg.solve change."""
from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from planner.numerics import numerics_identity
from planner.search.batch_linalg import matmul, solve_spd

RNG = np.random.default_rng(7)


def spd_stack(count: int, n: int, damping: float = 1e-3):
    """Damped Gram matrices J^T J + λI, as the Levenberg–Marquardt steps build them, and right-hand sides."""
    J = RNG.normal(size=(count, n + 5, n))
    A = matmul(np.swapaxes(J, 1, 2), J) + damping * np.eye(n)
    return A, RNG.normal(size=(count, n, 2))


@pytest.mark.parametrize("a_shape, b_shape", [((40, 3, 12), (40, 12, 7)), ((5, 4), (4, 6)), ((3, 1, 2, 5), (4, 5, 1)),
                                              ((12, 7), (30, 7, 2))])
def test_matmul_is_at_to_rounding_with_the_same_broadcasting(a_shape, b_shape):
    a, b = RNG.normal(size=a_shape), RNG.normal(size=b_shape)
    expected = a @ b
    got = matmul(a, b)
    assert got.shape == expected.shape
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-13 * np.abs(expected).max())


def test_matmul_sums_each_entry_in_order():
    # 1 + 1e-16 + 1e-16 + ... is 1 in order, and not 1 + the sum of the small ones: no pairwise
    # or blocked regrouping (BLAS's kernels keep several partial sums: 1.000000000000006 here).
    a = np.array([[1.0, *([1e-16] * 63)]])
    assert matmul(a, np.ones((64, 1)))[0, 0] == 1.0


@pytest.mark.parametrize("n", [1, 3, 7, 13])
def test_solve_spd_solves_to_rounding(n):
    A, b = spd_stack(50, n)
    x = solve_spd(A, b)
    np.testing.assert_allclose(x, np.linalg.solve(A, b), rtol=1e-9, atol=1e-12)
    residual = matmul(A, x) - b
    assert np.abs(residual).max() <= 1e-12 * np.abs(A).max() * np.abs(x).max()


@pytest.mark.parametrize("n, rank", [(3, 2), (7, 6), (13, 12)])
@pytest.mark.parametrize("relative_damping", [1e-16, 1e-14, 1e-12])
def test_solve_spd_is_backward_stable_on_nearly_singular_damped_gram_matrices(n, rank, relative_damping):
    """Where the PEPs' steps go: J^T J of a rank-deficient J (a 7-joint arm's 6-D tip, a singular
    configuration) plus a damping near the rounding of its norm.  x is then arbitrary along the
    near-null direction, but it must solve a nearby system: the backward error |Ax - b| /
    (|A| |x| + |b|) of LAPACK's LU, within a few times."""
    J = RNG.normal(size=(200, rank, n)) * RNG.uniform(0.1, 10, size=(200, 1, 1))
    A = matmul(np.swapaxes(J, 1, 2), J)
    A += (relative_damping * (1 + np.sum(J * J, axis=(1, 2))))[:, None, None] * np.eye(n)
    b = RNG.normal(size=(200, n, 1))

    def backward(x):
        r = np.abs(matmul(A, x) - b).max(axis=(1, 2))
        return r / (np.abs(A).max(axis=(1, 2)) * np.abs(x).max(axis=(1, 2)) + np.abs(b).max(axis=(1, 2)))

    ours = solve_spd(A, b)
    finite = np.isfinite(ours).all(axis=(1, 2))
    assert finite.mean() > 0.9                  # a pivot lost to rounding gives NaN: a rejected step
    try:
        lapack = np.linalg.solve(A[finite], b[finite])
    except np.linalg.LinAlgError:               # LAPACK gave up on one of them: ours did not
        lapack = None
    assert backward(ours[finite]).max() <= 1e-14
    if lapack is not None:
        assert backward(ours[finite]).max() <= max(10 * backward(lapack).max(), 1e-15)


def test_solve_spd_broadcasts_one_matrix_over_many_right_hand_sides():
    A, _ = spd_stack(1, 4)
    b = RNG.normal(size=(9, 4, 1))
    x = solve_spd(A[0], b)
    assert x.shape == (9, 4, 1)
    np.testing.assert_allclose(matmul(A[0], x), b, rtol=0, atol=1e-12)


def test_every_row_of_a_stack_is_computed_alone():
    # The spatial PEPs step only the rows still iterating: a row's doubles must not depend on the
    # other rows of its stack.
    A, b = spd_stack(30, 7)
    rows = np.array([3, 4, 17, 29])
    assert np.array_equal(solve_spd(A[rows], b[rows]), solve_spd(A, b)[rows])
    J = RNG.normal(size=(30, 12, 7))
    assert np.array_equal(matmul(np.swapaxes(J[rows], 1, 2), J[rows]), matmul(np.swapaxes(J, 1, 2), J)[rows])


def test_a_matrix_that_is_not_positive_definite_or_holds_nan_gives_nan_and_leaves_the_others():
    A, b = spd_stack(4, 3)
    A[0] = -np.eye(3)
    A[1, 2, 2] = np.nan
    A[2] = np.diag([1.0, 0.0, 1.0])
    x = solve_spd(A, b)
    assert np.isnan(x[:3]).all()
    np.testing.assert_allclose(x[3], np.linalg.solve(A[3], b[3]), rtol=1e-12)


@pytest.mark.parametrize("function, args", [(matmul, (np.ones((2, 3)), np.ones((2, 3)))),
                                            (matmul, (np.ones(3), np.ones(3))),
                                            (solve_spd, (np.ones((2, 3)), np.ones((2, 1)))),
                                            (solve_spd, (np.eye(3), np.ones((2, 1)))),
                                            (solve_spd, (np.eye(3), np.ones(3)))])
def test_shapes_that_do_not_fit_are_refused(function, args):
    with pytest.raises(ValueError, match="shapes|must be square"):
        function(*args)


OURS_AND_BLAS = (
    "import planner, hashlib, numpy as np\n"
    "from planner.search.batch_linalg import matmul, solve_spd\n"
    "r = np.random.default_rng(3); J = r.normal(size=(300, 12, 7)); Jt = np.swapaxes(J, 1, 2)\n"
    "b = r.normal(size=(300, 7, 1)); h = lambda *xs: hashlib.sha256(b''.join(x.tobytes() for x in xs)).hexdigest()\n"
    "A = matmul(Jt, J) + 1e-3 * np.eye(7); A_blas = Jt @ J + 1e-3 * np.eye(7)\n"
    "print(h(A, solve_spd(A, b)), h(A_blas, np.linalg.solve(A_blas, b)))")


def test_the_same_doubles_with_openblas_kernels_for_another_cpu():
    mine = numerics_identity()["blas"]
    if not mine.startswith("openblas") or mine.endswith(("Prescott", "Katmai")) or os.uname().machine != "x86_64":
        pytest.skip(f"needs OpenBLAS on x86-64 with kernels newer than Prescott's (here {mine})")

    def hashes(**env):
        out = subprocess.run([sys.executable, "-c", OURS_AND_BLAS], env={**os.environ, **env}, check=True,
                             capture_output=True, text=True).stdout.split()
        return out

    ours, blas = hashes()
    ours_generic, blas_generic = hashes(OPENBLAS_CORETYPE="Prescott")
    assert blas_generic != blas             # BLAS's doubles do change with the kernels ...
    assert ours_generic == ours             # ... these do not
