"""``spacerrt bench-model``: cost of every generated function, single and batched.

Prints figures; it asserts nothing (timings on a shared machine are not tests).
"""
from __future__ import annotations

import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from modelgen.build import compile_library, generate
from modelgen.spec import load_robot

from ..errors import UserError
from ..model import load_model

__all__ = ["ModelFigures", "run_model_benchmark"]


def _best_time(fn, repeat: int, number: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - t0) / number)
    return best


def _random_args(f, rng, count=None):
    shape = lambda size: (size,) if count is None else (count, size)
    args = []
    for name, size in f.inputs:
        a = rng.uniform(-1.0, 1.0, shape(size))
        if name == "gains":   # G1, Gu, dt, direction, vmax, inertia scaling
            a = np.broadcast_to([1.0, 2.0, 0.3, 1.0, 0.4, 1.0], shape(6)).copy()
        if size == 1 and count is None:
            a = a.reshape(())
        args.append(a)
    return args


@dataclass(frozen=True)
class ModelFigures:
    """What ``bench-model`` measured, in µs: ``functions`` {kind: (single call, per batched item)}
    for every generated function; ``lanes`` (the generated propagate batched, the lane kernel) per
    propagation of the torque permutation, and ``pvm_lanes`` (extend_pvm batched, the lane kernel)
    per PVM extension, for a planar model (else None)."""
    functions: dict
    lanes: tuple | None
    pvm_lanes: tuple | None = None


def run_model_benchmark(robot_path, *, batch: int = 1000, repeat: int = 5, out=print) -> ModelFigures:
    if isinstance(batch, bool) or not isinstance(batch, int) or batch < 1:
        raise UserError(f"--batch: an integer >= 1 expected, got {batch!r}")
    if isinstance(repeat, bool) or not isinstance(repeat, int) or repeat < 1:
        raise UserError(f"--repeat: an integer >= 1 expected, got {repeat!r}")
    robot = load_robot(robot_path)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        generate(robot, Path(tmp))
        t1 = time.perf_counter()
        compile_library(robot, Path(tmp))
        t2 = time.perf_counter()
    t3 = time.perf_counter()
    model = load_model(robot_path)
    t4 = time.perf_counter()
    rng = np.random.default_rng(0)
    out(f"model {robot.name} ({robot.n} joints), library {model.library}")
    out(f"modelgen: generate {t1 - t0:.2f} s, compile {t2 - t1:.2f} s; load from cache {t4 - t3:.3f} s")
    width = max(24, *(len(kind) for kind in model.fn))
    out(f"{'function':{width}s} {'single us/call':>15s} {'batch us/item':>14s}   (batch of {batch})")
    figures = {}
    for kind, f in model.fn.items():
        single_args = _random_args(f, rng)
        batch_args = _random_args(f, rng, batch)
        t_single = _best_time(lambda: f(*single_args), repeat, 2000)
        t_batch = _best_time(lambda: f.batch(*batch_args), repeat, 20) / batch
        figures[kind] = (t_single * 1e6, t_batch * 1e6)
        out(f"{kind:{width}s} {t_single * 1e6:15.2f} {t_batch * 1e6:14.3f}")
    per_ext = figures["extend_pvm"][1]
    out(f"propagation kernel (extend_pvm, batched): {per_ext:.3f} us per extension; "
        f"floor for one BiRRT iteration (2 extensions): {2 * per_ext:.3f} us")
    lanes = _lane_figures(model, rng, batch, repeat, out) if robot.kind == "planar" else None
    pvm_lanes = _pvm_lane_figures(model, rng, batch, repeat, out) if robot.kind == "planar" else None
    return ModelFigures(figures, lanes, pvm_lanes)


def _pvm_lane_figures(model, rng, batch: int, repeat: int, out) -> tuple[float, float]:
    """The PVM extension batched: the generated extend_pvm (one at a time) against the lane kernel
    (SR_LANES at a time, as ``pvm_arithmetic = "lanes"`` runs it); µs per extension."""
    from modelgen.settings import LANES

    from ..scenario import PlannerSettings
    from ..search.extend import PVMExtender, PVMLaneExtender

    settings = PlannerSettings()
    scalar_ext, lane_ext = PVMExtender(model, settings, +1), PVMLaneExtender(model, settings, +1)
    nodes = rng.uniform(-1.0, 1.0, (batch, model.node_size))
    seeds = rng.uniform(-1.0, 1.0, (batch, model.node_size))
    scalar = _best_time(lambda: scalar_ext(nodes, seeds), repeat, 20) / batch * 1e6
    vector = _best_time(lambda: lane_ext(nodes, seeds), repeat, 20) / batch * 1e6
    out(f"PVM extension, batched: extend_pvm {scalar:.3f} us, in SIMD lanes {vector:.3f} us per extension "
        f"({scalar / vector:.1f}x); floor for one BiRRT iteration with pvm_arithmetic = lanes (its 2 "
        f"extensions in one group of {LANES}): at most {LANES * vector:.3f} us")
    return scalar, vector


def _lane_figures(model, rng, batch: int, repeat: int, out) -> tuple[float, float]:
    """The torque permutation's propagations from one node: the generated propagate batched (one
    at a time, libm's sines) against the lane kernel (SR_LANES at a time, or WIDE_LANES where the
    model's wide lane unit is in use); µs per propagation."""
    from modelgen.settings import LANES, WIDE_LANES

    from ..search.extend import LanePropagator

    lanes = LanePropagator(model)
    node = rng.uniform(-1.0, 1.0, model.node_size)
    torques = rng.uniform(-1.0, 1.0, (batch, model.n)) * [link.max_torque for link in model.robot.links]
    nodes = np.repeat(node[None, :], batch, axis=0)
    scalar = _best_time(lambda: model.fn["propagate"].batch(nodes, torques, 0.3), repeat, 20) / batch * 1e6
    vector = _best_time(lambda: lanes(node, torques, 0.3), repeat, 20) / batch * 1e6
    wide = model.lib[f"{model.robot.c_name}_lanes_wide_active"]() == 1
    groups = f"groups of {WIDE_LANES} and {LANES}" if wide else f"groups of {LANES}"
    out(f"torque permutation, {3 ** model.n} propagations per extension: propagate batched {scalar:.3f} us, "
        f"in SIMD lanes ({groups}) {vector:.3f} us per propagation ({scalar / vector:.1f}x)")
    return scalar, vector
