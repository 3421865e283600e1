"""``python -m planner.cli``: the ``spacerrt`` command."""
from .main import run

run()
