"""The committed reference results (docs/results/reference/results.json: the paper's five and
20 generated reporting courses, offline and random, recorded on an AVX-512 machine) verify on
this machine. A few of its trials run here: two paper courses and a generated course that a
fresh data folder does not hold, so `vlmpc eval verify` generates it from its seed first and
the course hash check proves the generator made the same file."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).parents[2]
REFERENCE = ROOT / "docs" / "results" / "reference" / "results.json"
VLMPC = str(Path(sys.executable).with_name("vlmpc"))
# Trials that MuJoCo 4.2.0 (unpinned, the cause of issue 25) does not reproduce, so this test
# fails on that setup: indoor-1 offline #1 runs differently there, and the generator makes
# another gen2-outdoor-1004 file (verify refuses its sha256).
CHOSEN = {
    ("indoor-1", "offline", 1),
    ("gen2-outdoor-1004", "offline", 0),
    ("outdoor-2", "random", 0),
}


def test_the_reference_results_verify_here(tmp_path: Path) -> None:
    document = json.loads(REFERENCE.read_text(encoding="utf-8"))
    assert len(document["trials"]) == 100
    assert {t["method"] for t in document["trials"]} == {"offline", "random"}
    document["trials"] = [
        t for t in document["trials"] if (t["course"], t["method"], t["index"]) in CHOSEN
    ]
    assert len(document["trials"]) == len(CHOSEN)
    subset = tmp_path / "results.json"
    subset.write_text(json.dumps(document), encoding="utf-8")
    env = {k: v for k, v in os.environ.items() if not k.startswith("VLMPC_")}
    data = tmp_path / "data"
    run = subprocess.run(
        [VLMPC, "eval", "verify", str(subset), "--data-dir", str(data), "--json"],
        capture_output=True,
        text=True,
        timeout=240,
        env=env,
    )
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-2000:]
    body = json.loads(run.stdout.strip().splitlines()[-1])
    assert body["ok"] and body["totals"]["matched"] == len(CHOSEN)
    assert (data / "courses" / "gen2-outdoor-1004.toml").is_file()  # generated here, same hash
