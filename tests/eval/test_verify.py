"""`vlmpc eval verify`: a tiny real sweep (one course × offline, random and vlm-pc against the
scripted model server, its replies recorded) re-run from its results.json by the installed
command — matching, failing on an edited trial, skipping model trials without a reply cache,
refusing bad files, changed courses and changed prompts (`test_machine.py` checks the machine
recorded in the provenance)."""

from __future__ import annotations

import copy
import json
import os
import re
import sqlite3
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from server.eval.verify import VerifyError, plan_verify, skill_word
from tests.eval.conftest import BUDGET, REPLY, STEPS, make_settings
from tests.planner.fake_vlm import FakeVlmServer

VLMPC = str(Path(sys.executable).with_name("vlmpc"))
COURSE = "indoor-1"
#: the sweep's trials in its plan order (one trial per arm)
LABELS = ["offline", "random", "vlm-pc [scripted-vl]"]


def env() -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if not k.startswith("VLMPC_")}


def vlmpc(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [VLMPC, *args], capture_output=True, text=True, timeout=240, env=env(), cwd=cwd
    )


def episodes(data_dir: Path) -> int:
    with sqlite3.connect(data_dir / "vlmpc.db") as db:
        (count,) = db.execute("select count(*) from episodes").fetchone()
    return int(count)


def last_json(run: subprocess.CompletedProcess[str]) -> dict[str, Any]:
    data: dict[str, Any] = json.loads(run.stdout.strip().splitlines()[-1])
    return data


class Recorded:
    """The sweep's folders and its results document."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.out = root / "out"
        self.data = root / "data"
        self.replies = root / "replies"
        self.results = self.out / "results.json"

    def document(self) -> dict[str, Any]:
        data: dict[str, Any] = json.loads(self.results.read_text(encoding="utf-8"))
        return data

    def write(self, folder: Path, document: dict[str, Any]) -> Path:
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / "results.json"
        path.write_text(json.dumps(document), encoding="utf-8")
        return path


@pytest.fixture(scope="module")
def recorded(
    eval_vlm_server: FakeVlmServer, tmp_path_factory: pytest.TempPathFactory
) -> Iterator[Recorded]:
    server = eval_vlm_server
    server.reset()
    server.push(*[REPLY] * (STEPS + 4))
    sweep = Recorded(tmp_path_factory.mktemp("verify"))
    run = vlmpc(
        "eval", "--courses", COURSE, "--methods", "offline,random,vlm-pc",
        "--models", server.spec("scripted-vl"), "--trials", "1", "--budget", f"{BUDGET:g}",
        "--seed", "5", "--workers", "2", "--no-plots", "--record-replies", str(sweep.replies),
        "--out", str(sweep.out), "--data-dir", str(sweep.data),
    )  # fmt: skip
    assert run.returncode == 0, run.stderr
    assert len(server.requests) == STEPS  # vlm-pc asked once per step, the others never
    server.reset()
    yield sweep
    server.reset()


def test_verify_re_runs_every_trial_and_matches(
    recorded: Recorded, eval_vlm_server: FakeVlmServer, tmp_path: Path
) -> None:
    keep = tmp_path / "rerun"
    run = vlmpc(
        "eval", "verify", str(recorded.results), "--replay-replies", str(recorded.replies),
        "--data-dir", str(recorded.data), "--out", str(keep), "--json",
    )  # fmt: skip
    assert run.returncode == 0, run.stdout + run.stderr
    result = last_json(run)
    assert result["ok"] is True
    assert result["totals"] == {
        "trials": 3, "rerun": 3, "matched": 3, "differed": 0, "not_finished": 0, "skipped": 0
    }  # fmt: skip
    assert [t["label"] for t in result["trials"]] == LABELS
    document = recorded.document()
    for check, trial in zip(result["trials"], document["trials"], strict=True):
        assert check["status"] == "match" and check["key"] == trial["key"]
        assert check["rerun"]["steps"] == trial["steps"] > 0
        assert check["rerun"]["skill_seconds"] == trial["skill_seconds"]
        assert check["rerun"]["skills"] == [
            skill_word(p["skill"], p["magnitude"]) for p in trial["path"]
        ]
    assert len(eval_vlm_server.requests) == 0  # the model trial ran from the recorded replies
    assert result["machine"]["recorded"] == document["provenance"]["machine"]
    assert result["machine"]["here"]["cpu_model"] == document["provenance"]["machine"]["cpu_model"]
    assert "3 trials: 3 re-run, 3 match, 0 differ" in run.stdout and "verified" in run.stdout
    assert episodes(keep) == 3  # the re-run's own database, kept with --out
    assert episodes(recorded.data) == 3  # the data folder's database was not touched


def test_an_edited_trial_fails_and_is_named(recorded: Recorded, tmp_path: Path) -> None:
    """An older file's shape too: no machine details nor task / random magnitude recorded."""
    document = recorded.document()
    first = document["trials"][0]
    first["success"] = not first["success"]
    first["skill_seconds"] = round(first["skill_seconds"] - 1.5, 3)
    provenance = document["provenance"]
    provenance["machine"] = {k: provenance["machine"][k] for k in ("cpu_count", "os", "machine")}
    for key in ("task", "random_magnitude"):
        del provenance["settings"][key]
    path = recorded.write(tmp_path / "edited", document)
    run = vlmpc(
        "eval", "verify", str(path), "--trials", "1", "--data-dir", str(recorded.data), "--json"
    )
    assert run.returncode == 1, run.stdout + run.stderr
    result = last_json(run)
    assert result["ok"] is False
    assert result["totals"]["trials"] == 1 and result["totals"]["differed"] == 1
    (check,) = result["trials"]
    assert check["name"] == f"{COURSE} offline #0 (seed 5)" and check["status"] == "differs"
    assert check["differences"] == ["success", "skill_seconds"]
    assert check["rerun"]["skill_seconds"] == round(check["recorded"]["skill_seconds"] + 1.5, 3)
    assert f"{COURSE} offline #0" in run.stdout and "DIFFERS" in run.stdout
    assert "DIFFERENT on this machine" in run.stdout
    assert "recorded on:  CPU ? (" in run.stdout and "NumPy SIMD ?" in run.stdout


