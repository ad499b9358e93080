"""A frame over Claude's ~1 MB image limit is re-encoded under it; one under it is untouched."""

from __future__ import annotations

import cv2
import numpy as np

from server.mcp.frames import MAX_IMAGE_BYTES, fit_jpeg


def test_a_large_frame_is_made_to_fit_and_a_small_one_is_kept() -> None:
    rng = np.random.default_rng(5)
    noise = rng.integers(0, 255, (1200, 1600, 3), dtype=np.uint8)
    ok, encoded = cv2.imencode(".jpg", noise, [cv2.IMWRITE_JPEG_QUALITY, 98])
    big = encoded.tobytes()
    assert ok and len(big) > 1_000_000
    fitted = fit_jpeg(big)
    assert len(fitted) <= MAX_IMAGE_BYTES
    decoded = cv2.imdecode(np.frombuffer(fitted, np.uint8), cv2.IMREAD_COLOR)
    assert decoded is not None
    height, width = decoded.shape[:2]
    assert width * 3 == height * 4  # the same picture, maybe halved
    small = cv2.imencode(".jpg", noise[:240, :320])[1].tobytes()
    assert fit_jpeg(small) is small
