"""Dynamixel Protocol 2.0 packets: CRC-16, byte stuffing, instruction and status packets.

The wire format (ROBOTIS e-Manual, "Protocol 2.0")::

    FF FF FD 00 | ID | LEN_L LEN_H | INST | [ERR] PARAMS... | CRC_L CRC_H

``LEN`` counts the bytes after itself (instruction, error, parameters, CRC) *after* byte
stuffing; the CRC-16 (polynomial 0x8005, initial 0, no reflection) covers every byte from the
header to the last stuffed parameter. Wherever ``FF FF FD`` appears in the instruction, error
or parameter bytes, the sender puts an extra ``FD`` after it so that a receiver never takes
data for a header. All multi-byte values are little-endian.

The runner talks to the bus through ``dynamixel_sdk``; this module is the device side the
emulator speaks, and the byte counts the bus budget is computed from.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

HEADER = b"\xff\xff\xfd\x00"
BROADCAST_ID = 0xFE
# Header (4), ID, LEN_L, LEN_H: the bytes before the instruction.
PREAMBLE_BYTES = 7
CRC_BYTES = 2
# Longest packet the parser accepts; the SDK's own buffers are 1 KiB.
MAX_PACKET_BYTES = 1024
BITS_PER_BYTE = 10  # on the wire: 8 data bits, a start and a stop bit


class Instruction(IntEnum):
    """The instructions of Protocol 2.0 that the emulator and the runner use."""

    PING = 0x01
    READ = 0x02
    WRITE = 0x03
    STATUS = 0x55
    SYNC_READ = 0x82
    SYNC_WRITE = 0x83


class StatusError(IntEnum):
    """The error number in a status packet's ERR byte (bits 0-6)."""

    NONE = 0
    RESULT_FAIL = 1
    INSTRUCTION = 2
    CRC = 3
    DATA_RANGE = 4
    DATA_LENGTH = 5
    DATA_LIMIT = 6
    ACCESS = 7


# ERR bit 7: the device has a hardware error; its Hardware Error Status says which.
ALERT_BIT = 0x80


def _crc_table() -> list[int]:
    table = []
    for byte in range(256):
        crc = byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x8005) if crc & 0x8000 else (crc << 1)
        table.append(crc & 0xFFFF)
    return table


_CRC_TABLE = _crc_table()


def crc16(data: bytes, crc: int = 0) -> int:
    """CRC-16/BUYPASS of ``data`` (polynomial 0x8005), continuing from ``crc``."""
    for byte in data:
        crc = ((crc << 8) ^ _CRC_TABLE[((crc >> 8) ^ byte) & 0xFF]) & 0xFFFF
    return crc


def stuff(body: bytes) -> bytes:
    """``body`` with an ``FD`` added after every ``FF FF FD`` in it (triples of the input)."""
    out = bytearray()
    for i, byte in enumerate(body):
        out.append(byte)
        if byte == 0xFD and i >= 2 and body[i - 2] == 0xFF and body[i - 1] == 0xFF:
            out.append(0xFD)
    return bytes(out)


def unstuff(body: bytes) -> bytes:
    """Undo :func:`stuff`: drop the ``FD`` that follows each ``FF FF FD``.

    Raises:
        PacketError: a triple without its stuffing ``FD`` (a header inside a body).
    """
    out = bytearray()
    i = 0
    while i < len(body):
        byte = body[i]
        out.append(byte)
        if byte == 0xFD and i >= 2 and body[i - 2] == 0xFF and body[i - 1] == 0xFF:
            if i + 1 >= len(body) or body[i + 1] != 0xFD:
                raise PacketError("FF FF FD in a packet body without its stuffing FD")
            i += 1  # the stuffing byte; the scan goes on after it, so it starts no triple
        i += 1
    return bytes(out)


class PacketError(ValueError):
    """A packet that cannot be decoded (bad CRC, bad length, bad stuffing)."""