def test_model_trials_without_a_reply_cache_are_skipped(recorded: Recorded, tmp_path: Path) -> None:
    document = recorded.document()
    document["trials"] = [t for t in document["trials"] if t["method"] == "vlm-pc"]
    path = recorded.write(tmp_path / "model", document)
    run = vlmpc("eval", "verify", str(path), "--data-dir", str(recorded.data), "--json")
    assert run.returncode == 0, run.stdout + run.stderr
    result = last_json(run)
    (check,) = result["trials"]
    assert check["status"] == "skipped" and check["rerun"] is None
    assert "--replay-replies" in check["reason"]
    assert result["totals"]["skipped"] == 1 and result["totals"]["rerun"] == 0
    assert "nothing re-run" in run.stdout
    assert "vlm-pc [scripted-vl] #0" in run.stdout  # the arm's label, not eaten as markup
    # from a cache that lacks its replies it runs, misses at its first decision, and fails
    empty = tmp_path / "empty-cache"
    empty.mkdir()
    missed = vlmpc(
        "eval", "verify", str(path), "--replay-replies", str(empty), "--workers", "1",
        "--data-dir", str(recorded.data), "--json",
    )  # fmt: skip
    assert missed.returncode == 1, missed.stdout + missed.stderr
    (check,) = last_json(missed)["trials"]
    assert check["status"] == "not finished" and check["rerun"] is None
    assert check["reason"].startswith("error: reply cache miss")
    assert "1 did not finish" in missed.stdout


