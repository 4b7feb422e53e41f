"""The control tables of every device on the hand's bus: the XM430 motors and our boards.

One home for every address: the emulator's devices hold these tables, the real backend reads
and writes by these names, and ``docs/hardware.md`` documents the boards' tables from them
(tests/test_bus_tables.py checks that the page and this module agree).

Our boards copy the layout of a Dynamixel's common fields (model number at 0, firmware at 6,
ID at 7, baud rate at 8, return delay at 9, hardware error status at 70), so that the SDK's
ping, the runner's model check and the hardware-error alert work the same for every device.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum


class Access(str, Enum):
    """Who may write a field."""

    R = "R"  # read only (the device updates it)
    RW = "RW"  # read and write
    RW_EEPROM = "RW (EEPROM)"  # writable only while torque is off, kept across power cycles


@dataclass(frozen=True)
class Field:
    """One entry of a control table.

    Attributes:
        name: what the field is, as code and docs call it.
        address: its first byte.
        size: bytes, little-endian.
        access: who may write it.
        reset: value at power-on.
        unit: what one count means.
        timing: when the device updates it (for read-only fields).
    """

    name: str
    address: int
    size: int
    access: Access
    reset: int
    unit: str
    timing: str = ""


@dataclass(frozen=True)
class ControlTable:
    """A device type's fields and model number."""

    device: str
    model_number: int
    fields: tuple[Field, ...]

    def __getitem__(self, name: str) -> Field:
        for f in self.fields:
            if f.name == name:
                return f
        raise KeyError(f"{self.device} has no field {name!r}")

    @property
    def size(self) -> int:
        """Bytes of memory the table spans (its last field's end)."""
        return max(f.address + f.size for f in self.fields)


def _common(model_number: int, default_id: int) -> tuple[Field, ...]:
    return (
        Field("model_number", 0, 2, Access.R, model_number, "-"),
        Field("firmware_version", 6, 1, Access.R, 1, "-"),
        Field("id", 7, 1, Access.RW_EEPROM, default_id, "-"),
        Field("baud_rate", 8, 1, Access.RW_EEPROM, 3, "Dynamixel code: 1 = 57600, 3 = 1 Mbps"),
        Field("return_delay_time", 9, 1, Access.RW_EEPROM, 250, "2 us"),
    )


TICKS_PER_REV = 4096
XM430_MODEL_NUMBER = 1020
# XM430's Operating Mode values used here: 3 is position control within one turn.
OPERATING_MODE_POSITION = 3
# XM430 Hardware Error Status bits (e-Manual): which fault shut the motor down.
HARDWARE_ERROR_BITS = {
    0: "input voltage",
    2: "overheating",
    3: "motor encoder",
    4: "electrical shock",
    5: "overload",
}

XM430 = ControlTable(
    "XM430-W350-R",
    XM430_MODEL_NUMBER,
    (
        Field("model_number", 0, 2, Access.R, XM430_MODEL_NUMBER, "-"),
        Field("firmware_version", 6, 1, Access.R, 48, "-"),
        Field("id", 7, 1, Access.RW_EEPROM, 1, "-"),
        Field("baud_rate", 8, 1, Access.RW_EEPROM, 1, "Dynamixel code: 1 = 57600, 3 = 1 Mbps"),
        Field("return_delay_time", 9, 1, Access.RW_EEPROM, 250, "2 us"),
        Field("operating_mode", 11, 1, Access.RW_EEPROM, 3, "3 = position control"),
        Field("torque_enable", 64, 1, Access.RW, 0, "0 off, 1 on"),
        Field("hardware_error_status", 70, 1, Access.R, 0, "bit field", "on a fault"),
        Field("profile_velocity", 112, 4, Access.RW, 0, "0.229 rev/min (0 = fastest)"),
        Field("goal_position", 116, 4, Access.RW, 0, "1/4096 rev"),
        Field("present_position", 132, 4, Access.R, 0, "1/4096 rev", "continuously"),
    ),
)
PROFILE_VELOCITY_UNIT_RAD_S = 0.229 * 2 * 3.141592653589793 / 60.0

FINGERTIP_MODEL_NUMBER = 0x5401
ENCODER_MODEL_NUMBER = 0x5402
BRAKE_MODEL_NUMBER = 0x5403
TOF_PER_BOARD = 4
N_ENCODERS = 6
N_BRAKES = 6
# Sequence counters count new samples and wrap at 2^16.
SEQUENCE_MODULO = 1 << 16

FINGERTIP = ControlTable(
    "fingertip board",
    FINGERTIP_MODEL_NUMBER,
    _common(FINGERTIP_MODEL_NUMBER, 11)
    + (
        Field("hardware_error_status", 70, 1, Access.R, 0, "bit 0: a module failed to start"),
        Field("sequence", 120, 2, Access.R, 0, "samples", "+1 when all 4 ranges are new (30 Hz)"),
    )
    + tuple(
        Field(f"range_{k}", 122 + k, 1, Access.R, 255, "mm (255: nothing in range)", "30 Hz")
        for k in range(TOF_PER_BOARD)
    )
    + (Field("module_status", 126, 1, Access.R, 0, "bit k: module k failed its last range"),),
)
FINGERTIP_STATE = ("sequence", 120, 7)  # sequence, 4 ranges, module status: one read

ENCODER = ControlTable(
    "encoder board",
    ENCODER_MODEL_NUMBER,
    _common(ENCODER_MODEL_NUMBER, 21)
    + (
        Field("hardware_error_status", 70, 1, Access.R, 0, "bit 0: an encoder lost its magnet"),
        Field("sequence", 120, 2, Access.R, 0, "samples", "+1 when all 6 angles are new (30 Hz)"),
    )
    + tuple(
        Field(f"angle_{k}", 122 + 2 * k, 2, Access.R, 0, "1/4096 rev (12 bit)", "30 Hz")
        for k in range(N_ENCODERS)
    ),
)
ENCODER_STATE = ("sequence", 120, 14)

BRAKE = ControlTable(
    "brake driver",
    BRAKE_MODEL_NUMBER,
    _common(BRAKE_MODEL_NUMBER, 31)
    + (
        Field("brakes", 64, 1, Access.RW, 0, "bit j: joint j's brake engaged"),
        Field("hardware_error_status", 70, 1, Access.R, 0, "bit 0: high-voltage supply fault"),
    ),
)

TABLES = (XM430, FINGERTIP, ENCODER, BRAKE)


def markdown(table: ControlTable) -> str:
    """The table as the Markdown rows of docs/hardware.md (tests check the page has them)."""
    lines = [
        "| address | size | name | access | reset | unit | updated |",
        "|---|---|---|---|---|---|---|",
    ]
    for f in table.fields:
        lines.append(
            f"| {f.address} | {f.size} | {f.name} | {f.access.value} | {f.reset} | {f.unit} "
            f"| {f.timing} |"
        )
    return "\n".join(lines)
