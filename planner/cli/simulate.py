"""``spacerrt simulate SCENARIO.toml TRAJECTORY.csv``: the simulated air-bearing test bed.

Reads a planned trajectory (docs/formats.md), executes it ``--runs`` times on disturbed plants
(:mod:`planner.testbed`) in parallel worker processes and writes, into a folder that appears
only once complete: ``simulation.json`` (settings, per-run figures, summary), ``runs.csv``,
``table.md`` (the paper's Tables VIII-IX) and the plots of :mod:`planner.plots.testbed`.  A
spatial scenario's trajectory runs on the spatial test bed (:mod:`planner.testbed.spatial_run`,
its report :mod:`planner.testbed.spatial_report`).  Bad input exits 2 before anything is simulated or written.
"""
from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import math
import os
import re
import time
from pathlib import Path

from ..dask_backend import DaskBackend, parse_target
from ..io.paths import results_root
from ..io.results_folder import SIMULATION_RESULT, ResultFolder
from ..model import load_model
from ..resources import check_samples
from ..scenario_spatial import load_any_scenario
from ..testbed.options import ENCODER_16BIT, PAPER_DRIFT, PAPER_DRIFT_DIRECTION_DEG, SimulationOptions
from .errors import UserError

__all__ = ["register", "run_simulate", "options_from_args", "default_out_dir"]


def _number(kind, minimum=None, below=None, strict=False, what=""):
    def parse(text):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        if (kind is float and not math.isfinite(v)) or (minimum is not None and (v <= minimum if strict
                                                                                  else v < minimum)) \
                or (below is not None and v >= below):
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
        return v
    return parse


def _direction(text):
    if text.strip().lower() == "random":
        return None
    try:
        v = float(text)
    except ValueError:
        v = math.nan
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"expected an angle in degrees or 'random', got {text!r}")
    return v


def register(sub) -> None:
    p = sub.add_parser("simulate", help="execute a planned trajectory on the simulated air-bearing test bed",
                       description="Joint PID control (100 Hz, torque limits of the robot file) of the full "
                                   "(3+n)-DoF dynamics (spatial robots: (6+n)-DoF, inertia-decoupled loops), with "
                                   "table-tilt drift, mass and inertia errors and encoder quantisation; the paper's "
                                   "Tables VIII-IX over --runs runs.")
    p.add_argument("scenario", help="scenario TOML file (goal, obstacles, robot)")
    p.add_argument("trajectory", help="trajectory.csv written by 'spacerrt plan'")
    p.add_argument("--runs", type=_number(int, 1, what="an integer >= 1"), default=5,
                   help="disturbed runs (default 5, as the paper's experiment)")
    p.add_argument("--seed", type=_number(int, 0, what="an integer >= 0"), default=1,
                   help="run i draws its disturbance from (seed, i)")
    p.add_argument("--workers", type=_number(int, 1, what="an integer >= 1"),
                   help="parallel processes (default: the number of cores; not with --dask)")
    p.add_argument("--dask", metavar="ADDRESS",
                   help="run on Dask (spacerrt[dask]): local:N starts N worker processes here, tcp://HOST:PORT "
                        "uses a running 'dask scheduler' and its workers (docs/distributed.md)")
    p.add_argument("--out", help="output folder (default results/<scenario>-simulate-<trajectory folder>-seed<seed>-"
                                 "runs<runs>[-set<hash of the options that differ from their defaults>]/ "
                                 "under the current directory)")
    p.add_argument("--no-plots", action="store_true", help="write simulation.json, runs.csv and table.md only")
    d = p.add_argument_group("disturbances (--ideal sets all four to zero unless given)")
    d.add_argument("--ideal", action="store_true", help="no drift, no parameter errors, exact encoders")
    d.add_argument("--drift", type=_number(float, 0, what="a non-negative number (m/s^2)"),
                   help=f"table-tilt drift acceleration, m/s^2 (default {PAPER_DRIFT:g}, the paper's)")
    d.add_argument("--drift-direction", type=_direction, default=PAPER_DRIFT_DIRECTION_DEG,
                   help=f"deg from +x, or 'random' (uniform per run); default {PAPER_DRIFT_DIRECTION_DEG:g} "
                        "(the paper's 'negative X and positive Y')")
    d.add_argument("--mass-error", type=_number(float, 0, below=100, what="a percentage in [0, 100)"),
                   help="percent: each body's plant mass is uniform in nominal*(1 +- p/100) (default 5)")
    d.add_argument("--inertia-error", type=_number(float, 0, below=100, what="a percentage in [0, 100)"),
                   help="percent, the same for the moments of inertia (default 10)")
    d.add_argument("--encoder-resolution", type=_number(float, 0, what="a non-negative number (rad)"),
                   help=f"rad per count (default 2*pi/2^16 = {ENCODER_16BIT:.3g}, a 16-bit encoder; 0 = exact)")
    c = p.add_argument_group("controller and integration")
    c.add_argument("--bandwidth", type=_number(float, 0, strict=True, what="a positive number (rad/s)"),
                   default=SimulationOptions.bandwidth, help="triple closed-loop pole of each joint's PID (rad/s)")
    c.add_argument("--control-rate", type=_number(float, 0, strict=True, what="a positive number (Hz)"),
                   default=SimulationOptions.control_rate, help="Hz of the joint controllers")
    c.add_argument("--feedforward", action="store_true", help="add the planned inverse-dynamics torque")
    c.add_argument("--settle", type=_number(float, 0, what="a non-negative number (s)"), default=0.0,
                   help="s of holding the final reference before the final pose is taken")
    c.add_argument("--substeps", type=_number(int, 1, below=1001, what="an integer in [1, 1000]"),
                   default=SimulationOptions.substeps, help="RK4 steps of the plant per control period")
    p.set_defaults(func=run_simulate)


