"""schemathesis against the OpenAPI schema of a real `vlmpc serve`: no 5xx, documented status
codes and content types, responses that match their schemas, auth that is not ignored."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from tests.server.harness import TOKEN
from tests.server.serve_process import ServeProcess

# Names (backend, method, course) are checked against the registries at run time, so a
# schema-valid string may still get a 422 with a reason; positive_data_acceptance would flag it.
EXCLUDED = "positive_data_acceptance"


def test_schemathesis_finds_no_server_errors(tmp_path: Path) -> None:
    serve = ServeProcess(
        tmp_path / "data",
        env={"VLMPC_RUNNER__MAX_SIM_EPISODES": "2", "VLMPC_RUNNER__BUDGET_S": "5"},
    )
    try:
        cli = Path(sys.executable).with_name("schemathesis")
        result = subprocess.run(
            [
                str(cli),
                "run",
                f"{serve.url}/openapi.json",
                "--checks",
                "all",
                "--exclude-checks",
                EXCLUDED,
                "-H",
                f"Authorization: Bearer {TOKEN}",
                "--max-examples",
                "25",
                "--seed",
                "7",
                "--no-color",
            ],
            capture_output=True,
            text=True,
            timeout=240,
        )
    finally:
        serve.terminate()
    report = result.stdout[-6000:] + result.stderr[-2000:]
    assert result.returncode == 0, report
    assert "5xx" not in report.split("SUMMARY")[-1] or "Server error" not in report
