"""Compiling lane code for the tests: a few C sources into a throwaway shared library, with the lane
unit's own flags (vectorised for this CPU) or as a plain scalar build."""
from __future__ import annotations

import ctypes
import hashlib
import subprocess
from pathlib import Path

from modelgen.compile import KERNELS, machine_flags
from modelgen.settings import CFLAGS, UNIT_FLAGS

VECTOR = ("-O2", *CFLAGS, *UNIT_FLAGS["_lanes"])            # the lane unit's flags, plus this machine's
SCALAR = ("-O2", "-std=c99", "-fPIC", "-fno-tree-vectorize")  # no SIMD: one lane at a time


_BUILT: dict = {}
"""The libraries built in this test session, by compile command and source contents: several test
modules build the same one."""


def build(tmp: Path, name: str, sources, *, vector: bool = True, libm: bool = False, include=(),
          extra=()) -> ctypes.CDLL:
    """Compile ``sources`` into ``tmp/<name>.so``: vectorised for this CPU or scalar, with
    lane_math.h's sines or (``libm``) libm's.  The same command on sources of the same contents,
    already run in this session, gives its library again."""
    flags = [*(VECTOR if vector else SCALAR), *(machine_flags() if vector else []), *extra]
    if libm:
        flags.append("-DSR_LANE_LIBM")
    incs = [arg for folder in (*include, KERNELS) for arg in ("-I", str(folder))]
    key = (*flags, *incs, *(f"{p}:{hashlib.sha256(Path(p).read_bytes()).hexdigest()}" for p in sources))
    if key not in _BUILT:
        lib = tmp / f"{name}.so"
        subprocess.run(["cc", *flags, *incs, "-shared", "-o", str(lib), *map(str, sources), "-lm"],
                       check=True, capture_output=True, text=True)
        _BUILT[key] = ctypes.CDLL(str(lib))
    return _BUILT[key]


def vectorised_loops(tmp: Path, source: Path, include=()) -> list[str]:
    """The compiler's report of the loops it vectorised in ``source`` (compiled with the lane flags)."""
    incs = [arg for folder in (*include, KERNELS) for arg in ("-I", str(folder))]
    proc = subprocess.run(["cc", *VECTOR, *machine_flags(), "-fopt-info-vec-optimized", *incs, "-c", str(source),
                           "-o", str(tmp / f"{source.stem}.o")], check=True, capture_output=True, text=True)
    return [line for line in proc.stderr.splitlines() if "loop vectorized" in line]
