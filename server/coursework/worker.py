"""The map render worker: `python -m server.coursework.worker`, started by `WorkerProcess`.

It imports MuJoCo and OpenCV once, says `("ready", pid)`, then renders one `RenderJob` at a
time and answers `("ok", png_bytes)` or `("error", reason)`, until its stdin ends. Each render
builds the course's world and renderer and closes them again; what MuJoCo, Mesa and the
allocator keep anyway goes back when the process exits, which the parent has it do when idle,
after a number of renders, and (killed) when a render runs over its time limit.

It runs at a lower priority (nice NICE): on a box of two cores a render is what waits, not
the service's event loop or a running episode. Its stdout is the reply channel: file
descriptor 1 is moved aside at start, so whatever a library prints lands on stderr instead of
inside a frame.
"""

from __future__ import annotations

import os
import sys

from server.coursework.job import render_png
from server.coursework.wire import read_sync, write_sync

NICE = 10


def main() -> None:
    replies = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)
    sys.stdout = sys.stderr
    os.nice(NICE)
    import cv2  # noqa: F401  (imported before `ready`: the render's clock starts after it)

    import robot_driver.sim.examples  # noqa: F401

    write_sync(replies, ("ready", os.getpid()))
    while (job := read_sync(sys.stdin.buffer)) is not None:
        try:
            reply: tuple[str, object] = ("ok", render_png(job))
        except Exception as exc:  # a render error is this request's answer, not the end
            reply = ("error", f"{type(exc).__name__}: {exc}")
        write_sync(replies, reply)


if __name__ == "__main__":
    main()
