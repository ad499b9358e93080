"""Settings for the Go1 driver: addresses, stream rate, watchdog times and command limits.

The limits table itself (`Go1Limits`) is shared with the sim: `robot_driver/limits.py`.

Plain pydantic models: the server nests `Go1Settings` into its pydantic-settings tree
(`VLMPC_GO1__NETWORK=wifi`, ...). Nothing here opens a socket.
"""

from __future__ import annotations

import enum

from pydantic import Field

from robot_driver.limits import Go1Limits
from robot_driver.link.settings import LinkSettings

#: The robot's high-level controller on the wired network (robot's own Ethernet switch).
WIRED_HOST = "192.168.123.161"
#: The same controller seen through the robot's Wi-Fi access point.
WIFI_HOST = "192.168.12.1"
HIGH_LEVEL_PORT = 8082
#: Local port of Unitree's examples and the paper's code; 0 picks a free one.
DEFAULT_LOCAL_PORT = 8080
#: The course emulator's head camera stream (TCP; unrelated to the UDP ports above).
EMULATOR_CAMERA_PORT = 8090
#: Its head image size: the sim's default (a D435 gives 640x480, at about 4x the render cost).
EMULATOR_HEAD_SIZE = (320, 240)


class Network(enum.StrEnum):
    """How this machine reaches the robot; picks the default robot address."""

    WIRED = "wired"
    WIFI = "wifi"


class Go1Settings(LinkSettings):
    """Where the robot is and how the driver talks to it (the link's own times: LinkSettings)."""

    network: Network = Network.WIRED
    #: Overrides the network's default robot address (the emulator: 127.0.0.1).
    robot_host: str | None = None
    robot_port: int = Field(default=HIGH_LEVEL_PORT, ge=1, le=65535)
    local_host: str = "0.0.0.0"
    local_port: int = Field(default=DEFAULT_LOCAL_PORT, ge=0, le=65535)
    #: Command stream rate. Unitree's examples send every 2 ms; the paper's code every 30 ms.
    rate_hz: float = Field(default=500.0, ge=10.0, le=1000.0)
    #: An open-ended `drive()` stops when the caller has not fed it for this long.
    feed_timeout: float = Field(default=0.3, gt=0)
    limits: Go1Limits = Field(default_factory=Go1Limits)

    def link_name(self) -> str:
        host, port = self.robot_address()
        return f"go1-{host}-{port}"

    def robot_address(self) -> tuple[str, int]:
        """(host, port) of the robot's high-level controller."""
        if self.robot_host is not None:
            return self.robot_host, self.robot_port
        host = WIRED_HOST if self.network is Network.WIRED else WIFI_HOST
        return host, self.robot_port
