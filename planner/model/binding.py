"""Runtime binding to a robot's compiled model (ctypes on the generated C API).

Every generated function ``<robot>_<kind>`` has a companion ``<robot>_<kind>_batch`` that loops
over n items in C, so a batch of any size costs one ctypes call.  Inputs whose size equals
one item's are shared by all items (stride 0).  Outputs come back with CasADi's shapes:
a batch of N gives arrays of shape (N, rows, cols), vectors (N, rows), scalars (N,).
A single call (every argument one item) goes through buffers preallocated per function and
calls ``<name>_batch`` with n = 1, so its overhead stays near the C call's own cost;
it returns copies (single scalars as ``numpy.float64``), never views of those buffers.
"""
from __future__ import annotations

import ctypes
import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from modelgen.build import ensure_built, model_dir, model_lock, serialized_path
from modelgen.spatial_spec import SpatialRobot
from modelgen.spec import Robot, load_robot

__all__ = ["CompiledFunction", "Model", "load_model", "array_address"]


def array_address(a: np.ndarray) -> int:
    """The address of an array's first element, for a C kernel's pointer argument (the caller
    keeps the array alive and checks its layout)."""
    return a.__array_interface__["data"][0]

_c_int = ctypes.c_longlong
_F64 = np.dtype(np.float64)
_SCALARS = frozenset((float, int, np.float64))   # taken as is by a size-1 input


