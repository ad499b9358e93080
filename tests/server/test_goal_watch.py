"""The goal watch during a skill goes on past a late camera frame (a loaded machine's), and
ends on any other camera error, so the skill runs on unwatched only when the camera is gone."""

from __future__ import annotations

import asyncio

import numpy as np
import pytest

from robot_driver.errors import CameraError, StaleFrameError
from server.runner.goal import GoalHook
from vlmpc_types import Observation


def hook_that_sees_the_toy() -> GoalHook:
    hook = GoalHook("detector")
    hook.judge_live = lambda observation: True  # type: ignore[method-assign]
    return hook


async def test_a_late_frame_is_skipped_and_the_next_one_judged() -> None:
    calls: list[str] = []

    async def observe() -> Observation:
        calls.append("observe")
        if len(calls) == 1:
            raise StaleFrameError("newest frame is 0.601 s old (max 0.5)")
        return Observation(rgb=np.zeros((4, 4, 3), np.uint8), timestamp=0.0)

    await asyncio.wait_for(hook_that_sees_the_toy().watch_polling(observe), 5)
    assert calls == ["observe", "observe"]


async def test_a_camera_that_fails_ends_the_watch() -> None:
    async def observe() -> Observation:
        raise CameraError("camera unplugged")

    with pytest.raises(CameraError):
        await asyncio.wait_for(hook_that_sees_the_toy().watch_polling(observe), 5)
