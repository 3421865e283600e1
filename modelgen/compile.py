"""Compiling a model: the generated translation units (one per optimisation group,
:data:`modelgen.settings.OPT_GROUPS`) and the hand-written kernels, in parallel, linked into the
model's shared library; the build stamp that says when it must be compiled again.

The units a search calls in its inner loop are also compiled for this machine's CPU
(:data:`modelgen.settings.NATIVE_FLAGS`, unless ``SPACERRT_PORTABLE_BUILD=1``); the stamp records
the CPU, so a library built on another CPU (a shared file system) is compiled again, not run."""
from __future__ import annotations

import functools
import hashlib
import json
import os
import platform
import shutil
import subprocess
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from .errors import BuildError
from .settings import (
    CFLAGS,
    KERNEL_OPT,
    LIBRARY_FLAGS,
    NATIVE_FLAGS,
    NATIVE_UNITS,
    OPT_GROUPS,
    PORTABLE_ENV,
    UNIT_FLAGS,
    WIDE_DROP,
    WIDE_LANES,
)

__all__ = ["KERNELS", "COMPILER", "kernel_sources", "generated_sources", "compile_into", "build_stamp", "flags",
           "native_requested", "machine_flags", "requested_flags", "cpu_fingerprint", "stamp_matches",
           "native_has_avx512", "wide_lane_flags"]

KERNELS = Path(__file__).resolve().parent / "kernels"
COMPILER = "cc"


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def kernel_sources(robot) -> list[Path]:
    """The hand-written C compiled beside a robot's generated code."""
    if robot.kind == "planar":
        return [KERNELS / name for name in ("collision.c", "search.c", "verify.c", "postprocess.c", "shoot.c",
                                            "lanes.c", "separation.c")]
    return [KERNELS / name for name in ("collision3d.c", "path3d.c", "verify3d.c", "nearest3d.c")]


def flags() -> dict:
    """The compiler flags, as the cache key and the build stamp record them."""
    return {"common": list(CFLAGS), "kernels": KERNEL_OPT, "generated": dict(OPT_GROUPS),
            "units": {group: list(extra) for group, extra in UNIT_FLAGS.items()}}


def native_requested() -> bool:
    """Whether the hot units are to be compiled for this CPU (no ``SPACERRT_PORTABLE_BUILD=1``)."""
    return os.environ.get(PORTABLE_ENV, "").strip().lower() not in ("1", "true", "yes", "on")


@functools.cache
def _compiler_accepts(compiler: str, options: tuple[str, ...]) -> bool:
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "probe.c"
        src.write_text("int probe(void) { return 0; }\n")
        try:
            proc = subprocess.run([compiler, *options, "-c", str(src), "-o", str(Path(tmp) / "probe.o")],
                                  capture_output=True)
        except OSError:             # no such compiler: compile_into says so
            return False
        return proc.returncode == 0


def machine_flags() -> list[str]:
    """The flags the hot units get on this machine: :data:`LIBRARY_FLAGS`, and :data:`NATIVE_FLAGS`
    unless a portable build is asked for, each where the compiler accepts it (a compiler or
    architecture without ``-march=native`` builds without)."""
    return [f for f in requested_flags() if _compiler_accepts(COMPILER, (f,))]


def requested_flags() -> list[str]:
    """The machine flags a build asks for (:func:`machine_flags` keeps those the compiler takes)."""
    return [*LIBRARY_FLAGS, *(NATIVE_FLAGS if native_requested() else ())]


@functools.cache
def _native_defines(compiler: str) -> frozenset[str]:
    """The macros the compiler predefines for ``-march=native`` (empty if it refuses the flag)."""
    try:
        proc = subprocess.run([compiler, "-march=native", "-dM", "-E", "-x", "c", os.devnull],
                              capture_output=True, text=True)
    except OSError:
        return frozenset()
    if proc.returncode != 0:
        return frozenset()
    return frozenset(line.split()[1] for line in proc.stdout.splitlines() if line.startswith("#define "))


def native_has_avx512() -> bool:
    """Whether this CPU, as the compiler sees it with ``-march=native``, has AVX-512F."""
    return "__AVX512F__" in _native_defines(COMPILER)


WIDE_RECIPE = {"lanes": WIDE_LANES, "drop": list(WIDE_DROP), "prefer": "-mprefer-vector-width=512",
               "contract": "-ffp-contract=off", "include": "lane_wide.h"}
"""How the wide lane unit is compiled, as the build stamp compares it (its flags, which hold the
kernels folder's path and what the compiler accepted, are only recorded)."""


def wide_lane_flags(robot, cpu_check: bool = True) -> list[str]:
    """The flags of a planar model's lane unit compiled :data:`WIDE_LANES` wide (the torque
    permutation's groups, modelgen/kernels/lanes.c), or [] where a build has no wide unit: a
    portable build, or a CPU without AVX-512 (``cpu_check=False``: the flags in any build on any
    CPU, for the tests of the grouping).  The unit's functions are renamed ``*_wide``, its SR_LANES
    replaced by ``lane_wide.h``, and its vectors asked to be 512 bits wide (GCC's tuning for
    Intel's AVX-512 CPUs prefers 256, which would make a wide group cost two narrow ones)."""
    if cpu_check and (not native_requested() or not native_has_avx512()):
        return []
    c, r = robot.c_name, WIDE_RECIPE
    prefer = [f for f in (r["prefer"],) if _compiler_accepts(COMPILER, (f,))]
    return [*UNIT_FLAGS["_lanes"], *(f for f in machine_flags() if f not in r["drop"]), *prefer, r["contract"],
            f"-DSR_WIDE_LANES={r['lanes']}", "-include", str(KERNELS / r["include"]),
            f"-D{c}_rhs_lanes={c}_rhs_lanes_wide", f"-D{c}_rate_lanes={c}_rate_lanes_wide"]


