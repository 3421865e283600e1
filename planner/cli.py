"""The ``spacerrt`` command line.  User errors exit 2 with a message naming file and key."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from modelgen.build import BuildError
from modelgen.spec import SpecError

__all__ = ["main"]

REPO = Path(__file__).resolve().parents[1]
EXIT_OK, EXIT_USAGE, EXIT_NOT_FOUND = 0, 2, 3


class UserError(Exception):
    """A problem with what the user asked for: message printed, exit code 2."""


def _cmd_modelgen(args) -> int:
    from modelgen.build import ensure_built, model_dir
    root = Path(args.out) if args.out else None
    robot, lib = ensure_built(args.robot, root, force=not args.if_stale)
    print(f"{robot.name}: sources in {model_dir(robot, root)}, library {lib}")
    return EXIT_OK


def _cmd_bench_model(args) -> int:
    from .bench_model import run_model_benchmark
    run_model_benchmark(args.robot, batch=args.batch, repeat=args.repeat)
    return EXIT_OK


def _cmd_bench_plan(args) -> int:
    from .bench_plan import run_plan_benchmark
    run_plan_benchmark(args.scenario, iterations=args.iterations, seeds=args.seeds, first_seed=args.first_seed,
                       planner=args.planner, workers=args.workers, smooth=not args.no_smooth, overrides=args.set)
    return EXIT_OK


def _cmd_demo(args) -> int:
    from .demo import run_demo
    return run_demo(REPO, seed=args.seed)


def _build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="spacerrt", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)

    g = sub.add_parser("modelgen", help="derive, emit and compile a robot's model")
    g.add_argument("robot", help="robot TOML file")
    g.add_argument("--out", help="root folder for generated code (default: the repository's generated/)")
    g.add_argument("--if-stale", action="store_true", help="only regenerate when the manifest does not match")
    g.set_defaults(func=_cmd_modelgen)

    b = sub.add_parser("bench-model", help="time every generated function (single and batched calls)")
    b.add_argument("robot", nargs="?", default=str(REPO / "params/robots/cbk_pan_planar_3dof.toml"))
    b.add_argument("--batch", type=int, default=1000, help="items per batched call")
    b.add_argument("--repeat", type=int, default=5, help="timing repetitions (best is reported)")
    b.set_defaults(func=_cmd_bench_model)

    bp = sub.add_parser("bench-plan", help="one planner on one scenario over many seeds (figures, not a test)")
    bp.add_argument("scenario")
    bp.add_argument("--iterations", type=int, default=10000)
    bp.add_argument("--seeds", type=int, default=20)
    bp.add_argument("--first-seed", type=int, default=1)
    bp.add_argument("--planner", choices=["birrt-pvm", "rrt-pvm", "birrt-torque"])
    bp.add_argument("--workers", type=int, help="parallel processes (default: the number of cores)")
    bp.add_argument("--no-smooth", action="store_true")
    bp.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a planner setting")
    bp.set_defaults(func=_cmd_bench_plan)

    d = sub.add_parser("demo", help="plan Scenario A and print a summary (what `make demo` runs)")
    d.add_argument("--seed", type=int, default=1)
    d.set_defaults(func=_cmd_demo)

    from . import cli_plan
    cli_plan.register(sub, REPO)

    from . import cli_bench
    cli_bench.register(sub, REPO)

    from . import cli_simulate
    cli_simulate.register(sub, REPO)

    return p


def main(argv: list[str] | None = None) -> int:
    args = _build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (SpecError, UserError) as exc:
        print(f"spacerrt: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except BuildError as exc:
        print(f"spacerrt: model build failed: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("spacerrt: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
