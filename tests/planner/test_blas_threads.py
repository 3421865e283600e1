"""One BLAS thread per process (planner/__init__.py): by the environment variables when NumPy is
loaded after the planner, by threadpoolctl when it was loaded before; a thread count the user set
is kept.  Each case runs in a fresh interpreter (the order of imports is the point)."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

REPORT = ("from threadpoolctl import threadpool_info; import json; "
          "print(json.dumps([i['num_threads'] for i in threadpool_info() if i['user_api'] == 'blas']))")


def blas_threads(imports: str, **env) -> list[int]:
    clean = {k: v for k, v in os.environ.items() if k not in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS",
                                                               "MKL_NUM_THREADS")}
    out = subprocess.run([sys.executable, "-c", f"{imports}; {REPORT}"], env={**clean, **env}, check=True,
                         capture_output=True, text=True).stdout
    threads = json.loads(out)
    if not threads:
        pytest.skip("this NumPy has no BLAS library that threadpoolctl knows")
    return threads


@pytest.mark.parametrize("imports", ["import planner, numpy", "import numpy, planner",
                                     "import numpy, scipy.linalg; import planner.api"])
def test_blas_gets_one_thread_whatever_was_imported_first(imports):
    assert set(blas_threads(imports)) == {1}


def test_a_thread_count_the_user_set_is_kept():
    if (os.cpu_count() or 1) < 2:
        pytest.skip("one core: BLAS starts one thread anyway")
    assert set(blas_threads("import numpy, planner", OPENBLAS_NUM_THREADS="2")) == {2}
