"""The Dynamixel X-series control table (Protocol 2.0), once, for the rx200 driver and the emulator.

Names are the vendor's (ROBOTIS e-Manual, XL430-W250 / XM430-W350), as constants in capitals: the
address of ``Goal Position`` is ``GOAL_POSITION``. :data:`REGISTERS` adds each register's size, whether
it lives in EEPROM (writable only with torque off), whether it may be written at all and its range,
which the emulator enforces as a servo does (access error, data range error). Both models share every
register listed here except ``Current Limit`` (XM only) and address 126, which is ``Present Current``
on the XM and ``Present Load`` on the XL.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Register:
    name: str  # the vendor's name
    addr: int
    size: int  # bytes
    eeprom: bool  # written only with torque off
    writable: bool
    lo: int | None = None  # accepted range of a written value (None: any)
    hi: int | None = None


REGISTERS: dict[str, Register] = {r.name: r for r in [
    Register("Model Number", 0, 2, True, False),
    Register("Firmware Version", 6, 1, True, False),
    Register("ID", 7, 1, True, True, 0, 252),
    Register("Baud Rate", 8, 1, True, True, 0, 7),
    Register("Return Delay Time", 9, 1, True, True, 0, 254),
    Register("Drive Mode", 10, 1, True, True, 0, 13),
    Register("Operating Mode", 11, 1, True, True, 0, 16),
    Register("Secondary ID", 12, 1, True, True, 0, 255),
    Register("Protocol Type", 13, 1, True, True, 1, 2),
    Register("Homing Offset", 20, 4, True, True, -1044479, 1044479),
    Register("Moving Threshold", 24, 4, True, True, 0, 1023),
    Register("Temperature Limit", 31, 1, True, True, 0, 100),
    Register("Max Voltage Limit", 32, 2, True, True, 60, 140),
    Register("Min Voltage Limit", 34, 2, True, True, 60, 140),
    Register("PWM Limit", 36, 2, True, True, 0, 885),
    Register("Current Limit", 38, 2, True, True, 0, 1193),
    Register("Velocity Limit", 44, 4, True, True, 0, 1023),
    Register("Max Position Limit", 48, 4, True, True, 0, 4095),
    Register("Min Position Limit", 52, 4, True, True, 0, 4095),
    Register("Shutdown", 63, 1, True, True, 0, 255),
    Register("Torque Enable", 64, 1, False, True, 0, 1),
    Register("LED", 65, 1, False, True, 0, 1),
    Register("Status Return Level", 68, 1, False, True, 0, 2),
    Register("Registered Instruction", 69, 1, False, False),
    Register("Hardware Error Status", 70, 1, False, False),
    Register("Velocity I Gain", 76, 2, False, True, 0, 16383),
    Register("Velocity P Gain", 78, 2, False, True, 0, 16383),
    Register("Position D Gain", 80, 2, False, True, 0, 16383),
    Register("Position I Gain", 82, 2, False, True, 0, 16383),
    Register("Position P Gain", 84, 2, False, True, 0, 16383),
    Register("Goal PWM", 100, 2, False, True, -885, 885),
    Register("Goal Current", 102, 2, False, True, -1193, 1193),
    Register("Goal Velocity", 104, 4, False, True, -1023, 1023),
    Register("Profile Acceleration", 108, 4, False, True, 0, 32767),
    Register("Profile Velocity", 112, 4, False, True, 0, 32767),
    Register("Goal Position", 116, 4, False, True, -1048575, 1048575),
    Register("Realtime Tick", 120, 2, False, False),
    Register("Moving", 122, 1, False, False),
    Register("Moving Status", 123, 1, False, False),
    Register("Present PWM", 124, 2, False, False),
    Register("Present Current", 126, 2, False, False),
    Register("Present Velocity", 128, 4, False, False),
    Register("Present Position", 132, 4, False, False),
    Register("Velocity Trajectory", 136, 4, False, False),
    Register("Position Trajectory", 140, 4, False, False),
    Register("Present Input Voltage", 144, 2, False, False),
    Register("Present Temperature", 146, 1, False, False),
]}

MODEL_NUMBER = REGISTERS["Model Number"].addr
FIRMWARE_VERSION = REGISTERS["Firmware Version"].addr
ID = REGISTERS["ID"].addr
BAUD_RATE = REGISTERS["Baud Rate"].addr
RETURN_DELAY_TIME = REGISTERS["Return Delay Time"].addr
DRIVE_MODE = REGISTERS["Drive Mode"].addr
OPERATING_MODE = REGISTERS["Operating Mode"].addr
SECONDARY_ID = REGISTERS["Secondary ID"].addr
PROTOCOL_TYPE = REGISTERS["Protocol Type"].addr
MOVING_THRESHOLD = REGISTERS["Moving Threshold"].addr
TEMPERATURE_LIMIT = REGISTERS["Temperature Limit"].addr
PWM_LIMIT = REGISTERS["PWM Limit"].addr
VELOCITY_LIMIT = REGISTERS["Velocity Limit"].addr
MAX_POSITION_LIMIT = REGISTERS["Max Position Limit"].addr
MIN_POSITION_LIMIT = REGISTERS["Min Position Limit"].addr
SHUTDOWN = REGISTERS["Shutdown"].addr
TORQUE_ENABLE = REGISTERS["Torque Enable"].addr
LED = REGISTERS["LED"].addr
STATUS_RETURN_LEVEL = REGISTERS["Status Return Level"].addr
HARDWARE_ERROR_STATUS = REGISTERS["Hardware Error Status"].addr
GOAL_PWM = REGISTERS["Goal PWM"].addr
GOAL_CURRENT = REGISTERS["Goal Current"].addr
GOAL_VELOCITY = REGISTERS["Goal Velocity"].addr
PROFILE_ACCELERATION = REGISTERS["Profile Acceleration"].addr
PROFILE_VELOCITY = REGISTERS["Profile Velocity"].addr
GOAL_POSITION = REGISTERS["Goal Position"].addr
REALTIME_TICK = REGISTERS["Realtime Tick"].addr
MOVING = REGISTERS["Moving"].addr
MOVING_STATUS = REGISTERS["Moving Status"].addr
PRESENT_PWM = REGISTERS["Present PWM"].addr
PRESENT_CURRENT = REGISTERS["Present Current"].addr
PRESENT_VELOCITY = REGISTERS["Present Velocity"].addr
PRESENT_POSITION = REGISTERS["Present Position"].addr
PRESENT_INPUT_VOLTAGE = REGISTERS["Present Input Voltage"].addr
PRESENT_TEMPERATURE = REGISTERS["Present Temperature"].addr
EEPROM_END = TORQUE_ENABLE  # every address below is EEPROM
TABLE_SIZE = 256

# values
MODE_POSITION, MODE_PWM = 3, 16  # Operating Mode
DRIVE_REVERSE, DRIVE_TIME_BASED = 0x01, 0x04  # Drive Mode bits
MODELS = {"XL430-W250": 1060, "XM430-W350": 1020, "XM430-W210": 1030, "XL330-M288": 1200}
MODEL_NAMES = {v: k for k, v in MODELS.items()}
#: rpm at 12 V with no load (ROBOTIS e-Manual): the fastest a shaft can turn, at full PWM
NO_LOAD_RPM = {"XL430-W250": 61.0, "XM430-W350": 46.0}
#: Hardware Error Status bit -> name
HARDWARE_ERROR_BITS = {0: "input voltage error", 2: "overheating", 3: "motor encoder error",
                       4: "electrical shock", 5: "overload"}
#: status packet error field (low 7 bits) -> name; bit 7 (0x80) is the alert flag
PACKET_ERRORS = {1: "result fail", 2: "instruction error", 3: "CRC error", 4: "data range error",
                 5: "data length error", 6: "data limit error", 7: "access error"}
ERR_RESULT_FAIL, ERR_INSTRUCTION, ERR_CRC, ERR_DATA_RANGE, ERR_DATA_LENGTH, ERR_DATA_LIMIT, ERR_ACCESS = range(1, 8)
ALERT = 0x80


def register_at(addr: int) -> Register | None:
    """The register starting at ``addr`` (None inside one or in a gap)."""
    for r in REGISTERS.values():
        if r.addr == addr:
            return r
    return None
