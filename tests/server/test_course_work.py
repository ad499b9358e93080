"""Map renders and course lookups never stall the service (server.coursework), over a real
uvicorn server with real render worker processes.

A render in progress is held deterministically by stopping its worker (SIGSTOP) once the
worker has the job (`WorkerProcess.rendering`): while it is held, the test shows what still
answers — `/healthz`, the listing, an indoor-1 map — and what a time limit does to it.
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import signal
import threading
from collections.abc import AsyncIterator, Iterator
from pathlib import Path
from typing import Any

import pytest

from robot_driver.sim.course import load_course_file
from server.coursework.lookups import CourseLookups
from server.coursework.process import WorkerProcess
from server.coursework.renders import MAX_WAITING, MapRenders, PngCache, course_digest
from server.errors import BusyError
from server.settings import CourseSettings
from tests.server.big_courses import largest_course
from tests.server.harness import CUSHION_COURSE, LiveServer, live_server, make_settings

PNG = b"\x89PNG\r\n\x1a\n"
SMALL = CUSHION_COURSE.format(name="small-one")
WITHIN = 120.0  # generous: worker start-up and a 3000-geom render on a loaded 2-core box


@contextlib.asynccontextmanager
async def serve(tmp_path: Path, **courses: Any) -> AsyncIterator[LiveServer]:
    folder = tmp_path / "courses"
    folder.mkdir()
    (folder / "largest.toml").write_text(largest_course(), encoding="utf-8")
    values = {"folders": [folder], "render_timeout_s": WITHIN, **courses}
    settings = make_settings(tmp_path).model_copy(
        update={"courses": CourseSettings.model_validate(values)}
    )
    async with live_server(settings) as live:
        yield live


def maps_of(live: LiveServer) -> MapRenders:
    maps: MapRenders = live.app_state().course_work.maps
    return maps


@contextlib.contextmanager
def held(worker: WorkerProcess) -> Iterator[int]:
    """The worker stopped mid-job (SIGSTOP) until the block ends (SIGCONT)."""
    pid = worker.pid
    assert pid is not None and worker.rendering.is_set()
    os.kill(pid, signal.SIGSTOP)
    try:
        yield pid
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGCONT)


async def test_a_large_map_renders_aside_while_health_lists_and_small_maps_answer(
    tmp_path: Path,
) -> None:
    async with serve(tmp_path) as live:
        maps = maps_of(live)
        large = asyncio.create_task(live.client.get("/api/courses/largest/map.png"))
        await asyncio.wait_for(maps.large.worker.rendering.wait(), WITHIN)
        with held(maps.large.worker) as large_pid:
            health = await live.client.get("/healthz")
            assert health.status_code == 200
            listing = await live.client.get("/api/courses")
            assert listing.status_code == 200
            assert "largest" in {c["name"] for c in listing.json()}
            small = await live.client.get("/api/courses/indoor-1/map.png")
            assert small.status_code == 200 and small.content.startswith(PNG)
            assert maps.small.worker.pid not in (None, large_pid)
            assert not large.done()  # the large map is still being rendered
        picture = await asyncio.wait_for(large, WITHIN)
        assert picture.status_code == 200 and picture.content.startswith(PNG)
        renders = maps.large.worker.jobs
        again = await live.client.get("/api/courses/largest/map.png")
        assert again.content == picture.content and maps.large.worker.jobs == renders  # cached


async def test_a_render_over_its_time_limit_is_a_504_and_its_worker_is_killed(
    tmp_path: Path,
) -> None:
    async with serve(tmp_path, render_timeout_s=1.0) as live:
        maps = maps_of(live)
        slow = asyncio.create_task(live.client.get("/api/courses/indoor-1/map.png?width=200"))
        await asyncio.wait_for(maps.small.worker.rendering.wait(), WITHIN)
        with held(maps.small.worker) as pid:
            response = await asyncio.wait_for(slow, WITHIN)
            assert response.status_code == 504, response.text
            assert "took over 1 s" in response.json()["detail"]
            assert maps.small.worker.stopped.is_set()
            with pytest.raises(ProcessLookupError):
                os.kill(pid, 0)  # killed and reaped, not left busy
        maps.timeout_s = WITHIN  # a fresh worker renders the next map
        again = await live.client.get("/api/courses/indoor-1/map.png?width=200")
        assert again.status_code == 200 and maps.small.worker.pid != pid


async def test_a_worker_that_dies_mid_render_is_a_500_with_the_reason_and_is_replaced(
    tmp_path: Path,
) -> None:
    async with serve(tmp_path) as live:
        maps = maps_of(live)
        doomed = asyncio.create_task(live.client.get("/api/courses/indoor-1/map.png?width=300"))
        await asyncio.wait_for(maps.small.worker.rendering.wait(), WITHIN)
        pid = maps.small.worker.pid
        assert pid is not None
        os.kill(pid, signal.SIGKILL)
        response = await asyncio.wait_for(doomed, WITHIN)
        assert response.status_code == 500
        assert "map renderer exited" in response.json()["detail"]
        again = await live.client.get("/api/courses/indoor-1/map.png?width=300")
        assert again.status_code == 200 and maps.small.worker.pid not in (None, pid)


async def test_a_full_queue_is_a_503_with_retry_after_and_the_queue_drains(
    tmp_path: Path,
) -> None:
    async with serve(tmp_path) as live:
        maps = maps_of(live)
        spec = load_course_file("indoor-1")
        digest = course_digest(spec)
        first = maps.submit(spec, digest, None, 64)
        await asyncio.wait_for(maps.small.worker.rendering.wait(), WITHIN)
        with held(maps.small.worker):
            queued = [maps.submit(spec, digest, None, 65 + i) for i in range(MAX_WAITING)]
            assert maps.small.waiting == MAX_WAITING
            with pytest.raises(BusyError):
                maps.submit(spec, digest, None, 100)
            response = await live.client.get("/api/courses/indoor-1/map.png?width=101")
            assert response.status_code == 503, response.text
            assert response.headers["retry-after"] and "try again" in response.json()["detail"]
            shared = maps.submit(spec, digest, None, 65)  # the same picture: no new render
            assert maps.small.waiting == MAX_WAITING
        pictures = await asyncio.wait_for(asyncio.gather(first, *queued, shared), WITHIN)
        assert all(p.startswith(PNG) for p in pictures) and pictures[-1] == pictures[1]


async def test_an_idle_worker_exits_and_the_next_render_starts_one(tmp_path: Path) -> None:
    async with serve(tmp_path, render_idle_s=0.2) as live:
        maps = maps_of(live)
        first = await live.client.get("/api/courses/indoor-2/map.png?width=128")
        assert first.status_code == 200
        pid = maps.small.worker.pid
        await asyncio.wait_for(maps.small.worker.stopped.wait(), WITHIN)
        assert maps.small.worker.pid is None and pid is not None
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)
        second = await live.client.get("/api/courses/indoor-2/map.png?width=129")
        assert second.status_code == 200 and maps.small.worker.pid not in (None, pid)


async def test_the_cache_follows_the_content_not_the_name(tmp_path: Path) -> None:
    async with serve(tmp_path) as live:
        maps = maps_of(live)
        course = SMALL
        toml = {**live.auth, "Content-Type": "application/toml"}
        assert (await live.client.post("/api/courses", content=course, headers=toml)).is_success
        picture = (await live.client.get("/api/courses/small-one/map.png")).content
        renders = maps.small.worker.jobs
        assert (await live.client.delete("/api/courses/small-one", headers=live.auth)).is_success
        assert (await live.client.post("/api/courses", content=course, headers=toml)).is_success
        assert (await live.client.get("/api/courses/small-one/map.png")).content == picture
        assert maps.small.worker.jobs == renders  # the same course again: no render
        assert (await live.client.delete("/api/courses/small-one", headers=live.auth)).is_success
        moved = course.replace("x = 2.5", "x = 2.0")
        assert (await live.client.post("/api/courses", content=moved, headers=toml)).is_success
        changed = (await live.client.get("/api/courses/small-one/map.png")).content
        assert changed != picture and maps.small.worker.jobs == renders + 1


async def test_a_folder_file_over_1_mib_is_left_out_unread(tmp_path: Path) -> None:
    async with serve(tmp_path) as live:
        padding = "# " + "x" * 1000 + "\n"
        huge = SMALL.replace("small-one", "huge") + padding * 1100
        (tmp_path / "courses" / "huge.toml").write_text(huge, encoding="utf-8")
        names = {c["name"] for c in (await live.client.get("/api/courses")).json()}
        assert "largest" in names and "huge" not in names
        response = await live.client.get("/api/courses/huge")
        assert response.status_code == 404
        assert "a course file may have at most 1048576" in response.json()["detail"]


def test_the_png_cache_is_bounded_by_count_and_bytes() -> None:
    cache = PngCache(max_items=3, max_bytes=10)
    for i in range(3):
        cache.put(("d", i, 64), b"xx")
    assert cache.get(("d", 0, 64)) == b"xx"  # now the most recently used
    cache.put(("d", 3, 64), b"xx")
    assert len(cache) == 3 and cache.get(("d", 1, 64)) is None and cache.get(("d", 0, 64))
    cache.put(("d", 4, 64), b"x" * 8)
    assert cache.bytes <= 10 and cache.get(("d", 4, 64)) is not None
    cache.put(("d", 5, 64), b"x" * 11)  # larger than the whole cache: not kept
    assert cache.get(("d", 5, 64)) is None and cache.bytes <= 10


async def test_a_slow_lookup_is_a_503_and_a_repeat_joins_the_run_going_on() -> None:
    lookups = CourseLookups(timeout_s=0.2)
    gate = threading.Event()
    calls: list[int] = []

    def slow_listing() -> list[str]:
        calls.append(1)
        gate.wait(WITHIN)
        return ["indoor-1"]

    try:
        for _ in range(2):
            with pytest.raises(BusyError, match=r"listing took over 0\.2 s"):
                await lookups.run("list", "listing", slow_listing)
        assert len(calls) == 1  # the second request waited on the first run
        gate.set()
        lookups.timeout_s = WITHIN
        assert await lookups.run("list", "listing", slow_listing) == ["indoor-1"]
    finally:
        gate.set()
        lookups.close()
