"""MCP round trip: a tool call to its answer, over streamable HTTP (`/mcp`) and over stdio
(`vlmpc mcp`), against the plain REST call behind it.

A real `vlmpc serve` (its own process, SQLite in a tmp folder) runs one short sim episode on
the offline planner, so there is an episode with steps and frames to read. Then the MCP SDK's
own client calls each tool N times in a row, over each transport, and the same data is read
straight over REST as the baseline: `get_episode` against `GET /api/episodes/{id}`,
`get_frame` against `GET …/steps/{i}/frame`. The stdio server is a child process that calls
the service over loopback HTTP, as an agent host runs it.

    .venv/bin/python bench/mcp_roundtrip.py [--calls 200]

Prints p50/p99 per tool and transport; the last line is one JSON object. Never fails on timing.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import sys
import tempfile
import time
from collections.abc import Awaitable, Callable
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import httpx  # noqa: E402

from bench.service import pct  # noqa: E402
from tests.mcp.peers import call, http_session, stdio_session  # noqa: E402
from tests.server.harness import TOKEN  # noqa: E402
from tests.server.serve_process import ServeProcess  # noqa: E402


async def timed(calls: int, once: Callable[[], Awaitable[Any]]) -> dict[str, float]:
    for _ in range(3):  # warm-up
        await once()
    seconds = []
    for _ in range(calls):
        t0 = time.perf_counter()
        await once()
        seconds.append(time.perf_counter() - t0)
    return {
        "p50_ms": round(pct(seconds, 0.5) * 1e3, 2),
        "p99_ms": round(pct(seconds, 0.99) * 1e3, 2),
    }


async def tools(session: Any, episode_id: str, calls: int) -> dict[str, dict[str, float]]:
    async def frame() -> None:
        result = await session.call_tool("get_frame", {"episode_id": episode_id, "step": 0})
        assert not result.is_error

    return {
        "list_courses": await timed(calls, lambda: call(session, "list_courses")),
        "get_episode": await timed(
            calls, lambda: call(session, "get_episode", episode_id=episode_id)
        ),
        "get_frame": await timed(calls, frame),
        "stop_episode": await timed(
            calls, lambda: call(session, "stop_episode", episode_id=episode_id)
        ),
    }


async def run(calls: int) -> dict[str, Any]:
    results: dict[str, Any] = {"calls": calls}
    with tempfile.TemporaryDirectory() as tmp:
        served = ServeProcess(Path(tmp) / "service")
        try:
            async with httpx.AsyncClient(base_url=served.url, timeout=60) as rest:
                auth = {"Authorization": f"Bearer {TOKEN}"}
                body = {"course": "indoor-1", "method": "offline", "budget_s": 6.0}
                created = (
                    await rest.post("/api/episodes", json={**body, "realtime": False}, headers=auth)
                ).json()
                episode_id = created["id"]
                async with http_session(served.url, TOKEN) as session:
                    for _ in range(2000):  # follow it to its end, one read after another
                        if (await call(session, "get_episode", episode_id=episode_id))["ended"]:
                            break
                    results["http"] = await tools(session, episode_id, calls)

                async def episode() -> None:
                    (await rest.get(f"/api/episodes/{episode_id}")).raise_for_status()

                async def frame() -> None:
                    (await rest.get(f"/api/episodes/{episode_id}/steps/0/frame")).raise_for_status()

                results["rest"] = {
                    "get_episode": await timed(calls, episode),
                    "get_frame": await timed(calls, frame),
                }
            env = {"VLMPC_TOKEN": TOKEN, "VLMPC_DATA_DIR": str(Path(tmp) / "client")}
            async with stdio_session(served.url, env) as session:
                results["stdio"] = await tools(session, episode_id, calls)
        finally:
            served.terminate()
    for transport in ("http", "stdio", "rest"):
        for tool, figures in results[transport].items():
            print(
                f"{transport:5} {tool:13} p50 {figures['p50_ms']:7.2f} ms   "
                f"p99 {figures['p99_ms']:7.2f} ms"
            )
    return results


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--calls", type=int, default=200)
    args = parser.parse_args()
    print(json.dumps(asyncio.run(run(args.calls))))


if __name__ == "__main__":
    main()
