"""Lists, course maps, health, metrics and the dashboard page (token only for loopback)."""

from __future__ import annotations

from pathlib import Path

from server.api.static import is_loopback
from server.db.migrate import head_revision
from tests.server.harness import TOKEN, Lab, LiveServer


async def test_lists_health_and_course_map(server: LiveServer) -> None:
    methods = (await server.client.get("/api/methods")).json()
    names = {m["name"]: m for m in methods}
    assert {"vlm-pc", "no-history", "random", "offline", "scripted"} <= set(names)
    assert names["offline"]["uses_model"] is False and names["vlm-pc"]["uses_model"] is True
    backends = {b["name"]: b for b in (await server.client.get("/api/backends")).json()}
    assert backends["go1"]["physical"] is True and backends["sim"]["physical"] is False
    courses = [c["name"] for c in (await server.client.get("/api/courses")).json()]
    assert {"indoor-1", "indoor-2", "outdoor-1", "outdoor-2", "outdoor-3"} <= set(courses)
    course = (await server.client.get("/api/courses/indoor-1")).json()["data"]
    assert {"start", "goal", "obstacles", "bounds"} <= set(course)
    assert all(len(o["footprint"]) == 4 for o in course["obstacles"])
    assert (await server.client.get("/api/courses/atlantis")).status_code == 404
    assert (await server.client.get("/api/models")).status_code == 200
    health = (await server.client.get("/healthz")).json()
    assert health["status"] == "ok" and health["revision"] == head_revision()


async def test_metrics_count_steps_and_outcomes(server: LiveServer, lab: Lab) -> None:
    lab.goal_after = 2
    created = await server.create()
    await server.wait_ended(created["id"])
    text = (await server.client.get("/metrics")).text
    assert 'vlmpc_steps_total{kind="motion",method="scripted",robot="fake"} 2.0' in text
    assert 'vlmpc_episodes_total{outcome="succeeded",robot="fake"} 1.0' in text
    assert "vlmpc_decision_latency_seconds_bucket" in text
    assert "vlmpc_dropped_frames_total" in text


async def test_dashboard_page_gets_the_token_on_loopback_only(
    server: LiveServer, tmp_path: Path
) -> None:
    page = await server.client.get("/")
    assert page.status_code == 200
    assert page.headers["cache-control"] == "no-store"
    assert f'<meta name="vlmpc-token" content="{TOKEN}">' in page.text
    docs = await server.client.get("/openapi.json")
    assert "/api/episodes/{episode_id}/steps/{index}/frame" in docs.json()["paths"]
    assert TOKEN not in docs.text


def test_loopback_check() -> None:
    class Client:
        def __init__(self, host: str) -> None:
            self.host = host

    class Request:
        def __init__(self, host: str) -> None:
            self.client = Client(host)

    assert is_loopback(Request("127.0.0.1"))  # type: ignore[arg-type]
    assert is_loopback(Request("::1"))  # type: ignore[arg-type]
    assert not is_loopback(Request("192.168.1.5"))  # type: ignore[arg-type]
