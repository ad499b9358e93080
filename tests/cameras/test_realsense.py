"""RealSense: a recording with known colour and depth, played through the pipeline path."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from robot_driver.cameras.realsense import RealSenseCamera
from robot_driver.errors import CameraError
from tests.cameras.rs_recording import COLOR_FX, DEPTH_MM, colour_of, record


async def test_recorded_db3_plays_back_with_exact_colour_aligned_depth_and_intrinsics(
    tmp_path: Path,
) -> None:
    path = tmp_path / "known.db3"
    record(path, frames=10)
    camera = RealSenseCamera(playback=path)
    ended: list[CameraError] = []
    camera.add_error_listener(ended.append)
    frames = []
    async with camera:
        with pytest.raises(CameraError, match="end of stream"):
            while True:
                frames.append(await camera.next_frame(within=5.0))
    assert len(frames) >= 5 and ended
    red_values = {int(f.rgb[0, 0, 0]) for f in frames}
    assert red_values <= {20 + 10 * i for i in range(10)}
    first = frames[0]
    index = (int(first.rgb[0, 0, 0]) - 20) // 10
    assert np.array_equal(first.rgb, colour_of(index))
    assert first.depth is not None and first.depth.dtype == np.float32
    assert first.depth.shape == (480, 640)
    centre = first.depth[200:280, 280:360]
    assert np.allclose(centre, DEPTH_MM / 1000.0, atol=1e-3)
    assert first.intrinsics is not None
    assert first.intrinsics.fx == pytest.approx(COLOR_FX) and first.intrinsics.width == 640


async def test_missing_recording_is_a_camera_error(tmp_path: Path) -> None:
    with pytest.raises(CameraError, match="no such recording"):
        await RealSenseCamera(playback=tmp_path / "absent.db3").start()


async def test_no_device_is_a_camera_error_not_a_hang() -> None:
    with pytest.raises(CameraError, match="no such device"):
        await RealSenseCamera(serial="000000000000").start()
