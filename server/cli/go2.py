"""`vlmpc go2 emulate`: a Go2 stand-in that speaks the robot's DDS interface on loopback."""

from __future__ import annotations

import asyncio
import contextlib
import logging
from typing import TYPE_CHECKING

import typer

from robot_driver.cameras.sim import DEFAULT_FPS
from robot_driver.go1.emulated_health import EmulatedHealth
from robot_driver.go1.settings import EMULATOR_HEAD_SIZE
from robot_driver.go2.emulator import (
    EMULATOR_DOMAIN,
    EMULATOR_HTTP_PORT,
    LOW_HZ,
    STATE_HZ,
    Go2Emulator,
)
from robot_driver.go2.settings import Go2Settings

if TYPE_CHECKING:
    from robot_driver.go2.emulator_course import Go2CourseEmulator

go2_app = typer.Typer(
    help="Unitree Go2: the emulator on loopback (DDS), the link's status.", no_args_is_help=True
)

#: How often `emulate` prints the emulated pose.
REPORT_PERIOD = 1.0


def _report(emulator: Go2Emulator, course: Go2CourseEmulator | None) -> str:
    loop_now = asyncio.get_running_loop().time()
    b, sport = emulator.body, emulator.sport
    last = sport.handled[-1] if sport.handled else None
    line = (
        f"mode {sport.reported_mode(loop_now).name.lower()}  x {b.x:+.2f} y {b.y:+.2f} "
        f"yaw {b.yaw:+.2f}  v {b.vx:+.2f} {b.vy:+.2f} {b.yaw_rate:+.2f}  "
        f"height {b.body_height:.2f}  "
        + ("no request yet" if last is None else f"last api {last.api_id} code {last.code}")
    )
    if course is not None and course.motion.world_pose is not None:
        p = course.motion.world_pose
        line += f"  course x {p.x:+.2f} y {p.y:+.2f} yaw {p.yaw:+.2f}"
        if course.motion.contacts:
            line += "  touching " + ", ".join(sorted(course.motion.contacts))
    return line


async def _emulate(emulator: Go2Emulator, quiet: bool, course: Go2CourseEmulator | None) -> None:
    async with contextlib.AsyncExitStack() as stack:
        await stack.enter_async_context(course if course is not None else emulator)
        where = "" if course is None else f" in course {course.sim.course.name}"
        typer.echo(
            f"Go2 emulator in DDS domain {emulator.domain} on {emulator.interface}{where}: "
            f"rt/sportmodestate {emulator.state_hz:g} Hz, rt/lowstate {emulator.low_hz:g} Hz; "
            "Ctrl-C stops"
        )
        typer.echo(
            f"  Unitree's SDK reaches it with ChannelFactoryInitialize({emulator.domain}, "
            f'"{emulator.interface}")'
        )
        if course is not None:
            w, h = course.sim.head_size
            typer.echo(f"  front camera: videohub GetImageSample, {w}x{h} JPEG")
            typer.echo(f"  head stream for watching (MJPEG): {course.stream_url}")
            typer.echo(f"  referee (evaluation only, never the planner): {course.referee_url}")
        else:
            typer.echo("  no course: a kinematic body and no camera (videohub not served)")
        while True:
            await asyncio.sleep(REPORT_PERIOD)
            if not quiet:
                typer.echo(_report(emulator, course))


@go2_app.command("emulate")
def emulate(
    course: str | None = typer.Option(
        None, help="a sim course (a name such as outdoor-3, or a course file): obstacles stop it"
    ),
    domain: int = typer.Option(
        EMULATOR_DOMAIN, min=0, max=232, help="DDS domain id (the robot uses 0)"
    ),
    interface: str = typer.Option("lo", help="network interface DDS binds to"),
    seed: int = typer.Option(0, help="seed of the course layout"),
    state_rate: float = typer.Option(STATE_HZ, min=1.0, help="rt/sportmodestate samples/s"),
    low_rate: float = typer.Option(LOW_HZ, min=1.0, help="rt/lowstate samples/s"),
    http_port: int = typer.Option(
        EMULATOR_HTTP_PORT,
        min=0,
        max=65535,
        help="with --course: HTTP port of the referee and head stream",
    ),
    fps: float = typer.Option(DEFAULT_FPS, min=0.1, help="with --course: head camera frames/s"),
    width: int = typer.Option(EMULATOR_HEAD_SIZE[0], min=16, help="with --course: image width"),
    height: int = typer.Option(
        EMULATOR_HEAD_SIZE[1], min=16, help="with --course: image height (the robot: 1280x720)"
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
) -> None:
    """Run a Go2 stand-in: sport service, state topics and videohub over DDS (kinematic, or in
    a course)."""
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
    emulated = battery != 90.0 or battery_drain > 0 or fall_after is not None
    health = (
        EmulatedHealth(
            battery_soc=battery,
            drain_pct_per_min=battery_drain,
            fall_after_s=fall_after,
            fall_roll_deg=fall_roll,
        )
        if emulated
        else None  # a 90 % battery, level, nothing rewritten per state
    )
    course_emulator: Go2CourseEmulator | None = None
    if course is None:
        emulator = Go2Emulator(
            domain, interface, state_hz=state_rate, low_hz=low_rate, health=health
        )
    else:
        from robot_driver.go2.emulator_course import Go2CourseEmulator
        from robot_driver.sim import CourseError
        from server.cli.course_source import resolve

        source = resolve(course)
        try:
            course_emulator = Go2CourseEmulator(
                source,
                seed,
                domain=domain,
                interface=interface,
                http_port=http_port,
                state_hz=state_rate,
                low_hz=low_rate,
                fps=fps,
                head_size=(width, height),
                health=health,
            )
        except CourseError as exc:
            typer.echo(f"error: {exc}", err=True)
            raise typer.Exit(2) from exc
        emulator = course_emulator.emulator
    with contextlib.suppress(KeyboardInterrupt):
        asyncio.run(_emulate(emulator, quiet, course_emulator))


async def _status(settings: Go2Settings, seconds: float) -> None:
    from robot_driver.go2.driver import pose_of
    from robot_driver.go2.health import mode_name
    from robot_driver.go2.link import Go2Link
    from server.cli.link_status import echo_body, echo_link, watch

    link = Go2Link(settings)
    health, state = await watch(link, settings.connect_timeout, seconds)
    echo_link(
        f"Go2 in DDS domain {settings.domain} on {settings.interface}: answering", link, health
    )
    if state is not None:
        mode = f"{mode_name(state.mode)} / {state.gait_type}"
        battery = f"{state.soc} % · {state.voltage} V"
        echo_body(pose_of(state), mode, battery, state.rpy[0], state.rpy[1])
        typer.echo("  camera             colour only (no head depth): offline-rgb")


@go2_app.command("status")
def status(
    domain: int = typer.Option(0, help="DDS domain (the robot: 0; the emulator: 42)"),
    interface: str = typer.Option("eth0", help="network interface (the emulator: lo)"),
    seconds: float = typer.Option(2.0, help="how long to listen"),
) -> None:
    """Watch the Go2's link process without taking control (starting one if none runs; it
    streams zero Move while idle) and print link health, odometry, mode and battery. Works
    next to a running service."""
    from robot_driver.errors import LinkLostError

    settings = Go2Settings(domain=domain, interface=interface)
    try:
        asyncio.run(_status(settings, seconds))
    except LinkLostError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(1) from exc
