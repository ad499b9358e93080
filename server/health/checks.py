"""The health checks: figures in, green / amber / red per check out. Pure functions.

Before a trial (`in_trial=False`) a red check blocks the start (the pre-flight); during a trial
the same checks use the trial's limits (the battery's stop threshold, the fall angle), which is
where the guard acts. The thresholds are `HealthSettings`.

- link: red when not connected or the newest state is older than the driver's state_timeout.
- estop: red while the link streams damping (an e-stop, also one an earlier controller left
  on the link process); it blocks a start until the link lets go of it.
- battery: red under battery_start_min_pct (in a trial: battery_stop_pct); amber under
  battery_warn_pct (in a trial: under the start minimum).
- level: red when roll or pitch is beyond level_max_deg (in a trial: beyond fall_deg, and
  amber beyond level_max_deg).
- camera: red with no camera, a failed one, no frame, or a frame older than camera_max_age_s;
  amber under camera_min_fps.
- depth: red when frames are colour only and the method needs depth (depth_methods); amber
  when colour only and not needed (with why, for a robot that has no depth: the Go2's head).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Any

from robot_driver.cameras.base import CameraStats
from robot_driver.link.figures import RobotFigures
from server.health.settings import HealthSettings


class Status(enum.StrEnum):
    OK = "ok"
    WARN = "warn"
    FAIL = "fail"
    UNKNOWN = "unknown"


#: Worst first, for a robot's overall status.
SEVERITY = {Status.FAIL: 3, Status.WARN: 2, Status.UNKNOWN: 1, Status.OK: 0}


@dataclass(frozen=True, slots=True)
class Check:
    name: str
    status: Status
    message: str

    def as_dict(self) -> dict[str, Any]:
        return {"name": self.name, "status": self.status.value, "message": self.message}

    def describe(self) -> str:
        return f"{self.name}: {self.message}"


def worst(checks: list[Check]) -> Status:
    return max((c.status for c in checks), key=SEVERITY.__getitem__, default=Status.OK)


def link_check(fig: RobotFigures | None, error: str | None, state_timeout: float) -> Check:
    if error is not None:
        return Check("link", Status.FAIL, f"down: {error}")
    if fig is None or fig.state_age is None:
        return Check("link", Status.FAIL, "down: no HighState received")
    if not fig.link_up:
        return Check(
            "link",
            Status.FAIL,
            f"down: newest state {fig.state_age:.2f} s old (limit {state_timeout:g} s)",
        )
    return Check(
        "link",
        Status.OK,
        f"up: state {fig.state_age * 1000:.0f} ms old, {fig.state_rate_hz:.0f} Hz in, "
        f"{fig.command_rate_hz:.0f} Hz out",
    )


def estop_check(estopped: bool) -> Check:
    if estopped:
        return Check(
            "estop",
            Status.FAIL,
            "damping: an e-stop holds the robot (the link keeps it until it exits)",
        )
    return Check("estop", Status.OK, "not in damping")


def battery_check(fig: RobotFigures | None, s: HealthSettings, in_trial: bool) -> Check:
    if fig is None or fig.battery_soc is None:
        return Check("battery", Status.UNKNOWN, "no reading")
    soc = fig.battery_soc
    volts = f" · {fig.battery_voltage:.1f} V" if fig.battery_voltage else ""
    red, amber = (
        (s.battery_stop_pct, s.battery_start_min_pct)
        if in_trial
        else (s.battery_start_min_pct, s.battery_warn_pct)
    )
    if soc < red:
        what = "stop threshold" if in_trial else "start minimum"
        return Check("battery", Status.FAIL, f"{soc} %{volts}: under the {what} {red:g} %")
    if soc < amber:
        return Check("battery", Status.WARN, f"{soc} %{volts}: under {amber:g} %")
    return Check("battery", Status.OK, f"{soc} %{volts}")


def level_check(fig: RobotFigures | None, s: HealthSettings, in_trial: bool) -> Check:
    if fig is None or fig.roll_deg is None or fig.pitch_deg is None:
        return Check("level", Status.UNKNOWN, "no reading")
    tilt = max(abs(fig.roll_deg), abs(fig.pitch_deg))
    text = f"roll {fig.roll_deg:+.1f}°, pitch {fig.pitch_deg:+.1f}°"
    if in_trial and tilt > s.fall_deg:
        return Check("level", Status.FAIL, f"{text}: fallen (beyond {s.fall_deg:g}°)")
    if tilt > s.level_max_deg:
        if in_trial:
            return Check("level", Status.WARN, f"{text}: beyond {s.level_max_deg:g}°")
        return Check("level", Status.FAIL, f"{text}: not level (limit {s.level_max_deg:g}°)")
    return Check("level", Status.OK, text)


def camera_check(
    cam: CameraStats | None, configured: bool, error: str | None, s: HealthSettings
) -> Check:
    if not configured:
        return Check("camera", Status.FAIL, "no camera configured")
    if error is not None:
        return Check("camera", Status.FAIL, error)
    if cam is None or not cam.connected or cam.frame_age is None:
        return Check("camera", Status.FAIL, cam.error if cam and cam.error else "no frame yet")
    shape = f"{cam.width}×{cam.height}"
    text = f"{cam.fps:.1f} fps · {shape} · newest frame {cam.frame_age * 1000:.0f} ms old"
    if cam.frame_age > s.camera_max_age_s:
        return Check(
            "camera",
            Status.FAIL,
            f"newest frame {cam.frame_age:.2f} s old (limit {s.camera_max_age_s:g} s)",
        )
    if cam.fps < s.camera_min_fps:
        return Check("camera", Status.WARN, f"{text}: under {s.camera_min_fps:g} fps")
    return Check("camera", Status.OK, text)


def depth_check(
    cam: CameraStats | None, method: str | None, s: HealthSettings, note: str | None = None
) -> Check:
    needed = method is not None and method in s.depth_methods
    if cam is None or cam.depth is None:
        return Check("depth", Status.UNKNOWN, "no frame yet")
    if cam.depth:
        return Check("depth", Status.OK, "colour + depth")
    why = f" ({note})" if note else ""
    if needed:
        return Check("depth", Status.FAIL, f"colour only{why}; method {method} needs depth")
    return Check("depth", Status.WARN, f"colour only{why}")


def go1_checks(
    fig: RobotFigures | None,
    cam: CameraStats | None,
    *,
    settings: HealthSettings,
    state_timeout: float,
    method: str | None,
    in_trial: bool,
    camera_configured: bool,
    link_error: str | None = None,
    camera_error: str | None = None,
    estopped: bool = False,
    colour_only_note: str | None = None,
) -> list[Check]:
    """Every check of a robot with its camera, in the panel's order."""
    checks = [
        link_check(fig, link_error, state_timeout),
        estop_check(estopped),
        battery_check(fig, settings, in_trial),
        level_check(fig, settings, in_trial),
        camera_check(cam, camera_configured, camera_error, settings),
    ]
    if camera_configured and camera_error is None:
        checks.append(depth_check(cam, method, settings, colour_only_note))
    return checks


def blockers(checks: list[Check]) -> list[Check]:
    """The checks that keep a trial from starting: every red one."""
    return [c for c in checks if c.status is Status.FAIL]
