"""The emulator answers like an X-series servo, checked with ROBOTIS' dynamixel_sdk as an independent client."""

import time

import dynamixel_sdk as sdk
import pytest

from armbt.core import ManualClock
from armbt.drivers.control_table import (
    ERR_ACCESS,
    ERR_DATA_LIMIT,
    ERR_DATA_RANGE,
    GOAL_POSITION,
    HARDWARE_ERROR_STATUS,
    MAX_POSITION_LIMIT,
    MODEL_NUMBER,
    OPERATING_MODE,
    PRESENT_POSITION,
    PROFILE_VELOCITY,
    STATUS_RETURN_LEVEL,
    TORQUE_ENABLE,
)
from armbt.drivers.dynamixel_emulator import HEADER, Emulator, build_packet


@pytest.fixture
def bus(emu, patient_bus):
    port, ph = sdk.PortHandler(emu.port), sdk.PacketHandler(2.0)
    assert port.openPort() and port.setBaudRate(1_000_000)
    yield port, ph
    port.closePort()


def write(bus, dxl_id, addr, value, size):
    port, ph = bus
    fn = {1: ph.write1ByteTxRx, 2: ph.write2ByteTxRx, 4: ph.write4ByteTxRx}[size]
    return fn(port, dxl_id, addr, value)


def test_read_only_and_out_of_range_writes_are_refused(bus, emu):
    for addr, size in [(MODEL_NUMBER, 2), (PRESENT_POSITION, 4), (HARDWARE_ERROR_STATUS, 1)]:
        assert write(bus, 1, addr, 7, size) == (sdk.COMM_SUCCESS, ERR_ACCESS)
    assert emu.servos[1].get(MODEL_NUMBER, 2) == 1060
    assert write(bus, 1, OPERATING_MODE, 99, 1) == (sdk.COMM_SUCCESS, ERR_DATA_RANGE)
    assert emu.servos[1].table[OPERATING_MODE] == 3
    write(bus, 1, MAX_POSITION_LIMIT, 3000, 4)
    write(bus, 1, TORQUE_ENABLE, 1, 1)
    assert write(bus, 1, GOAL_POSITION, 3100, 4) == (sdk.COMM_SUCCESS, ERR_DATA_LIMIT)
    assert write(bus, 1, MAX_POSITION_LIMIT, 4095, 4) == (sdk.COMM_SUCCESS, ERR_ACCESS)  # EEPROM, torque on


def test_status_return_level(bus, emu):
    port, ph = bus
    write(bus, 2, STATUS_RETURN_LEVEL, 1, 1)  # answered: the write happened before the level changed
    assert emu.servos[2].table[STATUS_RETURN_LEVEL] == 1
    assert write(bus, 2, PROFILE_VELOCITY, 100, 4)[0] == sdk.COMM_RX_TIMEOUT  # level 1: writes get no reply
    assert emu.servos[2].get(PROFILE_VELOCITY, 4) == 100  # but are done
    assert ph.read4ByteTxRx(port, 2, PROFILE_VELOCITY)[1:] == (sdk.COMM_SUCCESS, 0)
    emu.servos[2].put(STATUS_RETURN_LEVEL, 1, 0)
    assert ph.read4ByteTxRx(port, 2, PROFILE_VELOCITY)[1] == sdk.COMM_RX_TIMEOUT  # level 0: pings only
    assert ph.ping(port, 2)[1] == sdk.COMM_SUCCESS


def test_bulk_read_and_write(bus, emu):
    port, ph = bus
    w = sdk.GroupBulkWrite(port, ph)
    assert w.addParam(1, PROFILE_VELOCITY, 4, [200, 0, 0, 0]) and w.addParam(4, OPERATING_MODE, 1, [16])
    assert w.txPacket() == sdk.COMM_SUCCESS
    r = sdk.GroupBulkRead(port, ph)
    assert r.addParam(1, PROFILE_VELOCITY, 4) and r.addParam(4, OPERATING_MODE, 1)
    assert r.txRxPacket() == sdk.COMM_SUCCESS
    assert r.getData(1, PROFILE_VELOCITY, 4) == 200 and r.getData(4, OPERATING_MODE, 1) == 16


@pytest.mark.parametrize("junk", [
    HEADER + bytes([1, 2, 0]) + b"\x01\x02",  # length 2: no room for an instruction
    HEADER + bytes([1, 0x00, 0x40]),  # a length no servo buffers
    build_packet(1, bytes([0x02, 132, 0, 4, 0]))[:9],  # a packet cut short
])
def test_bad_framing_costs_one_packet_not_the_bus(bus, emu, junk):
    port, ph = bus
    port.ser.write(junk)
    end = time.monotonic() + 10
    while not (emu.stats["bad_length"] or emu.stats["partial_timeout"]):
        assert time.monotonic() < end, "the emulator never gave up on the junk"
        time.sleep(0.005)
    assert ph.ping(port, 3)[1] == sdk.COMM_SUCCESS
    assert emu.servos  # the serve thread is alive and answering
    assert ph.read4ByteTxRx(port, 1, PRESENT_POSITION)[:2] == (2048, sdk.COMM_SUCCESS)


def test_a_limp_arm_falls_and_a_torqued_one_holds():
    rest = {2: 1000.0, 4: 3000.0}
    clock = ManualClock()  # no time passes before servo 4 is torqued, however late the test's thread runs
    with Emulator(gravity=rest, clock=clock.now) as emu:
        emu.servos[4].put(TORQUE_ENABLE, 1, 1)
        for _ in range(1000):  # 10 s of the emulator's time: the fall from 2048 takes 0.7 s
            if emu.present(2) <= 1001:
                break
            clock.advance(0.01)
            time.sleep(0.002)
        assert emu.present(2) <= 1001, "the limp shoulder did not fall"
        with emu.lock:  # both read at one instant: the emulator's thread moves the falling shaft between reads
            assert emu.servos[3].position == 4096 - emu.servos[2].position  # the shadow is on the same shaft
        assert emu.present(4) == 2048
