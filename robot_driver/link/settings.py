"""The settings every robot's link has: its process, its socket, the heartbeat and the stance.

A robot's own settings (`Go1Settings`, `Go2Settings`) extend `LinkSettings` with where the robot
is and what the link streams; the server nests them into its pydantic-settings tree
(`VLMPC_GO1__HEARTBEAT_TIMEOUT=0.1`, ...). Nothing here opens a socket.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class LinkSettings(BaseModel):
    """The link process's times and where it listens."""

    model_config = ConfigDict(extra="forbid")

    #: connect() fails when no valid state arrives within this time.
    connect_timeout: float = Field(default=2.0, gt=0)
    #: Motion stops when the newest robot state is older than this (link gone, robot off).
    #: 0.3 s is 150 states at 500 Hz, and 18 cm of walking at the paper's fastest 0.6 m/s.
    state_timeout: float = Field(default=0.3, gt=0)
    #: The link process commands zero velocity when the service's heartbeat (sent with every
    #: command and at 50 Hz between) is older than this: the service died, hung or its event
    #: loop stalled. A command stamped longer ago than this is refused as stale.
    heartbeat_timeout: float = Field(default=0.1, gt=0)
    #: After a lost heartbeat the robot stands still at zero velocity for this long, then the
    #: link lowers it (stands it down) and drops the lost controller.
    stance_after: float = Field(default=2.0, ge=0)
    #: A link process that lost its controller exits after this long without a new one (its
    #: stream stops; a lowered robot stays down). 0: wait for ever.
    link_exit_after: float = Field(default=60.0, ge=0)
    #: A link process this service started exits this long after its controller let go in
    #: order (the next episode within this time reuses it; meanwhile it streams stand-still).
    link_linger: float = Field(default=5.0, ge=0)
    #: The link's Unix socket; default one per robot address under the temp folder (so two
    #: services aiming at one robot meet at one link, which serves only one of them).
    link_socket: str | None = None
    #: Start a link process when none serves the robot (off: only attach to a running one).
    link_spawn: bool = True
    #: How long starting a link process (interpreter, imports, socket) may take.
    link_start_timeout: float = Field(default=15.0, gt=0)
    #: SCHED_FIFO priority of the link's sender thread when the OS allows it (0: normal).
    link_rt_priority: int = Field(default=10, ge=0, le=99)

    def link_name(self) -> str:
        """This robot's name among link sockets (`go1-192.168.123.161-8082`)."""
        return "link"
