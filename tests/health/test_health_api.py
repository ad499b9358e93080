"""Robot health against the course emulator on loopback: pre-flight, in-trial stops, API and
metrics. Every byte goes over UDP (HighCmd/HighState) and HTTP (MJPEG), as with a real Go1."""

from __future__ import annotations

import asyncio
import json
import math
from pathlib import Path
from typing import Any

from prometheus_client.parser import text_string_to_metric_families
from websockets.exceptions import ConnectionClosed

from robot_driver.go1.codec import Mode
from robot_driver.go1.emulated_health import EmulatedHealth
from robot_driver.go1.emulator import FaultInjection
from server.events import EpisodeStateEvent, RobotAlertEvent, Subscription
from tests.go1.conftest import LOADED_BOX_TIMEOUT
from tests.health.conftest import rig
from tests.server.harness import TOKEN, next_event
from tests.server.wsclient import connect


def emulator_report(reports: list[dict[str, Any]]) -> dict[str, Any]:
    (report,) = [r for r in reports if r["name"] == "emulator"]
    return report


async def next_alert(events: Subscription, check: str, within: float = 20) -> RobotAlertEvent:
    """The next guard alert of `check` (a loaded box may add a passing `link` alert)."""
    async with asyncio.timeout(within):
        while True:
            alert = await next_event(events, RobotAlertEvent, within)
            if alert.check == check:
                return alert


def checks(report: dict[str, Any]) -> dict[str, str]:
    return {c["name"]: c["status"] for c in report["checks"]}


async def test_low_battery_and_no_depth_refuse_the_start_naming_each_check(
    tmp_path: Path,
) -> None:
    async with rig(tmp_path, EmulatedHealth(battery_soc=20)) as (course, live):
        response = await live.client.post(
            "/api/episodes", json={"backend": "emulator", "method": "offline"}, headers=live.auth
        )
        assert response.status_code == 409, response.text
        body = response.json()
        failed = {c["name"]: c for c in body["failed_checks"]}
        assert set(failed) == {"battery", "depth"}
        assert "20 %" in failed["battery"]["message"] and "30 %" in failed["battery"]["message"]
        assert "battery" in body["detail"] and "depth" in body["detail"]
        # nothing was created, and the robot was never told to move
        listed = (await live.client.get("/api/episodes")).json()["episodes"]
        assert listed == []
        assert all(
            c.cmd.mode != Mode.WALK or c.cmd.velocity == (0.0, 0.0) for c in course.emulator.history
        )
        # the same reasons on the robot panel's API, for the method the operator picked
        reports = (
            await live.client.get("/api/robots", params={"method": "offline"}, headers=live.auth)
        ).json()
        report = emulator_report(reports)
        assert checks(report)["battery"] == "fail" and checks(report)["depth"] == "fail"
        assert checks(report)["link"] == "ok" and checks(report)["level"] == "ok"
        assert not report["ready"] and len(report["blockers"]) == 2
        metrics = (await live.client.get("/metrics")).text
        assert 'vlmpc_preflight_refusals_total{backend="emulator",check="battery"} 1.0' in metrics


async def test_a_battery_drained_mid_trial_stops_it_with_that_reason(tmp_path: Path) -> None:
    # 40 % passes the pre-flight (30 %); once it walks it loses 30 %/s: under 15 % in < 1 s
    emulated = EmulatedHealth(battery_soc=40, drain_pct_per_min=1800)
    async with rig(tmp_path, emulated) as (course, live):
        events = live.app_state().bus.subscribe()
        episode = await live.create(backend="emulator")
        alert = await next_alert(events, "battery")
        assert alert.episode_id == episode["id"]
        assert alert.action == "stop"
        ended = await live.wait_ended(episode["id"])
        assert ended["state"] == "stopped"
        assert "battery" in ended["end_reason"] and "stop threshold 15 %" in ended["end_reason"]
        last = course.emulator.last_command
        assert last is not None and last.cmd.velocity == (0.0, 0.0) and last.cmd.yaw_speed == 0
        assert last.cmd.mode != Mode.DAMPING, "a low battery stops, it does not drop the robot"
        assert emulated.soc(asyncio.get_running_loop().time()) < 40


async def test_an_emulated_fall_estops_the_trial(tmp_path: Path) -> None:
    async with rig(tmp_path, EmulatedHealth(fall_after_s=0.5)) as (course, live):
        async with connect(live.ws_url + "/ws/robots") as ws:
            first = json.loads(await ws.recv())
            assert first["type"] == "robots"
            damping = asyncio.create_task(
                course.emulator.wait_for_command(lambda c: c.mode == Mode.DAMPING, within=20)
            )
            events = live.app_state().bus.subscribe()
            episode = await live.create(backend="emulator")
            alert = await next_alert(events, "level")
            assert alert.action == "estop"
            await damping
            state = await next_event(events, EpisodeStateEvent, within=10)
            while state.state == "running":
                state = await next_event(events, EpisodeStateEvent, within=10)
            assert state.state == "stopped" and "fall: roll +80°" in (state.reason or "")
            # the robot channel told its watchers too
            async with asyncio.timeout(10):
                while True:
                    message = json.loads(await ws.recv())
                    if message["type"] == "robot_alert" and message["check"] == "level":
                        break
            assert message["check"] == "level" and message["episode_id"] == episode["id"]
        ended = await live.wait_ended(episode["id"])
        assert "fall" in ended["end_reason"] and "e-stop" in ended["end_reason"]
        # the robot lies there, damped: the next start is refused, naming both
        again = await live.client.post(
            "/api/episodes", json={"backend": "emulator"}, headers=live.auth
        )
        assert again.status_code == 409, again.text
        assert {"level", "estop"} <= {c["name"] for c in again.json()["failed_checks"]}


