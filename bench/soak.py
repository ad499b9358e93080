"""Soak: does the service's memory come back after course work, and does `/healthz` stay quick
while it happens?

A real `vlmpc serve` (a child process, SQLite in a tmp folder, the token in VLMPC_TOKEN) gets
N rounds of: upload a course (generated courses, log fields of 50-200 logs, and every third
round a course at the limits: 200 obstacles, 3000 geoms), its listing and lookup, its map at
a varied width, and a short sim episode on it (random planner, 2 s budget, not paced), then
the course is deleted. Meanwhile `/healthz` is asked every 20 ms. Then the service idles until
its map render workers have exited (`courses.render_idle_s`).

Memory is read from /proc: the service process alone (`rss`) and with its children, the render
workers (`rss_total`). `start` is after one warm-up round (first imports, first GL context,
SQLite caches); `cold` before it. Prints the figures; the last line is one JSON object.
Never fails on timing.

    .venv/bin/python bench/soak.py [--rounds 18] [--render-idle-s 30]
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import os
import sys
import tempfile
import time
from collections.abc import AsyncIterator
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Any

import httpx

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench.service_load import percentiles, rss_mb  # noqa: E402
from tests.server.big_courses import largest_course, many_logs  # noqa: E402
from tests.server.harness import TOKEN  # noqa: E402
from tests.server.serve_process import ServeProcess  # noqa: E402

GENERATED = sorted((ROOT / "tests" / "sim" / "data" / "generated").glob("*.toml"))
AUTH = {"Authorization": f"Bearer {TOKEN}"}
HEALTH_PERIOD_S = 0.02
SAMPLE_PERIOD_S = 0.2


def children(pid: int) -> list[int]:
    """The direct children of `pid` (the render workers), from /proc."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        with contextlib.suppress(OSError, ValueError, IndexError):
            fields = stat.read_text().rsplit(")", 1)[1].split()
            if int(fields[1]) == pid:
                found.append(int(stat.parent.name))
    return found


def total_mb(pid: int) -> float:
    kids = 0.0
    for child in children(pid):
        with contextlib.suppress(OSError):
            kids += rss_mb(child)
    return round(rss_mb(pid) + kids, 1)


async def exited(pids: list[int], within: float) -> None:
    """Wait until each process in `pids` has exited (a pidfd turns readable), up to `within`."""
    loop = asyncio.get_running_loop()
    for pid in pids:
        try:
            fd = os.pidfd_open(pid)
        except ProcessLookupError:
            continue
        gone = asyncio.Event()
        loop.add_reader(fd, gone.set)
        try:
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(gone.wait(), within)
        finally:
            loop.remove_reader(fd)
            os.close(fd)


def course_for(index: int) -> tuple[str, str]:
    """The round's course text and name: at the limits every third round, else varied."""
    if index % 3 == 2:
        name = f"soak-largest-{index}"
        return largest_course(name, shift=0.1 * index), name
    if index % 3 == 1:
        name = f"soak-logs-{index}"
        return many_logs(name, count=50 + (index * 37) % 151), name
    source = GENERATED[index % len(GENERATED)].read_text(encoding="utf-8")
    original = source.split('name = "', 1)[1].split('"', 1)[0]
    name = f"soak-gen-{index}"
    return source.replace(f'name = "{original}"', f'name = "{name}"', 1), name


@dataclass
class Soak:
    client: httpx.AsyncClient
    pid: int
    health: list[tuple[float, float]] = field(default_factory=list)  # (start, seconds)
    windows: dict[str, list[tuple[float, float]]] = field(default_factory=dict)  # by phase
    peak: float = 0.0
    peak_total: float = 0.0
    rounds: list[dict[str, Any]] = field(default_factory=list)

    async def ask_health(self, stop: asyncio.Event) -> None:
        while not stop.is_set():
            began = time.monotonic()
            response = await self.client.get("/healthz")
            self.health.append((began, time.monotonic() - began))
            assert response.status_code == 200, response.text
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(stop.wait(), HEALTH_PERIOD_S)  # pacing, not syncing

    async def sample(self, stop: asyncio.Event) -> None:
        while not stop.is_set():
            self.peak = max(self.peak, rss_mb(self.pid))
            self.peak_total = max(self.peak_total, total_mb(self.pid))
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(stop.wait(), SAMPLE_PERIOD_S)

    @contextlib.asynccontextmanager
    async def phase(self, name: str) -> AsyncIterator[None]:
        """Note when a phase ran, to split the /healthz figures by what the service did."""
        began = time.monotonic()
        try:
            yield
        finally:
            self.windows.setdefault(name, []).append((began, time.monotonic()))

    async def round(self, index: int) -> dict[str, Any]:
        text, name = course_for(index)
        size = name.split("-")[1]  # gen, logs or largest
        c = self.client
        headers = {**AUTH, "Content-Type": "application/toml"}
        async with self.phase("upload"):
            uploaded = await c.post("/api/courses", content=text, headers=headers)
        assert uploaded.status_code == 201, uploaded.text
        async with self.phase("listing and lookup"):
            listing = await c.get("/api/courses")
            lookup = await c.get(f"/api/courses/{name}")
        assert listing.status_code == 200 and name in {x["name"] for x in listing.json()}
        assert lookup.status_code == 200, lookup.text
        began = time.monotonic()
        async with self.phase(f"map {size}"):
            width = 240 + 40 * (index % 20)
            picture = await c.get(f"/api/courses/{name}/map.png", params={"width": width})
        rendered = time.monotonic() - began
        assert picture.status_code == 200, picture.text
        body = {"backend": "sim", "course": name, "method": "random", "seed": index}
        async with self.phase(f"episode {size}"):
            created = await c.post(
                "/api/episodes", json={**body, "budget_s": 2.0, "realtime": False}, headers=AUTH
            )
            assert created.status_code == 201, created.text
            episode = await self.ended(created.json()["id"])
        deleted = await c.delete(f"/api/courses/{name}", headers=AUTH)
        assert deleted.status_code == 204, deleted.text
        start_s = (_time(episode["started_at"]) - _time(episode["created_at"])).total_seconds()
        return {
            "course": name,
            "map_s": round(rendered, 2),
            "episode": episode["state"],
            "steps": episode["step_count"],
            "create_to_running_s": round(start_s, 2),
            "rss": rss_mb(self.pid),
            "rss_total": total_mb(self.pid),
        }

    async def ended(self, episode_id: str) -> dict[str, Any]:
        while True:  # a bench polls; the tests wait on the manager
            episode: dict[str, Any] = (await self.client.get(f"/api/episodes/{episode_id}")).json()
            if episode["state"] not in ("created", "running", "paused"):
                return episode
            await asyncio.sleep(0.1)

    def health_during(self, windows: list[tuple[float, float]]) -> list[float]:
        return [s for t, s in self.health if any(a <= t <= b for a, b in windows)]


