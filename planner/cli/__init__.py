"""The ``spacerrt`` command line: one module per family of commands."""
from .main import build_parser, main, run

__all__ = ["main", "run", "build_parser"]
