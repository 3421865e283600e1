"""Compiling lane code for the tests: a few C sources into a throwaway shared library."""
from __future__ import annotations

import ctypes
import subprocess
from pathlib import Path

from modelgen.compile import KERNELS, machine_flags

SCALAR = ("-O2", "-std=c99", "-fPIC")                       # no -fopenmp-simd: one lane at a time
VECTOR = ("-O2", "-std=c99", "-fPIC", "-fopenmp-simd")      # plus this machine's flags below


def build(tmp: Path, name: str, sources, *, vector: bool = True, libm: bool = False, include=()) -> ctypes.CDLL:
    """Compile ``sources`` into ``tmp/<name>.so``: vectorised for this CPU or scalar, with
    lane_math.h's sines or (``libm``) libm's."""
    flags = [*(VECTOR if vector else SCALAR), *(machine_flags() if vector else [])]
    if libm:
        flags.append("-DSR_LANE_LIBM")
    lib = tmp / f"{name}.so"
    incs = [arg for folder in (*include, KERNELS) for arg in ("-I", str(folder))]
    subprocess.run(["cc", *flags, *incs, "-shared", "-o", str(lib), *map(str, sources), "-lm"],
                   check=True, capture_output=True, text=True)
    return ctypes.CDLL(str(lib))
