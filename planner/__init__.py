"""spacerrt's planner.  Its arrays are small (a node has 2 + 2n numbers), so BLAS thread pools
would only spin beside the compiled kernels and steal the cores that parallel benchmark workers
use: one BLAS thread per process unless the user asks otherwise.  The environment variables do
that for a NumPy loaded after this package; one loaded before it has started its pools already,
so threadpoolctl limits them (a script that imports NumPy first planned Scenario B 16 % slower
with OpenBLAS's two threads on a 2-core machine)."""
import os as _os
import sys as _sys

_BLAS_THREADS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
_user_threads = any(_var in _os.environ for _var in _BLAS_THREADS)
for _var in _BLAS_THREADS:
    _os.environ.setdefault(_var, "1")
if "numpy" in _sys.modules and not _user_threads:
    from threadpoolctl import threadpool_limits as _threadpool_limits

    _threadpool_limits(limits=1, user_api="blas")
