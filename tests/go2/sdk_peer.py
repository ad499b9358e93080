"""Unitree's own Python SDK as a peer process: `python -m tests.go2.sdk_peer DOMAIN`.

The SDK's `ChannelFactory` is one per process (a singleton bound to one domain), so the SDK
runs here, in a process of its own, and takes one JSON command per line on stdin, answering
one JSON line each on stdout. The SDK prints to stdout itself; its prints go to stderr so they
cannot corrupt the answers. Commands:

- `{"op": "call", "name": "SpeedLevel", "args": [1]}`: `SportClient().<name>(*args)`, answers
  `{"code": what it returned}` (a code; `[code, value]` for a getter)
- `{"op": "move", "x": .., "y": .., "z": .., "seconds": s, "hz": r}`: `SportClient().Move`
  streamed at r Hz for s seconds (as a client holds a skill), answers the codes and the wall
  time of the last Move
- `{"op": "image"}`: `VideoClient().GetImageSample()`, answers the code and the JPEG (base64)
- `{"op": "read", "topic": "rt/sportmodestate"|"rt/lowstate", "count": n}`: a
  `ChannelSubscriber` reads n samples, answers how many came within 5 s and the last one's fields
"""

from __future__ import annotations

import base64
import json
import os
import sys
import threading
import time
from typing import Any

from unitree_sdk2py.core.channel import ChannelFactoryInitialize, ChannelSubscriber
from unitree_sdk2py.go2.sport.sport_client import SportClient
from unitree_sdk2py.go2.video.video_client import VideoClient
from unitree_sdk2py.idl.unitree_go.msg.dds_ import LowState_, SportModeState_

READ_TIMEOUT = 5.0
TYPES = {"rt/sportmodestate": SportModeState_, "rt/lowstate": LowState_}


def _fields(sample: Any) -> Any:
    if isinstance(sample, bytes):
        return list(sample)
    if isinstance(sample, list):
        return [_fields(v) for v in sample]
    if hasattr(sample, "__dataclass_fields__"):
        return {name: _fields(getattr(sample, name)) for name in sample.__dataclass_fields__}
    return sample


class Peer:
    def __init__(self, domain: int) -> None:
        ChannelFactoryInitialize(domain, "lo")
        self.sport = SportClient()
        self.sport.SetTimeout(2.0)
        self.sport.Init()
        self.video = VideoClient()
        self.video.SetTimeout(2.0)
        self.video.Init()
        self.readers: dict[str, ChannelSubscriber] = {}
        self.samples: dict[str, list[Any]] = {}
        self.arrived = threading.Condition()

    def call(self, name: str, args: list[Any] | None = None) -> dict[str, Any]:
        return {"code": getattr(self.sport, name)(*(args or []))}

    def move(self, x: float, y: float, z: float, seconds: float, hz: float) -> dict[str, Any]:
        codes, last = [], 0.0
        end = time.monotonic() + seconds
        while True:
            codes.append(self.sport.Move(x, y, z))
            last = time.time()
            if time.monotonic() >= end:
                break
            time.sleep(1.0 / hz)  # a client's send rate, not a synchronisation
        return {"codes": sorted(set(codes)), "sent": len(codes), "last_move_wall": last}

    def image(self) -> dict[str, Any]:
        code, data = self.video.GetImageSample()
        jpeg = base64.b64encode(bytes(data)).decode() if data is not None else None
        return {"code": code, "jpeg": jpeg}

    def read(self, topic: str, count: int) -> dict[str, Any]:
        if topic not in self.readers:
            self.samples[topic] = []

            def handler(sample: Any, topic: str = topic) -> None:
                with self.arrived:
                    self.samples[topic].append(sample)
                    self.arrived.notify_all()

            reader = ChannelSubscriber(topic, TYPES[topic])
            reader.Init(handler, 10)
            self.readers[topic] = reader
        with self.arrived:
            wanted = len(self.samples[topic]) + count
            self.arrived.wait_for(lambda: len(self.samples[topic]) >= wanted, READ_TIMEOUT)
            # more may have come by the time this thread wakes: the `count` asked for
            got = self.samples[topic][wanted - count : wanted]
        return {"count": len(got), "last": _fields(got[-1]) if got else None}


def main() -> None:
    out = os.fdopen(os.dup(1), "w", buffering=1)
    os.dup2(2, 1)  # the SDK's own prints go to stderr
    peer = Peer(int(sys.argv[1]))
    out.write(json.dumps({"ready": True}) + "\n")
    for line in sys.stdin:
        command = json.loads(line)
        op = command.pop("op")
        try:
            answer = getattr(peer, op)(**command)
        except Exception as exc:  # answered, so the test shows it instead of a timeout
            answer = {"error": f"{type(exc).__name__}: {exc}"}
        out.write(json.dumps(answer) + "\n")


if __name__ == "__main__":
    main()
