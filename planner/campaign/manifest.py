"""A campaign folder's manifest (``campaign.json``): what its stored runs depend on (the
fingerprint: scenario and robot hashes, setting overrides, each scenario's planner settings as its
runs use them, smoothing, refinement, the OMPL budget, the swept keys, and the numerics of the
machines that computed the runs) and one entry per session (command, machine, commit, date, runs
computed).  A campaign whose fingerprint differs from the stored one is refused rather than mixed
into the same folder, and a folder that is neither empty nor a campaign is refused before
anything is written."""
from __future__ import annotations

import dataclasses
import datetime as _dt
import hashlib
import json
import os
import platform
import subprocess
from pathlib import Path

from ..io.paths import REPOSITORY
from ..io.results_folder import check_writable_parent
from ..scenario import PlannerSettings, Scenario
from .config import CampaignConfig, CampaignError, finished_runs

__all__ = ["MANIFEST", "CAMPAIGN_FORMAT", "read_manifest", "fingerprint", "merge_fingerprint", "with_numerics",
           "numerics_differences", "check_folder", "git_commit", "machine_info", "now"]

MANIFEST = "campaign.json"
CAMPAIGN_FORMAT = "spacerrt-campaign/1"
_OWN = {MANIFEST, "runs", "results.csv", "tables.md", "plots"}      # what a campaign writes in its folder


def read_manifest(out: Path) -> dict | None:
    path = Path(out) / MANIFEST
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text())
    except ValueError as exc:
        raise CampaignError(f"{path}: not a readable campaign manifest ({exc})") from None
    if not isinstance(data, dict) or (data.get("format") != CAMPAIGN_FORMAT and "sessions" not in data):
        raise CampaignError(f"{path}: not a campaign manifest of spacerrt bench")
    return data


def check_folder(out: Path) -> None:
    """``out`` may hold this campaign: new, empty, or a campaign folder (its manifest and nothing
    but what a campaign writes there)."""
    if out.exists() and not out.is_dir():
        raise CampaignError(f"--out {out}: exists and is not a folder")
    check_writable_parent("--out", out)
    if not out.is_dir():
        return
    entries = sorted(e.name for e in os.scandir(out))
    if read_manifest(out) is None:
        if entries:
            raise CampaignError(f"--out {out}: a new or empty folder, or an earlier campaign folder (with its "
                                f"{MANIFEST}); it holds {', '.join(entries[:5])}, which are left as they are")
        return
    # Hidden names are the campaign's own temporary files (".<name>.<random>.tmp").
    foreign = [name for name in entries if name not in _OWN and not name.startswith(".")]
    if foreign:
        raise CampaignError(f"--out {out}: a campaign folder holding only what spacerrt bench writes; it also "
                            f"holds {', '.join(foreign[:5])}, which are left as they are")


