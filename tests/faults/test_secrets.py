"""A planted model API key never appears in logs, DB rows, events or pages.

The real `vlmpc serve` (JSON logs) asks the scripted model server, which echoes the key back
in its error messages the way a provider's 401 does; every place the service writes is then
read back and searched for the key.
"""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path

import httpx
from websockets.sync.client import connect

from tests.faults.conftest import PLANTED_KEY
from tests.planner.fake_vlm import FakeVlmServer, Scripted
from tests.server.harness import TOKEN
from tests.server.serve_process import ServeProcess

AUTH = {"Authorization": f"Bearer {TOKEN}"}


def database_text(path: Path) -> str:
    with sqlite3.connect(path) as db:
        tables = [r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type='table'")]
        return "\n".join(repr(row) for t in tables for row in db.execute(f'SELECT * FROM "{t}"'))


def test_a_planted_api_key_appears_nowhere(tmp_path: Path, model_server: FakeVlmServer) -> None:
    echo = f"Incorrect API key provided: {PLANTED_KEY}"
    model_server.push(Scripted(None, status=500, error=echo))
    model_server.default = Scripted(None, status=401, error=echo)
    data = tmp_path / "data"
    serve = ServeProcess(
        data,
        env={
            "VLMPC_LOG_FORMAT": "json",
            "VLMPC_LOG_LEVEL": "debug",
            "VLMPC_MODELS__OPENAI_COMPAT_API_KEY": PLANTED_KEY,
            "VLMPC_MODELS__MAX_RETRIES": "0",
        },
    )
    pages: list[str] = []
    events: list[str] = []
    try:
        with httpx.Client(base_url=serve.url, timeout=30) as client:
            created = client.post(
                "/api/episodes",
                json={
                    "backend": "sim",
                    "course": "indoor-1",
                    "method": "vlm-pc",
                    "model": model_server.spec(),
                    "seed": 3,
                },
                headers=AUTH,
            )
            assert created.status_code == 201, created.text
            episode_id = created.json()["id"]
            with connect(f"ws://127.0.0.1:{serve.port}/ws/episodes/{episode_id}") as ws:
                events.extend(m for m in ws if isinstance(m, str))
            episode = client.get(f"/api/episodes/{episode_id}").json()
            assert episode["state"] == "failed", episode
            assert "auth" in episode["end_reason"]
            for path in (
                f"/api/episodes/{episode_id}",
                f"/api/episodes/{episode_id}/steps/0",
                "/api/episodes",
                "/api/models",
                "/healthz",
                "/metrics",
                "/openapi.json",
                "/",
            ):
                page = client.get(path)
                assert page.status_code == 200, path
                pages.append(page.text)
    finally:
        serve.terminate()
    logs = "".join(serve.output)
    db_rows = database_text(data / "vlmpc.db")
    step0 = json.loads(pages[1])
    assert "[redacted]" in step0["error"]  # the echo reached the record, the key did not
    records = [json.loads(line) for line in serve.output if line.startswith("{")]
    assert any(r.get("episode_id") == episode_id and r.get("step") == 0 for r in records)
    assert any(e for e in events if "model_reply" in e)
    for where, text in (("logs", logs), ("db", db_rows), ("events", "".join(events))):
        assert PLANTED_KEY not in text, where
    for page in pages:
        assert PLANTED_KEY not in page
