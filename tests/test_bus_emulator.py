"""The emulated bus answers the real dynamixel_sdk as the devices would."""

import time

import dynamixel_sdk as sdk
import pytest
from bus_fixtures import emulated_bus

from proxexp.bus.tables import BRAKE_MODEL_NUMBER, FINGERTIP_MODEL_NUMBER, XM430_MODEL_NUMBER
from proxexp.world.emulated_bus import Fault, FaultKind


def wait_for(condition, timeout_s: float = 3.0) -> bool:
    """Poll ``condition`` until it holds or ``timeout_s`` passes (a loaded machine is slow)."""
    deadline = time.perf_counter() + timeout_s
    while time.perf_counter() < deadline:
        if condition():
            return True
        time.sleep(0.01)
    return False


@pytest.fixture
def bus():
    with emulated_bus() as emu:
        port = sdk.PortHandler(emu.port)
        assert port.openPort() and port.setBaudRate(1_000_000)
        yield emu, port, sdk.PacketHandler(2.0)
        port.closePort()


def test_ping_answers_each_device_with_its_model_number_and_nothing_for_a_missing_id(bus):
    _, port, ph = bus
    assert ph.ping(port, 1) == (XM430_MODEL_NUMBER, sdk.COMM_SUCCESS, 0)
    assert ph.ping(port, 12) == (FINGERTIP_MODEL_NUMBER, sdk.COMM_SUCCESS, 0)
    assert ph.ping(port, 31) == (BRAKE_MODEL_NUMBER, sdk.COMM_SUCCESS, 0)
    assert ph.ping(port, 99)[1] == sdk.COMM_RX_TIMEOUT


def test_read_and_write_go_to_the_control_table(bus):
    emu, port, ph = bus
    assert ph.write4ByteTxRx(port, 2, 112, 17) == (sdk.COMM_SUCCESS, 0)
    assert ph.read4ByteTxRx(port, 2, 112) == (17, sdk.COMM_SUCCESS, 0)
    assert emu.devices[2].get("profile_velocity") == 17
    # Read-only fields refuse a write with the Access error (7).
    assert ph.write1ByteTxRx(port, 1, 70, 1) == (sdk.COMM_SUCCESS, 7)


def test_eeprom_is_locked_while_torque_is_on(bus):
    _, port, ph = bus
    assert ph.write1ByteTxRx(port, 1, 11, 3) == (sdk.COMM_SUCCESS, 0)
    assert ph.write1ByteTxRx(port, 1, 64, 1) == (sdk.COMM_SUCCESS, 0)
    assert ph.write1ByteTxRx(port, 1, 11, 3) == (sdk.COMM_SUCCESS, 7)


def test_sync_write_sets_both_goals_and_sync_read_returns_both_boards(bus):
    emu, port, ph = bus
    write = sdk.GroupSyncWrite(port, ph, 116, 4)
    write.addParam(1, list((500).to_bytes(4, "little")))
    write.addParam(2, list((700).to_bytes(4, "little")))
    assert write.txPacket() == sdk.COMM_SUCCESS
    # No status packet to wait for: the emulator's registers show when it arrived.
    assert wait_for(lambda: [emu.devices[i].get("goal_position") for i in (1, 2)] == [500, 700])
    read = sdk.GroupSyncRead(port, ph, 120, 7)
    assert read.addParam(11) and read.addParam(12)
    assert read.txRxPacket() == sdk.COMM_SUCCESS
    for board in (11, 12):
        assert read.getData(board, 122, 1) == emu.devices[board].get("range_0") & 0xFF
    # The plant's clock moves the boards' sequence counters at 30 Hz.
    first, t0 = read.getData(11, 120, 2), time.perf_counter()
    time.sleep(0.2)
    assert read.txRxPacket() == sdk.COMM_SUCCESS
    new_samples = (read.getData(11, 120, 2) - first) % 65536
    assert 1 <= new_samples <= 30 * (time.perf_counter() - t0) + 1


def test_torque_on_moves_the_plants_motor_toward_its_goal(bus):
    emu, port, ph = bus
    start = ph.read4ByteTxRx(port, 1, 132)[0]
    assert ph.write1ByteTxRx(port, 1, 64, 1) == (sdk.COMM_SUCCESS, 0)
    assert ph.write4ByteTxRx(port, 1, 116, start + 400)[0] == sdk.COMM_SUCCESS
    assert wait_for(lambda: ph.read4ByteTxRx(port, 1, 132)[0] > start + 100)
    assert [e["value"] for e in emu.events if e["event"] == "torque"] == [1]


@pytest.mark.parametrize(
    "fault,result",
    [
        ("drop:1:count=1", sdk.COMM_RX_TIMEOUT),
        ("silent:1", sdk.COMM_RX_TIMEOUT),
        ("crc:1:count=1", sdk.COMM_RX_CORRUPT),
        ("latency:1:count=1:ms=120", sdk.COMM_RX_TIMEOUT),
    ],
)
def test_each_fault_shows_to_the_sdk_as_a_failed_reply(fault, result):
    with emulated_bus(fault) as emu:
        port = sdk.PortHandler(emu.port)
        assert port.openPort()
        ph = sdk.PacketHandler(2.0)
        assert ph.read4ByteTxRx(port, 1, 132)[1] == result
        time.sleep(0.15)  # let a late reply arrive; the next request clears it
        expected = sdk.COMM_RX_TIMEOUT if fault.startswith("silent") else sdk.COMM_SUCCESS
        assert ph.read4ByteTxRx(port, 1, 132)[1] == expected
        assert ph.read4ByteTxRx(port, 2, 132)[1] == sdk.COMM_SUCCESS  # others unaffected
        port.closePort()


def test_garbled_replies_never_pass_as_good_ones():
    with emulated_bus("garble:11") as emu:
        port = sdk.PortHandler(emu.port)
        assert port.openPort()
        ph = sdk.PacketHandler(2.0)
        results = {ph.read1ByteTxRx(port, 11, 122)[1] for _ in range(10)}
        assert sdk.COMM_SUCCESS not in results
        port.closePort()


def test_a_hardware_error_raises_the_alert_bit_and_drops_torque():
    with emulated_bus("hardware_error:2:after=2") as emu:
        port = sdk.PortHandler(emu.port)
        assert port.openPort()
        ph = sdk.PacketHandler(2.0)
        assert ph.write1ByteTxRx(port, 2, 64, 1) == (sdk.COMM_SUCCESS, 0)
        assert ph.read1ByteTxRx(port, 2, 64) == (1, sdk.COMM_SUCCESS, 0)
        value, result, error = ph.read1ByteTxRx(port, 2, 70)
        assert (value, result, error & 0x80) == (0x20, sdk.COMM_SUCCESS, 0x80)
        assert ph.read1ByteTxRx(port, 2, 64)[0] == 0
        port.closePort()


def test_a_fault_spec_is_parsed_or_refused_with_the_allowed_kinds():
    assert Fault.parse("drop:11:after=40:count=2") == Fault(FaultKind.drop, 11, 40, 2)
    assert Fault.parse("latency:1:ms=5").ms == 5.0
    with pytest.raises(ValueError, match="unknown kind 'dorp'.*drop, crc"):
        Fault.parse("dorp:11")
    with pytest.raises(ValueError, match="unknown key 'aftr'"):
        Fault.parse("drop:11:aftr=3")
