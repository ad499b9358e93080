"""Service overhead per decision and frame latency to WebSocket viewers.

A real server (uvicorn on loopback, SQLite in a tmp folder, every step committed) runs episodes
on an instant fake robot with an instant scripted planner, so what is left of each step's wall
time is the service itself: observe, JPEG encode, frame file + DB commit, events. Then the same
episode with 1 and with 20 WebSocket viewers: latency from a frame's publication to its
arrival (JPEG bytes received) at each viewer.

    .venv/bin/python bench/service.py [--steps 200]

Prints p50/p99 figures; the last line is one JSON object. Never fails on timing.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from websockets.asyncio.client import connect  # noqa: E402

from tests.server.harness import live_server, make_settings  # noqa: E402


def pct(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, round(q * (len(ordered) - 1)))] if ordered else 0.0


async def viewer(url: str, latencies: list[float]) -> None:
    async with connect(url, max_size=None) as ws:
        header: dict[str, object] | None = None
        async for message in ws:
            if isinstance(message, bytes) and header is not None:
                latencies.append(time.time() - float(header["ts"]))  # type: ignore[arg-type]
                header = None
            elif isinstance(message, str):
                event = json.loads(message)
                header = event if event["type"] == "frame" else None


async def run(steps: int) -> dict[str, object]:
    results: dict[str, object] = {"steps": steps}
    with tempfile.TemporaryDirectory() as tmp:
        settings = make_settings(Path(tmp), budget_s=3.0 * steps)
        async with live_server(settings) as server:
            server.lab.frame_size = (320, 240)
            created = await server.create()
            done = await server.wait_ended(created["id"], within=600)
            overhead = [s["wall_seconds"] - s["decide_seconds"] for s in done["steps"]]
            results["overhead_ms_p50"] = round(pct(overhead, 0.5) * 1000, 2)
            results["overhead_ms_p99"] = round(pct(overhead, 0.99) * 1000, 2)
            results["overhead_ms_mean"] = round(statistics.fmean(overhead) * 1000, 2)
            print(
                f"service overhead per decision: p50 {results['overhead_ms_p50']} ms, "
                f"p99 {results['overhead_ms_p99']} ms over {len(overhead)} steps"
            )
            for viewers in (1, 20):
                server.lab.time_scale = 0.01  # 30 ms per Walk Small: frames arrive paced
                latencies: list[float] = []
                episode = await server.create(budget_s=3.0 * min(steps, 100))
                url = f"{server.ws_url}/ws/episodes/{episode['id']}"
                tasks = [asyncio.create_task(viewer(url, latencies)) for _ in range(viewers)]
                await server.wait_ended(episode["id"], within=600)
                await asyncio.gather(*tasks, return_exceptions=True)
                key = f"frame_latency_ms_{viewers}_viewers"
                results[f"{key}_p50"] = round(pct(latencies, 0.5) * 1000, 2)
                results[f"{key}_p99"] = round(pct(latencies, 0.99) * 1000, 2)
                results[f"frames_received_{viewers}_viewers"] = len(latencies)
                print(
                    f"frame latency, {viewers} viewer(s): p50 {results[f'{key}_p50']} ms, "
                    f"p99 {results[f'{key}_p99']} ms ({len(latencies)} frames)"
                )
            results["dropped_frames"] = server.app_state().bus.dropped_frames
    return results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=200)
    args = parser.parse_args()
    print(json.dumps(asyncio.run(run(args.steps))))


if __name__ == "__main__":
    main()