def test_bad_files_exit_2_with_the_reason(recorded: Recorded, tmp_path: Path) -> None:
    broken = tmp_path / "broken.json"
    broken.write_text('{"schema_version": 1, "trials": [', encoding="utf-8")
    run = vlmpc("eval", "verify", str(broken))
    assert run.returncode == 2 and "not valid JSON" in run.stderr, run.stderr
    missing = vlmpc("eval", "verify", str(tmp_path / "nothing.json"))
    assert missing.returncode == 2 and "no results.json" in missing.stderr

    settings = make_settings(recorded.data)
    good = recorded.document()
    cases: list[tuple[dict[str, Any], str]] = []
    old = copy.deepcopy(good)
    old["schema_version"] = 0
    cases.append((old, "schema_version 0"))
    no_steps = copy.deepcopy(good)
    del no_steps["trials"][1]["steps"]
    cases.append((no_steps, "trial #2 has no 'steps'"))
    text_seed = copy.deepcopy(good)
    text_seed["trials"][0]["seed"] = "5"
    cases.append((text_seed, "trial #1: 'seed' is '5', not int"))
    empty = {**copy.deepcopy(good), "trials": []}
    cases.append((empty, "holds no trials"))
    other_method = copy.deepcopy(good)
    other_method["trials"][0]["method"] = "telepathy"
    cases.append((other_method, "method 'telepathy'"))
    no_table = copy.deepcopy(good)
    del no_table["provenance"]["settings"]["skill_table_sha256"]
    cases.append((no_table, "records no skill table"))
    other_table = copy.deepcopy(good)
    other_table["provenance"]["settings"]["skill_table_sha256"] = "0" * 64
    cases.append((other_table, "skill table 'paper' here"))
    other_prompts = copy.deepcopy(good)
    other_prompts["provenance"]["settings"]["prompts_sha256"] = "0" * 64
    for i, (document, reason) in enumerate(cases):
        path = recorded.write(tmp_path / f"case-{i}", document)
        with pytest.raises(VerifyError, match=re.escape(reason)):
            plan_verify(path, settings)
    # the prompts matter only to the model trials, run only from a reply cache
    path = recorded.write(tmp_path / "prompts", other_prompts)
    assert [c.status for c in plan_verify(path, settings).checks] == [
        "pending",
        "pending",
        "skipped",
    ]
    with pytest.raises(VerifyError, match="prompt set 'paper' here"):
        plan_verify(path, settings, replay=recorded.replies)
    with pytest.raises(VerifyError, match="--trials must be at least 1"):
        plan_verify(recorded.results, settings, limit=0)


def test_a_changed_or_missing_course_is_refused(recorded: Recorded, tmp_path: Path) -> None:
    document = recorded.document()
    changed = copy.deepcopy(document)
    changed["courses"][0]["sha256"] = "f" * 64
    path = recorded.write(tmp_path / "changed", changed)
    run = vlmpc("eval", "verify", str(path), "--data-dir", str(recorded.data))
    assert run.returncode == 2, run.stdout + run.stderr
    assert f"course {COURSE!r}: the file offered here" in run.stderr
    assert "another layout; refusing to verify" in run.stderr and run.stdout == ""

    elsewhere = copy.deepcopy(document)
    for trial in elsewhere["trials"]:
        trial["course"] = "my-garden"
    elsewhere["courses"][0].update(
        name="my-garden", origin={"kind": "generated", "seed": 1234, "generator_version": 1}
    )
    path = recorded.write(tmp_path / "elsewhere", elsewhere)
    with pytest.raises(VerifyError, match="course 'my-garden' is not offered here") as caught:
        plan_verify(path, make_settings(recorded.data))
    assert "vlmpc courses generate --seed 1234" in str(caught.value)
    # only the selected trials' courses are checked: a model trial skipped needs no course
    model_only = copy.deepcopy(elsewhere)
    model_only["trials"] = [t for t in model_only["trials"] if t["method"] == "vlm-pc"]
    path = recorded.write(tmp_path / "skipped", model_only)
    plan = plan_verify(path, make_settings(recorded.data))
    assert [c.status for c in plan.checks] == ["skipped"]
