"""Write a robot's generated C and compile it into a shared library, reusing both only while they
match the robot.

Where a model lives (:func:`model_dir`): the robots of the repository's ``params/robots/`` in
``generated/<robot-name>/`` (committed, reviewed as diffs); any other robot file in the user
cache, ``$XDG_CACHE_HOME/spacerrt/models/<robot-name>-<hash>/`` (``~/.cache`` by default), keyed
by its parameters, so two files of the same name never rebuild over each other.  An explicit
``root`` puts it in ``root/<robot-name>/``.

The cache key (:func:`cache_key`: the hash of the robot's parameters, generator version,
SymPy/CasADi versions, compiler flags) and the robot's parameters are stored in
``manifest.json``; generated code is reused only on an exact match, and a rebuild says which
parameters changed.  The library in ``build/`` is compiled from the generated sources and the
hand-written kernels (``modelgen/kernels/``) as separate translation units; its stamp records
the sha256 of every source, so editing a kernel recompiles without regenerating.

Generation runs in a child process with a memory limit, into a temporary folder that replaces
the model's folder only when complete: Ctrl-C or SIGTERM stop it at once and leave the previous
model as it was.  Builds and loads of one model are serialised by a lock file beside its folder.
"""
from __future__ import annotations

import fcntl
import hashlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from contextlib import contextmanager
from importlib.metadata import version
from pathlib import Path

from .compile import compile_into, flags, generated_sources, kernel_sources, stamp_matches
from .errors import BuildError, FolderInUse
from .settings import (
    GAUSS_POINTS,
    GENERATOR_VERSION,
    LANE_MAX_JOINTS,
    LANES,
    REFINE_KINDS,
    RK4_SUBSTEPS,
    SEPARATION_PREFIX,
    SPATIAL_SETTINGS,
)
from .spatial_spec import SpatialRobot
from .spec import Robot, load_robot, parameter_changes

__all__ = ["REPO_GENERATED", "REPO_ROBOTS", "cache_key", "robot_source", "model_dir", "generate", "compile_library",
           "ensure_built", "BuildError", "library_path", "serialized_path", "model_lock", "kernel_sources",
           "user_cache_root", "changed_parameters", "FolderInUse", "generated_sources"]

# The RK4 propagation and the PVM extension are large unrolled graphs that only the planner's C
# calls, and the refinement's compiled block is derived again from sat_angle_increment where the
# planner needs it symbolically; every other function is also written in CasADi's serialisation.
NOT_SERIALIZED = ("propagate", "extend_pvm", *REFINE_KINDS)

REPO_GENERATED = Path(__file__).resolve().parents[1] / "generated"
REPO_ROBOTS = Path(__file__).resolve().parents[1] / "params" / "robots"
GENERATION_MEMORY_FRACTION = 0.75
"""Of the physical memory, what a model's generation may use (beyond it, it fails with a message)."""


def robot_source(robot: Robot) -> str:
    """Which file a model comes from: relative to the repository for its robots (the manifest is
    committed), else the absolute path."""
    path = Path(robot.path).resolve()
    try:
        return path.relative_to(REPO_ROBOTS.parents[1]).as_posix()
    except ValueError:
        return str(path)


def cache_key(robot: Robot) -> dict:
    return {
        "robot": robot.name,
        "robot_file": Path(robot.path).name,
        "robot_sha256": robot.sha256,
        "generator_version": GENERATOR_VERSION,
        "sympy_version": version("sympy"),
        "casadi_version": version("casadi"),
        "cflags": flags(),
        "rk4_substeps": RK4_SUBSTEPS,
        "lanes": LANES,
        "lane_max_joints": LANE_MAX_JOINTS,
        "gauss_points": GAUSS_POINTS,
    } | _spatial_key(robot)


def _spatial_key(robot) -> dict:
    """Spatial robots: their kind and the spatial generator's own settings (nothing for planar ones)."""
    if robot.kind != "spatial":
        return {}
    return {"kind": "spatial", "spatial_settings": dict(SPATIAL_SETTINGS)}