async def test_a_silent_link_is_an_alert_then_fails_the_trial_as_before(tmp_path: Path) -> None:
    async with rig(tmp_path, EmulatedHealth()) as (course, live):
        events = live.app_state().bus.subscribe()
        episode = await live.create(backend="emulator")
        await course.emulator.wait_for_command(lambda c: c.velocity[0] > 0, within=20)
        course.emulator.faults = FaultInjection(drop_rate=1.0)  # the robot goes silent
        alert = await next_alert(events, "link")
        assert alert.action == "watchdog"
        assert "link degrading" in alert.message and f"{LOADED_BOX_TIMEOUT:g} s" in alert.message
        ended = await live.wait_ended(episode["id"])
        assert ended["state"] == "failed" and "state silent" in ended["end_reason"]


def gauges(text: str) -> dict[tuple[str, str], float]:
    out: dict[tuple[str, str], float] = {}
    for family in text_string_to_metric_families(text):
        for sample in family.samples:
            if sample.labels.get("backend") == "emulator" and "check" not in sample.labels:
                out[(sample.name, "emulator")] = sample.value
    return out


async def test_api_and_metrics_report_the_same_figures(tmp_path: Path) -> None:
    async with rig(tmp_path, EmulatedHealth(battery_soc=77)) as (course, live):
        # without the token nothing connects to an idle robot: it is reported, not probed
        idle = emulator_report((await live.client.get("/api/robots")).json())
        assert idle["source"] == "idle" and idle["link"] is None and not idle["ready"]
        assert course.emulator.peer is None, "nothing has talked to the robot"
        # the first sample opens the probe: rates count from then, so wait for a full window
        deadline = asyncio.get_running_loop().time() + 15
        while True:
            reply = await live.client.get("/api/robots", headers=live.auth)
            report = emulator_report(reply.json())
            metrics = gauges((await live.client.get("/metrics")).text)
            same = metrics[("vlmpc_robot_health_sample", "emulator")] == report["sample"]
            steady = report["link"]["command_rate_hz"] > 100 and report["camera"]["fps"] > 0
            if same and steady:  # a full rate window on the link, frames on the camera
                break
            assert asyncio.get_running_loop().time() < deadline, "never one steady sample"
        link, camera = report["link"], report["camera"]
        assert report["source"] == "probe" and report["status"] in ("ok", "warn")
        assert link["battery_soc"] == 77 and link["link_up"]
        assert link["battery_voltage"] == 8 * round(3300 + 900 * 0.77) / 1000
        assert link["roll_deg"] == 0.0 and link["mode_name"] is not None
        assert camera["connected"] and camera["depth"] is False
        assert (camera["width"], camera["height"]) == (320, 240)
        expected = {
            "link_up": 1.0,
            "command_rate_hz": link["command_rate_hz"],
            "state_rate_hz": link["state_rate_hz"],
            "state_age_seconds": link["state_age"],
            "battery_percent": 77.0,
            "battery_volts": link["battery_voltage"],
            "roll_degrees": link["roll_deg"],
            "pitch_degrees": link["pitch_deg"],
            "mode": link["mode"],
            "camera_connected": 1.0,
            "camera_fps": camera["fps"],
            "camera_frame_age_seconds": camera["frame_age"],
            "camera_depth": 0.0,
        }
        for key, value in expected.items():
            got = metrics[(f"vlmpc_robot_{key}", "emulator")]
            assert math.isclose(got, float(value), rel_tol=1e-9), (key, got, value)
        # real rates (the emulator shares this loop: under load its 500 Hz falls well short)
        assert link["state_rate_hz"] > 0

        # a trial takes the robot over: the probe lets go, the panel reads the trial's robot
        episode = await live.create(backend="emulator")
        monitor = live.app_state().manager.health
        assert not monitor._probes
        report = emulator_report(await monitor.current())
        assert report["source"] == "episode" and report["episode_id"] == episode["id"]
        assert report["link"]["battery_soc"] == 77
        await live.control(episode["id"], "stop")


async def test_the_robot_channel_probes_only_after_auth(tmp_path: Path) -> None:
    async with rig(tmp_path, EmulatedHealth(battery_soc=64)) as (course, live):
        url = live.ws_url + "/ws/robots?probe=emulator&method=random"
        async with connect(url) as ws:
            first = json.loads(await ws.recv())
            assert emulator_report(first["robots"])["source"] == "idle"
            await ws.send(json.dumps({"type": "auth", "token": "wrong"}))
            async with asyncio.timeout(10):
                while True:
                    try:
                        await ws.recv()
                    except ConnectionClosed:
                        break
            assert ws.close_code == 4401
        assert course.emulator.peer is None
        async with connect(url) as ws:
            await ws.send(json.dumps({"type": "auth", "token": TOKEN}))
            async with asyncio.timeout(20):
                while True:
                    message = json.loads(await ws.recv())
                    if message["type"] != "robots":
                        assert message == {"type": "ack", "command": "auth"}
                        continue
                    report = emulator_report(message["robots"])
                    if report["source"] == "probe":
                        break
        assert checks(report)["battery"] == "ok" and report["link"]["battery_soc"] == 64
        assert checks(report)["depth"] == "warn"  # colour only, and random needs no depth
        assert report["ready"] and report["blockers"] == []
