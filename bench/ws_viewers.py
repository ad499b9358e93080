"""N WebSocket viewers of one episode, in their own process (so they load the service, not it).

    python bench/ws_viewers.py WS_URL N

Each viewer reads events until the server closes the socket (episode end) or the process gets
SIGTERM. Prints `connected N` once every viewer has its snapshot; at the end one JSON line:
frame latencies (publication `ts` -> JPEG received, wall clock) in seconds, frames per viewer,
and per viewer the seconds from opening its socket to having its snapshot.
Only frame headers are parsed (the server writes `{"type":"frame"` first), so the viewers'
own JSON work does not swamp what is measured, the service's. Like a browser, each viewer
offers permessage-deflate; whether the server takes it is the server's choice.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import signal
import sys
import time
from dataclasses import dataclass, field

from websockets.asyncio.client import connect

FRAME_HEADER = '{"type":"frame"'


@dataclass
class Viewers:
    n: int
    latencies: list[float] = field(default_factory=list)
    snapshot_s: list[float] = field(default_factory=list)
    counts: list[int] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.counts = [0] * self.n


async def viewer(url: str, viewers: Viewers, index: int) -> None:
    t0 = time.perf_counter()
    async with connect(url, max_size=None, open_timeout=60) as ws:
        await ws.recv()  # the snapshot
        viewers.snapshot_s.append(time.perf_counter() - t0)
        if len(viewers.snapshot_s) == viewers.n:
            print(f"connected {viewers.n}", flush=True)
        header: dict[str, object] | None = None
        async for message in ws:
            if isinstance(message, bytes) and header is not None:
                viewers.latencies.append(time.time() - float(header["ts"]))  # type: ignore[arg-type]
                viewers.counts[index] += 1
                header = None
            elif isinstance(message, str):
                header = json.loads(message) if message.startswith(FRAME_HEADER) else None


async def main(url: str, n: int) -> None:
    viewers = Viewers(n)
    tasks = [asyncio.create_task(viewer(url, viewers, i)) for i in range(n)]
    stop = asyncio.Event()
    asyncio.get_running_loop().add_signal_handler(signal.SIGTERM, stop.set)
    everyone = asyncio.gather(*tasks, return_exceptions=True)
    waiter = asyncio.create_task(stop.wait())
    await asyncio.wait({everyone, waiter}, return_when=asyncio.FIRST_COMPLETED)
    for task in tasks:
        task.cancel()
    with contextlib.suppress(asyncio.CancelledError):
        await everyone
    waiter.cancel()
    result = {
        "latencies": viewers.latencies,
        "frames_per_viewer": viewers.counts,
        "snapshot_s": viewers.snapshot_s,
    }
    print(json.dumps(result), flush=True)


if __name__ == "__main__":
    asyncio.run(main(sys.argv[1], int(sys.argv[2])))
