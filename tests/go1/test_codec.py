"""Codec: golden bytes against Unitree's binding on loopback, CRC, and damaged packets."""

from __future__ import annotations

import random
import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from unitree_legged_sdk import robot_interface as sdk

from robot_driver.go1.codec import (
    HIGH_CMD_SIZE,
    HIGH_STATE_SIZE,
    HighCmd,
    HighState,
    PacketError,
    PacketFault,
    decode_high_cmd,
    decode_high_state,
    encode_high_cmd,
    encode_high_state,
)
from robot_driver.go1.crc import CrcVariant, covered_length, crc32_words, crc32_words_reference
from tests.go1.peer import (
    binding_state_fields,
    binding_udp,
    fill_binding_cmd,
    loopback_socket,
    new_cmd,
    our_state_fields,
)
from tests.go1.states import random_cmd, random_state

SEED = 20240611
CASES = 40


def test_highcmd_bytes_equal_what_the_binding_sends() -> None:
    rng = random.Random(SEED)
    with loopback_socket() as sock:
        udp = binding_udp(sock.getsockname()[1])
        cmd = new_cmd(udp)
        for _ in range(CASES):
            ours = random_cmd(rng)
            fill_binding_cmd(cmd, ours)
            udp.SetSend(cmd)
            assert udp.Send() == HIGH_CMD_SIZE
            sent, _ = sock.recvfrom(4096)
            assert sent == encode_high_cmd(ours)
            decoded, info = decode_high_cmd(sent)
            assert decoded == ours
            assert info.variant is CrcVariant.PLAIN


def test_default_highcmd_equals_binding_init_cmd_data() -> None:
    with loopback_socket() as sock:
        udp = binding_udp(sock.getsockname()[1])
        udp.SetSend(new_cmd(udp))
        udp.Send()
        sent, _ = sock.recvfrom(4096)
    assert sent == encode_high_cmd(HighCmd())
    assert sent[:3] == b"\xfe\xef\xee"


@pytest.mark.parametrize(
    ("level_flag", "variant"), [(0xEE, CrcVariant.SCRAMBLED), (0x00, CrcVariant.PLAIN)]
)
def test_binding_decodes_our_highstate_field_by_field(level_flag: int, variant: CrcVariant) -> None:
    rng = random.Random(SEED + level_flag)
    with loopback_socket() as robot:
        udp = binding_udp(robot.getsockname()[1])
        udp.SetSend(new_cmd(udp))
        udp.Send()
        _, binding_addr = robot.recvfrom(4096)
        got = sdk.HighState()
        for _ in range(CASES // 4):
            ours = random_state(rng, level_flag=level_flag)
            robot.sendto(encode_high_state(ours, variant), binding_addr)
            assert udp.Recv() >= 0
            udp.GetRecv(got)
            theirs = binding_state_fields(got)
            for name, value in our_state_fields(ours).items():
                assert theirs[name] == value, name


def test_binding_rejects_the_wrong_variant_for_its_level_flag() -> None:
    """The binding's own rule (0xEE -> scrambled only): our encoder must not get it backwards."""
    with loopback_socket() as robot:
        udp = binding_udp(robot.getsockname()[1])
        udp.SetSend(new_cmd(udp))
        udp.Send()
        _, binding_addr = robot.recvfrom(4096)
        robot.sendto(encode_high_state(HighState(), CrcVariant.PLAIN), binding_addr)
        assert udp.Recv() < 0


@settings(max_examples=60, deadline=None)
@given(st.binary(max_size=1200).map(lambda b: b[: len(b) - len(b) % 4]))
def test_fast_crc_equals_unitree_bit_loop(data: bytes) -> None:
    assert crc32_words(data) == crc32_words_reference(data)


@pytest.mark.parametrize("variant", list(CrcVariant))
def test_highstate_round_trip_either_variant(variant: CrcVariant) -> None:
    state = random_state(random.Random(SEED))
    decoded, info = decode_high_state(encode_high_state(state, variant))
    assert decoded == state
    assert info.variant is variant and not info.oversized


def test_oversized_but_valid_is_accepted_and_flagged() -> None:
    state = random_state(random.Random(SEED))
    decoded, info = decode_high_state(encode_high_state(state) + b"\x00trailing")
    assert decoded == state and info.oversized


def test_fed_one_byte_at_a_time_every_prefix_is_short() -> None:
    packet = encode_high_state(random_state(random.Random(SEED)))
    for end in range(HIGH_STATE_SIZE):
        with pytest.raises(PacketError) as err:
            decode_high_state(packet[:end])
        assert err.value.fault is PacketFault.SHORT
    assert decode_high_state(packet)[0] is not None


def test_wrong_head_is_foreign() -> None:
    packet = bytearray(encode_high_state(HighState()))
    packet[1] = 0x00
    with pytest.raises(PacketError) as err:
        decode_high_state(bytes(packet))
    assert err.value.fault is PacketFault.BAD_HEAD


@settings(max_examples=80, deadline=None)
@given(st.integers(min_value=2, max_value=covered_length(HIGH_STATE_SIZE) - 1), st.integers(0, 7))
def test_any_bit_flip_in_covered_bytes_is_a_crc_error(offset: int, bit: int) -> None:
    packet = bytearray(encode_high_state(random_state(random.Random(SEED))))
    packet[offset] ^= 1 << bit
    with pytest.raises(PacketError) as err:
        decode_high_state(bytes(packet))
    assert err.value.fault is PacketFault.BAD_CRC


def test_highcmd_crc_leaves_byte_124_uncovered_like_unitree() -> None:
    packet = bytearray(encode_high_cmd(HighCmd(mode=2)))
    packet[124] ^= 0xFF
    assert decode_high_cmd(bytes(packet))[0].reserve != 0
    (stored,) = struct.unpack_from("<I", packet, HIGH_CMD_SIZE - 4)
    assert stored == crc32_words(bytes(packet[:124]))
