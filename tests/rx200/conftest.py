"""Fixtures: an emulated RX200 bus on a real pty, and the real driver connected to it."""

import pytest
from rx200_helpers import PATIENT_LATENCY_MS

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




@pytest.fixture
def patient_bus(monkeypatch):
    """The SDK in this process waits ~1 s per attempt for a reply (see PATIENT_LATENCY_MS)."""
    import dynamixel_sdk.port_handler as port_handler

    monkeypatch.setattr(port_handler, "LATENCY_TIMER", PATIENT_LATENCY_MS)
