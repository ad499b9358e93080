"""Named robots from a file: a lab's Go1s, Go2s and emulators, each a backend entry of its own.

The robots file (setting `robots_file`, default DATA_DIR/robots.toml; `vlmpc serve --robots`)
lists `[[robot]]` tables. Each names a robot, its kind (a shipped backend: go1, emulator, go2,
go2-emulator) and where it is; the robot's entry is its kind's, built with the settings the
robot's fields override. So each robot gets what the service keys by backend name: its own link
process (the link is named by its address), health, pre-flight, guard, one trial at a time.

The shipped backends stay as robots named after their kind, read from the settings as before.
"""

from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from robot_driver.robot import Robot
from server.backends.spec import BackendEntry, BackendSpec
from server.settings import Settings

ROBOT_NAME = r"^[a-z][a-z0-9]*(-[a-z0-9]+)*$"
RobotKind = Literal["go1", "emulator", "go2", "go2-emulator"]
CameraKind = Literal["realsense", "opencv", "folder", "rgbd", "none"]

#: The fields each kind takes (beside name, kind and description).
KIND_FIELDS: dict[str, frozenset[str]] = {
    "go1": frozenset({"host", "port", "local_port", "camera", "camera_kind"}),
    "emulator": frozenset({"host", "port", "local_port", "camera", "depth"}),
    "go2": frozenset({"interface", "domain"}),
    "go2-emulator": frozenset({"domain", "referee"}),
}
#: What each kind must be told (the rest defaults to the settings').
KIND_REQUIRED: dict[str, frozenset[str]] = {
    "go1": frozenset({"host"}),
    "emulator": frozenset({"port", "camera"}),
    "go2": frozenset({"interface"}),
    "go2-emulator": frozenset({"domain", "referee"}),
}


class RobotsFileError(ValueError):
    """The robots file is unreadable or invalid; the message names the file and the field."""


class NamedRobot(BaseModel):
    """One `[[robot]]` of the robots file."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str = Field(pattern=ROBOT_NAME, max_length=32, description="lower-case, dashes")
    kind: RobotKind
    description: str | None = Field(default=None, max_length=200)
    host: str | None = Field(default=None, min_length=1, description="go1/emulator: its address")
    port: int | None = Field(default=None, ge=1, le=65535, description="its high-level UDP port")
    local_port: int = Field(
        default=0, ge=0, le=65535, description="go1/emulator: our UDP port (0: any free one)"
    )
    camera: str | None = Field(
        default=None,
        min_length=1,
        description="go1: the camera source (see camera_kind); emulator: its MJPEG stream URL",
    )
    camera_kind: CameraKind | None = Field(default=None, description="go1: default rgbd")
    depth: bool = Field(default=True, description="emulator: aligned depth beside the stream")
    interface: str | None = Field(default=None, min_length=1, description="go2: its network")
    domain: int | None = Field(default=None, ge=0, le=232, description="go2: its DDS domain")
    referee: str | None = Field(
        default=None, min_length=1, description="go2-emulator: the course emulator's /referee"
    )

    @model_validator(mode="after")
    def _fields_of_kind(self) -> NamedRobot:
        given = {f for f in self.model_fields_set if f not in ("name", "kind", "description")}
        foreign = sorted(given - KIND_FIELDS[self.kind])
        if foreign:
            takes = ", ".join(sorted(KIND_FIELDS[self.kind]))
            raise ValueError(f"{foreign[0]!r} is not a {self.kind} field ({self.kind}: {takes})")
        missing = sorted(KIND_REQUIRED[self.kind] - given)
        if missing:
            raise ValueError(f"a {self.kind} needs {missing[0]!r}")
        return self

    # ----------------------------------------------------------------- the robot's settings
    def apply(self, settings: Settings) -> Settings:
        """`settings` with this robot's connection and camera in place of the shipped ones."""
        # A link socket set in the settings is the shipped robot's: each named robot's link
        # gets the one of its own address (robot_driver.link.process).
        if self.kind in ("go1", "emulator"):
            update: dict[str, object] = {"local_port": self.local_port, "link_socket": None}
            if self.host is not None:
                update["robot_host"] = self.host
            elif self.kind == "emulator":
                update["robot_host"] = "127.0.0.1"
            if self.port is not None:
                update["robot_port"] = self.port
            if self.kind == "emulator":
                update["local_host"] = "127.0.0.1"
            go1 = settings.go1.model_copy(update=update)
            camera = settings.camera.model_copy(update=self._camera_update())
            return settings.model_copy(update={"go1": go1, "camera": camera})
        if self.kind == "go2":
            update = {"interface": self.interface, "link_socket": None}
            if self.domain is not None:
                update["domain"] = self.domain
            return settings.model_copy(update={"go2": settings.go2.model_copy(update=update)})
        emulator = settings.go2_emulator.model_copy(
            update={"domain": self.domain, "referee_url": self.referee}
        )
        go2 = settings.go2.model_copy(update={"link_socket": None})
        return settings.model_copy(update={"go2_emulator": emulator, "go2": go2})

    def _camera_update(self) -> dict[str, object]:
        if self.kind == "emulator":
            return {"emulator_url": self.camera, "emulator_depth": self.depth}
        if self.camera is None and self.camera_kind is None:
            return {}
        return {"kind": self.camera_kind or "rgbd", "source": self.camera}

    def address(self) -> tuple[object, ...]:
        """What two robots of the file must not share (they would drive the same robot)."""
        if self.kind in ("go1", "emulator"):
            return ("udp", self.host or "127.0.0.1", self.port)
        if self.kind == "go2":
            return ("dds", self.interface, self.domain or 0)
        return ("dds", "lo", self.domain)