class CompiledFunction:
    """One generated function; call it with single arguments or with batches.

    A single call (every argument one item) copies the arguments into buffers owned by this
    object, whose addresses were fixed in the C pointer arrays at construction, and calls
    ``<name>_batch`` with n = 1.  Results are fresh objects (scalars as ``numpy.float64``,
    arrays copied), never views of those buffers, so the next call cannot overwrite them.
    A call that finds the buffers in use (another thread, or an argument whose conversion
    calls back into this function) takes the allocating batch path instead.
    """

    def __init__(self, lib: ctypes.CDLL, c_name: str, sig: dict, doc: str = ""):
        self.name, self.__doc__ = c_name, doc
        self.inputs = [(name, r * c) for name, r, c in sig["inputs"]]
        self.outputs = [(name, r, c) for name, r, c in sig["outputs"]]
        self._lib = lib                 # keeps the library loaded while its functions are in use
        # Private function pointers: lib[...] is not cached (getattr(lib, ...) is), so no other
        # binding of the same CDLL object can change their argtypes.
        self._fn = lib[c_name + "_batch"]
        self._fn.argtypes = [_c_int, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
        self._fn.restype = ctypes.c_int
        self._fn1 = lib[c_name + "_batch"]
        self._fn1.argtypes = None       # called only with the ctypes objects built below
        self._fn1.restype = ctypes.c_int

        # Single-call buffers.  Per input: (buffer, shape of one item, size-1 flag).
        self._n_in = len(self.inputs)
        self._in1 = tuple((np.zeros(size), () if size == 1 else (size,), size == 1)
                          for _, size in self.inputs)
        # Per output: (array to copy the result from, scalar flag).  CasADi writes dense
        # column-major data, so a matrix output is the transpose of a (cols, rows) buffer.
        stores, out1 = [], []
        for _, r, c in self.outputs:
            store = np.zeros((c, r))
            stores.append(store)
            if c > 1:
                out1.append((store.T, False))
            elif r > 1:
                out1.append((store[0], False))
            else:
                out1.append((store.reshape(1), True))
        self._out1 = tuple(out1)
        self._out1_only = out1[0] if len(out1) == 1 else None
        self._stores = stores           # the buffers whose addresses _cargs1 holds
        # The ctypes arguments of a single call, built once: n = 1, the input pointers, the
        # strides (zeros; irrelevant for n = 1), the output pointers.
        self._cargs1 = (_c_int(1),
                        (ctypes.c_void_p * max(1, self._n_in))(*[b.ctypes.data for b, _, _ in self._in1]),
                        (_c_int * max(1, self._n_in))(),
                        (ctypes.c_void_p * max(1, len(stores)))(*[s.ctypes.data for s in stores]))
        # Ownership of the single-call buffers: one token in a list.  list.pop and list.append
        # are atomic (under the GIL, and locked per object in free-threaded builds), so at most
        # one call holds the buffers; the others allocate.  Cheaper than a threading.Lock here.
        token = [None]
        self._take, self._give_back = token.pop, token.append

    def __repr__(self):
        ins = ", ".join(n for n, _ in self.inputs)
        return f"<CompiledFunction {self.name}({ins})>"

    def _prepare(self, args):
        """Convert and check arguments: (arrays, strides, item count or None if all single)."""
        if len(args) != self._n_in:
            raise TypeError(f"{self.name} takes {self._n_in} arguments "
                            f"({', '.join(n for n, _ in self.inputs)}), got {len(args)}")
        arrays, strides, count = [], [], None
        for a, (name, size) in zip(args, self.inputs):
            try:
                a = np.asarray(a, dtype=np.float64)   # not ascontiguousarray: it makes 0-d arrays 1-d
            except (TypeError, ValueError):
                raise TypeError(f"{self.name}: argument '{name}' must be {size} number(s) "
                                f"per item, got {type(a).__name__}") from None
            if not a.flags.c_contiguous:
                a = np.ascontiguousarray(a)
            if a.ndim == 0 or (a.ndim == 1 and size > 1):
                if a.size != size:
                    raise ValueError(f"{self.name}: argument '{name}' needs {size} numbers, got shape {a.shape}")
                strides.append(0)
            else:
                items = a.shape[0]
                if a.size != items * size or items == 0:
                    raise ValueError(f"{self.name}: argument '{name}' needs {size} numbers per item, "
                                     f"got shape {a.shape}")
                if count is not None and items != count:
                    raise ValueError(f"{self.name}: argument '{name}' has {items} items, others {count}")
                count = items
                strides.append(size)
            arrays.append(a)
        return arrays, strides, count

    def batch(self, *args):
        """Evaluate for a batch; returns fresh arrays (a tuple for several outputs).

        An argument holding one item's numbers is shared by every item (stride 0).
        """
        return self._run(*self._prepare(args))

    def _run(self, arrays, strides, count):
        """The batch call on prepared arguments (:meth:`_prepare`)."""
        count = 1 if count is None else count
        n_in, n_out = max(1, len(arrays)), max(1, len(self.outputs))
        # Pointer arrays per call (not per object): concurrent batches cannot mix arguments.
        ptrs = (ctypes.c_void_p * n_in)(*[array_address(a) for a in arrays])
        stride = (_c_int * n_in)(*strides)
        outs = [np.empty((count, c, r)) for _, r, c in self.outputs]
        res = (ctypes.c_void_p * n_out)(*[array_address(o) for o in outs])
        if self._fn(count, ptrs, stride, res):
            raise RuntimeError(f"{self.name} failed")
        shaped = []
        for buf, (_, r, c) in zip(outs, self.outputs):
            if c == 1:
                shaped.append(buf[:, 0, :] if r > 1 else buf[:, 0, 0])
            else:
                shaped.append(buf.transpose(0, 2, 1))
        return shaped[0] if len(shaped) == 1 else tuple(shaped)

    def __call__(self, *args):
        """Single arguments give single results; any batched argument makes it a batch."""
        if len(args) != self._n_in:
            return self._call_general(args)
        try:
            self._take()
        except IndexError:      # buffers in use: another thread, or a call from an argument's __array__
            return self._call_general(args)
        try:
            for a, (buf, shape, scalar) in zip(args, self._in1):
                t = type(a)
                if t is np.ndarray and a.shape == shape and a.dtype is _F64:
                    buf[...] = a
                elif scalar and t in _SCALARS:
                    buf[0] = a
                else:
                    try:
                        a = np.asarray(a, dtype=np.float64)
                    except (TypeError, ValueError):
                        break           # the general path raises the error
                    if a.shape != shape:
                        break           # batched, or the wrong size: the general path sorts it out
                    buf[...] = a
            else:
                if self._fn1(*self._cargs1):
                    raise RuntimeError(f"{self.name} failed")
                only = self._out1_only
                if only is not None:
                    return only[0][0] if only[1] else only[0].copy()
                return tuple(o[0] if s else o.copy() for o, s in self._out1)
        finally:
            self._give_back(None)
        return self._call_general(args)

    def _call_general(self, args):
        """Any arguments: batches, wrong ones (for the error), or a call while the buffers are busy."""
        prepared = self._prepare(args)
        out = self._run(*prepared)
        if prepared[2] is not None:
            return out
        return tuple(o[0] for o in out) if isinstance(out, tuple) else out[0]


@dataclass(frozen=True)
class Model:
    """A robot and its compiled functions; ``fn[kind]`` gives any generated function.

    Parameters
    ----------
    robot : Robot
        The robot file the model was generated from.
    library : Path
        The compiled shared library.
    model_hash : str
        The hash of the robot's parameters (the cache key's).
    fn : dict
        {kind: CompiledFunction} for every generated function (see the manifest).
    generated_root : Path or None
        Where the generated code lives (None: the default place).
    lib : ctypes.CDLL or None
        The loaded library, for the kernels with bindings of their own.
    casadi_text : str
        CasADi's serialisation of the expression functions, read when the model was loaded.
    """
    robot: Robot
    library: Path
    model_hash: str
    fn: dict
    generated_root: Path | None = None
    lib: ctypes.CDLL | None = field(default=None, repr=False)   # for kernels with their own binding
    casadi_text: str = field(default="", repr=False)          # the serialised functions, read at load
    _casadi: dict = field(default_factory=dict, repr=False, init=False)   # filled on first use
    # Functions their users derive from this model's, built once per loaded model (the refinement's blocks).
    derived: dict = field(default_factory=dict, repr=False, init=False, compare=False)

    @property
    def n(self) -> int:
        return self.robot.n

    @property
    def node_size(self) -> int:
        return 2 + 2 * self.robot.n

    @property
    def substeps(self) -> int:
        """States per propagation (the rows of propagate's output, one per RK4 substep)."""
        return self.fn["propagate"].outputs[0][1]

    # The methods below mirror the generated functions; each takes single or batched arguments.
    def sat_rate_map(self, q):
        return self.fn["sat_rate_map"](q)

    def sat_rate(self, q, dq):
        return self.fn["sat_rate"](q, dq)

    def sat_position(self, sat_angle, q, com):
        return self.fn["sat_position"](sat_angle, q, com)

    def sat_velocity(self, sat_angle, q, dsat_angle, dq):
        return self.fn["sat_velocity"](sat_angle, q, dsat_angle, dq)

    def tip_pose(self, sat_angle, q, com):
        return self.fn["tip_pose"](sat_angle, q, com)

    def tip_jacobian(self, sat_angle, q):
        return self.fn["tip_jacobian"](sat_angle, q)

    def dynamic_jacobian(self, sat_angle, q):
        return self.fn["dynamic_jacobian"](sat_angle, q)

    def joint_positions(self, sat_angle, q, com):
        return self.fn["joint_positions"](sat_angle, q, com)

    def reduced_inertia(self, q):
        return self.fn["reduced_inertia"](q)

    def reduced_coriolis(self, q, dq):
        return self.fn["reduced_coriolis"](q, dq)

    def forward_dynamics(self, q, dq, u):
        return self.fn["forward_dynamics"](q, dq, u)

    def inverse_dynamics(self, q, dq, ddq):
        return self.fn["inverse_dynamics"](q, dq, ddq)

    def propagate(self, node, u, dt):
        return self.fn["propagate"](node, u, dt)

    def extend_pvm(self, node, seed, gains):
        return self.fn["extend_pvm"](node, seed, gains)

    def sat_angle_increment(self, q0, q1):
        return self.fn["sat_angle_increment"](q0, q1)

    def derive(self, key, build):
        """``build()``, computed once per loaded model and kept under ``key`` in ``derived``: what
        the refinement derives from this model's functions (its blocks, their compiled forms)."""
        if key not in self.derived:
            self.derived[key] = build()
        return self.derived[key]

    def kernel_layout(self, kernel: str, structs, extra: int = 0) -> tuple[int, ...]:
        """Check that the ctypes ``structs`` a binding mirrors have the sizes the hand-written
        kernel ``kernel`` reports (``<robot>_<kernel>_struct_sizes``): a kernel edited without its
        binding, or a library of another layout, would otherwise corrupt memory silently.
        Returns the ``extra`` sizes it reports after them (buffers a binding allocates)."""
        fn = self.lib[f"{self.robot.c_name}_{kernel}_struct_sizes"]
        fn.argtypes, fn.restype = [ctypes.c_void_p], None
        sizes = (_c_int * 16)()         # room for any kernel's list, whatever the caller expects
        fn(sizes)
        for struct, size in zip(structs, sizes):
            if ctypes.sizeof(struct) != size:
                raise RuntimeError(f"{self.library}: the {kernel} kernel's {struct.__name__} has {size} bytes, its "
                                   f"binding {ctypes.sizeof(struct)}: rebuild the model (spacerrt modelgen)")
        return tuple(int(v) for v in sizes[len(structs):len(structs) + extra])

    def casadi(self, kind: str):
        """The symbolic ``casadi.Function`` behind ``fn[kind]`` (deserialised on first use from the
        text read when the model was loaded, so a rebuild meanwhile cannot swap it), for
        optimisation problems that need exact derivatives; propagate and extend_pvm excluded."""
        if not self._casadi:
            import casadi as ca

            funcs = ca.StringDeserializer(self.casadi_text).unpack()
            prefix = self.robot.c_name + "_"
            self._casadi.update({f.name()[len(prefix):]: f for f in funcs})
        return self._casadi[kind]

    def system_com(self, sat_angle, q, sat_position=(0.0, 0.0)):
        """The (fixed) system CoM when the satellite CoM is at ``sat_position``."""
        return np.asarray(sat_position) - self.fn["sat_position"](sat_angle, q, np.zeros(2))


def load_model(robot_path: Path | str | Robot, generated_root: Path | None = None, *,
               log=None) -> Model:
    """Load a robot's compiled model, regenerating and compiling it first if it is stale.

    Parameters
    ----------
    robot_path : path, Robot or SpatialRobot
        The robot file (or the loaded robot).
    generated_root : Path, optional
        Where its generated code lives (default: ``generated/`` for the repository's robots, the
        user cache for others; see :mod:`modelgen.build`).
    log : callable, optional
        Receives the messages of a rebuild (default: standard error).

    Returns
    -------
    Model
        Every artefact (library, function table, serialised functions) read at once under the
        model's lock, checked against the manifest: one model version for the whole run.
    """
    robot = robot_path if isinstance(robot_path, (Robot, SpatialRobot)) else load_robot(robot_path)
    kwargs = {} if log is None else {"log": log}
    robot, lib_path = ensure_built(robot, generated_root, **kwargs)
    folder = model_dir(robot, generated_root)
    with model_lock(folder, exclusive=False):
        manifest = json.loads((folder / "manifest.json").read_text())
        casadi_file = serialized_path(robot, generated_root)
        casadi_text = casadi_file.read_text()
        lib = ctypes.CDLL(str(lib_path))
    expected = (manifest.get("files_sha256") or {}).get(casadi_file.name)
    if manifest.get("robot_sha256") != robot.sha256 or (
            expected and hashlib.sha256(casadi_text.encode()).hexdigest() != expected):
        raise RuntimeError(f"the model of {robot.path} in {folder} changed while it was loaded; load it again")
    fns = {kind: CompiledFunction(lib, meta["c_name"], meta, meta["doc"])
           for kind, meta in manifest["functions"].items()}
    # Absolute: a later change of directory must not point the path at another file (CasADi opens
    # the library again by its path for the refinement's compiled block).
    return Model(robot=robot, library=Path(lib_path).absolute(), model_hash=robot.sha256, fn=fns,
                 generated_root=generated_root, lib=lib, casadi_text=casadi_text)
