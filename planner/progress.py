"""Progress bars: tqdm's, without its monitor thread.

tqdm starts a monitor thread with its first bar (even a disabled one) and leaves it running; it
only tunes how often a bar redraws.  A thread left running makes forking unsafe, and the plot
worker (:mod:`planner.plots.background`) is forked: after one plan in a process, the next
command there would draw its figures itself."""
from __future__ import annotations

from tqdm import tqdm

__all__ = ["ProgressBar", "search_bar"]


class ProgressBar(tqdm):
    """A tqdm bar that starts no monitor thread (same arguments as :class:`tqdm.tqdm`)."""

    monitor_interval = 0


def search_bar(total: int, name: str, planner: str) -> ProgressBar:
    """The bar of a tree search of ``total`` iterations (scenario ``name``, ``planner``): planar
    and spatial plans show the same one."""
    return ProgressBar(total=total, desc=f"{name} {planner}", unit="it", unit_scale=True, leave=False, disable=None)
