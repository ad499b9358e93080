"""`vlmpc go1 emulate|status`: a Go1 stand-in on loopback, and a link check against a robot."""

from __future__ import annotations

import asyncio
import contextlib
import logging

import typer

from robot_driver.go1.crc import CrcVariant
from robot_driver.go1.emulator import FaultInjection, Go1Emulator
from robot_driver.go1.settings import HIGH_LEVEL_PORT, Go1Settings, Network

go1_app = typer.Typer(help="Unitree Go1: the emulator, and link checks.", no_args_is_help=True)

#: How often `emulate` prints the emulated pose.
REPORT_PERIOD = 1.0


async def _emulate(emulator: Go1Emulator, quiet: bool) -> None:
    async with emulator:
        host, port = emulator.address
        typer.echo(f"Go1 emulator on udp://{host}:{port} ({emulator.rate_hz:g} Hz); Ctrl-C stops")
        while True:
            await asyncio.sleep(REPORT_PERIOD)
            if quiet:
                continue
            b = emulator.body
            peer = (
                "no peer yet"
                if emulator.peer is None
                else f"peer {emulator.peer[0]}:{emulator.peer[1]}"
            )
            typer.echo(
                f"{peer}  mode {b.mode} gait {b.gait_type}  x {b.x:+.2f} y {b.y:+.2f} "
                f"yaw {b.yaw:+.2f}  v {b.vx:+.2f} {b.vy:+.2f} {b.yaw_rate:+.2f}  "
                f"height {b.body_height:.2f}"
            )


@go1_app.command("emulate")
def emulate(
    host: str = typer.Option("127.0.0.1", help="address to listen on"),
    port: int = typer.Option(HIGH_LEVEL_PORT, help="UDP port (the robot's is 8082)"),
    rate: float = typer.Option(500.0, help="HighState packets per second"),
    crc: CrcVariant = typer.Option(CrcVariant.SCRAMBLED, help="CRC variant of HighState"),
    drop: float = typer.Option(0.0, min=0.0, max=1.0, help="fraction of states dropped"),
    corrupt: float = typer.Option(0.0, min=0.0, max=1.0, help="fraction of states corrupted"),
    seed: int = typer.Option(0, help="seed of the fault injection"),
    quiet: bool = typer.Option(False, help="do not print the pose every second"),
) -> None:
    """Run a kinematic Go1 stand-in that speaks the high-level UDP protocol."""
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
    emulator = Go1Emulator(
        host=host,
        port=port,
        rate_hz=rate,
        crc_variant=crc,
        faults=FaultInjection(drop_rate=drop, corrupt_rate=corrupt, seed=seed),
    )
    with contextlib.suppress(KeyboardInterrupt):
        asyncio.run(_emulate(emulator, quiet))


async def _status(settings: Go1Settings, seconds: float) -> None:
    from robot_driver.go1.driver import Go1Driver

    async with Go1Driver(settings) as driver:
        await asyncio.sleep(seconds)
        health = driver.health()
        pose = driver.pose()
        state = driver.link.state
    typer.echo(f"robot {settings.robot_address()[0]}:{settings.robot_address()[1]}: answering")
    for name, value in health.as_dict().items():
        typer.echo(f"  {name:18} {value}")
    if pose is not None and state is not None:
        typer.echo(f"  pose               x {pose.x:+.3f} y {pose.y:+.3f} yaw {pose.yaw:+.3f}")
        typer.echo(f"  mode / gait        {state.mode} / {state.gait_type}")
        typer.echo(f"  battery            {state.bms.soc} %")


@go1_app.command("status")
def status(
    network: Network = typer.Option(Network.WIRED, help="wired 192.168.123.161, wifi 192.168.12.1"),
    host: str | None = typer.Option(None, help="robot address (overrides --network)"),
    port: int = typer.Option(HIGH_LEVEL_PORT, help="robot UDP port"),
    local_port: int = typer.Option(0, help="local UDP port (0: any free one)"),
    seconds: float = typer.Option(2.0, help="how long to listen"),
) -> None:
    """Connect (sending only the idle command, mode 0), print link health and odometry."""
    from robot_driver.errors import LinkLostError

    settings = Go1Settings(network=network, robot_host=host, robot_port=port, local_port=local_port)
    try:
        asyncio.run(_status(settings, seconds))
    except LinkLostError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(1) from exc
