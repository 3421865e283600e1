"""``spacerrt modelgen``, ``bench-model`` and ``bench-plan``: the model generator and the
benchmarks (figures printed, nothing asserted)."""
from __future__ import annotations

from pathlib import Path

from modelgen.build import ensure_built, model_dir

from ..io.paths import REPOSITORY
from ..registry import planner_names
from .errors import EXIT_OK

__all__ = ["register"]


def register(sub) -> None:
    g = sub.add_parser("modelgen", help="derive, emit and compile a robot's model")
    g.add_argument("robot", help="robot TOML file")
    g.add_argument("--out", help="root folder for generated code (default: generated/ for the repository's "
                                 "robots, else the user cache)")
    g.add_argument("--if-stale", action="store_true", help="only regenerate when the manifest does not match")
    g.set_defaults(func=_modelgen)

    b = sub.add_parser("bench-model", help="time every generated function (single and batched calls)")
    b.add_argument("robot", nargs="?", default=str(REPOSITORY / "params/robots/cbk_pan_planar_3dof.toml"))
    b.add_argument("--batch", type=int, default=1000, help="items per batched call")
    b.add_argument("--repeat", type=int, default=5, help="timing repetitions (best is reported)")
    b.set_defaults(func=_bench_model)

    bp = sub.add_parser("bench-plan", help="one planner on one scenario over many seeds (figures, not a test)")
    bp.add_argument("scenario")
    bp.add_argument("--iterations", type=int, help="main-loop iterations (default: the scenario's)")
    bp.add_argument("--seeds", type=int, default=20)
    bp.add_argument("--first-seed", type=int, default=1)
    bp.add_argument("--planner", choices=planner_names())
    bp.add_argument("--workers", type=int, help="parallel processes (default: the number of cores)")
    bp.add_argument("--no-smooth", action="store_true")
    bp.add_argument("--plots", action="store_true", help="write each run's plots too (timed as output)")
    bp.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a planner setting")
    bp.set_defaults(func=_bench_plan)


def _modelgen(args) -> int:
    root = Path(args.out) if args.out else None
    robot, lib = ensure_built(args.robot, root, force=not args.if_stale)
    print(f"{robot.name}: sources in {model_dir(robot, root)}, library {lib}")
    return EXIT_OK


def _bench_model(args) -> int:
    from ..bench.model import run_model_benchmark
    run_model_benchmark(args.robot, batch=args.batch, repeat=args.repeat)
    return EXIT_OK


def _bench_plan(args) -> int:
    from ..bench.plan import run_plan_benchmark
    run_plan_benchmark(args.scenario, iterations=args.iterations, seeds=args.seeds, first_seed=args.first_seed,
                       planner=args.planner, workers=args.workers, smooth=not args.no_smooth, overrides=args.set,
                       plots=args.plots)
    return EXIT_OK