def options_from_args(args) -> SimulationOptions:
    """The defaults of SimulationOptions, or no disturbance at all with --ideal; given options win."""
    base = SimulationOptions()
    if args.ideal:
        base = dataclasses.replace(base, drift=0.0, mass_error_percent=0.0, inertia_error_percent=0.0,
                                   encoder_resolution=0.0)
    given = {name: value for name, value in (("drift", args.drift), ("mass_error_percent", args.mass_error),
                                             ("inertia_error_percent", args.inertia_error),
                                             ("encoder_resolution", args.encoder_resolution))
             if value is not None}
    try:
        return dataclasses.replace(base, **given, drift_direction_deg=args.drift_direction,
                                   control_rate=args.control_rate, bandwidth=args.bandwidth,
                                   feedforward=args.feedforward, settle=args.settle, substeps=args.substeps)
    except ValueError as exc:       # SimulationOptions' own checks: one validation, whatever argparse let by
        raise UserError(f"spacerrt simulate: {exc}") from None


def default_out_dir(scenario_name: str, trajectory: Path | str, seed: int, runs: int,
                    options: SimulationOptions | None = None) -> Path:
    """``results/<scenario>-simulate-<trajectory's folder>-seed<seed>-runs<runs>`` under the current
    directory, then ``-set<8 hex>`` if any option differs from its default (the first 8 hex digits
    of the sha256 of those options as sorted JSON): two simulations that differ in anything that
    changes their figures never share a default folder."""
    folder = re.sub(r"[^A-Za-z0-9._-]+", "_", Path(os.path.abspath(trajectory)).parent.name).lstrip(".") or "trajectory"
    name = f"{scenario_name}-simulate-{folder}-seed{seed}-runs{runs}"
    defaults = SimulationOptions().as_dict()
    changed = {k: v for k, v in (options or SimulationOptions()).as_dict().items() if v != defaults[k]}
    if changed:
        name += "-set" + hashlib.sha256(json.dumps(changed, sort_keys=True).encode()).hexdigest()[:8]
    return results_root() / name


def _dask_target(args):
    """The Dask cluster ``--dask`` names (None: this machine's process pool)."""
    if args.dask is None:
        return None
    if args.workers is not None:
        raise UserError("--workers: not with --dask (local:N sets the number of Dask workers; a cluster has its own)")
    return parse_target(args.dask)


def run_simulate(args) -> int:
    """Execute a planned trajectory on the simulated test bed and write the simulation folder.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``simulate`` (``spacerrt simulate --help``).

    Returns
    -------
    int
        The exit code (0).
    """
    # Imported here: the test bed (CasADi) only for the command that runs it.
    from ..testbed.kinds import select_testbed
    from ..testbed.report import check_limits
    from ..testbed.runs import run_simulations

    t0 = time.perf_counter()
    scenario = load_any_scenario(args.scenario)
    robot = scenario.robot
    bed = select_testbed(scenario.kind)
    planned = bed.read(args.trajectory, robot.n, robot.path)
    options = options_from_args(args)
    span = float(planned.t[-1] - planned.t[0]) + options.settle
    check_samples("spacerrt simulate", "--control-rate", span * options.control_rate * options.substeps,
                  f"plant steps (trajectory {span:g} s incl. --settle x --control-rate {options.control_rate:g} Hz "
                  f"x --substeps {options.substeps})")
    bed.check_start(args.trajectory, scenario, planned)
    check_limits(args.trajectory, scenario, planned)
    target = _dask_target(args)
    out = Path(args.out) if args.out else default_out_dir(scenario.name, args.trajectory, args.seed, args.runs,
                                                          options)
    folder = ResultFolder.claim(out, SIMULATION_RESULT)
    model = load_model(robot.path)
    bed.check_kinematics(args.trajectory, model, planned)
    backend = None if target is None else DaskBackend.open(target)
    try:
        workers = args.workers or os.cpu_count() or 1
        results = run_simulations(scenario, planned, options, runs=args.runs, seed=args.seed, workers=workers,
                                  backend=backend)
        report = bed.build_report(scenario, model, planned, options, results, trajectory_file=args.trajectory,
                                  seed=args.seed, workers=workers if backend is None else
                                  backend.describe()["workers"])
        report["backend"] = "process pool" if backend is None else backend.label
    finally:
        if backend is not None:
            backend.close()
    report["wall_time_s"] = time.perf_counter() - t0
    context = dataclasses.make_dataclass("Context", ["scenario", "model"])(scenario, model)
    bed.write(folder, report, context, planned, results, plots=not args.no_plots)
    for line in bed.summary_lines(report):
        print(line)
    print(f"  results in {folder.path}")
    return 0