def cpu_flags() -> str | None:
    """The CPU's feature flags as /proc/cpuinfo lists them (x86's ``flags``, Arm's ``Features``),
    "" if it lists none, None where it cannot be read (not Linux)."""
    try:
        with open("/proc/cpuinfo") as fh:
            return next((line.split(":", 1)[1].strip() for line in fh if line.startswith(("flags", "Features"))), "")
    except OSError:
        return None


def cpu_fingerprint() -> str:
    """What a native build depends on: the architecture and, on Linux, the CPU's feature flags."""
    flags = cpu_flags()
    parts = [platform.machine(), platform.processor() if flags is None else flags]
    return hashlib.sha256(" ".join(parts).encode()).hexdigest()[:16]


def generated_sources(robot, folder: Path) -> list[Path]:
    """The generated C translation units in a model's folder (one per optimisation group)."""
    return [folder / f"{robot.c_name}{suffix}.c" for suffix, _ in OPT_GROUPS
            if (folder / f"{robot.c_name}{suffix}.c").exists()]


def compile_into(robot, folder: Path, lib: Path) -> Path:
    """Compile the generated units in ``folder`` and the kernels (in parallel, each at its
    optimisation level) and link them into ``lib``, swapped into place when complete."""
    lib.parent.mkdir(parents=True, exist_ok=True)
    if shutil.which(COMPILER) is None:
        raise BuildError(f"no C compiler: '{COMPILER}' is not on PATH (install gcc or clang)")
    levels = dict(OPT_GROUPS)
    hot = machine_flags()           # for the units the search calls in its inner loop
    units = []
    for src in generated_sources(robot, folder):
        group = src.stem[len(robot.c_name):]
        units.append((src, levels[group], [*UNIT_FLAGS.get(group, ()), *(hot if group in NATIVE_UNITS else [])]))
    lane_unit = folder / f"{robot.c_name}_lanes.c"
    wide = wide_lane_flags(robot) if lane_unit.exists() else []
    if wide:
        units.append((lane_unit, levels["_lanes"], wide))
    kernel_extra = [*(hot if "kernels" in NATIVE_UNITS else []), *([f"-DSR_WIDE_LANES={WIDE_LANES}"] if wide else [])]
    units += [(src, KERNEL_OPT, kernel_extra) for src in kernel_sources(robot)]
    with tempfile.TemporaryDirectory(dir=lib.parent) as tmp:
        objects = [Path(tmp) / f"{i}-{src.stem}.o" for i, (src, _, _) in enumerate(units)]
        jobs = [[COMPILER, opt, *CFLAGS, *extra, "-I", str(folder), "-I", str(KERNELS), "-c", str(src), "-o", str(obj)]
                for (src, opt, extra), obj in zip(units, objects)]
        with ThreadPoolExecutor(max_workers=max(1, min(len(jobs), os.cpu_count() or 1))) as pool:
            for cmd, proc in zip(jobs, pool.map(lambda c: subprocess.run(c, capture_output=True, text=True), jobs)):
                if proc.returncode != 0:
                    raise BuildError(f"compiling {cmd[-3]} failed ({' '.join(cmd)}):\n{proc.stderr}")
        out = Path(tmp) / lib.name
        cmd = [COMPILER, "-shared", "-o", str(out), *map(str, objects), "-lm"]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            raise BuildError(f"linking {lib.name} failed ({' '.join(cmd)}):\n{proc.stderr}")
        os.replace(out, lib)
    stamp = lib.parent / "stamp.json"
    fd, tmp_stamp = tempfile.mkstemp(prefix=".stamp.", suffix=".tmp", dir=lib.parent)
    with os.fdopen(fd, "w") as fh:
        fh.write(json.dumps(build_stamp(robot, folder) | {"machine_flags": hot, "wide_lanes": wide or None}) + "\n")
    os.replace(tmp_stamp, stamp)
    return lib


def build_stamp(robot, folder: Path) -> dict:
    sources = [*generated_sources(robot, folder), folder / f"{robot.c_name}.h", folder / "model_config.h",
               *kernel_sources(robot), *sorted(KERNELS.glob("*.h"))]     # every header: a kernel may include any
    native = native_requested()
    return {"sources_sha256": {p.name: _sha256(p) for p in sources if p.exists()}, "cflags": flags(),
            "compiler": COMPILER, "native": native, "requested_flags": requested_flags(),
            "wide_recipe": WIDE_RECIPE, "cpu": cpu_fingerprint() if native else None}


def stamp_matches(robot, folder: Path, recorded: dict) -> bool:
    """Whether a library's recorded stamp is the one a build now would write (``machine_flags``,
    what the compiler accepted, and ``wide_lanes``, the wide unit's flags, are records, not
    conditions: they follow from the compiler, the CPU and ``wide_recipe``, which are compared)."""
    recorded = {k: v for k, v in recorded.items() if k not in ("machine_flags", "wide_lanes")}
    return recorded == build_stamp(robot, folder)
