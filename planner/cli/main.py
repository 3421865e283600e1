"""The ``spacerrt`` command line.  User errors exit 2 with a message naming the file (or option),
the key and what was expected; a plan without a proper trajectory exits 3."""
from __future__ import annotations

import argparse
import gc
import signal
import sys
import threading

from modelgen.build import BuildError, FolderInUse
from modelgen.spec import SpecError

from ..io.results_folder import OutputFolderError
from . import bench, model, plan, simulate
from .errors import EXIT_FAILED, EXIT_INTERRUPTED, EXIT_USAGE, UserError

__all__ = ["main", "run", "build_parser"]


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="spacerrt", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)
    for module in (model, plan, bench, simulate):
        module.register(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    """Run one ``spacerrt`` command.

    Parameters
    ----------
    argv : list of str, optional
        The arguments (default: the process's).

    Returns
    -------
    int
        The exit code: 0 success, 2 bad input, 3 no proper trajectory, 1 a failed build or run,
        130 interrupted.
    """
    args = build_parser().parse_args(argv)
    previous = _stops_as_interrupt()
    try:
        return args.func(args)
    except (SpecError, UserError, OutputFolderError, FolderInUse) as exc:
        print(f"spacerrt: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except BuildError as exc:
        print(f"spacerrt: model build failed: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:
        try:
            print("spacerrt: interrupted", file=sys.stderr)
        except OSError:             # the terminal is gone (SIGHUP): the clean stop is what counts
            pass
        return EXIT_INTERRUPTED
    except BrokenPipeError:         # output piped into a reader that stopped (| head): nothing to say
        sys.stderr.close()
        return EXIT_FAILED
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)


def run() -> None:
    """The ``spacerrt`` process (its console script and ``python -m planner.cli``): :func:`main`,
    then exit with its code.

    Before exiting, every object is moved out of the garbage collector's sight (``gc.freeze``): the
    interpreter's last collection would otherwise visit each of the plan's objects on the way out
    (about 50 ms of a one-second ``plan``).  Nothing then needs it: the result folder is complete,
    every file closed, the workers stopped; exit handlers still run and the standard streams are
    flushed as always."""
    code = main()
    gc.freeze()
    sys.exit(code)


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def _stops_as_interrupt() -> dict:
    """SIGTERM (kill, a batch system's stop) and SIGHUP (the terminal closed) take Ctrl-C's path:
    a clean stop (worker processes and generator children stopped, temporary folders removed,
    finished runs kept).  SIGHUP only where it has its default action: under ``nohup`` (ignored)
    the command runs on.  Only in the main thread, where Python can install handlers; returns the
    handlers replaced, to put back."""
    if threading.current_thread() is not threading.main_thread():
        return {}
    stops = [signal.SIGTERM]
    if hasattr(signal, "SIGHUP") and signal.getsignal(signal.SIGHUP) is signal.SIG_DFL:
        stops.append(signal.SIGHUP)
    return {signum: signal.signal(signum, _interrupt) for signum in stops}


if __name__ == "__main__":
    run()
