"""`vlmpc eval --backend emulator`: a sweep whose trial runs through a course emulator.

A real local worker process starts the course emulator for its trial (free ports), runs the
offline planner's episode with the `emulator` backend (Go1 driver over UDP, RGB-D camera over
HTTP, referee mode) and writes the same report as a sim sweep. The budget is kept short: the
trial shows the path works and is scored; success rates are measured in docs/go1.md. A sweep
over two named robots (`--robots`) runs one trial on each, as a user runs it.
"""

from __future__ import annotations

import io
import json
import subprocess
from pathlib import Path

from rich.console import Console

from server.eval.plan import SweepSpec
from server.eval.sweep import run_sweep
from server.settings import Settings
from tests.eval.test_cli import VLMPC
from tests.eval.test_cli import env as clean_env
from tests.realpath.robots import free_address, write_emulator_robots

LAWN = str(Path(__file__).parent / "data" / "lawn.toml")


def test_an_emulator_sweep_runs_its_trial_through_the_real_path(tmp_path: Path) -> None:
    settings = Settings(data_dir=tmp_path / "data")
    spec = SweepSpec(
        courses=("outdoor-3",), methods=("offline",), trials=1, budget_s=6.0, backend="emulator"
    )
    out = tmp_path / "out"
    console = Console(file=io.StringIO(), width=120)
    result = run_sweep(settings, spec, out, workers=1, plots=False, console=console)
    [outcome] = result.outcomes
    assert outcome.state in ("timed_out", "succeeded"), outcome.reason
    assert outcome.steps >= 1 and outcome.skill_seconds > 0
    lines = [json.loads(line) for line in (out / "trials.jsonl").read_text().splitlines()]
    [trial] = [line for line in lines if line["event"] == "finished"]
    assert trial["backend"] == "emulator" and trial["key"].endswith("|emulator")
    assert trial["state"] == outcome.state
    assert (out / "results.md").is_file()


def test_a_sweep_over_two_named_robots_runs_one_trial_on_each(tmp_path: Path) -> None:
    """`vlmpc eval --robots emu-a,emu-b` as a user runs it: the robots file names two Go1
    emulators; one worker per robot serves each trial's course emulator on its robot's ports
    and runs the trial as an episode on that robot; the report says which robot ran which."""
    names = ("emu-a", "emu-b")
    robots = write_emulator_robots(
        tmp_path / "robots.toml", [(name, *free_address()) for name in names]
    )
    out, data = tmp_path / "out", tmp_path / "data"
    args = [
        "eval", "--robots", ",".join(names), "--courses", LAWN, "--methods", "offline",
        "--trials", "2", "--budget", "12", "--no-plots", "--out", str(out),
        "--data-dir", str(data),
    ]  # fmt: skip
    environment = {**clean_env(), "VLMPC_ROBOTS_FILE": str(robots)}
    done = subprocess.run(
        [VLMPC, *args], capture_output=True, text=True, timeout=300, env=environment, check=False
    )
    assert done.returncode == 0, done.stderr
    lines = [json.loads(line) for line in (out / "trials.jsonl").read_text().splitlines()]
    finished = [line for line in lines if line["event"] == "finished"]
    assert sorted(line["robot"] for line in finished) == list(names)
    assert all(line["backend"] == "emulator" for line in finished)
    assert all(line["state"] in ("timed_out", "succeeded") for line in finished), finished
    trials = json.loads((out / "results.json").read_text())["trials"]
    assert sorted(t["robot"] for t in trials) == list(names)  # from the episodes' rows
    report = (out / "results.md").read_text()
    assert "## Robots" in report
    for trial in trials:
        assert f"| {trial['robot']} | {trial['episode_id'][:8]} |" in report

    # robots a sweep cannot serve are refused before anything runs, with the reason
    for robot, reason in (("go1", "is a go1"), ("nobody", "unknown backend 'nobody'")):
        refused = subprocess.run(
            [VLMPC, *args[:1], "--robots", robot, *args[3:]],
            capture_output=True,
            text=True,
            timeout=120,
            env=environment,
            check=False,
        )
        assert refused.returncode == 2 and reason in refused.stderr, refused.stderr
