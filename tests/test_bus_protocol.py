"""Protocol 2.0 packets against the examples of the ROBOTIS e-Manual (Protocol 2.0 page)."""

import pytest

from proxexp.bus.protocol import (
    BROADCAST_ID,
    Instruction,
    Packet,
    PacketError,
    PacketReader,
    crc16,
    decode,
    encode_instruction,
    encode_status,
    stuff,
    unstuff,
)


def hexbytes(text: str) -> bytes:
    return bytes.fromhex(text)


# (what, packet) pairs printed in the e-Manual's "Instruction Details".
MANUAL_PACKETS = [
    ("ping ID 1", "FF FF FD 00 01 03 00 01 19 4E"),
    ("ping reply XM430-W210", "FF FF FD 00 01 07 00 55 00 06 04 26 65 5D"),
    ("read 132, 4 bytes", "FF FF FD 00 01 07 00 02 84 00 04 00 1D 15"),
    ("read reply 166", "FF FF FD 00 01 08 00 55 00 A6 00 00 00 8C C0"),
    ("write goal 512", "FF FF FD 00 01 09 00 03 74 00 00 02 00 00 CA 89"),
    ("write status", "FF FF FD 00 01 04 00 55 00 A1 0C"),
    ("sync read", "FF FF FD 00 FE 09 00 82 84 00 04 00 01 02 CE FA"),
    ("sync read reply ID 2", "FF FF FD 00 02 08 00 55 00 1F 08 00 00 BA BE"),
    ("sync write", "FF FF FD 00 FE 11 00 83 74 00 04 00 01 96 00 00 00 02 AA 00 00 00 82 87"),
]


@pytest.mark.parametrize("what,packet", MANUAL_PACKETS)
def test_crc_of_every_manual_packet_is_its_last_two_bytes(what, packet):
    raw = hexbytes(packet)
    assert crc16(raw[:-2]) == raw[-2] | (raw[-1] << 8), what


def test_instruction_packets_encode_to_the_manual_bytes():
    assert encode_instruction(1, Instruction.PING) == hexbytes(MANUAL_PACKETS[0][1])
    assert encode_instruction(1, Instruction.READ, bytes([0x84, 0, 4, 0])) == hexbytes(
        MANUAL_PACKETS[2][1]
    )
    write = bytes([0x74, 0x00]) + (512).to_bytes(4, "little")
    assert encode_instruction(1, Instruction.WRITE, write) == hexbytes(MANUAL_PACKETS[4][1])
    sync_read = bytes([0x84, 0, 4, 0, 1, 2])
    assert encode_instruction(BROADCAST_ID, Instruction.SYNC_READ, sync_read) == hexbytes(
        MANUAL_PACKETS[6][1]
    )
    sync_write = bytes([0x74, 0, 4, 0, 1]) + (150).to_bytes(4, "little")
    sync_write += bytes([2]) + (170).to_bytes(4, "little")
    assert encode_instruction(BROADCAST_ID, Instruction.SYNC_WRITE, sync_write) == hexbytes(
        MANUAL_PACKETS[8][1]
    )


def test_status_packets_encode_and_decode_to_the_manual_bytes():
    assert encode_status(1, 0, bytes([0x06, 0x04, 0x26])) == hexbytes(MANUAL_PACKETS[1][1])
    assert encode_status(1, 0, (166).to_bytes(4, "little")) == hexbytes(MANUAL_PACKETS[3][1])
    assert encode_status(1) == hexbytes(MANUAL_PACKETS[5][1])
    reply = decode(hexbytes(MANUAL_PACKETS[7][1]))
    assert reply == Packet(2, Instruction.STATUS, (2079).to_bytes(4, "little"), 0)
    ping = decode(hexbytes(MANUAL_PACKETS[1][1]))
    assert int.from_bytes(ping.params[:2], "little") == 1030


@pytest.mark.parametrize(
    "plain,stuffed",
    [
        ("10 00 FF FF FD 22", "10 00 FF FF FD FD 22"),
        ("10 00 FF FF FD", "10 00 FF FF FD FD"),
        ("FF FF FD FF FF FD", "FF FF FD FD FF FF FD FD"),
        ("FF FF FD FD", "FF FF FD FD FD"),
        ("FF FF FF FD", "FF FF FF FD FD"),
        ("FF FD FF FF 00 FD", "FF FD FF FF 00 FD"),
    ],
)
def test_byte_stuffing_both_ways(plain, stuffed):
    assert stuff(hexbytes(plain)) == hexbytes(stuffed)
    assert unstuff(hexbytes(stuffed)) == hexbytes(plain)


def test_a_stuffed_packet_round_trips_and_counts_the_stuffing_in_its_length():
    params = bytes([0x7A, 0x00, 0xFF, 0xFF, 0xFD, 0x01])
    raw = encode_instruction(3, Instruction.WRITE, params)
    assert raw[5] == 1 + len(params) + 1 + 2  # instruction + params + stuffing FD + CRC
    assert decode(raw) == Packet(3, Instruction.WRITE, params)


def test_a_triple_without_its_stuffing_is_refused():
    with pytest.raises(PacketError, match="stuffing"):
        unstuff(hexbytes("55 00 FF FF FD 01"))


def test_reader_skips_garbage_splits_packets_and_reports_a_bad_crc():
    good = hexbytes(MANUAL_PACKETS[0][1])
    bad = bytearray(hexbytes(MANUAL_PACKETS[2][1]))
    bad[-1] ^= 0x01
    reader = PacketReader()
    stream = b"\x00\xff\x12" + good + bytes(bad) + good
    out = []
    for i in range(0, len(stream), 5):  # bytes arrive in pieces
        out += reader.feed(stream[i : i + 5])
    assert isinstance(out[0], Packet) and out[0].instruction == Instruction.PING
    assert isinstance(out[1], PacketError) and "CRC" in str(out[1])
    assert isinstance(out[2], Packet) and len(out) == 3
