"""The in-trial guard: a running trial is stopped when the battery runs low or the robot falls.

Every `guard_period_s` it reads the episode's robot (no I/O: the link keeps the newest state):
- battery under `battery_stop_pct` → stop (the robot stands still) and the episode ends with
  that reason;
- roll or pitch beyond `fall_deg` → e-stop (damping) and the episode ends with that reason;
- the newest state older than half the driver's `state_timeout` → an alert only: at the full
  timeout the driver's watchdog stops the robot and fails the skill, as it always has.
Each is a `robot_alert` event on the episode's WebSocket and on the robot channel.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any

from robot_driver.link.robot import LinkedRobot
from server.events import EventBus, RobotAlertEvent
from server.health.reading import read
from server.health.settings import HealthSettings
from server.runner.episode import EpisodeRunner

log = logging.getLogger(__name__)

#: A state older than this fraction of the driver's state timeout is reported (once per
#: episode of staleness) before the watchdog trips at the full timeout.
LINK_WARN_FRACTION = 0.5


class TrialGuard:
    def __init__(
        self,
        runner: EpisodeRunner,
        robot: LinkedRobot,
        settings: HealthSettings,
        bus: EventBus,
        on_alert: Callable[[dict[str, Any]], None],
    ) -> None:
        self.runner = runner
        self.robot = robot
        self.settings = settings
        self.bus = bus
        self.on_alert = on_alert
        self._link_alerted = False

    async def run(self) -> None:
        """Watch until the episode ends or the guard has stopped it."""
        while not self.runner.done:
            if await self.check_once():
                return
            await self.runner.wait_done(self.settings.guard_period_s)

    async def check_once(self) -> bool:
        """One look; True when it stopped the trial."""
        reading = read(self.robot)
        fig = reading.figures
        if fig is None or not self.robot.driver.connected:
            return False
        s = self.settings
        if fig.battery_soc is not None and fig.battery_soc < s.battery_stop_pct:
            reason = (
                f"battery {fig.battery_soc} % is under the stop threshold "
                f"{s.battery_stop_pct:g} %; robot stopped"
            )
            await self._end("battery", "stop", reason, estop=False)
            return True
        if fig.roll_deg is not None and fig.pitch_deg is not None:
            tilt = max(abs(fig.roll_deg), abs(fig.pitch_deg))
            if tilt > s.fall_deg:
                reason = (
                    f"fall: roll {fig.roll_deg:+.0f}°, pitch {fig.pitch_deg:+.0f}° beyond "
                    f"{s.fall_deg:g}°; e-stop (damping)"
                )
                await self._end("level", "estop", reason, estop=True)
                return True
        age = fig.state_age
        degraded = age is None or age > reading.state_timeout * LINK_WARN_FRACTION
        if degraded and not self._link_alerted:
            self._link_alerted = True
            shown = "no" if age is None else f"{age:.2f} s old"
            self._alert(
                "link",
                "watchdog",
                f"link degrading: robot state {shown} (the driver's watchdog stops the robot "
                f"at {reading.state_timeout:g} s)",
            )
        elif not degraded:
            self._link_alerted = False
        return False

    async def _end(self, check: str, action: str, reason: str, *, estop: bool) -> None:
        log.warning("episode %s: %s", self.runner.id, reason)
        self._alert(check, action, reason)
        await self.runner.stop(estop=estop, reason=reason)

    def _alert(self, check: str, action: str, message: str) -> None:
        event = RobotAlertEvent(
            episode_id=self.runner.id,
            backend=self.runner.config.robot_name,
            check=check,
            action=action,
            message=message,
        )
        self.bus.publish(event)
        self.on_alert(event.model_dump(mode="json"))