def _sha256(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


PER_RUN = ("planner", "iterations", "seed", "ompl_budget")
"""Settings that are each run's own: its run file's path names the first three, and the runner
gives an OMPL run its budget (the fixed key ompl_budget says how, for the whole folder)."""


def run_settings(config: CampaignConfig, scenarios: dict[str, Scenario]) -> dict:
    """{scenario name: {setting: value}}: every planner setting its runs share, overrides and
    today's defaults applied (PER_RUN and the swept keys left out).  A default that changes
    between versions then refuses a folder instead of mixing two kinds of runs in it."""
    shared = lambda key: key not in PER_RUN and key not in {k for k, _ in config.grid}  # noqa: E731
    return {name: {k: v for k, v in dataclasses.asdict(sc.settings).items() if shared(k)}
            for name, sc in scenarios.items()}


def fingerprint(config: CampaignConfig, scenarios: dict[str, Scenario]) -> dict:
    """What the stored runs' results depend on besides (scenario, planner, iterations, seed)."""
    return {
        "scenarios": {name: _sha256(sc.path) for name, sc in scenarios.items()},
        "robots": {sc.robot.name: sc.robot.sha256 for sc in scenarios.values()},
        "overrides": list(config.overrides),
        "settings": run_settings(config, scenarios),
        "smooth": config.smooth,
        "refine": config.refine,
        "ompl_budget": config.ompl_budget,
        "grid_keys": [key for key, _ in config.grid],
    }


_FIXED = {"smooth": True, "refine": True, "ompl_budget": None, "grid_keys": []}
"""What every run of a folder shares (with the value a manifest without the key means).  The swept
values, like the iteration counts, may grow: they are in the run folders' names.  The overrides
are not compared as written but by what they do, in each scenario's shared settings: the same
settings with other words (``--set pvm_arithmetic=scalar`` on a folder made when that was the
default) continue a folder."""


def merge_fingerprint(out: Path, stored: dict | None, new: dict) -> dict:
    """The union of both fingerprints; CampaignError where they disagree."""
    if stored is None:
        return new
    where = f"{Path(out) / MANIFEST}"
    for key, default in _FIXED.items():
        if stored.get(key, default) != new[key]:
            raise CampaignError(f"{where}: the runs in this folder were made with {key} = "
                                f"{stored.get(key, default)!r}, this campaign asks for {new[key]!r}; use another --out")
    merged = {key: new[key] for key in _FIXED}
    merged["overrides"] = new["overrides"]       # this session's (each session's command is kept too)
    for key, what in (("scenarios", "scenario file"), ("robots", "robot file")):
        old = stored.get(key, {})
        for name, digest in new[key].items():
            if name in old and old[name] != digest:
                raise CampaignError(f"{where}: the {what} of {name!r} changed since its runs in this folder "
                                    f"were made (sha256 {old[name][:12]} -> {digest[:12]}); use another --out "
                                    f"or delete the folder")
        merged[key] = {**old, **new[key]}
    # What each scenario's stored runs used: the manifest's record, or for a scenario it does not
    # hold (a manifest from before manifests held settings, or from a later session), its runs'.
    # A setting such a record lacks is what PlannerSettings.ABSENT_MEANS says, or unknown.
    old = dict(stored.get("settings", {}))
    old.update(_settings_of_runs(out, [name for name in new["settings"] if name not in old]))
    for name, values in new["settings"].items():
        if name not in old:
            continue                    # no run of it yet
        made = {**PlannerSettings.ABSENT_MEANS, **old[name]}
        differ = [k for k, v in values.items() if k in made and made[k] != v]
        if differ:
            k = differ[0]
            raise CampaignError(f"{where}: the runs of {name!r} in this folder were made with {k} = {made[k]!r}, "
                                f"this campaign's use {values[k]!r} (a changed default or override); use another "
                                f"--out")
    merged["settings"] = {**stored.get("settings", {}), **new["settings"]}
    return merged


def with_numerics(out: Path, stored: dict | None, merged: dict, computing: dict | None) -> dict:
    """``merged`` (:func:`merge_fingerprint`'s) with the numerics of the folder's runs
    (:func:`planner.numerics.numerics_identity` of the machines that computed them): the stored
    fingerprint's, or for a folder without, ``computing`` (this session's, None when it computes
    nothing) if the folder holds no run yet, else None (runs from before campaigns recorded it,
    which nothing can check).  CampaignError if this session would compute with other numerics
    than the stored runs: their last digits would differ from those of the runs beside them."""
    known = (stored or {}).get("numerics")
    if not any(finished_runs(out)):         # no run yet (or a first session stopped early): nothing to mix
        return {**merged, "numerics": known if computing is None else computing}
    if known is not None and computing is not None and computing != known:
        raise CampaignError(f"{Path(out) / MANIFEST}: this session would compute with other numerics than the "
                            f"runs in this folder: {numerics_differences(computing, known, 'the folder')}; their "
                            f"last digits would differ (docs/reproducibility.md): use another --out, or run it "
                            f"on a machine of theirs")
    return {**merged, "numerics": known}     # None: runs from before campaigns recorded numerics


def numerics_differences(theirs: dict | None, ours: dict, whose: str) -> str:
    """"key value (whose: value); ..." for every key the two numerics identities disagree on."""
    theirs = theirs or {}
    keys = [*ours, *(k for k in theirs if k not in ours)]
    return "; ".join(f"{k} {theirs.get(k)} ({whose}'s: {ours.get(k)})" for k in keys if theirs.get(k) != ours.get(k))


def _settings_of_runs(out: Path, names) -> dict:
    """{scenario name: the settings its first stored run reports} for the scenarios ``names``,
    whose settings the manifest does not hold (written before manifests held them)."""
    found: dict[str, dict] = {}
    for path in finished_runs(out):
        name = path.relative_to(Path(out) / "runs").parts[0]
        if name in names and name not in found:
            try:
                settings = json.loads(path.read_text()).get("settings", {})
            except (OSError, ValueError):
                continue                # an unreadable run is the tables' business, not this check's
            if isinstance(settings, dict):
                found[name] = settings
    return found


def git_commit(repo: Path = REPOSITORY) -> str | None:
    """HEAD's hash, with '+dirty' if tracked files have changes; None outside a git checkout."""
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=repo, capture_output=True, text=True, timeout=10)
        if head.returncode != 0:
            return None
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=repo,
                               capture_output=True, text=True, timeout=10)
        return head.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return None


def machine_info() -> dict:
    return {"platform": platform.platform(), "machine": platform.machine(),
            "processor": platform.processor() or None, "cpu_count": os.cpu_count(),
            "python": platform.python_version(), "hostname": platform.node()}


def now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).astimezone().isoformat(timespec="seconds")
