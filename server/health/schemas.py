"""The robot health report as the API documents it (`GET /api/robots`, the robot channel)."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, Field


class CheckOut(BaseModel):
    name: str = Field(description="link, battery, level, camera, depth (go1); ready (sim)")
    status: Literal["ok", "warn", "fail", "unknown"] = Field(
        description="green, amber, red, or not known (nothing read)"
    )
    message: str


class LinkFigures(BaseModel):
    link_up: bool
    command_rate_hz: float
    state_rate_hz: float
    state_age: float | None = Field(description="seconds since the newest HighState")
    battery_soc: int | None = Field(description="state of charge, percent (BMS)")
    battery_voltage: float | None = Field(description="pack voltage (sum of the BMS cells)")
    battery_current_a: float | None
    roll_deg: float | None
    pitch_deg: float | None
    mode: int | None = Field(description="HighState.mode")
    mode_name: str | None


class CameraFigures(BaseModel):
    name: str
    connected: bool
    fps: float
    frame_age: float | None
    width: int | None
    height: int | None
    depth: bool | None = Field(description="frames come with aligned depth")
    error: str | None


class RobotHealth(BaseModel):
    name: str = Field(description="The robot's name (a shipped backend's, or a robots file's).")
    backend: str = Field(description="Its kind: sim, go1, emulator, go2, go2-emulator.")
    physical: bool
    description: str
    available: bool
    kind: Literal["go1", "sim", "other"]
    source: str = Field(
        description="episode (the trial's robot), probe (connected while idle), idle, "
        "starting (a pre-flight holds it), suspended (not probed after an e-stop), error, ready"
    )
    episode_id: str | None = None
    sample: int = Field(description="the sample's number; the metrics carry the same")
    sampled_at: float | None = Field(description="epoch seconds")
    method: str = Field(description="the method depth was judged for")
    needs_depth: bool
    link: LinkFigures | None
    camera: CameraFigures | None
    checks: list[CheckOut]
    status: Literal["ok", "warn", "fail", "unknown"] = Field(description="the worst check")
    ready: bool = Field(description="every check read and none red")
    blockers: list[str] = Field(description="why a start would be refused now")
