"""The bus budget of one sensor tick: every packet's bytes, return delays and USB latency.

One tick of ``backend=real`` (proxexp/world/real.py) is, in order:

1. SYNC_WRITE Goal Position to both motors (no reply);
2. WRITE the brake byte to the brake driver, and its status packet;
3. SYNC_READ Present Position of both motors, one status packet each;
4. SYNC_READ the fingertip boards' state (sequence, 4 ranges, module status);
5. READ the encoder board's state (sequence, 6 angles).

The same list is what bench/bus.py times through the emulator and docs/hardware.md tabulates.
"""

from __future__ import annotations

from dataclasses import dataclass

from proxexp.bus.protocol import BITS_PER_BYTE, instruction_bytes, status_bytes
from proxexp.bus.tables import ENCODER_STATE, FINGERTIP_STATE, XM430
from proxexp.config import RealBackendConfig

# Sync read/write parameters: address (2) and length (2) before the per-device part.
ADDRESS_AND_LENGTH = 4


@dataclass(frozen=True)
class PacketCost:
    """One packet of a tick: who sends it and how many bytes it has."""

    what: str
    bytes: int
    replies: int  # status packets that follow it on the bus (each after a return delay)


def tick_packets(cfg: RealBackendConfig) -> list[PacketCost]:
    """The packets of one tick, instruction and status packets separately."""
    n_motors = len(cfg.ids.motors)
    n_tips = len(cfg.ids.fingertips)
    goal = XM430["goal_position"].size
    present = XM430["present_position"].size
    tip_len = FINGERTIP_STATE[2]
    enc_len = ENCODER_STATE[2]
    return [
        PacketCost(
            "SYNC_WRITE goal position",
            instruction_bytes(ADDRESS_AND_LENGTH + n_motors * (1 + goal)),
            0,
        ),
        PacketCost("WRITE brakes", instruction_bytes(2 + 1), 1),
        PacketCost("  status of the brake driver", status_bytes(0), 0),
        PacketCost(
            "SYNC_READ present position", instruction_bytes(ADDRESS_AND_LENGTH + n_motors), n_motors
        ),
        PacketCost("  status of each motor", n_motors * status_bytes(present), 0),
        PacketCost(
            "SYNC_READ fingertip state", instruction_bytes(ADDRESS_AND_LENGTH + n_tips), n_tips
        ),
        PacketCost("  status of each fingertip board", n_tips * status_bytes(tip_len), 0),
        PacketCost("READ encoder state", instruction_bytes(2 + 2), 1),
        PacketCost("  status of the encoder board", status_bytes(enc_len), 0),
    ]


@dataclass(frozen=True)
class Budget:
    """Time of one tick on the bus [s], and what it is made of."""

    bytes: int
    replies: int
    wire_s: float
    delays_s: float
    usb_s: float

    @property
    def total_s(self) -> float:
        return self.wire_s + self.delays_s + self.usb_s


def tick_budget(cfg: RealBackendConfig) -> Budget:
    """The bus time of one tick at ``cfg.baud_rate`` with ``cfg.return_delay_us``."""
    packets = tick_packets(cfg)
    n_bytes = sum(p.bytes for p in packets)
    replies = sum(p.replies for p in packets)
    transactions = sum(1 for p in packets if p.replies)
    return Budget(
        bytes=n_bytes,
        replies=replies,
        wire_s=n_bytes * BITS_PER_BYTE / cfg.baud_rate,
        delays_s=replies * cfg.return_delay_us * 1e-6,
        usb_s=transactions * cfg.usb_latency_ms * 1e-3,
    )