def _time(value: str) -> datetime:
    return datetime.fromisoformat(value)


async def run(rounds: int, render_idle_s: float) -> dict[str, Any]:
    env = {"VLMPC_COURSES__RENDER_IDLE_S": str(render_idle_s)}
    with tempfile.TemporaryDirectory() as tmp:
        serve = ServeProcess(Path(tmp) / "data", env=env)
        pid = serve.process.pid
        try:
            async with httpx.AsyncClient(base_url=serve.url, timeout=300) as client:
                soak = Soak(client, pid)
                cold = rss_mb(pid)
                warm = await soak.round(999)
                start, start_total = rss_mb(pid), total_mb(pid)
                print(f"RSS cold {cold} MiB; after a warm-up round {start} MiB ({warm})")
                stop = asyncio.Event()
                asker = asyncio.create_task(soak.ask_health(stop))
                sampler = asyncio.create_task(soak.sample(stop))
                began = time.monotonic()
                for index in range(rounds):
                    soak.rounds.append(await soak.round(index))
                    print(json.dumps(soak.rounds[-1]))
                work_s = time.monotonic() - began
                stop.set()
                await asyncio.gather(asker, sampler)
                await exited(children(pid), render_idle_s + 60)
                end, end_total = rss_mb(pid), total_mb(pid)
                workers_left = len(children(pid))
        finally:
            serve.terminate()
    health = percentiles([s for _, s in soak.health])
    phases = {k: percentiles(soak.health_during(w)) for k, w in sorted(soak.windows.items())}
    result = {
        "rounds": rounds,
        "work_s": round(work_s, 1),
        "render_idle_s": render_idle_s,
        "rss_cold_mb": cold,
        "rss_start_mb": start,
        "rss_peak_mb": soak.peak,
        "rss_end_mb": end,
        "rss_end_vs_start": round(end / start, 3),
        "rss_total_start_mb": start_total,
        "rss_total_peak_mb": soak.peak_total,
        "rss_total_end_mb": end_total,
        "rss_total_end_vs_start": round(end_total / start_total, 3),
        "workers_left": workers_left,
        "healthz": health,
        "healthz_by_phase": phases,
        "large_map_s": [r["map_s"] for r in soak.rounds if "largest" in r["course"]],
        "create_to_running_s_max": max(r["create_to_running_s"] for r in soak.rounds),
        "create_to_running_s_largest": [
            r["create_to_running_s"] for r in soak.rounds if "largest" in r["course"]
        ],
        "episodes": sorted({r["episode"] for r in soak.rounds}),
    }
    print(
        f"RSS start {start} MiB, peak {soak.peak} MiB, end {end} MiB "
        f"(x{result['rss_end_vs_start']}); with the render workers: start {start_total}, "
        f"peak {soak.peak_total}, end {end_total} MiB (x{result['rss_total_end_vs_start']})"
    )
    print(
        f"/healthz p50 {health['p50_ms']} ms, p99 {health['p99_ms']} ms, max {health['max_ms']} "
        f"ms ({health['n']} requests over the work)"
    )
    for name, figures in phases.items():
        print(
            f"  while {name}: p50 {figures['p50_ms']} ms, p99 {figures['p99_ms']} ms, "
            f"max {figures['max_ms']} ms ({figures['n']})"
        )
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=18)
    parser.add_argument("--render-idle-s", type=float, default=30.0)
    args = parser.parse_args()
    print(json.dumps(asyncio.run(run(args.rounds, args.render_idle_s))))


if __name__ == "__main__":
    main()
