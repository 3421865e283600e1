"""Write a plan's results: report.json, trajectory.csv and plots, into a folder that appears
only once complete (written to a temporary sibling, then renamed)."""
from __future__ import annotations

import json
import math
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path

from .trajectory import write_csv

__all__ = ["default_out_dir", "write_results", "atomic_folder"]


def default_out_dir(repo: Path, scenario_name: str, planner: str, seed: int) -> Path:
    return repo / "results" / f"{scenario_name}-{planner}-{seed}"


def _jsonable(x):
    if isinstance(x, float) and not math.isfinite(x):
        return None if math.isnan(x) else ("inf" if x > 0 else "-inf")
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    return x


@contextmanager
def atomic_folder(out_dir: Path):
    """A temporary sibling of out_dir to write into; it replaces out_dir only if the block
    completes, and is removed if it raises (no partial output folders)."""
    out_dir = Path(out_dir)
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}-", dir=out_dir.parent))
    tmp.chmod(0o755)    # mkdtemp makes it private; results are meant to be shared
    try:
        yield tmp
        if out_dir.exists():
            shutil.rmtree(out_dir)
        tmp.rename(out_dir)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def write_results(result, out_dir: Path, *, plots: bool = True, animate: bool = False) -> Path:
    with atomic_folder(out_dir) as tmp:
        (tmp / "report.json").write_text(json.dumps(_jsonable(result.report), indent=2) + "\n")
        write_csv(result.trajectory, tmp / "trajectory.csv")
        if plots:
            from .plots import write_plots
            write_plots(result, tmp, animate=animate)
    return Path(out_dir)
