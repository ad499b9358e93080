"""Settings for the Go2 driver: its DDS domain and interface, the Move rate, times and limits.

The link's own times (heartbeat, stance, process) are `LinkSettings`'. Plain pydantic models:
the server nests `Go2Settings` into its settings tree (`VLMPC_GO2__INTERFACE=enp3s0`, ...).
Nothing here opens a socket.
"""

from __future__ import annotations

from pydantic import Field

from robot_driver.go2.limits import Go2Limits
from robot_driver.link.settings import LinkSettings

#: The robot's DDS domain (Unitree's SDK default, `ChannelFactoryInitialize(0, iface)`).
ROBOT_DOMAIN = 0


class Go2Settings(LinkSettings):
    """Where the Go2 is (a DDS domain on one network interface) and how the link drives it."""

    #: As the Go1's (LinkSettings), a little shorter: a killed service's socket closes only
    #: when the kernel has torn the process down (measured ~95 ms for a service under load),
    #: so the heartbeat is what stops the robot within 100 ms: 4 beats at 50 Hz.
    heartbeat_timeout: float = Field(default=0.08, gt=0)
    #: DDS domain id: the robot uses 0; the emulator its own (`vlmpc go2 emulate --domain`).
    domain: int = Field(default=ROBOT_DOMAIN, ge=0, le=232)
    #: The network interface on the robot's wired network (192.168.123.0/24), `lo` for the
    #: emulator. Cyclone DDS uses only this interface.
    interface: str = Field(default="eth0", min_length=1)
    #: Move is re-sent at this rate while a skill runs (the robot holds a Move for about 1 s).
    rate_hz: float = Field(default=20.0, ge=5.0, le=200.0)
    #: How often the link's stream thread checks its deadlines and the heartbeat.
    watch_hz: float = Field(default=200.0, ge=20.0, le=1000.0)
    #: A sport call (StandUp, ...) fails with code 3104 when no reply comes in this time (the
    #: SDK client's default).
    call_timeout: float = Field(default=1.0, gt=0)
    #: After StandUp the link waits this long before BalanceStand (standing up takes ~1.5 s).
    stand_up_seconds: float = Field(default=1.5, ge=0)
    #: An open-ended `drive()` stops when the caller has not fed it for this long.
    feed_timeout: float = Field(default=0.3, gt=0)
    limits: Go2Limits = Field(default_factory=Go2Limits)

    def link_name(self) -> str:
        return f"go2-{self.domain}-{self.interface}"
