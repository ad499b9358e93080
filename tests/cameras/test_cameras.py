"""Folder replay, the latest-frame/max-age view, loss as an error event, MJPEG read by OpenCV."""

from __future__ import annotations

import asyncio
import socket
from pathlib import Path

import cv2
import numpy as np
import pytest

from robot_driver.cameras.mjpeg import MjpegServer
from robot_driver.cameras.opencv import OpenCVCamera
from robot_driver.cameras.replay import FolderCamera
from robot_driver.errors import CameraError, StaleFrameError

SEED = 11


def write_frames(folder: Path, count: int, with_depth: bool = False) -> list[np.ndarray]:
    rng = np.random.default_rng(SEED)
    images = []
    for i in range(count):
        img = np.zeros((480, 640, 3), np.uint8)
        img[..., 0] = 30 * (i + 1)
        img[100:300, 200:400] = rng.integers(0, 255, 3, dtype=np.uint8)
        cv2.imwrite(str(folder / f"{i:04d}.png"), cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
        if with_depth:
            np.save(folder / f"{i:04d}.npy", np.full((480, 640), 0.5 + i, np.float32))
        images.append(img)
    return images


async def test_folder_replay_gives_frames_in_order_then_ends_with_an_error_event(
    tmp_path: Path,
) -> None:
    images = write_frames(tmp_path, 3, with_depth=True)
    camera = FolderCamera(tmp_path, fps=100.0)
    events: list[CameraError] = []
    camera.add_error_listener(events.append)
    seen = []
    async with camera:
        with pytest.raises(CameraError, match="end of stream"):
            while True:
                seen.append(await camera.next_frame(within=2.0))
        # after the loss every view fails at once instead of waiting
        with pytest.raises(CameraError):
            await camera.latest()
    assert [f.seq for f in seen] == [1, 2, 3]
    for frame, image, i in zip(seen, images, range(3), strict=True):
        assert np.array_equal(frame.rgb, image)
        assert frame.depth is not None and float(frame.depth[0, 0]) == pytest.approx(0.5 + i)
    assert len(events) == 1


async def test_latest_refuses_a_stale_frame(tmp_path: Path) -> None:
    write_frames(tmp_path, 1)
    async with FolderCamera(tmp_path, fps=10.0, loop=True) as camera:
        frame = await camera.latest(max_age=1.0)
        assert frame.rgb.shape == (480, 640, 3)
        assert camera.latest_nowait(max_age=60.0) is not None
        with pytest.raises(StaleFrameError, match="old"):
            camera.latest_nowait(max_age=0.0)


async def test_unopenable_sources_fail_at_start(tmp_path: Path) -> None:
    with pytest.raises(CameraError, match="no images"):
        await FolderCamera(tmp_path).start()
    with socket.socket() as closed:
        closed.bind(("127.0.0.1", 0))
        port = closed.getsockname()[1]
    with pytest.raises(CameraError, match="cannot open"):
        await OpenCVCamera(f"http://127.0.0.1:{port}/stream.mjpg").start()


async def test_opencv_camera_reads_an_mjpeg_stream(tmp_path: Path) -> None:
    images = write_frames(tmp_path, 3)
    async with FolderCamera(tmp_path, fps=30.0, loop=True) as source:
        server = MjpegServer(source, port=0)
        await server.start()
        try:
            async with OpenCVCamera(server.url) as camera:
                frames = [await camera.next_frame(within=10.0) for _ in range(6)]
        finally:
            await server.close()
    for frame in frames:
        assert frame.rgb.shape == (480, 640, 3)
        errors = [np.abs(frame.rgb.astype(int) - img.astype(int)).mean() for img in images]
        assert min(errors) < 4.0  # JPEG is lossy; the nearest source image is this frame
    reds = {int(np.median(f.rgb[:50, :50, 0])) for f in frames}
    assert len(reds) >= 2  # the stream moves on, it is not one frozen image


async def test_mjpeg_snapshot_is_one_jpeg(tmp_path: Path) -> None:
    write_frames(tmp_path, 1)
    async with FolderCamera(tmp_path, fps=30.0, loop=True) as source:
        server = MjpegServer(source, port=0)
        await server.start()
        try:
            reader, writer = await asyncio.open_connection("127.0.0.1", server.port)
            writer.write(b"GET /snapshot.jpg HTTP/1.1\r\nHost: x\r\n\r\n")
            data = await asyncio.wait_for(reader.read(), 5.0)
            writer.close()
            await writer.wait_closed()
        finally:
            await server.close()
    head, _, body = data.partition(b"\r\n\r\n")
    assert head.startswith(b"HTTP/1.1 200") and b"image/jpeg" in head
    decoded = cv2.imdecode(np.frombuffer(body, np.uint8), cv2.IMREAD_COLOR)
    assert decoded is not None and decoded.shape == (480, 640, 3)


class _PushCamera(FolderCamera):
    """A camera whose frames and loss the test pushes by hand (no thread)."""

    async def start(self) -> None:
        return None

    async def close(self) -> None:
        return None


async def test_a_frame_that_came_with_the_loss_is_handed_out_nothing_after_it(
    tmp_path: Path,
) -> None:
    camera = _PushCamera(tmp_path)
    image = np.zeros((4, 4, 3), np.uint8)
    first = camera._publish(image)
    waiting = asyncio.create_task(camera.next_frame(within=2.0))
    await asyncio.sleep(0)  # let the consumer wait before both arrive in one loop turn
    camera._publish(image + 1)
    camera._fail(CameraError("unplugged"))
    camera._publish(image + 2)  # a source that keeps going after the loss is ignored
    last = await waiting
    assert (first.seq, last.seq) == (1, 2) and int(last.rgb[0, 0, 0]) == 1
    with pytest.raises(CameraError, match="unplugged"):
        await camera.next_frame(within=2.0)
    with pytest.raises(CameraError, match="unplugged"):
        camera.latest_nowait(max_age=60.0)
