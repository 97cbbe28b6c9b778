"""Fixtures: an emulated RX200 bus on a real pty, and the real driver connected to it."""

import sys
import time

import pytest

from armbt.drivers.dynamixel_emulator import Emulator
from armbt.drivers.rx200 import RX200Arm


@pytest.fixture
def emu():
    with Emulator() as e:
        yield e


@pytest.fixture
def arm(emu):
    a = RX200Arm(emu.port, warn=lambda msg: None)
    yield a
    a.close()


@pytest.fixture
def packets():
    """packets(emu): every instruction packet the emulator has received so far."""
    return lambda emu: sum(v for k, v in emu.stats.items() if k not in ("corrupted", "delayed", "late_sent", "garbled"))


#: The SDK waits 2 x its USB latency timer (16 ms) + 2 ms for a reply: about 34 ms. The emulator answers
#: from a thread of the test process, so on a loaded machine a starved emulator misses that window a few
#: times in a row and a present servo reads as missing. A patient latency timer (500 ms: about 1 s per
#: attempt) leaves every reply as fast as before and only the give-up point later. Not for tests that
#: expect a timeout.
PATIENT_LATENCY_MS = 500


@pytest.fixture
def patient_bus(monkeypatch):
    """The SDK in this process waits ~1 s per attempt for a reply (see PATIENT_LATENCY_MS)."""
    import dynamixel_sdk.port_handler as port_handler

    monkeypatch.setattr(port_handler, "LATENCY_TIMER", PATIENT_LATENCY_MS)


def patient_cli_command(*args) -> list:
    """``python -m armbt ARGS`` with the patient SDK of :func:`patient_bus` in the child process."""
    code = ("import sys, dynamixel_sdk.port_handler as p; p.LATENCY_TIMER = %d; "
            "from armbt.cli import main; sys.exit(main(sys.argv[1:]))" % PATIENT_LATENCY_MS)
    return [sys.executable, "-c", code, *args]


def settled(emu, ids=range(1, 7), deadline=30.0):
    """Present positions once two reads 0.2 s apart agree to a tick (the hold's profile has run out)."""
    end = time.monotonic() + deadline
    a = [emu.present(i) for i in ids]
    while time.monotonic() < end:
        time.sleep(0.2)
        b = [emu.present(i) for i in ids]
        if max(abs(x - y) for x, y in zip(a, b)) <= 1:
            return b
        a = b
    raise AssertionError(f"the servos never came to rest: {a}")
