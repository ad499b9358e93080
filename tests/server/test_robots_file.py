"""The robots file: named robots become backend entries with their own connection and camera;
a mistake is refused with the file and the field named."""

from __future__ import annotations

from pathlib import Path

import pytest

from server.backends import default_backends
from server.backends.robots_file import RobotsFileError, load_robots
from server.settings import Settings
from tests.server.harness import TOKEN, Lab, live_server, make_settings

LAB = """
[[robot]]
name = "go1-lab"
kind = "go1"
host = "192.168.123.161"
port = 8082
camera = "http://127.0.0.1:8093"

[[robot]]
name = "emu-a"
kind = "emulator"
port = 18082
camera = "http://127.0.0.1:18090/stream.mjpg"
depth = false

[[robot]]
name = "go2-lab"
kind = "go2"
interface = "enp3s0"

[[robot]]
name = "go2-emu"
kind = "go2-emulator"
domain = 61
referee = "http://127.0.0.1:18091/referee"
"""


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "robots.toml"
    path.write_text(text, "utf-8")
    return path


def test_each_named_robot_is_an_entry_of_its_kind_with_its_own_settings(tmp_path: Path) -> None:
    settings = Settings(data_dir=tmp_path, robots_file=write(tmp_path, LAB))
    registry = default_backends(settings)
    shipped = ["sim", "go1", "emulator", "go2", "go2-emulator"]
    assert registry.names() == [*shipped, "go1-lab", "emu-a", "go2-lab", "go2-emu"]
    kinds = {e.name: e.kind for e in registry.entries()}
    assert kinds["go1-lab"] == "go1" and kinds["emu-a"] == "emulator" and kinds["sim"] == "sim"
    assert all(e.physical for e in registry.entries() if e.name != "sim")
    assert registry.get("go2-emu").skill_table == "go2"

    lab = registry.get("go1-lab").settings_for(settings)
    assert lab.go1.robot_address() == ("192.168.123.161", 8082)
    assert (lab.camera.kind, lab.camera.source) == ("rgbd", "http://127.0.0.1:8093")
    assert lab.go1.local_port == 0 and lab.go1.link_socket is None
    emu = registry.get("emu-a").settings_for(settings)
    assert emu.go1.robot_address() == ("127.0.0.1", 18082)
    assert emu.camera.emulator_url == "http://127.0.0.1:18090/stream.mjpg"
    assert not emu.camera.emulator_depth
    assert registry.get("go2-lab").settings_for(settings).go2.interface == "enp3s0"
    go2emu = registry.get("go2-emu").settings_for(settings).go2_emulator
    assert (go2emu.domain, go2emu.referee_url) == (61, "http://127.0.0.1:18091/referee")
    # the shipped robots keep the settings as they are
    assert registry.get("go1").settings_for(settings) is settings
    assert settings.go1.robot_port == 8082 and settings.camera.kind == "realsense"


def test_the_default_file_is_read_from_the_data_folder_when_it_is_there(tmp_path: Path) -> None:
    assert Settings(data_dir=tmp_path).resolved_robots_file is None
    write(tmp_path, LAB)
    assert "emu-a" in default_backends(Settings(data_dir=tmp_path)).names()


@pytest.mark.parametrize(
    ("text", "named"),
    [
        ('[[robot]]\nname = "Go1 A"\nkind = "go1"\nhost = "h"', "robot[0].name"),
        ('[[robot]]\nname = "a"\nkind = "go3"', "robot[0].kind"),
        ('[[robot]]\nname = "a"\nkind = "go1"\nhost = "h"\nport = 70000', "robot[0].port"),
        ('[[robot]]\nname = "a"\nkind = "go1"\nhost = "h"\ninterface = "eth1"', "'interface'"),
        ('[[robot]]\nname = "a"\nkind = "go2"', "needs 'interface'"),
        ('[[robot]]\nname = "a"\nkind = "emulator"\nport = 9\ncamera = "u"\ncolour = 1', "colour"),
        ('[[robot]]\nname = "go1"\nkind = "go1"\nhost = "h"', "shipped backend's name"),
        ('[[robot]]\nname = "a"\nkind = "go1"\nhost = "h"\n' * 2, "robot[1].name"),
        (
            '[[robot]]\nname = "a"\nkind = "go1"\nhost = "h"\n'
            '[[robot]]\nname = "b"\nkind = "go1"\nhost = "h"\n',
            "has the address of 'a'",
        ),
        ("[[robot]\n", "not TOML"),
        ('[robots]\nname = "a"', "robots"),
    ],
)
def test_a_mistake_names_the_file_and_the_field(tmp_path: Path, text: str, named: str) -> None:
    path = write(tmp_path, text)
    with pytest.raises(RobotsFileError) as caught:
        load_robots(path, reserved=frozenset({"go1", "sim"}))
    assert str(path) in str(caught.value) and named in str(caught.value)


def test_a_robots_file_that_is_set_must_exist(tmp_path: Path) -> None:
    settings = Settings(data_dir=tmp_path, robots_file=tmp_path / "missing.toml")
    with pytest.raises(RobotsFileError, match="cannot be read"):
        default_backends(settings)


async def test_the_api_takes_a_robot_by_name_and_backend_as_its_alias(tmp_path: Path) -> None:
    settings = make_settings(tmp_path).model_copy(update={"robots_file": write(tmp_path, LAB)})
    async with live_server(settings, Lab()) as server:
        robots = (await server.client.get("/api/robots")).json()
        names = [r["name"] for r in robots]
        assert {"go1-lab", "emu-a", "go2-lab", "go2-emu"} <= set(names)
        assert next(r for r in robots if r["name"] == "emu-a")["backend"] == "emulator"
        listed = (await server.client.get("/api/backends")).json()
        assert {b["name"]: b["kind"] for b in listed}["go2-lab"] == "go2"
        created = await server.create(robot="fake", budget_s=1)
        assert (created["robot"], created["backend"]) == ("fake", "fake")
        both = await server.client.post(
            "/api/episodes", json={"robot": "fake", "backend": "sim"}, headers=server.auth
        )
        assert both.status_code == 422 and "differ" in both.text
        unknown = await server.client.post(
            "/api/episodes", json={"robot": "go1-nope"}, headers=server.auth
        )
        assert unknown.status_code == 422 and "go1-nope" in unknown.text
        await server.wait_ended(created["id"])
        by_robot = await server.client.get("/api/episodes", params={"robot": "fake"})
        assert [e["id"] for e in by_robot.json()["episodes"]] == [created["id"]]


def test_serve_refuses_an_invalid_robots_file_with_the_reason(tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from server.cli.main import app

    path = write(tmp_path, '[[robot]]\nname = "a"\nkind = "go2"\n')
    result = CliRunner().invoke(
        app,
        ["serve", "--data-dir", str(tmp_path), "--robots", str(path)],
        env={"VLMPC_TOKEN": TOKEN},
    )
    assert result.exit_code == 2
    assert "needs 'interface'" in result.output
