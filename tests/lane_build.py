"""Compiling lane code for the tests: a few C sources into a throwaway shared library, with the lane
unit's own flags (vectorised for this CPU) or as a plain scalar build."""
from __future__ import annotations

import ctypes
import hashlib
import subprocess
from pathlib import Path

from modelgen.compile import KERNELS, machine_flags, wide_lane_flags
from modelgen.settings import CFLAGS, UNIT_FLAGS, WIDE_LANES

VECTOR = ("-O2", *CFLAGS, *UNIT_FLAGS["_lanes"])            # the lane unit's flags, plus this machine's
SCALAR = ("-O2", "-std=c99", "-fPIC", "-fno-tree-vectorize")  # no SIMD: one lane at a time


_BUILT: dict = {}
"""The libraries built in this test session, by compile command and source contents: several test
modules build the same one."""


def build(tmp: Path, name: str, sources, *, vector: bool = True, libm: bool = False, include=(),
          extra=(), wide=None) -> ctypes.CDLL:
    """Compile ``sources`` into ``tmp/<name>.so``: vectorised for this CPU or scalar, with
    lane_math.h's sines or (``libm``) libm's; with ``wide`` = (robot, lane unit, extra flags) that
    unit also compiled WIDE_LANES wide, as modelgen.compile does on an AVX-512 CPU (here on any
    CPU), with the extra flags.  The same command on sources of the same contents, already run in
    this session, gives its library again."""
    flags = [*(VECTOR if vector else SCALAR), *(machine_flags() if vector else []), *extra]
    if libm:
        flags.append("-DSR_LANE_LIBM")
    wide_flags = []
    if wide is not None:
        wide_flags = [*CFLAGS, "-O2", *wide_lane_flags(wide[0], cpu_check=False), *(["-DSR_LANE_LIBM"] if libm else []),
                      *wide[2]]
        flags.append(f"-DSR_WIDE_LANES={WIDE_LANES}")
    incs = [arg for folder in (*include, KERNELS) for arg in ("-I", str(folder))]
    key = (*flags, *incs, *wide_flags,
           *(f"{p}:{hashlib.sha256(Path(p).read_bytes()).hexdigest()}" for p in sources))
    if key not in _BUILT:
        lib = tmp / f"{name}.so"
        objects = []
        if wide is not None:
            objects.append(tmp / f"{name}-wide.o")
            subprocess.run(["cc", *wide_flags, *incs, "-c", str(wide[1]), "-o", str(objects[0])],
                           check=True, capture_output=True, text=True)
        subprocess.run(["cc", *flags, *incs, "-shared", "-o", str(lib), *map(str, sources), *map(str, objects), "-lm"],
                       check=True, capture_output=True, text=True)
        _BUILT[key] = ctypes.CDLL(str(lib))
    return _BUILT[key]


def vectorised_loops(tmp: Path, source: Path, include=(), flags=None) -> list[str]:
    """The compiler's report of the loops it vectorised in ``source`` (compiled with the lane flags,
    or ``flags``)."""
    incs = [arg for folder in (*include, KERNELS) for arg in ("-I", str(folder))]
    flags = [*VECTOR, *machine_flags()] if flags is None else ["-O2", *CFLAGS, *flags]
    proc = subprocess.run(["cc", *flags, "-fopt-info-vec-optimized", *incs, "-c", str(source),
                           "-o", str(tmp / f"{source.stem}.o")], check=True, capture_output=True, text=True)
    return [line for line in proc.stderr.splitlines() if "loop vectorized" in line]
