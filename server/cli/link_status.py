"""`vlmpc go1 status` and `vlmpc go2 status`: watch a robot's link process without taking
control, then print what it measured. The robots differ only in their state's fields."""

from __future__ import annotations

import asyncio
from typing import Any, TypeVar

import typer

from robot_driver.link.client import LinkClient
from robot_driver.link.robot import HasDict
from vlmpc_types import Pose

T = TypeVar("T")
H = TypeVar("H", bound=HasDict)


async def watch(
    link: LinkClient[T, H], connect_timeout: float, seconds: float
) -> tuple[H, T | None]:
    """Open `link` as an observer, wait for the robot's first state, listen `seconds` (for the
    rates) and close: (link health, newest state)."""
    await link.open(observe=True)
    try:
        await link.wait_state(connect_timeout)
        await asyncio.sleep(seconds)
        return link.health(), link.state
    finally:
        await link.close()


def echo_link(headline: str, link: LinkClient[Any, Any], health: HasDict) -> None:
    typer.echo(headline)
    typer.echo(f"  link process       pid {link.pid} on {link.socket_path}")
    for name, value in health.as_dict().items():
        typer.echo(f"  {name:18} {value}")


def echo_body(pose: Pose, mode: str, battery: str, roll: float, pitch: float) -> None:
    typer.echo(f"  pose               x {pose.x:+.3f} y {pose.y:+.3f} yaw {pose.yaw:+.3f}")
    typer.echo(f"  mode / gait        {mode}")
    typer.echo(f"  battery            {battery}")
    typer.echo(f"  roll / pitch       {roll:+.3f} / {pitch:+.3f} rad")
