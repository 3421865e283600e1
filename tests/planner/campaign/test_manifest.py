"""planner.campaign.manifest: reading campaign.json (and refusing what is not one), which folders may
hold a campaign, the fingerprint of what stored runs depend on and how two fingerprints merge or clash
(the numerics of the machines that computed the runs among them), and the provenance helpers (git
commit, machine, date)."""
from __future__ import annotations

import dataclasses
import datetime as dt
import hashlib
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from planner.campaign.config import CampaignConfig, CampaignError, load_scenarios
from planner.campaign.manifest import (
    CAMPAIGN_FORMAT,
    MANIFEST,
    check_folder,
    fingerprint,
    git_commit,
    machine_info,
    merge_fingerprint,
    now,
    read_manifest,
    with_numerics,
)
from planner.io.results_folder import OutputFolderError

REPO = Path(__file__).resolve().parents[3]
SCENARIO_A = REPO / "params" / "scenarios" / "scenario_a.toml"


def test_read_manifest_returns_none_without_one_and_the_data_with_one(tmp_path):
    assert read_manifest(tmp_path) is None
    data = {"format": CAMPAIGN_FORMAT, "sessions": [], "fingerprint": {"smooth": True}}
    (tmp_path / MANIFEST).write_text(json.dumps(data))
    assert read_manifest(tmp_path) == data
    (tmp_path / MANIFEST).write_text(json.dumps({"sessions": [{"status": "complete"}]}))     # before the tag
    assert read_manifest(tmp_path)["sessions"] == [{"status": "complete"}]


@pytest.mark.parametrize("text, fragment", [("{", "not a readable campaign manifest"),
                                            ("[1, 2]", "not a campaign manifest of spacerrt bench"),
                                            ('{"format": "spacerrt-plan-report/1"}', "not a campaign manifest")])
def test_a_manifest_that_is_not_a_campaigns_is_refused_naming_the_file(tmp_path, text, fragment):
    (tmp_path / MANIFEST).write_text(text)
    with pytest.raises(CampaignError) as info:
        read_manifest(tmp_path)
    assert str(info.value).startswith(f"{tmp_path / MANIFEST}: {fragment}")


def test_check_folder_accepts_a_new_or_empty_folder_and_a_campaigns_own(tmp_path):
    check_folder(tmp_path / "new" / "deeper")
    (tmp_path / "empty").mkdir()
    check_folder(tmp_path / "empty")
    c = tmp_path / "c"
    for name in ("runs", "plots"):
        (c / name).mkdir(parents=True)
    for name in (MANIFEST, "results.csv", "tables.md", ".tables.md.x1y2.tmp"):
        (c / name).write_text(json.dumps({"format": CAMPAIGN_FORMAT}) if name == MANIFEST else "")
    check_folder(c)


