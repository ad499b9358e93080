"""The shared message builders: the pre-serialised image is the dict image's JSON, and the
camera mount points the optical axis forward and down by the sim's pitch."""

from __future__ import annotations

import json
import math

from robot_driver.sim.robot_model import CAMERA_PITCH
from server.foxglove import messages as fox


def test_image_json_is_the_image_message() -> None:
    jpeg = bytes(range(256)) * 40
    ns = 1_766_000_000_123_456_789
    assert json.loads(fox.image_json(ns, jpeg)) == fox.image(ns, jpeg)


def test_the_camera_looks_forward_and_down_by_its_pitch() -> None:
    q = fox.CAMERA_ROTATION
    x, y, z, w = q["x"], q["y"], q["z"], q["w"]
    # the optical z axis (0, 0, 1) rotated into the base frame
    forward = (2 * (x * z + y * w), 2 * (y * z - x * w), 1 - 2 * (x * x + y * y))
    assert math.isclose(forward[0], math.cos(CAMERA_PITCH), abs_tol=1e-9)
    assert math.isclose(forward[1], 0.0, abs_tol=1e-9)
    assert math.isclose(forward[2], -math.sin(CAMERA_PITCH), abs_tol=1e-9)
    # the optical x axis (image right) is the robot's right, -y
    right = (1 - 2 * (y * y + z * z), 2 * (x * y + z * w), 2 * (x * z - y * w))
    assert math.isclose(right[1], -1.0, abs_tol=1e-9)