def user_cache_root() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "spacerrt" / "models"


def _in_repository(robot: Robot) -> bool:
    try:
        Path(robot.path).resolve().relative_to(REPO_ROBOTS)
        return REPO_GENERATED.is_dir()
    except ValueError:
        return False


def model_dir(robot: Robot, root: Path | None = None) -> Path:
    if root is not None:
        return Path(root) / robot.name
    if _in_repository(robot):
        return REPO_GENERATED / robot.name
    return user_cache_root() / f"{robot.name}-{robot.sha256[:16]}"


def library_path(robot: Robot, root: Path | None = None) -> Path:
    return model_dir(robot, root) / "build" / f"lib{robot.c_name}.so"


def serialized_path(robot: Robot, root: Path | None = None) -> Path:
    """CasADi's own serialisation of the expression functions (for NLPs that need derivatives:
    the refinement step, the test-bed plant).  Committed with the C for the repository's robots."""
    return model_dir(robot, root) / f"{robot.c_name}.casadi"


@contextmanager
def model_lock(folder: Path, exclusive: bool):
    """A lock on one model, beside its folder (the folder itself is replaced by a rebuild):
    shared while a model is loaded, exclusive while it is built."""
    folder.parent.mkdir(parents=True, exist_ok=True)
    with open(folder.parent / f".{folder.name}.lock", "a") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX if exclusive else fcntl.LOCK_SH)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def _sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def generate(robot: Robot, root: Path | None = None, out: Path | None = None) -> Path:
    """Derive, emit and write the sources, the serialised functions and the manifest into ``out``
    (default: the model's folder); return that folder.  Runs in the calling process."""
    from .emit import emit_sources, manifest_text

    out = Path(out) if out is not None else model_dir(robot, root)
    out.mkdir(parents=True, exist_ok=True)
    if robot.kind == "spatial":
        from .spatial import FUNCTION_DOCS as docs
        from .spatial import NOT_SERIALIZED as not_serialized
        from .spatial import build_spatial_functions
        funcs, extra = build_spatial_functions(robot), []
    else:
        from .derive import FUNCTION_DOCS, build_functions, build_parametric_functions, derive_symbolic
        from .nlp_blocks import separation_docs
        sym = derive_symbolic(robot)
        funcs, extra = build_functions(robot, sym), build_parametric_functions(robot, sym)
        docs = {**FUNCTION_DOCS, **separation_docs(robot.n)}
        # The compiled refinement blocks are not serialised: the planner builds their SX functions itself.
        not_serialized = (*NOT_SERIALIZED, *(k for k in docs if k.startswith(SEPARATION_PREFIX)))
    kinds = [f.name()[len(robot.c_name) + 1:] for f in funcs]
    key = cache_key(robot)
    comment = (f"Autogenerated by spacerrt modelgen {GENERATOR_VERSION} from robot file "
               f"{key['robot_file']} (parameters sha256 {robot.sha256}). Do not edit: run "
               f"'spacerrt modelgen {key['robot_file']}' to regenerate.")
    lanes = robot.kind == "planar" and robot.n <= LANE_MAX_JOINTS    # the torque permutation's lane unit
    files = emit_sources(robot.c_name, funcs, comment, joints=robot.n, lanes=lanes)
    for name, text in files.items():
        _write_atomic(out / name, text)
    if not lanes:                           # no longer a lane model: its old lane unit must not be compiled
        (out / f"{robot.c_name}_lanes.c").unlink(missing_ok=True)
    casadi_file = out / f"{robot.c_name}.casadi"
    _write_serialized(casadi_file, [f for f, k in zip(funcs, kinds) if k not in not_serialized] + extra)
    hashes = {name: _sha256(out / name) for name in sorted(files)}
    hashes[casadi_file.name] = _sha256(casadi_file)
    _write_atomic(out / "manifest.json",
                  manifest_text(dict(key, robot_source=robot_source(robot), parameters=robot.parameters(),
                                     files_sha256=hashes), funcs, kinds, docs))
    return out


