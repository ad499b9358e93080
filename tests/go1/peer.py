"""Unitree's compiled binding as a test peer on loopback, and field converters for it.

The binding prints "UDP Initialized" on the C stdout; that is its own logging, not ours.
"""

from __future__ import annotations

import socket
from typing import Any

from unitree_legged_sdk import robot_interface as sdk

from robot_driver.go1.codec import HighCmd, HighState

HIGHLEVEL = 0xEE


def binding_udp(target_port: int) -> Any:
    """A high-level binding UDP that sends from an ephemeral port to 127.0.0.1:target_port."""
    return sdk.UDP(HIGHLEVEL, 0, "127.0.0.1", target_port)


def new_cmd(udp: Any) -> Any:
    cmd = sdk.HighCmd()
    udp.InitCmdData(cmd)
    return cmd


def fill_binding_cmd(cmd: Any, ours: HighCmd) -> None:
    """Write our HighCmd's fields into a binding HighCmd."""
    cmd.mode = ours.mode
    cmd.gaitType = ours.gait_type
    cmd.speedLevel = ours.speed_level
    cmd.footRaiseHeight = ours.foot_raise_height
    cmd.bodyHeight = ours.body_height
    cmd.position = list(ours.position)
    cmd.euler = list(ours.euler)
    cmd.velocity = list(ours.velocity)
    cmd.yawSpeed = ours.yaw_speed
    cmd.bms.off = ours.bms[0]
    cmd.bms.reserve = list(ours.bms[1:])
    for i, led in enumerate(cmd.led):
        led.r, led.g, led.b = ours.led[3 * i : 3 * i + 3]
    cmd.wirelessRemote = list(ours.wireless_remote)
    cmd.SN = list(ours.sn)
    cmd.version = list(ours.version)
    cmd.bandWidth = ours.band_width
    cmd.reserve = ours.reserve


def binding_state_fields(st: Any) -> dict[str, Any]:
    """A binding HighState as a dict keyed like our HighState (nested values as tuples)."""
    imu = st.imu
    bms = st.bms
    return {
        "imu": (
            tuple(imu.quaternion),
            tuple(imu.gyroscope),
            tuple(imu.accelerometer),
            tuple(imu.rpy),
            imu.temperature,
        ),
        "motors": tuple(
            (
                m.mode,
                m.q,
                m.dq,
                m.ddq,
                m.tauEst,
                m.q_raw,
                m.dq_raw,
                m.ddq_raw,
                m.temperature,
                *m.reserve,
            )
            for m in st.motorState
        ),
        "bms": (
            bms.version_h,
            bms.version_l,
            bms.bms_status,
            bms.SOC,
            bms.current,
            bms.cycle,
            tuple(bms.BQ_NTC),
            tuple(bms.MCU_NTC),
            tuple(bms.cell_vol),
        ),
        "foot_force": tuple(st.footForce),
        "foot_force_est": tuple(st.footForceEst),
        "mode": st.mode,
        "progress": st.progress,
        "gait_type": st.gaitType,
        "foot_raise_height": st.footRaiseHeight,
        "position": tuple(st.position),
        "body_height": st.bodyHeight,
        "velocity": tuple(st.velocity),
        "yaw_speed": st.yawSpeed,
        "range_obstacle": tuple(st.rangeObstacle),
        "foot_position_to_body": tuple(c for p in st.footPosition2Body for c in (p.x, p.y, p.z)),
        "foot_speed_to_body": tuple(c for p in st.footSpeed2Body for c in (p.x, p.y, p.z)),
        "wireless_remote": bytes(st.wirelessRemote),
        "level_flag": st.levelFlag,
        "sn": tuple(st.SN),
        "version": tuple(st.version),
        "band_width": st.bandWidth,
        "reserve": st.reserve,
    }


def our_state_fields(state: HighState) -> dict[str, Any]:
    """Our HighState in the same shape as `binding_state_fields`."""
    imu = state.imu
    bms = state.bms
    return {
        "imu": (imu.quaternion, imu.gyroscope, imu.accelerometer, imu.rpy, imu.temperature),
        "motors": tuple(
            (
                m.mode,
                m.q,
                m.dq,
                m.ddq,
                m.tau_est,
                m.q_raw,
                m.dq_raw,
                m.ddq_raw,
                m.temperature,
                *m.reserve,
            )
            for m in state.motors
        ),
        "bms": (
            bms.version_h,
            bms.version_l,
            bms.status,
            bms.soc,
            bms.current_ma,
            bms.cycle,
            bms.bq_ntc,
            bms.mcu_ntc,
            bms.cell_mv,
        ),
        "foot_force": state.foot_force,
        "foot_force_est": state.foot_force_est,
        "mode": state.mode,
        "progress": state.progress,
        "gait_type": state.gait_type,
        "foot_raise_height": state.foot_raise_height,
        "position": state.position,
        "body_height": state.body_height,
        "velocity": state.velocity,
        "yaw_speed": state.yaw_speed,
        "range_obstacle": state.range_obstacle,
        "foot_position_to_body": state.foot_position_to_body,
        "foot_speed_to_body": state.foot_speed_to_body,
        "wireless_remote": state.wireless_remote,
        "level_flag": state.level_flag,
        "sn": state.sn,
        "version": state.version,
        "band_width": state.band_width,
        "reserve": state.reserve,
    }


def loopback_socket(timeout: float = 2.0) -> socket.socket:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(timeout)
    return sock