class RobotsFile(BaseModel):
    model_config = ConfigDict(extra="forbid")

    robot: list[NamedRobot] = Field(default_factory=list)


def load_robots(path: Path, *, reserved: frozenset[str] = frozenset()) -> list[NamedRobot]:
    """The robots `path` lists; RobotsFileError naming the file and field when it is invalid.
    `reserved`: names taken by the shipped backends."""
    try:
        data = tomllib.loads(path.read_text("utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise RobotsFileError(f"robots file {path}: cannot be read: {exc}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise RobotsFileError(f"robots file {path}: not TOML: {exc}") from exc
    try:
        robots = RobotsFile.model_validate(data).robot
    except ValidationError as exc:
        raise RobotsFileError(f"robots file {path}: {_first_error(exc)}") from exc
    seen: dict[str, int] = {}
    addresses: dict[tuple[object, ...], str] = {}
    for index, robot in enumerate(robots):
        where = f"robots file {path}: robot[{index}]"
        if robot.name in reserved:
            raise RobotsFileError(
                f"{where}.name: {robot.name!r} is a shipped backend's name; choose another"
            )
        if robot.name in seen:
            first = seen[robot.name]
            raise RobotsFileError(f"{where}.name: {robot.name!r} is robot[{first}]'s name too")
        seen[robot.name] = index
        address = robot.address()
        if address in addresses:
            raise RobotsFileError(
                f"{where}: {robot.name!r} has the address of {addresses[address]!r} "
                f"({', '.join(map(str, address[1:]))})"
            )
        addresses[address] = robot.name
    return robots


def _first_error(exc: ValidationError) -> str:
    error = exc.errors()[0]
    loc = "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in error["loc"]).lstrip(".")
    message = error["msg"].removeprefix("Value error, ")
    return f"{loc}: {message}" if loc else message


def named_entry(kind: BackendEntry, robot: NamedRobot) -> BackendEntry:
    """The backend entry of `robot`: its kind's, with the robot's settings in every spec."""

    def build(spec: BackendSpec) -> Robot:
        named = dataclasses.replace(spec, settings=robot.apply(spec.settings), robot=robot.name)
        return kind.factory(named)

    return dataclasses.replace(
        kind,
        name=robot.name,
        kind=kind.name,
        factory=build,
        description=robot.description or f"{kind.description}: {robot.name}",
        settings_for=robot.apply,
    )
