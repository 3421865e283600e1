"""What a run's last digits depend on besides spacerrt's code and the packages' versions: the
machine's numerics.  Three libraries pick their code by the CPU they run on, and each pick
computes other doubles for the same input (docs/reproducibility.md measured what that does to
plans):

* NumPy runs its ufuncs (``arctan2``, ``arccos``, ``exp``, ...) in the widest SIMD target the
  CPU has among those it was built with (``NPY_DISABLE_CPU_FEATURES`` removes some);
* OpenBLAS runs matrix products and solves in kernels for the CPU it detects
  (``OPENBLAS_CORETYPE`` overrides it);
* glibc's libm computes ``sin``, ``cos``, ``exp``, ``atan2``, ... with FMA instructions where the
  CPU has FMA and AVX2, with FMA4 or AVX where it has those instead, else with SSE2
  (``GLIBC_TUNABLES=glibc.cpu.hwcaps=-FMA,...`` masks them); the generated C and Python's
  ``math`` call it.

Two machines with the same :func:`numerics_identity` (and the same code and versions) compute
the same runs bit for bit; the campaign keeps one per folder and a Dask cluster one per cluster."""
from __future__ import annotations

import functools
import os
import platform

from modelgen.compile import cpu_flags

__all__ = ["numerics_identity"]

_LIBM_TIERS = (("fma", ("FMA", "AVX2")), ("fma4", ("FMA4",)), ("avx", ("AVX",)))
"""glibc's libm variants on x86-64, in the order its selectors try them, and the CPU features
each needs (sysdeps/x86_64/fpu/multiarch); SSE2 where none is usable."""


def numerics_identity() -> dict:
    """{"machine", "numpy simd", "blas", "libm"}: this process's numerics, as strings (a new dict
    each call, computed once: none of them changes while a process runs)."""
    return dict(_identity())


@functools.cache
def _identity() -> tuple:
    return (("machine", platform.machine()), ("numpy simd", _numpy_targets()), ("blas", _blas()),
            ("libm", _libm()))


def _numpy_targets() -> str:
    """The SIMD targets NumPy's ufuncs run in here: for every optimised function, the widest of
    the targets it was built with that this CPU has and NPY_DISABLE_CPU_FEATURES leaves."""
    import numpy
    from numpy.lib.introspect import opt_func_info
    current = {target["current"] for signatures in opt_func_info().values() for target in signatures.values()
               if target.get("current")}
    return f"numpy {numpy.__version__}: " + " ".join(sorted(current))


def _blas() -> str:
    """NumPy's BLAS library, with the kernels OpenBLAS picked.  A wheel's NumPy brings its own (in
    numpy.libs or numpy/.dylibs); SciPy's, loaded or not by the time this is asked, is left out,
    so the answer does not depend on what was imported before.  A NumPy whose BLAS is elsewhere
    (a distribution's, shared): every BLAS that threadpoolctl finds once SciPy's is loaded too,
    the same set whatever was imported before.  (CasADi's own OpenBLAS, which the refinement's
    IPOPT uses, is built for one target, CORE2, on every CPU.)"""
    import numpy
    own = os.path.dirname(os.path.abspath(numpy.__file__))
    inside = (own + os.sep, own + ".libs" + os.sep)
    numpys = [i for i in _blas_libraries() if str(i.get("filepath", "")).startswith(inside)]
    if not numpys:
        try:
            import scipy.linalg  # noqa: F401  (its BLAS, so that the set below does not depend on imports)
        except ImportError:
            pass
    found = sorted({" ".join(str(part) for part in (i.get("internal_api"), i.get("version"), i.get("architecture"))
                             if part) for i in numpys or _blas_libraries()})
    return "; ".join(found) or "none found"


def _blas_libraries() -> list[dict]:
    from threadpoolctl import threadpool_info
    return [i for i in threadpool_info() if i.get("user_api") == "blas"]


def _libm() -> str:
    """The C library and, for glibc on x86-64, the libm variant it runs on this CPU."""
    name, release = platform.libc_ver()
    if not name:
        return f"{platform.system()} {platform.release()}"
    if name != "glibc" or platform.machine() not in ("x86_64", "AMD64"):
        return f"{name} {release}"
    usable = {flag.upper() for flag in (cpu_flags() or "").split()} - _masked_hwcaps(release)
    tier = next((label for label, needs in _LIBM_TIERS if all(f in usable for f in needs)), "sse2")
    return f"{name} {release} {tier}"


def _masked_hwcaps(release: str) -> set[str]:
    """The features ``GLIBC_TUNABLES=glibc.cpu.hwcaps=-A,-B`` tells glibc ``release`` to ignore:
    names as glibc matches them, case and all (``-AVX2_Usable`` before glibc 2.33, ``-AVX2`` since)."""
    old = tuple(int(p) for p in release.split(".")[:2] if p.isdigit()) < (2, 33)
    masked: set[str] = set()
    for tunable in os.environ.get("GLIBC_TUNABLES", "").split(":"):
        key, _, value = tunable.partition("=")
        if key == "glibc.cpu.hwcaps":
            names = [item[1:] for item in value.split(",") if item.startswith("-")]
            masked |= {n.removesuffix("_Usable") for n in names if n.endswith("_Usable")} if old else set(names)
    return masked
