"""The commands as a user runs them: `vlmpc eval` interrupted with Ctrl-C and resumed,
`vlmpc replay --json` and `vlmpc export`, each the installed command in a subprocess."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

from tests.eval.conftest import REPLY, STEPS, VlmSweep
from tests.planner.fake_vlm import FakeVlmServer

VLMPC = str(Path(sys.executable).with_name("vlmpc"))
TRIALS = 4


def env() -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if not k.startswith("VLMPC_")}


def vlmpc(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [VLMPC, *args], capture_output=True, text=True, timeout=240, env=env(), check=False
    )


def finished(out: Path) -> list[dict[str, object]]:
    lines = (out / "trials.jsonl").read_text(encoding="utf-8").splitlines()
    return [r for r in map(json.loads, lines) if r["event"] == "finished"]


def test_ctrl_c_then_resume_runs_only_the_missing_trials(tmp_path: Path) -> None:
    data, out = tmp_path / "data", tmp_path / "out"
    args = [
        "eval", "--courses", "outdoor-1", "--methods", "random", "--trials", str(TRIALS),
        "--budget", "20", "--workers", "1", "--no-plots", "--out", str(out),
        "--data-dir", str(data),
    ]  # fmt: skip
    process = subprocess.Popen(
        [VLMPC, *args], stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env()
    )
    assert process.stderr is not None
    for line in process.stderr:  # one line per finished trial: interrupt after the first
        if " wall (episode " in line:
            process.send_signal(signal.SIGINT)
            break
    _, rest = process.communicate(timeout=120)
    assert process.returncode == 130, rest
    assert "run the same command to resume" in rest
    before = finished(out)
    done_before = [r for r in before if r["state"] == "timed_out"]
    assert 1 <= len(done_before) < TRIALS
    stopped = [r for r in before if r["state"] == "stopped"]
    assert len(stopped) <= 1  # the trial Ctrl-C cut short, ended cleanly as stopped

    resumed = vlmpc(*args)
    assert resumed.returncode == 0, resumed.stderr
    assert f"{TRIALS} trials: {len(done_before)} already done, " in resumed.stdout
    assert f"{TRIALS - len(done_before)} run" in resumed.stdout
    after = [r for r in finished(out) if r["state"] == "timed_out"]
    assert len(after) == TRIALS
    assert {r["key"] for r in after} == {f"outdoor-1|random|-|-|{i}|{i}|20" for i in range(TRIALS)}
    assert {r["episode_id"] for r in done_before} <= {r["episode_id"] for r in after}
    report = json.loads((out / "results.json").read_text(encoding="utf-8"))
    assert len(report["trials"]) == TRIALS
    this_code = report["provenance"]["git_revision"] or "unknown"
    assert report["provenance"]["trial_revisions"] == {this_code: TRIALS}

    # The trials done before Ctrl-C as if an older commit had run them: kept, and said so.
    old = {r["episode_id"] for r in done_before}
    lines = (out / "trials.jsonl").read_text(encoding="utf-8").splitlines()
    records = [json.loads(line) for line in lines]
    for record in records:
        if record["event"] == "finished" and record["episode_id"] in old:
            record["revision"] = "0ld"
    (out / "trials.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))
    again = vlmpc(*args)
    assert again.returncode == 0, again.stderr
    said = " ".join((again.stdout + again.stderr).split())
    assert f"kept {len(old)} finished trials run by other code ({len(old)} by 0ld)" in said, said
    report = json.loads((out / "results.json").read_text(encoding="utf-8"))
    revisions = report["provenance"]["trial_revisions"]
    assert revisions == {"0ld": len(old), this_code: TRIALS - len(old)}, revisions


def test_replay_and_export_commands(
    vlm_sweep: VlmSweep, scripted_vlm: FakeVlmServer, tmp_path: Path
) -> None:
    result, settings, _ = vlm_sweep
    episode_id = result.outcomes[0].episode_id or ""
    data = str(settings.data_dir)
    scripted_vlm.push(*[REPLY] * STEPS)
    replay = vlmpc(
        "replay", episode_id, "--method", "vlm-pc", "--model", scripted_vlm.spec(), "--json",
        "--data-dir", data,
    )  # fmt: skip
    assert replay.returncode == 0, replay.stderr
    summary = json.loads(replay.stdout)["summary"]
    assert summary["decision_points"] == STEPS and summary["full_agreement"] == 1.0
    video = tmp_path / "clip.mp4"
    export = vlmpc("export", episode_id, "--format", "mp4", "-o", str(video), "--data-dir", data)
    assert export.returncode == 0, export.stderr
    assert video.stat().st_size > 10_000
    missing = vlmpc("export", "nope", "-o", str(tmp_path / "x.jsonl"), "--data-dir", data)
    assert missing.returncode == 2 and "no episode 'nope'" in missing.stderr
