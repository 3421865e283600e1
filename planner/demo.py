"""What `make demo` runs: plan Scenario A (building the model if needed), print the report
summary and write the results and plots."""
from __future__ import annotations

from pathlib import Path

from .api import plan
from .cli_plan import summary_lines
from .output import write_results

__all__ = ["run_demo"]


def run_demo(repo: Path, seed: int = 1, iterations: int = 10000) -> int:
    scenario = repo / "params/scenarios/scenario_a.toml"
    print(f"planning {scenario.relative_to(repo)} with BiRRT PVM, {iterations} iterations, seed {seed}")
    result = plan(scenario, iterations=iterations, seed=seed, progress=True)
    out = write_results(result, repo / "results" / f"demo-scenario-a-{seed}")
    for line in summary_lines(result.report):
        print(line)
    print(f"  results and plots in {out.relative_to(repo)}/")
    return result.exit_code
