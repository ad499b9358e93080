"""`vlmpc go1 emulate|status|link`: a Go1 stand-in on loopback, a link check against a robot,
and the robot's link process run by hand."""

from __future__ import annotations

import asyncio
import contextlib
import logging
from typing import TYPE_CHECKING

import typer

from robot_driver.cameras.sim import DEFAULT_FPS
from robot_driver.go1.crc import CrcVariant
from robot_driver.go1.emulated_health import EmulatedHealth
from robot_driver.go1.emulator import FaultInjection, Go1Emulator
from robot_driver.go1.settings import (
    EMULATOR_CAMERA_PORT,
    EMULATOR_HEAD_SIZE,
    HIGH_LEVEL_PORT,
    Go1Settings,
    Network,
)

if TYPE_CHECKING:
    from robot_driver.go1.course_emulator import CourseEmulator

go1_app = typer.Typer(
    help="Unitree Go1: the emulator, link checks and the link process.", no_args_is_help=True
)

#: How often `emulate` prints the emulated pose.
REPORT_PERIOD = 1.0


def _report(emulator: Go1Emulator, course: CourseEmulator | None) -> str:
    b = emulator.body
    peer = "no peer yet" if emulator.peer is None else f"peer {emulator.peer[0]}:{emulator.peer[1]}"
    line = (
        f"{peer}  mode {b.mode} gait {b.gait_type}  x {b.x:+.2f} y {b.y:+.2f} "
        f"yaw {b.yaw:+.2f}  v {b.vx:+.2f} {b.vy:+.2f} {b.yaw_rate:+.2f}  "
        f"height {b.body_height:.2f}"
    )
    if course is not None and course.motion.world_pose is not None:
        p = course.motion.world_pose
        line += f"  course x {p.x:+.2f} y {p.y:+.2f} yaw {p.yaw:+.2f}"
        if course.motion.contacts:
            line += "  touching " + ", ".join(sorted(course.motion.contacts))
    return line


async def _emulate(
    emulator: Go1Emulator, quiet: bool, course: CourseEmulator | None = None
) -> None:
    async with contextlib.AsyncExitStack() as stack:
        await stack.enter_async_context(course if course is not None else emulator)
        host, port = emulator.address
        where = "" if course is None else f" in course {course.sim.course.name}"
        typer.echo(
            f"Go1 emulator on udp://{host}:{port} ({emulator.rate_hz:g} Hz){where}; Ctrl-C stops"
        )
        if course is not None:
            typer.echo(f"head camera (MJPEG) at {course.camera_url}")
            if course.depth is not None:
                typer.echo(f"depth and intrinsics beside it: {course.base_url} (rgbd camera)")
            typer.echo(f"referee (evaluation only, never the planner): {course.referee_url}")
        while True:
            await asyncio.sleep(REPORT_PERIOD)
            if not quiet:
                typer.echo(_report(emulator, course))


@go1_app.command("emulate")
def emulate(
    host: str = typer.Option("127.0.0.1", help="address to listen on"),
    port: int = typer.Option(HIGH_LEVEL_PORT, help="UDP port (the robot's is 8082)"),
    rate: float = typer.Option(500.0, help="HighState packets per second"),
    crc: CrcVariant = typer.Option(CrcVariant.SCRAMBLED, help="CRC variant of HighState"),
    drop: float = typer.Option(0.0, min=0.0, max=1.0, help="fraction of states dropped"),
    corrupt: float = typer.Option(0.0, min=0.0, max=1.0, help="fraction of states corrupted"),
    seed: int = typer.Option(0, help="seed of the fault injection and the course layout"),
    course: str | None = typer.Option(
        None, help="a sim course (a name such as indoor-1, or a course file): obstacles stop it"
    ),
    camera_port: int = typer.Option(EMULATOR_CAMERA_PORT, help="with --course: MJPEG HTTP port"),
    fps: float = typer.Option(DEFAULT_FPS, min=0.1, help="with --course: head camera frames/s"),
    width: int = typer.Option(
        EMULATOR_HEAD_SIZE[0], min=16, help="with --course: head image width"
    ),
    height: int = typer.Option(
        EMULATOR_HEAD_SIZE[1], min=16, help="with --course: head image height"
    ),
    quiet: bool = typer.Option(False, help="do not print the pose every second"),
    battery: float = typer.Option(90.0, min=0.0, max=100.0, help="battery charge, percent"),
    battery_drain: float = typer.Option(
        0.0, min=0.0, help="percent of charge lost per minute once the robot first walks"
    ),
    fall_after: float | None = typer.Option(
        None, min=0.0, help="the robot falls (rolls over) this many s after it first walks"
    ),
    fall_roll: float = typer.Option(80.0, help="roll after the fall, degrees"),
    depth: bool = typer.Option(
        True, help="with --course: serve aligned depth; --no-depth emulates a colour-only camera"
    ),
) -> None:
    """Run a Go1 stand-in that speaks the high-level UDP protocol (kinematic, or in a course)."""
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
    faults = FaultInjection(drop_rate=drop, corrupt_rate=corrupt, seed=seed)
    emulated = battery != 90.0 or battery_drain > 0 or fall_after is not None
    health = (
        EmulatedHealth(
            battery_soc=battery,
            drain_pct_per_min=battery_drain,
            fall_after_s=fall_after,
            fall_roll_deg=fall_roll,
        )
        if emulated
        else None  # the plain emulator: a 90 % battery, level, nothing rewritten per state
    )
    course_emulator: CourseEmulator | None = None
    if course is None:
        emulator = Go1Emulator(
            host=host, port=port, rate_hz=rate, crc_variant=crc, faults=faults, health=health
        )
    else:
        from robot_driver.go1.course_emulator import CourseEmulator
        from robot_driver.sim import CourseError
        from server.cli.course_source import resolve

        source = resolve(course)
        try:
            course_emulator = CourseEmulator(
                source,
                seed,
                host=host,
                port=port,
                camera_port=camera_port,
                rate_hz=rate,
                fps=fps,
                head_size=(width, height),
                crc_variant=crc,
                faults=faults,
                health=health,
                depth=depth,
            )
        except CourseError as exc:
            typer.echo(f"error: {exc}", err=True)
            raise typer.Exit(2) from exc
        emulator = course_emulator.emulator
    with contextlib.suppress(KeyboardInterrupt):
        asyncio.run(_emulate(emulator, quiet, course_emulator))