def _write_serialized(path: Path, funcs) -> None:
    import casadi as ca

    tmp = path.with_name(path.name + ".tmp")
    writer = ca.FileSerializer(str(tmp))
    writer.pack(funcs)
    del writer                      # flushes and closes the file
    os.replace(tmp, path)


def _generate_in_child(robot_path: str, out: str, memory: int) -> None:
    """The child process of :func:`_generate_isolated`: a memory limit, then :func:`generate`."""
    import resource
    import signal

    signal.signal(signal.SIGINT, signal.SIG_DFL)     # the parent decides; a Ctrl-C just ends the child
    resource.setrlimit(resource.RLIMIT_AS, (memory, memory))
    robot = load_robot(robot_path)
    generate(robot, out=Path(out))


# The child is a fresh interpreter that imports only this module, not a multiprocessing child: a
# "spawn" child imports the parent's __main__ again, so a user's script without an
# `if __name__ == "__main__"` guard ran a second time in it, and its load_model waited for the
# model lock its own parent held, for ever.
_CHILD = ("import sys; from modelgen.build import _generate_in_child; "
          "_generate_in_child(sys.argv[1], sys.argv[2], int(sys.argv[3]))")


def _memory_budget() -> int:
    try:
        return int(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE") * GENERATION_MEMORY_FRACTION)
    except (ValueError, OSError, AttributeError):
        return 8 * 2 ** 30


def _generate_isolated(robot: Robot, folder: Path) -> None:
    """Generate into a temporary sibling in a child process; move it into place when complete."""
    folder.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{folder.name}-", suffix=".tmp", dir=folder.parent))
    tmp.chmod(0o755)        # mkdtemp makes it private; the model folder is shared
    memory = _memory_budget()
    env = dict(os.environ)  # the child finds this modelgen first, wherever the parent found it
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(Path(__file__).resolve().parents[1]),
                                                    env.get("PYTHONPATH", "")) if p)
    child = None
    try:
        child = subprocess.Popen([sys.executable, "-c", _CHILD, str(robot.path), str(tmp), str(memory)], env=env)
        code = child.wait()
        if code != 0:
            raise BuildError(f"generating the model of {robot.path} failed (exit code {code}; "
                             f"it may have run out of its {memory / 2 ** 30:.1f} GiB memory limit: a robot with "
                             f"fewer joints needs less)")
        if folder.exists():
            old = folder.with_name(f".{folder.name}-old-{os.getpid()}.tmp")
            os.rename(folder, old)
            os.rename(tmp, folder)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.rename(tmp, folder)
    except BaseException:
        if child is not None and child.poll() is None:
            child.terminate()
            try:
                child.wait(5)
            except subprocess.TimeoutExpired:
                child.kill()
                child.wait()
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def compile_library(robot: Robot, root: Path | None = None) -> Path:
    """Compile the model's generated code and kernels into its library (:mod:`modelgen.compile`)."""
    return compile_into(robot, model_dir(robot, root), library_path(robot, root))


def changed_parameters(old: dict, new: dict, limit: int = 6) -> str:
    """What differs between two parameter dicts, as ``links[1].mass 2.5 -> 2.6; ...``."""
    diffs = parameter_changes(old, new)
    more = f"; and {len(diffs) - limit} more" if len(diffs) > limit else ""
    return "; ".join(diffs[:limit]) + more


def _read_manifest(folder: Path) -> dict | None:
    try:
        return json.loads((folder / "manifest.json").read_text())
    except (OSError, ValueError):
        return None