def test_check_folder_refuses_a_file_and_a_folder_of_other_things(tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(CampaignError, match="exists and is not a folder"):
        check_folder(tmp_path / "f")
    user = tmp_path / "user"
    user.mkdir()
    for name in "abcdefg":
        (user / f"{name}.txt").write_text("mine")
    with pytest.raises(CampaignError) as info:
        check_folder(user)
    assert "it holds a.txt, b.txt, c.txt, d.txt, e.txt, which are left as they are" in str(info.value)  # five named


def test_check_folder_refuses_a_campaign_folder_holding_a_users_file(tmp_path):
    (tmp_path / MANIFEST).write_text(json.dumps({"format": CAMPAIGN_FORMAT}))
    (tmp_path / "runs").mkdir()
    (tmp_path / "notes.md").write_text("mine")
    with pytest.raises(CampaignError, match=r"it also holds notes.md, which are left as they are"):
        check_folder(tmp_path)


def test_check_folder_refuses_an_unwritable_place(tmp_path):
    (tmp_path / "file").write_text("x")
    with pytest.raises(OutputFolderError, match=r"^--out .*: a path inside a folder; .*file is not a folder"):
        check_folder(tmp_path / "file" / "campaign")


@pytest.fixture(scope="module")
def scenarios():
    return load_scenarios(CampaignConfig((str(SCENARIO_A),)))


def test_fingerprint_holds_file_hashes_and_the_settings_runs_depend_on(scenarios):
    c = CampaignConfig((str(SCENARIO_A),), overrides=("dt=0.4",), smooth=False, refine=True, ompl_budget=2.0,
                       grid=(("connect_every", ("3", "5")),))
    fp = fingerprint(c, scenarios)
    robot = scenarios["scenario-a"].robot
    fp.pop("settings")
    assert fp == {"scenarios": {"scenario-a": hashlib.sha256(SCENARIO_A.read_bytes()).hexdigest()},
                  "robots": {robot.name: robot.sha256}, "overrides": ["dt=0.4"], "smooth": False, "refine": True,
                  "ompl_budget": 2.0, "grid_keys": ["connect_every"]}
    # Every setting the runs share, overrides applied: not a run's own (its path names planner,
    # iterations and seed; the runner gives an OMPL run its budget), nor a swept one.
    settings = fingerprint(c, load_scenarios(c))["settings"]
    shared = dataclasses.asdict(scenarios["scenario-a"].settings)
    for key in ("planner", "iterations", "seed", "ompl_budget", "connect_every"):
        del shared[key]
    assert settings == {"scenario-a": {**shared, "dt": 0.4}} and shared["pvm_arithmetic"] == "lanes"
    json.dumps(settings)                                            # it goes into campaign.json


def new_fp(**changes):
    fp = {"scenarios": {"a": "1" * 64}, "robots": {"r": "2" * 64}, "overrides": [], "smooth": True, "refine": True,
          "ompl_budget": None, "grid_keys": [], "settings": {"a": {"dt": 0.3, "pvm_arithmetic": "lanes"}}}
    return {**fp, **changes}


def test_a_changed_shared_setting_is_refused_naming_the_scenario_and_both_values(tmp_path):
    """A default changed between versions (the PVM arithmetic) or an override: two kinds of runs
    would be mixed in one folder and one table."""
    stored = new_fp(settings={"a": {"dt": 0.3, "pvm_arithmetic": "scalar"}, "b": {"dt": 0.2}})
    with pytest.raises(CampaignError) as info:
        merge_fingerprint(tmp_path, stored, new_fp())
    assert str(info.value) == (f"{tmp_path / MANIFEST}: the runs of 'a' in this folder were made with "
                               f"pvm_arithmetic = 'scalar', this campaign's use 'lanes' (a changed default or "
                               f"override); use another --out")
    merged = merge_fingerprint(tmp_path, new_fp(settings={"b": {"dt": 0.2}}), new_fp())
    assert merged["settings"] == {"b": {"dt": 0.2}, "a": {"dt": 0.3, "pvm_arithmetic": "lanes"}}


def _stored_run(out, scenario, settings):
    path = out / "runs" / scenario / "birrt-pvm" / "1000" / "seed-1.json"
    path.parent.mkdir(parents=True)
    path.write_text(json.dumps({"settings": settings}))


def test_an_older_manifest_is_checked_against_its_stored_runs_settings(tmp_path):
    """A manifest from before manifests held the settings: a stored run's report says what it used;
    one without pvm_arithmetic ran scalar (PlannerSettings.ABSENT_MEANS); a setting it does not
    report is unknown and not compared."""
    stored = {key: value for key, value in new_fp().items() if key != "settings"}
    _stored_run(tmp_path, "a", {"dt": 0.3})
    with pytest.raises(CampaignError, match=r"the runs of 'a' in this folder were made with pvm_arithmetic = "
                                            r"'scalar', this campaign's use 'lanes'"):
        merge_fingerprint(tmp_path, stored, new_fp())
    scalar = new_fp(settings={"a": {"dt": 0.3, "pvm_arithmetic": "scalar", "new_setting": 1}})
    assert merge_fingerprint(tmp_path, stored, scalar)["settings"] == scalar["settings"]
    with pytest.raises(CampaignError, match=r"made with dt = 0.3, this campaign's use 0.4"):
        merge_fingerprint(tmp_path, stored, new_fp(settings={"a": {"dt": 0.4, "pvm_arithmetic": "scalar"}}))


def test_overrides_are_compared_by_what_they_do_not_as_written(tmp_path):
    """``--set pvm_arithmetic=scalar`` continues a folder made when scalar was the default: the
    same settings in other words; another value is refused by the settings check."""
    scalar = {"a": {"dt": 0.3, "pvm_arithmetic": "scalar"}}
    stored = new_fp(overrides=[], settings=scalar)
    merged = merge_fingerprint(tmp_path, stored, new_fp(overrides=["pvm_arithmetic=scalar"], settings=scalar))
    assert merged["overrides"] == ["pvm_arithmetic=scalar"] and merged["settings"] == scalar
    with pytest.raises(CampaignError, match=r"made with dt = 0.3, this campaign's use 0.4"):
        merge_fingerprint(tmp_path, stored, new_fp(overrides=["dt=0.4"],
                                                   settings={"a": {"dt": 0.4, "pvm_arithmetic": "scalar"}}))


def test_a_stored_runs_own_budget_is_not_compared(tmp_path):
    """An OMPL run reports the budget the runner gave it (ompl_budget), not the scenario's."""
    stored = {key: value for key, value in new_fp().items() if key != "settings"}
    _stored_run(tmp_path, "a", {"dt": 0.3, "pvm_arithmetic": "lanes", "ompl_budget": 0.0123, "seed": 7})
    assert merge_fingerprint(tmp_path, stored, new_fp())["settings"] == new_fp()["settings"]


def test_a_scenario_the_manifest_holds_no_settings_of_is_checked_against_its_runs(tmp_path):
    """An older folder with scenarios a and b, resumed once with b alone, has settings for b only;
    a later resume with a still meets a's runs."""
    stored = new_fp(settings={"b": {"dt": 0.3, "pvm_arithmetic": "lanes"}})
    _stored_run(tmp_path, "a", {"dt": 0.3})
    with pytest.raises(CampaignError, match=r"the runs of 'a' in this folder were made with pvm_arithmetic = "
                                            r"'scalar', this campaign's use 'lanes'"):
        merge_fingerprint(tmp_path, stored, new_fp())


def test_merging_into_no_stored_fingerprint_gives_the_new_one(tmp_path):
    assert merge_fingerprint(tmp_path, None, new_fp()) == new_fp()


def test_merging_takes_the_union_of_scenarios_and_robots(tmp_path):
    stored = new_fp(scenarios={"b": "3" * 64}, robots={"r": "2" * 64, "old": "4" * 64})
    merged = merge_fingerprint(tmp_path, stored, new_fp())
    assert merged["scenarios"] == {"b": "3" * 64, "a": "1" * 64}
    assert merged["robots"] == {"r": "2" * 64, "old": "4" * 64}


def test_a_manifest_without_a_fixed_key_means_its_default(tmp_path):
    stored = {"scenarios": {}, "robots": {}}                         # written before the keys existed
    assert merge_fingerprint(tmp_path, stored, new_fp())["smooth"] is True
    with pytest.raises(CampaignError, match=r"made with refine = True, this campaign asks for False"):
        merge_fingerprint(tmp_path, stored, new_fp(refine=False))


@pytest.mark.parametrize("key, old, new", [("smooth", True, False),
                                           ("ompl_budget", None, 5.0), ("grid_keys", ["dt"], ["dt", "gu"])])
def test_a_different_fixed_setting_is_refused_naming_both_values(tmp_path, key, old, new):
    with pytest.raises(CampaignError) as info:
        merge_fingerprint(tmp_path, new_fp(**{key: old}), new_fp(**{key: new}))
    assert str(info.value) == (f"{tmp_path / MANIFEST}: the runs in this folder were made with {key} = {old!r}, "
                               f"this campaign asks for {new!r}; use another --out")


@pytest.mark.parametrize("key, what", [("scenarios", "scenario file"), ("robots", "robot file")])
def test_a_changed_file_is_refused_naming_it_and_both_hashes(tmp_path, key, what):
    name = next(iter(new_fp()[key]))
    stored = new_fp(**{key: {name: "abcdef0123456789" + "0" * 48}})
    with pytest.raises(CampaignError) as info:
        merge_fingerprint(tmp_path, stored, new_fp())
    assert f"the {what} of {name!r} changed" in str(info.value)
    assert "(sha256 abcdef012345 -> " + new_fp()[key][name][:12] + ")" in str(info.value)


HERE = {"machine": "x86_64", "numpy simd": "numpy 2: X86_V2", "blas": "openblas 0.3 Haswell", "libm": "glibc 2.36 fma"}


def test_a_new_folder_takes_the_numerics_of_the_session_that_computes_its_runs(tmp_path):
    assert with_numerics(tmp_path, None, {"smooth": True}, HERE) == {"smooth": True, "numerics": HERE}
    assert with_numerics(tmp_path, new_fp(), new_fp(), HERE)["numerics"] == HERE   # a manifest, no run yet
    assert with_numerics(tmp_path, None, new_fp(), None)["numerics"] is None       # nothing computed


def test_a_folder_without_runs_takes_the_numerics_of_the_session_that_computes_them(tmp_path):
    """A first session stopped before its first run left its numerics in the manifest: there is
    nothing to mix, so another machine's session may take the folder."""
    stored = {**new_fp(), "numerics": HERE}
    other = {**HERE, "blas": "openblas 0.3 SkylakeX"}
    assert with_numerics(tmp_path, stored, new_fp(), other)["numerics"] == other
    assert with_numerics(tmp_path, stored, new_fp(), None)["numerics"] == HERE


def test_the_stored_numerics_are_kept_and_a_session_of_other_numerics_is_refused(tmp_path):
    _stored_run(tmp_path, "a", {"dt": 0.3})
    stored = {**new_fp(), "numerics": HERE}
    assert with_numerics(tmp_path, stored, new_fp(), dict(HERE))["numerics"] == HERE
    assert with_numerics(tmp_path, stored, new_fp(), None)["numerics"] == HERE      # a session with nothing to run
    with pytest.raises(CampaignError) as info:
        with_numerics(tmp_path, stored, new_fp(), {**HERE, "libm": "glibc 2.36 sse2"})
    assert str(info.value) == (f"{tmp_path / MANIFEST}: this session would compute with other numerics than the "
                               f"runs in this folder: libm glibc 2.36 sse2 (the folder's: glibc 2.36 fma); their "
                               f"last digits would differ (docs/reproducibility.md): use another --out, or run it on "
                               f"a machine of theirs")
    # A part only one of them names (another version's identity) is named too.
    with pytest.raises(CampaignError, match=r"runs in this folder: gpu none \(the folder's: None\); their"):
        with_numerics(tmp_path, stored, new_fp(), {**HERE, "gpu": "none"})


def test_runs_from_before_numerics_were_recorded_leave_them_unknown(tmp_path):
    """A folder whose runs were computed before campaigns recorded numerics: nothing says on what
    machine, so nothing is claimed or checked, whatever later sessions compute with."""
    _stored_run(tmp_path, "a", {"dt": 0.3})
    assert with_numerics(tmp_path, new_fp(), new_fp(), HERE)["numerics"] is None
    assert with_numerics(tmp_path, {**new_fp(), "numerics": None}, new_fp(), HERE)["numerics"] is None


def test_git_commit_is_heads_hash_or_none_outside_a_checkout(tmp_path):
    assert git_commit(tmp_path) is None
    if not (REPO / ".git").exists():
        pytest.skip("not a git checkout")
    head = subprocess.run(["git", "log", "-1", "--format=%H"], cwd=REPO, capture_output=True, text=True).stdout.strip()
    commit = git_commit()
    assert re.fullmatch(r"[0-9a-f]{40}(\+dirty)?", commit) and commit.startswith(head)


def test_machine_info_describes_this_machine():
    info = machine_info()
    assert set(info) == {"platform", "machine", "processor", "cpu_count", "python", "hostname"}
    # Against the interpreter's and the kernel's own records, not the platform module it reads.
    assert info["cpu_count"] == os.cpu_count() and info["machine"] == os.uname().machine
    assert info["python"] == "{}.{}.{}".format(*sys.version_info[:3])
    assert info["hostname"] == os.uname().nodename and info["processor"] != ""      # None rather than empty
    json.dumps(info)


def test_now_is_the_local_time_to_the_second_with_its_offset():
    before = dt.datetime.now(dt.timezone.utc).replace(microsecond=0)
    stamp = dt.datetime.fromisoformat(now())
    after = dt.datetime.now(dt.timezone.utc)
    assert stamp.tzinfo is not None and stamp.microsecond == 0
    assert before <= stamp <= after