@dataclass(frozen=True)
class Packet:
    """A decoded packet.

    Attributes:
        device_id: the ID byte (``BROADCAST_ID`` for broadcasts).
        instruction: the instruction byte (``Instruction.STATUS`` for a reply).
        params: the parameters after unstuffing (for a status packet, after the ERR byte).
        error: a status packet's ERR byte; 0 for instruction packets.
    """

    device_id: int
    instruction: int
    params: bytes
    error: int = 0


def _frame(device_id: int, body: bytes) -> bytes:
    stuffed = stuff(body)
    length = len(stuffed) + CRC_BYTES
    head = HEADER + bytes([device_id, length & 0xFF, length >> 8])
    packet = head + stuffed
    crc = crc16(packet)
    return packet + bytes([crc & 0xFF, crc >> 8])


def encode_instruction(device_id: int, instruction: int, params: bytes = b"") -> bytes:
    """An instruction packet to ``device_id`` with ``params`` (stuffed, CRC appended)."""
    return _frame(device_id, bytes([instruction]) + bytes(params))


def encode_status(device_id: int, error: int = 0, params: bytes = b"") -> bytes:
    """A status packet from ``device_id``: ERR byte ``error`` then ``params``."""
    return _frame(device_id, bytes([Instruction.STATUS, error]) + bytes(params))


def status_bytes(n_params: int) -> int:
    """Bytes on the wire of a status packet with ``n_params`` parameters (none stuffed)."""
    return PREAMBLE_BYTES + 2 + n_params + CRC_BYTES


def instruction_bytes(n_params: int) -> int:
    """Bytes on the wire of an instruction packet with ``n_params`` parameters."""
    return PREAMBLE_BYTES + 1 + n_params + CRC_BYTES


class PacketReader:
    """Splits a byte stream into packets, resynchronising on the next header after garbage.

    Feed it bytes as they arrive; :meth:`packets` yields each whole packet, or a
    :class:`PacketError` in its place for one whose CRC or stuffing is wrong (the receiver of
    Protocol 2.0 drops such a packet without answering).
    """

    def __init__(self) -> None:
        self._buf = bytearray()

    def feed(self, data: bytes) -> list[Packet | PacketError]:
        """Add ``data``; return the packets (or errors) it completes, oldest first."""
        self._buf += data
        out: list[Packet | PacketError] = []
        while True:
            start = self._find_header()
            if start < 0:
                # Keep a tail that may be the start of a header.
                keep = 3 if len(self._buf) >= 3 else len(self._buf)
                del self._buf[: len(self._buf) - keep]
                return out
            del self._buf[:start]
            if len(self._buf) < PREAMBLE_BYTES:
                return out
            length = self._buf[5] | (self._buf[6] << 8)
            if length < 3 or PREAMBLE_BYTES + length > MAX_PACKET_BYTES:
                del self._buf[:1]
                out.append(PacketError(f"impossible length {length}"))
                continue
            total = PREAMBLE_BYTES + length
            if len(self._buf) < total:
                return out
            raw = bytes(self._buf[:total])
            del self._buf[:total]
            try:
                out.append(decode(raw))
            except PacketError as err:
                out.append(err)

    def _find_header(self) -> int:
        i = self._buf.find(HEADER)
        return i


def decode(raw: bytes) -> Packet:
    """One whole packet (header to CRC) as a :class:`Packet`.

    Raises:
        PacketError: wrong header, length, CRC or stuffing.
    """
    if raw[:4] != HEADER or len(raw) < PREAMBLE_BYTES + 3:
        raise PacketError("not a Protocol 2.0 packet")
    length = raw[5] | (raw[6] << 8)
    if len(raw) != PREAMBLE_BYTES + length:
        raise PacketError(f"length field {length} but {len(raw) - PREAMBLE_BYTES} bytes follow")
    crc = raw[-2] | (raw[-1] << 8)
    if crc16(raw[:-2]) != crc:
        raise PacketError(f"CRC mismatch from ID {raw[4]}")
    body = unstuff(raw[PREAMBLE_BYTES:-2])
    instruction = body[0]
    if instruction == Instruction.STATUS:
        if len(body) < 2:
            raise PacketError("status packet without an ERR byte")
        return Packet(raw[4], instruction, bytes(body[2:]), body[1])
    return Packet(raw[4], instruction, bytes(body[1:]))
