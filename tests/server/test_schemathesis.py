"""schemathesis against the OpenAPI schema of a real `vlmpc serve`, every check on (nothing
excluded): no 5xx, documented status codes and content types, responses that match their
schemas, auth that is not ignored, schema-valid data accepted and schema-violating data refused.
`schemathesis.toml` beside this file says where a documented 422 answers valid data, and why."""

from __future__ import annotations

import math
import re
import subprocess
import sys
from pathlib import Path

import httpx

from tests.server.harness import TOKEN
from tests.server.serve_process import ServeProcess

CONFIG = Path(__file__).with_name("schemathesis.toml")

#: Generated cases over the whole schema (issue 9: 1,000), spread evenly over the operations.
TOTAL_CASES = 1000


def test_schemathesis_finds_no_server_errors(tmp_path: Path) -> None:
    serve = ServeProcess(
        tmp_path / "data",
        env={"VLMPC_RUNNER__MAX_SIM_EPISODES": "2", "VLMPC_RUNNER__BUDGET_S": "5"},
    )
    try:
        schema = httpx.get(f"{serve.url}/openapi.json", timeout=30).json()
        operations = sum(
            1 for ops in schema["paths"].values() for m in ops if m in ("get", "post", "put")
        )
        per_operation = math.ceil(TOTAL_CASES / operations)
        cli = Path(sys.executable).with_name("schemathesis")
        result = subprocess.run(
            [
                str(cli),
                "--config-file",
                str(CONFIG),
                "run",
                f"{serve.url}/openapi.json",
                "--checks",
                "all",
                "-H",
                f"Authorization: Bearer {TOKEN}",
                "--max-examples",
                str(per_operation),
                "--seed",
                "7",
                # A start on an absent robot is refused after its pre-flight has waited for
                # the robot (2 s) and a link process started: seconds on a loaded machine.
                "--request-timeout",
                "30",
                "--no-color",
            ],
            capture_output=True,
            text=True,
            timeout=280,
        )
    finally:
        serve.terminate()
    report = result.stdout[-6000:] + result.stderr[-2000:]
    assert result.returncode == 0, report
    generated = re.search(r"(\d+) generated", report)
    assert generated is not None and int(generated.group(1)) >= TOTAL_CASES, report[-1500:]
    assert "5xx" not in report.split("SUMMARY")[-1] or "Server error" not in report
