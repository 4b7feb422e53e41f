"""docs/hardware.md, the control tables in code and the bus budget agree."""

from pathlib import Path

import pytest
from cli_fixtures import compose_config

from proxexp.bus.budget import tick_budget, tick_packets
from proxexp.bus.protocol import BROADCAST_ID, Instruction, encode_instruction, encode_status
from proxexp.bus.tables import BRAKE, ENCODER, FINGERTIP, XM430, markdown
from proxexp.config import RealBackendConfig
from proxexp.validation import validate

DOC = (Path(__file__).resolve().parents[1] / "docs" / "hardware.md").read_text()


@pytest.mark.parametrize("table", [FINGERTIP, ENCODER, BRAKE, XM430], ids=lambda t: t.device)
def test_the_hardware_page_holds_every_row_of_every_table(table):
    for row in markdown(table).splitlines()[2:]:
        assert row in DOC, f"{table.device}: {row}"


def test_the_budget_counts_the_bytes_the_packets_really_have():
    cfg = RealBackendConfig()
    packets = {p.what.strip(): p.bytes for p in tick_packets(cfg)}
    goals = bytes([116, 0, 4, 0]) + 2 * bytes(5)
    assert packets["SYNC_WRITE goal position"] == len(
        encode_instruction(BROADCAST_ID, Instruction.SYNC_WRITE, goals)
    )
    read = bytes([120, 0, 7, 0, 11, 12])
    assert packets["SYNC_READ fingertip state"] == len(
        encode_instruction(BROADCAST_ID, Instruction.SYNC_READ, read)
    )
    assert packets["status of each fingertip board"] == 2 * len(encode_status(11, 0, bytes(7)))
    assert packets["status of the encoder board"] == len(encode_status(21, 0, bytes(14)))
    budget = tick_budget(cfg)
    assert (budget.bytes, budget.replies) == (185, 6)
    assert f"**{budget.total_s * 1e3:.2f} ms**" in DOC


def test_the_default_baud_rate_passes_and_the_factory_one_is_refused():
    validate(compose_config("hand=lab", "backend=real"))
    slow = compose_config("hand=lab", "backend=real", "backend.baud_rate=57600")
    with pytest.raises(ValueError, match="backend.baud_rate: one tick needs 36.2 ms"):
        validate(slow)
