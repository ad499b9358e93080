"""The heap trimmer gives back what a thread freed: glibc keeps a worker thread's freed heap
(as it kept a finished sim episode's world and renderer) until `malloc_trim` returns it.

The scenario runs in a fresh interpreter: in a test worker that has already run hundreds of
tests, freed memory from earlier ones can serve the churn without the heap growing at all."""

from __future__ import annotations

import asyncio
import subprocess
import sys
from pathlib import Path

import numpy as np
import numpy.typing as npt

from server.memory import HeapTrimmer, resident_mb

Kept = list[npt.NDArray[np.float64]]


def churn(kept: Kept) -> None:
    """Allocate ~190 MB in 64 KiB blocks on this thread and free all but every 50th: the kept
    blocks pin the heap, so nothing goes back to the system by itself."""
    blocks = [np.ones(8 * 1024) for _ in range(3000)]
    kept.extend(blocks[::50])


async def scenario() -> None:
    trimmer = HeapTrimmer(growth_mb=64.0)
    start = resident_mb()
    assert start is not None
    assert not await trimmer.check()  # no growth: nothing to do
    kept: Kept = []
    await asyncio.to_thread(churn, kept)
    grown = resident_mb()
    assert grown is not None and grown > start + 100  # freed, but still held
    assert await trimmer.check()
    after = resident_mb()
    assert after is not None and after < grown - 100, (start, grown, after)
    assert trimmer.trims == 1 and len(kept) == 60
    assert not await trimmer.check()


def test_freed_heap_goes_back_once_it_has_grown() -> None:
    code = "import asyncio; from tests.server.test_memory import scenario; asyncio.run(scenario())"
    run = subprocess.run(
        [sys.executable, "-c", code],
        cwd=Path(__file__).parents[2],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 0, run.stderr[-3000:]