async def _status(settings: Go1Settings, seconds: float) -> None:
    from robot_driver.go1.driver import pose_of
    from robot_driver.go1.link import Go1Link
    from server.cli.link_status import echo_body, echo_link, watch

    link = Go1Link(settings)
    health, state = await watch(link, settings.connect_timeout, seconds)
    host, port = settings.robot_address()
    echo_link(f"robot {host}:{port}: answering", link, health)
    if state is not None:
        roll, pitch = state.imu.rpy[0], state.imu.rpy[1]
        mode = f"{state.mode} / {state.gait_type}"
        echo_body(pose_of(state), mode, f"{state.bms.soc} %", roll, pitch)


@go1_app.command("status")
def status(
    network: Network = typer.Option(Network.WIRED, help="wired 192.168.123.161, wifi 192.168.12.1"),
    host: str | None = typer.Option(None, help="robot address (overrides --network)"),
    port: int = typer.Option(HIGH_LEVEL_PORT, help="robot UDP port"),
    local_port: int = typer.Option(0, help="local UDP port (0: any free one)"),
    seconds: float = typer.Option(2.0, help="how long to listen"),
) -> None:
    """Watch the robot's link process (starting one, which streams the idle command, mode 0,
    if none runs) without taking control; print link health and odometry. Works next to a
    running service."""
    from robot_driver.errors import LinkLostError

    settings = Go1Settings(network=network, robot_host=host, robot_port=port, local_port=local_port)
    try:
        asyncio.run(_status(settings, seconds))
    except LinkLostError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(1) from exc


@go1_app.command("link")
def link(
    network: Network = typer.Option(Network.WIRED, help="wired 192.168.123.161, wifi 192.168.12.1"),
    host: str | None = typer.Option(None, help="robot address (overrides --network)"),
    port: int | None = typer.Option(None, help="robot UDP port (default 8082)"),
    local_port: int | None = typer.Option(None, help="local UDP port (default 8080; 0: any)"),
    socket: str | None = typer.Option(None, help="Unix socket (default: one per robot address)"),
    exit_after: float = typer.Option(
        0.0, help="exit this long after losing a controller (0: never)"
    ),
) -> None:
    """Run the robot's link process in the foreground: the 500 Hz sender, watchdog and limits.

    A service (`vlmpc serve` with backend go1 or emulator) attaches to it instead of starting
    its own; it keeps running between services. Other settings come from VLMPC_GO1__… / TOML.
    """
    from robot_driver.go1.link_process import socket_path_for
    from robot_driver.go1.link_server import run_link
    from robot_driver.link.lock import LinkLockError
    from server.cli.config import load_settings

    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
    base = load_settings().go1
    settings = base.model_copy(
        update={
            "network": network,
            "robot_host": host if host is not None else base.robot_host,
            "robot_port": port if port is not None else base.robot_port,
            "local_port": local_port if local_port is not None else base.local_port,
            "link_socket": socket if socket is not None else base.link_socket,
        }
    )
    path = socket_path_for(settings)
    robot_host, robot_port = settings.robot_address()
    typer.echo(f"Go1 link to udp://{robot_host}:{robot_port} on {path}; Ctrl-C stops")
    try:
        asyncio.run(run_link(settings, path, exit_after=exit_after, linger=None))
    except LinkLockError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(3) from exc
