"""Runtime binding to a robot's compiled model (ctypes on the generated C API).

Every generated function ``<robot>_<kind>`` has a companion ``<robot>_<kind>_batch`` that loops
over n items in C, so a batch of any size costs one ctypes call.  Inputs whose size equals
one item's are shared by all items (stride 0).  Outputs come back with CasADi's shapes:
a batch of N gives arrays of shape (N, rows, cols), vectors (N, rows), scalars (N,).
"""
from __future__ import annotations

import ctypes
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from modelgen.spec import Robot, load_robot

__all__ = ["CompiledFunction", "Model", "load_model"]

_c_int = ctypes.c_longlong


class CompiledFunction:
    """One generated function; call it with single arguments or with batches."""

    def __init__(self, lib: ctypes.CDLL, c_name: str, sig: dict, doc: str = ""):
        self.name, self.__doc__ = c_name, doc
        self.inputs = [(name, r * c) for name, r, c in sig["inputs"]]
        self.outputs = [(name, r, c) for name, r, c in sig["outputs"]]
        self._fn = getattr(lib, c_name + "_batch")
        self._fn.argtypes = [_c_int, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
        self._fn.restype = ctypes.c_int
        self._args = (ctypes.c_void_p * len(self.inputs))()
        self._stride = (_c_int * len(self.inputs))()
        self._res = (ctypes.c_void_p * len(self.outputs))()
        self._args_addr = ctypes.addressof(self._args)
        self._stride_addr = ctypes.addressof(self._stride)
        self._res_addr = ctypes.addressof(self._res)

    def __repr__(self):
        ins = ", ".join(n for n, _ in self.inputs)
        return f"<CompiledFunction {self.name}({ins})>"

    def _prepare(self, args):
        if len(args) != len(self.inputs):
            raise TypeError(f"{self.name} takes {len(self.inputs)} arguments "
                            f"({', '.join(n for n, _ in self.inputs)}), got {len(args)}")
        arrays, count = [], None
        for i, (a, (name, size)) in enumerate(zip(args, self.inputs)):
            a = np.asarray(a, dtype=np.float64)
            if not a.flags.c_contiguous:
                a = np.ascontiguousarray(a)
            if a.ndim == 0 or (a.ndim == 1 and size > 1):
                if a.size != size:
                    raise ValueError(f"{self.name}: argument '{name}' needs {size} numbers, got shape {a.shape}")
                self._stride[i] = 0
            else:
                items = a.shape[0]
                if a.size != items * size or items == 0:
                    raise ValueError(f"{self.name}: argument '{name}' needs {size} numbers per item, "
                                     f"got shape {a.shape}")
                if count is not None and items != count:
                    raise ValueError(f"{self.name}: argument '{name}' has {items} items, others {count}")
                count = items
                self._stride[i] = size
            self._args[i] = a.__array_interface__["data"][0]
            arrays.append(a)
        return arrays, count

    def batch(self, *args):
        """Evaluate for a batch; returns one array (or a tuple for several outputs)."""
        arrays, count = self._prepare(args)
        count = 1 if count is None else count
        outs = []
        for j, (_, r, c) in enumerate(self.outputs):
            buf = np.empty((count, c, r))
            self._res[j] = buf.__array_interface__["data"][0]
            outs.append(buf)
        if self._fn(count, self._args_addr, self._stride_addr, self._res_addr):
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
        arrays, count = self._prepare(args)
        out = self.batch(*arrays)
        if count is not None:
            return out
        return tuple(o[0] for o in out) if isinstance(out, tuple) else out[0]


@dataclass(frozen=True)
class Model:
    """A robot and its compiled functions; ``fn[kind]`` gives any generated function."""
    robot: Robot
    library: Path
    model_hash: str
    fn: dict

    @property
    def n(self) -> int:
        return self.robot.n

    @property
    def node_size(self) -> int:
        return 2 + 2 * self.robot.n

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

    def system_com(self, sat_angle, q, sat_position=(0.0, 0.0)):
        """The (fixed) system CoM when the satellite CoM is at ``sat_position``."""
        return np.asarray(sat_position) - self.fn["sat_position"](sat_angle, q, np.zeros(2))


def load_model(robot_path: Path | str | Robot, generated_root: Path | None = None, *,
               log=None) -> Model:
    """Load a robot's compiled model, regenerating and compiling it first if it is stale."""
    from modelgen.build import ensure_built, model_dir   # SymPy is imported only if a build is needed

    robot = robot_path if isinstance(robot_path, Robot) else load_robot(robot_path)
    kwargs = {} if log is None else {"log": log}
    robot, lib_path = ensure_built(robot, generated_root, **kwargs)
    manifest = json.loads((model_dir(robot, generated_root) / "manifest.json").read_text())
    lib = ctypes.CDLL(str(lib_path))
    fns = {kind: CompiledFunction(lib, meta["c_name"], meta, meta["doc"])
           for kind, meta in manifest["functions"].items()}
    return Model(robot=robot, library=lib_path, model_hash=robot.sha256, fn=fns)
