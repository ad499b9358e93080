"""A Go1 HighCmd as the link frames carry it (the framing itself: robot_driver/link/frames.py)."""

from __future__ import annotations

from robot_driver.go1.codec import HighCmd
from robot_driver.link import frames as link_frames
from robot_driver.link.frames import CmdValues, Frame


def cmd_values(cmd: HighCmd) -> CmdValues:
    """The fields of a HighCmd the driver sets."""
    return (
        int(cmd.mode),
        int(cmd.gait_type),
        cmd.body_height,
        cmd.velocity[0],
        cmd.velocity[1],
        cmd.yaw_speed,
    )


def high_cmd(values: CmdValues) -> HighCmd:
    mode, gait, height, vx, vy, yaw = values
    return HighCmd(mode=mode, gait_type=gait, body_height=height, velocity=(vx, vy), yaw_speed=yaw)


def cmd_frame(sent_at: float, cmd: HighCmd) -> bytes:
    """IDLE: stand still with this command's mode, gait and body height."""
    return link_frames.cmd_frame(sent_at, cmd_values(cmd))


def motion_frame(sent_at: float, cmd: HighCmd, until: float, fed: bool) -> bytes:
    return link_frames.motion_frame(sent_at, cmd_values(cmd), until, fed)


def parse_cmd(f: Frame) -> HighCmd:
    """IDLE -> the HighCmd to stream."""
    return high_cmd(link_frames.parse_cmd(f))


def parse_motion(f: Frame) -> tuple[HighCmd, float, bool]:
    """MOTION -> (command, until, fed)."""
    values, until, fed = link_frames.parse_motion(f)
    return high_cmd(values), until, fed