def _stale_reason(robot: Robot, root: Path | None) -> str | None:
    folder = model_dir(robot, root)
    if not (folder / "manifest.json").exists():
        return "no generated code yet"
    have = _read_manifest(folder)
    if have is None:
        return "manifest.json is unreadable"
    want = cache_key(robot)
    if have.get("robot_sha256") != want["robot_sha256"]:
        changed = changed_parameters(have.get("parameters", {}), robot.parameters())
        return f"parameters changed ({changed or 'see the robot file'})"
    for k, v in want.items():
        if k != "robot_file" and have.get(k) != v:
            return f"{k} changed ({have.get(k)!r} -> {v!r})"
    for name, digest in (have.get("files_sha256") or {}).items():
        path = folder / name
        if not path.exists():
            return f"{name} is missing"
        if _sha256(path) != digest:
            return f"{name} differs from what was generated (edited by hand?)"
    if not serialized_path(robot, root).exists():
        return "the serialized CasADi functions are missing"
    return None


def _library_current(robot: Robot, root: Path | None) -> bool:
    lib = library_path(robot, root)
    stamp = lib.parent / "stamp.json"
    if not lib.exists() or not stamp.exists():
        return False
    try:
        return stamp_matches(robot, model_dir(robot, root), json.loads(stamp.read_text()))
    except json.JSONDecodeError:
        return False


def _check_owner(robot: Robot, root: Path | None) -> None:
    """Two robot files with one name would rebuild over each other's folder at every switch: a
    folder named after a robot holds one robot file's model (the cache folders are keyed by
    content, so only generated/ and explicit roots can clash)."""
    folder = model_dir(robot, root)
    have = _read_manifest(folder)
    if not have:
        _refuse_foreign(robot, folder)
        return
    if have.get("robot_sha256") == robot.sha256:
        return
    if have.get("robot_source") not in (None, robot_source(robot)):
        raise BuildError(f"{robot.path}: robot name {robot.name!r} is already the name of "
                         f"{have['robot_source']}, whose model is in {folder} (other parameters); two robot files "
                         "cannot share a model folder: give one of them another name")


def _refuse_foreign(robot: Robot, folder: Path) -> None:
    """A folder at a model's place that is not a model (no manifest) is replaced only if it holds
    nothing but what the generator writes: anything else is a user's, and stays."""
    if not folder.exists() and not folder.is_symlink():
        return
    own = {f"{robot.c_name}.c", f"{robot.c_name}.h", f"{robot.c_name}.casadi", "model_config.h", "manifest.json",
           "build"}
    if folder.is_symlink() or not folder.is_dir():
        foreign = [folder.name]
    else:
        foreign = sorted(p.name for p in folder.iterdir() if p.name not in own)
    if foreign:
        raise FolderInUse(f"{folder} is not a generated model folder (it holds {', '.join(foreign[:5])}"
                         f"{', ...' if len(foreign) > 5 else ''}); the model of {robot.path} would replace it: "
                         f"move it away or choose another --out")


def ensure_built(robot_or_path, root: Path | None = None, *, force: bool = False,
                 log=lambda msg: print(msg, file=sys.stderr)) -> tuple[Robot, Path]:
    """Regenerate and recompile only what is stale; say so when it does.  Returns (robot, library)."""
    robot = robot_or_path if isinstance(robot_or_path, (Robot, SpatialRobot)) else load_robot(robot_or_path)
    folder = model_dir(robot, root)
    if not _read_manifest(folder):
        _refuse_foreign(robot, folder)      # before the lock file appears beside a user's folder
    with model_lock(folder, exclusive=True):
        _check_owner(robot, root)
        reason = "regeneration requested" if force else _stale_reason(robot, root)
        if reason:
            t0 = time.perf_counter()
            log(f"modelgen: {robot.name}: {reason}; regenerating the model in {folder}")
            _generate_isolated(robot, folder)
            log(f"modelgen: {robot.name}: generated in {time.perf_counter() - t0:.1f} s")
        if reason or not _library_current(robot, root):
            t0 = time.perf_counter()
            compile_library(robot, root)
            log(f"modelgen: {robot.name}: compiled in {time.perf_counter() - t0:.1f} s")
    return robot, library_path(robot, root)
