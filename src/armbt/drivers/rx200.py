"""The real ReactorX-200 on Dynamixel Protocol 2.0 (official ``dynamixel_sdk``), no ROS.

One U2D2 adapter, one bus at 1 Mbps, seven servos (DOMAIN.md). What this driver does:

* **Start-up** (:class:`RX200Arm`): open the port, check the USB latency timer (warns with the fix if
  above 1 ms), ping every ID (a silent one is named; any 12 V X-series model is accepted at any joint
  and named if it differs from the calibration), refuse to start on a latched hardware error (with the
  ``armbt arm reboot`` hint), and make the EEPROM match what the driver needs (:func:`required_settings`:
  time-based position mode on the joints, the shadow shoulder ID 3 reversed with secondary ID 2, PWM
  mode and a PWM Limit on the gripper, Min/Max Position and Velocity Limits as the servos' own
  backstop) -- **only on servos whose torque is off**. It never turns torque off: a torqued servo in
  the wrong mode stops the start-up with the fix, ``armbt arm configure`` (:func:`configure_servos`:
  at the sleep pose, after confirmation). Torque goes on with the first motion or :meth:`set_torque`.
* **Mapping** servo ticks <-> model angles (seed sign convention) is calibration data:
  ``armbt/data/rx200_calibration.yaml`` (IDs, models, sign -1 for elbow and wrist_angle, offsets,
  limits, gripper ticks, safety overrides). Goals are always ticks 0..4095 (+180 deg is 4095).
* **Motion**: :meth:`RX200Arm.execute` runs :mod:`armbt.drivers.safety` first (the same check as the
  twin: limits, speed, board, NaN, then the start tolerance) and refuses with :class:`UnsafeMotion`
  before anything is sent. :class:`GoalStream` then follows the trajectory with look-ahead goals (one
  sync write of profile acceleration / time / goal position, addresses 108..119, every 10 ms, each
  aiming 100 ms ahead), so a late write never stops the servos; :meth:`halt` decelerates along the
  path. State is one sync read of addresses 120..135 (Realtime Tick, moving, PWM, current, velocity,
  position); the tick dates each reply, so a late answer to an earlier request is skipped as stale.
* **Gripper**: PWM mode with a bounded effort; the PWM goes to 0 at the finger limits (and on
  :meth:`close`), so it never pushes an end stop; closed on an object it keeps its grip.
* **Faults**: timeouts, corrupt replies and CRC-error status replies are retried (``bus.retries``,
  default 3, and for at least ``bus.retry_window``, 0.3 s, so a stalled host is not taken for a dead bus)
  and counted (:attr:`RX200Arm.counters`, shown by ``armbt arm info`` and a run's summary);
  a status packet with the alert bit makes the driver read Hardware Error Status (70) and raise a
  :class:`HardwareFault` naming servo and error; a servo that stops answering raises
  :class:`ServoSilent` naming it; the port vanishing raises :class:`PortLost` at once. On any fault
  the arm is made safe by policy: ``on_fault="hold"`` (default: healthy servos hold where they are)
  or ``"torque-off"``.

The emulated bus for tests and demos is :mod:`armbt.drivers.dynamixel_emulator` (``armbt emulate``).
"""

from __future__ import annotations

import math
import os
import sys
import threading
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ArmbtError, DriverFault
from ..model import ArmModel
from ..yamlio import load_yaml
from .base import Arm, Backend, JointTrajectory, RealClock
from .control_table import (
    DRIVE_MODE,
    DRIVE_REVERSE,
    DRIVE_TIME_BASED,
    EEPROM_END,
    ERR_CRC,
    GOAL_PWM,
    HARDWARE_ERROR_BITS,
    HARDWARE_ERROR_STATUS,
    MAX_POSITION_LIMIT,
    MIN_POSITION_LIMIT,
    MODE_POSITION,
    MODE_PWM,
    MODEL_NAMES,
    MODELS,
    NO_LOAD_RPM,
    OPERATING_MODE,
    PACKET_ERRORS,
    PRESENT_INPUT_VOLTAGE,
    PRESENT_POSITION,
    PRESENT_TEMPERATURE,
    PROFILE_ACCELERATION,
    PWM_LIMIT,
    REALTIME_TICK,
    SECONDARY_ID,
    TORQUE_ENABLE,
    VELOCITY_LIMIT,
)
from .safety import SafetyLimits, UnsafeMotion, check_motion, check_start

# Realtime Tick(2) Moving(1) Moving Status(1) Present PWM(2) / Current(2) / Velocity(4) / Position(4):
# one sync read of the state, dated by the tick
STATE_ADDR, STATE_LEN = REALTIME_TICK, 16
TICK_WRAP = 32768  # Realtime Tick counts milliseconds modulo this
#: 12 V X-series models sharing every register armbt uses (DOMAIN.md): any of them may sit at any joint
X_SERIES_12V = {MODELS["XL430-W250"], MODELS["XM430-W350"], MODELS["XM430-W210"]}
TICK = 2.0 * math.pi / 4096.0
VELOCITY_UNIT = 0.229 * 2.0 * math.pi / 60.0  # rad/s per LSB
MAX_PROFILE_MS = 32737
#: s is_holding waits for the fingers to come to rest (a held block rocks them as the arm stops), and how far
#: (m) the opening may change meanwhile for fingers that still read as moving to count as resting on it
HOLD_SETTLE = 0.3
HOLD_STILL = 0.001


class PortLost(DriverFault):
    """The serial port went away (adapter unplugged, emulator stopped)."""


class ServoSilent(DriverFault):
    """One or more servos stopped answering while the rest of the bus works."""

    def __init__(self, message: str, ids: list[int]):
        super().__init__(message)
        self.ids = ids


class HardwareFault(DriverFault):
    """A servo latched a hardware error (overload, overheating, voltage, encoder, electrical shock)."""

    def __init__(self, message: str, dxl_id: int, status: int):
        super().__init__(message)
        self.dxl_id = dxl_id
        self.status = status


def describe_hardware_error(status: int) -> str:
    names = [name for bit, name in HARDWARE_ERROR_BITS.items() if status & (1 << bit)]
    return ", ".join(names) or f"unknown (0x{status:02x})"


# ------------------------------------------------------------------------------------------------
# calibration data
# ------------------------------------------------------------------------------------------------
@dataclass
class JointCal:
    name: str
    dxl_id: int
    model: str
    sign: float
    offset: float  # rad
    limits: tuple[float, float]  # rad, model convention
    shadow_id: int | None = None
    shadow_model: str | None = None


@dataclass
class Calibration:
    joints: list[JointCal]
    gripper: dict
    safety: dict
    bus: dict
    baudrate: int = 1_000_000
    source: str = "<builtin>"

    @classmethod
    def load(cls, path: str | Path | None = None) -> "Calibration":
        """Read a calibration YAML (default: the shipped ``rx200_calibration.yaml``)."""
        if path is None:
            path = Path(__file__).resolve().parent.parent / "data" / "rx200_calibration.yaml"
            source = "rx200_calibration.yaml"
        else:
            source = str(path)
        data = load_yaml(path, what="calibration")
        try:
            joints = []
            for name, j in data["joints"].items():
                shadow = j.get("shadow") or {}
                lo, hi = j["limits_deg"]
                joints.append(JointCal(name, int(j["id"]), j["model"], float(j.get("sign", 1)),
                                       math.radians(float(j.get("offset_deg", 0.0))),
                                       (math.radians(lo), math.radians(hi)),
                                       shadow.get("id"), shadow.get("model")))
            if len(joints) != 5:
                raise ValueError("an RX200 calibration lists exactly 5 joints")
            return cls(joints, dict(data["gripper"]), dict(data.get("safety", {})), dict(data.get("bus", {})),
                       int(data.get("baudrate", 1_000_000)), source)
        except (KeyError, TypeError, ValueError, AttributeError, OverflowError) as error:
            raise ArmbtError(f"{source}: malformed RX200 calibration ({error})") from None

    @property
    def joint_ids(self) -> list[int]:
        return [j.dxl_id for j in self.joints]

    @property
    def gripper_id(self) -> int:
        return int(self.gripper["id"])

    @property
    def all_ids(self) -> list[int]:
        ids = []
        for j in self.joints:
            ids.append(j.dxl_id)
            if j.shadow_id is not None:
                ids.append(j.shadow_id)
        return ids + [self.gripper_id]

    def expected_models(self) -> dict[int, tuple[str, str]]:
        out = {}
        for j in self.joints:
            out[j.dxl_id] = (j.name, j.model)
            if j.shadow_id is not None:
                out[j.shadow_id] = (f"{j.name}_shadow", j.shadow_model or j.model)
        out[self.gripper_id] = ("gripper", self.gripper["model"])
        return out

    def servo_name(self, dxl_id: int) -> str:
        return self.expected_models().get(dxl_id, (f"id{dxl_id}", ""))[0]

    @property
    def limits(self) -> np.ndarray:
        """(5, 2) joint limits, rad: the calibration's, narrowed to what a servo's 0..4095 ticks reach.

        A commanded angle may lie up to one tick beyond the tick range (it rounds into it): with offset 0
        that keeps +-180 deg, and +180 deg becomes tick 4095, never 4096."""
        out = []
        for j in self.joints:
            ends = sorted(j.sign * (np.array([-1.0, 4096.0]) - 2048.0) * TICK + j.offset)
            out.append((max(j.limits[0], ends[0]), min(j.limits[1], ends[1])))
        return np.array(out)

    @property
    def signs(self) -> np.ndarray:
        return np.array([j.sign for j in self.joints])

    @property
    def offsets(self) -> np.ndarray:
        return np.array([j.offset for j in self.joints])

    def to_ticks(self, q) -> np.ndarray:
        """Model angles (5,) rad -> goal ticks (5,) int in 0..4095 (a servo refuses any other goal).

        Angles within :attr:`limits` are at most one tick outside the range; anything further is a bug
        upstream of the safety check and raises rather than being clamped."""
        raw = 2048.0 + self.signs * (np.asarray(q, dtype=float) - self.offsets) / TICK
        if np.any(raw < -1.0 - 1e-6) or np.any(raw > 4096.0 + 1e-6):
            raise UnsafeMotion(f"joint angles {np.round(np.degrees(q), 2).tolist()} deg are outside the servos' "
                               f"0..4095 tick range (nothing was sent)")
        return np.clip(np.rint(raw), 0, 4095).astype(int)

    def position_limit_ticks(self, margin: float) -> list[tuple[int, int]]:
        """(min, max) Min/Max Position Limit ticks per joint: its limits widened by ``margin`` rad, so
        the servo itself refuses a goal the software check should never have let through."""
        out = []
        for j, (lo, hi) in zip(self.joints, self.limits):
            ends = 2048.0 + j.sign * (np.array([lo - margin, hi + margin]) - j.offset) / TICK
            a, b = sorted(np.clip(np.rint(ends), 0, 4095).astype(int))
            out.append((int(a), int(b)))
        return out

    def to_angles(self, ticks) -> np.ndarray:
        return self.signs * (np.asarray(ticks, dtype=float) - 2048.0) * TICK + self.offsets

    def gripper_opening(self, ticks: float) -> float:
        g = self.gripper
        w = (ticks - g["closed_ticks"]) / (g["open_ticks"] - g["closed_ticks"])
        return float(g["min_opening"] + w * (g["max_opening"] - g["min_opening"]))

    def gripper_ticks_for(self, opening: float) -> float:
        """Inverse of :meth:`gripper_opening`: the servo position at a finger opening (m)."""
        g = self.gripper
        w = (opening - g["min_opening"]) / (g["max_opening"] - g["min_opening"])
        return float(g["closed_ticks"] + w * (g["open_ticks"] - g["closed_ticks"]))


def stop_ramp(trajectory: JointTrajectory, tau: float, accel_limits, dt: float = 0.005) -> JointTrajectory:
    """The rest of ``trajectory`` from ``tau`` on, slowed to a stop at the acceleration limits.

    Time is warped (s' falls linearly from 1 to 0 over the stop time), so the arm stays on the path it
    was following and stops no later than the path's end."""
    v = (trajectory.sample(tau + dt) - trajectory.sample(tau)) / dt
    stop = max(2 * dt, float(np.max(np.abs(v) / np.asarray(accel_limits, dtype=float))))
    t = np.append(np.arange(0.0, stop, dt), stop)
    warped = tau + t - t * t / (2.0 * stop)
    return JointTrajectory(t, np.array([trajectory.sample(w) for w in warped]))


def check_latency_timer(port: str, sysfs_root: str = "/sys/bus/usb-serial/devices") -> str | None:
    """A warning (with the fix) if the FTDI latency timer behind ``port`` is above 1 ms, else None."""
    device = os.path.basename(os.path.realpath(port))
    path = Path(sysfs_root) / device / "latency_timer"
    try:
        value = int(path.read_text().strip())
    except (OSError, ValueError):
        return None  # not a USB serial adapter (a pty, a native UART): nothing to tune
    if value <= 1:
        return None
    return (f"{port}: USB latency timer is {value} ms (want 1): every bus round trip waits for it. "
            f"Fix now: echo 1 | sudo tee {path} ; for good: a udev rule "
            f"ACTION==\"add\", SUBSYSTEM==\"usb-serial\", DRIVER==\"ftdi_sio\", ATTR{{latency_timer}}=\"1\"")


# ------------------------------------------------------------------------------------------------
# the bus: SDK calls with bounded retries, counters and clean faults
# ------------------------------------------------------------------------------------------------
class Bus:
    """Protocol 2.0 transactions on one port with retries, counters and a lock (thread-safe)."""

    def __init__(self, port: str, baudrate: int = 1_000_000, retries: int = 3, names=None,
                 retry_window: float = 0.0):
        import dynamixel_sdk as sdk

        self.sdk = sdk
        self.port_name = port
        self.baudrate = baudrate
        self.retries = int(retries)
        # a transaction is given up only after `retries` retries *and* this long: a host that stalls for a
        # few hundred ms (vision, a loaded machine) is not a dead bus
        self.retry_window = float(retry_window)
        self.names = names or (lambda i: f"id{i}")
        self.counters: Counter = Counter()
        self.lock = threading.RLock()
        self.lost: PortLost | None = None
        self._ticks: dict[int, tuple[int, float]] = {}  # id -> (realtime tick, host time) of its last fresh reply
        self.before_transaction = None  # called with the lock held before every attempt (goal streaming)
        if not os.path.exists(port):
            raise ArmbtError(f"serial port {port} does not exist (is the U2D2 plugged in? `armbt emulate` "
                             f"gives an emulated one)")
        self.port = sdk.PortHandler(port)
        self.ph = sdk.PacketHandler(2.0)
        try:
            ok = self.port.openPort() and self.port.setBaudRate(baudrate)
        except Exception as error:  # serial.SerialException, OSError
            raise ArmbtError(f"cannot open serial port {port}: {error}") from None
        if not ok:
            raise ArmbtError(f"cannot open serial port {port} at {baudrate} baud")

    def close(self) -> None:
        with self.lock:
            try:
                if self.port.ser is not None:
                    self.port.closePort()
            except Exception:
                pass

    # -- the retry loop ---------------------------------------------------------------------------
    def _lose(self, error: Exception) -> None:
        self.lost = PortLost(f"serial port {self.port_name} vanished ({error}); the arm is no longer "
                             f"controlled -- check the USB cable and power, then restart")
        self.counters["port_lost"] += 1
        self.close()
        raise self.lost

    def transact(self, what: str, op):
        """Run ``op() -> (value, comm_result, status_error)`` with retries; returns (value, error).

        A status reply saying the servo got our instruction with a bad CRC is retried like a lost reply.
        (The SDK empties the input buffer before every send; a late reply landing after the send is
        caught by :meth:`sync_read`'s Realtime Tick check.)"""
        sdk = self.sdk
        with self.lock:
            if self.lost:
                raise self.lost
            kind = "error"
            started, attempt = time.monotonic(), 0
            while True:
                attempt += 1
                self.port.is_using = False
                if self.before_transaction is not None:
                    self.before_transaction()
                try:
                    value, result, error = op()
                except Exception as exc:  # SerialException, OSError, or the SDK tripping on a dead port
                    self._lose(exc)
                if result == sdk.COMM_SUCCESS and (error & 0x7F) != ERR_CRC:
                    self.counters["ok"] += 1
                    return value, error
                if result == sdk.COMM_SUCCESS:
                    kind = "status_crc"
                else:
                    kind = {sdk.COMM_RX_TIMEOUT: "timeout", sdk.COMM_RX_CORRUPT: "corrupt"}.get(result, "comm_error")
                self.counters[kind] += 1
                if attempt > self.retries and time.monotonic() - started >= self.retry_window:
                    break
                self.counters["retries"] += 1
            self.counters["gave_up"] += 1
            raise DriverFault(f"bus: {what}: no valid reply after {attempt} attempts in "
                              f"{time.monotonic() - started:.2f} s (last: {kind}); check the servo's power and cabling")

    def _fresh(self, dxl_id: int, tick: int) -> bool:
        """Is a reply dated ``tick`` (Realtime Tick, ms) newer than the last one accepted from the servo?

        A stale reply (an answer to an earlier, given-up request) is older than one already accepted."""
        last = self._ticks.get(dxl_id)
        now = time.monotonic()
        if last is not None and now - last[1] < 0.45 * TICK_WRAP / 1000.0:
            if (tick - last[0]) % TICK_WRAP > TICK_WRAP // 2:
                return False
        self._ticks[dxl_id] = (tick, now)
        return True

    def counters_line(self) -> str:
        """The bus counters on one line (what ``armbt arm info`` and a run's summary show)."""
        c = self.counters
        keys = ("ok", "timeout", "corrupt", "status_crc", "stale", "retries", "gave_up", "sync_read", "sync_write")
        return ", ".join(f"{k} {c[k]}" for k in keys)

    def _check_status(self, dxl_id: int, error: int, what: str) -> None:
        if error & 0x7F:
            raise DriverFault(f"servo {dxl_id} ({self.names(dxl_id)}): {what} refused: "
                              f"{PACKET_ERRORS.get(error & 0x7F, hex(error))}")

    # -- instructions -----------------------------------------------------------------------------
    def ping(self, dxl_id: int) -> tuple[int | None, int]:
        """(model number or None if no answer, status error byte). Retries like any transaction."""
        try:
            model, error = self.transact(f"ping {dxl_id}", lambda: self.ph.ping(self.port, dxl_id))
        except PortLost:
            raise
        except DriverFault:
            return None, 0
        return model, error

    def read(self, dxl_id: int, addr: int, n: int) -> tuple[bytes, int]:
        def op():
            data, result, error = self.ph.readTxRx(self.port, dxl_id, addr, n)
            if result == self.sdk.COMM_SUCCESS and len(data) != n and not error & 0x7F:
                self.counters["stale"] += 1  # a late answer to another request: ask again
                return data, self.sdk.COMM_RX_CORRUPT, 0
            return data, result, error
        data, error = self.transact(f"read {n} bytes at {addr} from servo {dxl_id} ({self.names(dxl_id)})", op)
        self._check_status(dxl_id, error, f"read at {addr}")
        return bytes(data), error

    def write(self, dxl_id: int, addr: int, data: bytes) -> int:
        def op():
            result, error = self.ph.writeTxRx(self.port, dxl_id, addr, len(data), list(data))
            return None, result, error
        _, error = self.transact(f"write at {addr} to servo {dxl_id} ({self.names(dxl_id)})", op)
        self._check_status(dxl_id, error, f"write at {addr}")
        return error

    def sync_write(self, addr: int, n: int, data: dict[int, bytes]) -> None:
        """Group sync write (no replies, so nothing to retry: a lost packet shows up in the next read)."""
        sdk = self.sdk
        with self.lock:
            if self.lost:
                raise self.lost
            group = sdk.GroupSyncWrite(self.port, self.ph, addr, n)
            for dxl_id, payload in data.items():
                group.addParam(dxl_id, list(payload))
            self.port.is_using = False
            try:
                result = group.txPacket()
            except Exception as exc:
                self._lose(exc)
            if result != sdk.COMM_SUCCESS:
                self.counters["tx_fail"] += 1
                raise DriverFault(f"bus: sync write at {addr} failed ({self.ph.getTxRxResult(result)})")
            self.counters["sync_write"] += 1

    def sync_read(self, addr: int, n: int, ids: list[int], fast: bool = False) -> tuple[dict, dict]:
        """Group sync read: ({id: bytes}, {id: status error byte}), retried as one transaction.

        If the block covers Realtime Tick, a reply older than the servo's last accepted one is stale:
        skipped (counted ``stale``) and the fresh one awaited. A servo that stops answering is named."""
        sdk = self.sdk
        ids = list(ids)
        tick_at = REALTIME_TICK - addr if addr <= REALTIME_TICK and REALTIME_TICK + 2 <= addr + n else None

        def stale(dxl_id: int, payload: bytes) -> bool:
            """A reply of the wrong length answers another request; an older tick, an earlier one."""
            if len(payload) == n and (tick_at is None or
                                      self._fresh(dxl_id, int.from_bytes(payload[tick_at:tick_at + 2], "little"))):
                return False
            self.counters["stale"] += 1
            return True

        def op():
            result = self.ph.syncReadTx(self.port, addr, n, ids, len(ids), fast)
            if result != sdk.COMM_SUCCESS:
                return None, result, 0
            data, errors = {}, {}
            if fast:
                raw, result, _ = self.ph.fastSyncReadRx(self.port, sdk.BROADCAST_ID, (n + 4) * len(ids))
                if result != sdk.COMM_SUCCESS:
                    return None, result, 0
                raw = bytes(raw)
                for k in range(len(ids)):
                    block = raw[k * (n + 4):(k + 1) * (n + 4)]
                    if len(block) < n + 2 or block[1] not in ids:
                        return None, sdk.COMM_RX_CORRUPT, 0
                    errors[block[1]] = block[0]
                    data[block[1]] = block[2:2 + n]
                if any(stale(i, data[i]) for i in list(data)):
                    return None, sdk.COMM_RX_CORRUPT, 0  # a whole stale packet: ask again
            else:
                for dxl_id in ids:
                    for _ in range(4):  # skip stale replies still queued for this servo
                        payload, result, error = self.ph.readRx(self.port, dxl_id, n)
                        if result != sdk.COMM_SUCCESS:
                            return None, result, 0
                        if error & 0x7F == ERR_CRC or not stale(dxl_id, bytes(payload)):
                            break
                    else:
                        return None, sdk.COMM_RX_CORRUPT, 0
                    data[dxl_id], errors[dxl_id] = bytes(payload), error
                    if error & 0x7F == ERR_CRC:
                        return None, sdk.COMM_SUCCESS, error  # the request was garbled: send it again
            return (data, errors), sdk.COMM_SUCCESS, 0

        try:
            (data, errors), _ = self.transact(f"sync read of {n} bytes at {addr} from {ids}", op)
        except PortLost:
            raise
        except DriverFault as fault:
            silent = self.silent(ids)
            if not silent:
                raise
            names = ", ".join(f"{i} ({self.names(i)})" for i in silent)
            raise ServoSilent(f"servo(s) {names} do not answer ({fault}); the others do: check that servo's "
                              f"cable and connectors in the daisy chain", silent) from None
        self.counters["sync_read"] += 1
        return data, errors

    def silent(self, ids) -> list[int]:
        """The servos among ``ids`` that answer no ping while others do (empty if none answers: then the
        bus itself, not a servo, is the problem). A servo must miss two pings to count as silent, so a
        busy moment is not taken for a dead servo."""
        ids = list(ids)
        missing = [i for i in ids if not self._answers(i)]
        if len(missing) == len(ids):
            return []
        return [i for i in missing if not self._answers(i)]

    def _answers(self, dxl_id: int) -> bool:
        with self.lock:
            self.port.is_using = False
            try:
                _, result, _ = self.ph.ping(self.port, dxl_id)
            except Exception as exc:
                self._lose(exc)
            return result == self.sdk.COMM_SUCCESS

    def reboot(self, dxl_id: int) -> None:
        def op():
            result, error = self.ph.reboot(self.port, dxl_id)
            return None, result, error
        self.transact(f"reboot servo {dxl_id}", op)
        self._ticks.pop(dxl_id, None)  # its Realtime Tick restarts from 0


def _u32(value: int) -> bytes:
    return (int(value) & 0xFFFFFFFF).to_bytes(4, "little")


def _s(data: bytes, offset: int, n: int) -> int:
    return int.from_bytes(data[offset:offset + n], "little", signed=True)


# ------------------------------------------------------------------------------------------------
# EEPROM: what the driver needs in every servo, and the only two ways it gets written
# ------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Setting:
    """One EEPROM register the driver needs at a value. ``mode``: the driver cannot run without it
    (operating/drive mode, the shadow's secondary ID); else a backstop limit."""

    label: str
    addr: int
    size: int
    value: int
    mode: bool


def required_settings(cal: Calibration) -> dict[int, list[Setting]]:
    """Per servo: time-based position mode on the joints (the shadow reversed, obeying ID 2), PWM mode on
    the gripper with a PWM Limit, and Min/Max Position and Velocity Limits as the servos' own backstop."""
    margin = math.radians(float(cal.safety.get("backstop_margin_deg", 2.0)))
    velocity = int(round(float(cal.safety.get("velocity_limit", math.pi)) / VELOCITY_UNIT))  # 131, as the vendor
    out: dict[int, list[Setting]] = {}
    for j, (lo, hi) in zip(cal.joints, cal.position_limit_ticks(margin)):
        limits = [Setting("min position limit", MIN_POSITION_LIMIT, 4, lo, False),
                  Setting("max position limit", MAX_POSITION_LIMIT, 4, hi, False),
                  Setting("velocity limit", VELOCITY_LIMIT, 4, velocity, False)]
        out[j.dxl_id] = [Setting("operating mode", OPERATING_MODE, 1, MODE_POSITION, True),
                         Setting("drive mode", DRIVE_MODE, 1, DRIVE_TIME_BASED, True), *limits]
        if j.shadow_id is not None:  # it reports in its reversed frame, which equals the master's
            out[j.shadow_id] = [Setting("operating mode", OPERATING_MODE, 1, MODE_POSITION, True),
                                Setting("drive mode", DRIVE_MODE, 1, DRIVE_TIME_BASED | DRIVE_REVERSE, True),
                                Setting("secondary id", SECONDARY_ID, 1, j.dxl_id, True), *limits]
    g = cal.gripper
    out[cal.gripper_id] = [Setting("operating mode", OPERATING_MODE, 1, MODE_PWM, True),
                           Setting("drive mode", DRIVE_MODE, 1, 0, True),
                           Setting("pwm limit", PWM_LIMIT, 2, int(g.get("pwm_limit", g.get("pwm", 350))), False)]
    return out


def eeprom_differences(bus: Bus, cal: Calibration) -> dict[int, tuple[bool, list[tuple[Setting, int]]]]:
    """{id: (torque on, [(setting, present value), ...])} for every servo whose EEPROM differs."""
    out = {}
    for dxl_id, settings in required_settings(cal).items():
        table = bus.read(dxl_id, 0, EEPROM_END + 1)[0]  # the EEPROM and Torque Enable in one read
        diffs = [(st, int.from_bytes(table[st.addr:st.addr + st.size], "little")) for st in settings]
        diffs = [(st, v) for st, v in diffs if v != st.value]
        if diffs:
            out[dxl_id] = (bool(table[TORQUE_ENABLE]), diffs)
    return out


def write_settings(bus: Bus, dxl_id: int, diffs: list[tuple[Setting, int]]) -> None:
    for st, _ in diffs:
        bus.write(dxl_id, st.addr, int(st.value).to_bytes(st.size, "little"))


def describe_difference(diff: tuple[Setting, int]) -> str:
    st, present = diff
    return f"{st.label} {present} (armbt needs {st.value})"


def configure_servos(port: str, calibration=None, *, sleep_pose, confirm, tolerance: float = 0.15,
                     say=print) -> int:
    """``armbt arm configure``: write the EEPROM the driver needs; returns the number of servos changed.

    Servos with torque off are written at once. If any torqued servo needs a change, the arm must be at
    ``sleep_pose`` (model angles, within ``tolerance`` rad: resting on itself, nothing falls) and
    ``confirm(question) -> bool`` must say yes; then torque goes off on every servo and stays off.
    """
    cal = calibration if isinstance(calibration, Calibration) else Calibration.load(calibration)
    bus = Bus(port, cal.baudrate, int(cal.bus.get("retries", 3)), names=cal.servo_name)
    try:
        diffs = eeprom_differences(bus, cal)
        for dxl_id, (_, d) in diffs.items():
            say(f"servo {dxl_id} ({cal.servo_name(dxl_id)}): {', '.join(describe_difference(x) for x in d)}")
        if any(torque for torque, _ in diffs.values()):
            data, _ = bus.sync_read(PRESENT_POSITION, 4, cal.joint_ids)
            q = cal.to_angles([_s(data[i], 0, 4) for i in cal.joint_ids])
            gap = np.abs(q - np.asarray(sleep_pose, dtype=float))
            if np.max(gap) > tolerance:
                j = int(np.argmax(gap))
                raise ArmbtError(f"torque is on and the arm is not at its sleep pose ({cal.joints[j].name} is "
                                 f"{math.degrees(gap[j]):.0f} deg away): configuring turns torque off, so move it "
                                 f"to the sleep pose first (or support it and turn torque off)")
            if not confirm("the arm will go limp (torque off on every servo) while its EEPROM is written; "
                           "it rests at its sleep pose. Continue?"):
                raise ArmbtError("not configured (not confirmed); nothing was changed")
            bus.sync_write(TORQUE_ENABLE, 1, {i: b"\x00" for i in cal.all_ids})
            time.sleep(0.05)  # a sync write has no reply: let the servos act before writing EEPROM
        for dxl_id, (_, d) in diffs.items():
            write_settings(bus, dxl_id, d)
        return len(diffs)
    finally:
        bus.close()


# ------------------------------------------------------------------------------------------------
# the arm
# ------------------------------------------------------------------------------------------------
class GoalStream:
    """Follows one trajectory with look-ahead goal writes, from its own thread and, through the bus's
    ``before_transaction`` hook, ahead of any transaction when a goal is due soon.

    Each goal extends the chord to the sample one period ahead over ``lookahead`` s (time-based profile,
    acceleration 0): the servo moves along the trajectory at its speed and reaches the next sample on
    time, and if the next write is late it keeps going the same way for up to ``lookahead`` instead of
    stopping. The horizon never reaches past the trajectory's end (so a goal overshoots the path by at most
    accel x period x lookahead / 2, about 3 mrad at the RX200's limits), and the last write is the final
    sample with the time left. ``tau`` is taken with the bus in hand, so a write that waited aims right.
    """

    def __init__(self, arm: "RX200Arm", trajectory: JointTrajectory, ramp: bool = False):
        self.arm, self.trajectory, self.ramp = arm, trajectory, ramp  # ramp: a halt's stop ramp
        self.period = 1.0 / float(arm.cal.bus.get("stream_rate", 100))
        self.horizon = float(arm.cal.bus.get("lookahead", 0.1))
        self.stop = threading.Event()
        self.finished = False
        self.start = self.due = time.monotonic()
        self.thread = threading.Thread(target=self._run, name="rx200-stream", daemon=True)

    def _run(self) -> None:
        bus = self.arm.bus
        try:
            while not self.finished:
                wait = self.due - time.monotonic()
                if wait > 0 and self.stop.wait(wait):
                    return
                with bus.lock:
                    if self.stop.is_set():
                        return
                    self.send_if_due()
        except BaseException as error:  # handed to the caller's thread at its next call
            self.arm._stream_error = error
            self.finished = True

    def send_if_due(self, within: float = 0.0) -> None:
        """Write the next goal if it is due within ``within`` s (the caller holds the bus lock)."""
        now = time.monotonic()
        if self.finished or self.stop.is_set() or now + within < self.due:
            return
        q, tau = self.trajectory, now - self.start
        left = q.duration - tau
        if left <= self.period:
            goal, seconds = q.final, left
            self.finished = True
        else:
            h = min(self.horizon, left)
            here = q.sample(tau)
            goal, seconds = here + (h / self.period) * (q.sample(tau + self.period) - here), h
        cal = self.arm.cal
        ticks = cal.to_ticks(goal)
        ms = _u32(min(max(1, int(round(seconds * 1000.0))), MAX_PROFILE_MS))
        self.arm.bus.sync_write(PROFILE_ACCELERATION, 12, {i: _u32(0) + ms + _u32(ticks[j])
                                                    for j, i in enumerate(cal.joint_ids)})
        self.due = now + self.period


@dataclass
class ServoState:
    """One sync read of every servo, decoded."""

    time: float
    ticks: dict[int, int]
    velocity: dict[int, int]  # 0.229 rpm units, servo frame
    current: dict[int, int]
    moving: dict[int, bool]


class RX200Arm(Arm):
    """:class:`armbt.drivers.base.Arm` on a real (or emulated) RX200 bus.

    Args:
        port: serial device (``/dev/ttyUSB0``, or the path ``armbt emulate`` prints).
        calibration: calibration YAML path (default: the shipped one).
        model: the kinematic model used for the board check (default ``ArmModel.rx200()`` with the
            calibration's joint limits).
        on_fault: ``"hold"`` (healthy servos hold position) or ``"torque-off"`` (``--on-fault torque-off``).
        retries: extra attempts per transaction on timeout/corrupt reply (default: calibration ``bus.retries``).
        fast_read: use FAST_SYNC_READ for the state read.
        configure: make the servos' EEPROM match the driver (modes, shadow) at start-up.
        sysfs_root: where USB serial devices expose ``latency_timer`` (tests point it elsewhere).
    """

    stream_class = GoalStream  # benchmarks/bus_stream.py swaps in the previous streamer as its baseline

    def __init__(self, port: str, *, calibration: str | Path | Calibration | None = None,
                 model: ArmModel | None = None, on_fault: str = "hold", retries: int | None = None,
                 fast_read: bool = False, configure: bool = True,
                 sysfs_root: str = "/sys/bus/usb-serial/devices", warn=None):
        if on_fault not in ("hold", "torque-off"):
            raise ArmbtError(f"on_fault must be 'hold' or 'torque-off', not {on_fault!r}")
        self.cal = calibration if isinstance(calibration, Calibration) else Calibration.load(calibration)
        # the calibration's limits (its offsets narrow the tick range): a new model, never an edited one
        self.model = (model or ArmModel.rx200()).replace(joint_limits=self.cal.limits.copy())
        self.safety = SafetyLimits.from_dict(self.cal.safety)
        self.on_fault = on_fault
        self.fast_read = fast_read
        self.port_name = port
        self._warn = warn or (lambda msg: print(f"armbt: warning: {msg}", file=sys.stderr))
        self.warnings: list[str] = []
        self.fault: DriverFault | None = None
        self._stream: GoalStream | None = None
        self._stream_error: BaseException | None = None  # raised in the caller's thread at its next call
        self._motion_end = 0.0  # monotonic time the last trajectory ends
        self._gripper_cmd: tuple[str, float] | None = None
        self._gripper_pushing = False  # a non-zero goal PWM is applied
        self._last_state: ServoState | None = None
        self._torque = False
        self._closed = False
        latency = check_latency_timer(port, sysfs_root)
        if latency:
            self._note(latency)
        self.bus = Bus(port, self.cal.baudrate,
                       int(self.cal.bus.get("retries", 3) if retries is None else retries),
                       names=self.cal.servo_name, retry_window=float(self.cal.bus.get("retry_window", 0.0)))
        self.bus.before_transaction = self._goal_due
        try:
            self.models = self._ping_all()
            self._check_no_hardware_errors()
            if configure:
                self._configure()
            self._torque = all(self.bus.read(i, TORQUE_ENABLE, 1)[0][0] for i in self.cal.joint_ids)
        except BaseException:
            self.bus.close()
            raise

    # -- start-up ---------------------------------------------------------------------------------
    def _note(self, msg: str) -> None:
        self.warnings.append(msg)
        self._warn(msg)

    def _ping_all(self) -> dict[int, int]:
        """Ping every servo: name the silent ones; accept any 12 V X-series model and say which it is."""
        found, missing, wrong = {}, [], []
        for dxl_id, (name, model_name) in self.cal.expected_models().items():
            model, _ = self.bus.ping(dxl_id)
            if model is None:
                missing.append(f"{dxl_id} ({name})")
                continue
            found[dxl_id] = model
            found_name = MODEL_NAMES.get(model, "unknown")
            if model not in X_SERIES_12V:
                wrong.append(f"servo {dxl_id} ({name}) is model {model} ({found_name}), not a 12 V X-series "
                             f"servo armbt drives (XL430-W250, XM430-W350, XM430-W210)")
            elif MODELS.get(model_name) != model:
                self._note(f"servo {dxl_id} ({name}) is an {found_name} (the calibration says {model_name}): "
                           f"same control table, accepted")
        if missing:
            raise ArmbtError(f"no answer on {self.port_name} from servo(s) {', '.join(missing)}: check the 12 V "
                             f"supply, the daisy chain and the baud rate ({self.cal.baudrate})")
        if wrong:
            raise ArmbtError("; ".join(wrong))
        return found

    def _check_no_hardware_errors(self) -> None:
        for dxl_id in self.cal.all_ids:
            status = self.bus.read(dxl_id, HARDWARE_ERROR_STATUS, 1)[0][0]
            if status:
                raise HardwareFault(self._hardware_message(dxl_id, status), dxl_id, status)

    def _hardware_message(self, dxl_id: int, status: int) -> str:
        return (f"servo {dxl_id} ({self.cal.servo_name(dxl_id)}): hardware error: {describe_hardware_error(status)} "
                f"(status 0x{status:02x}); its torque is off -- remove the cause, then "
                f"`armbt arm reboot {dxl_id} --port {self.port_name}`")

    def _configure(self) -> None:
        """Make EEPROM match the driver, but only on servos whose torque is already off.

        Turning torque off on a powered arm drops the shoulder and elbow (and a held block), so a servo
        with torque on and a wrong mode stops the start-up with the fix (``armbt arm configure`` at the
        sleep pose); a torqued servo whose only difference is a backstop limit is left as it is, with a
        warning."""
        refuse, later = [], []
        for dxl_id, (torque, diffs) in eeprom_differences(self.bus, self.cal).items():
            if not torque:
                write_settings(self.bus, dxl_id, diffs)
                continue
            name = f"servo {dxl_id} ({self.cal.servo_name(dxl_id)})"
            modes = [d for d in diffs if d[0].mode]
            (refuse if modes else later).append(f"{name}: {', '.join(describe_difference(d) for d in diffs)}")
        hint = (f"put the arm in its sleep pose and run `armbt arm configure --port {self.port_name}` "
                f"(it turns torque off after asking)")
        if refuse:
            raise ArmbtError(f"servo modes differ from what armbt needs and torque is on, so armbt will not "
                             f"change them (the arm would fall): {'; '.join(refuse)}; {hint}")
        if later:
            self._note(f"backstop limits not set (torque is on): {'; '.join(later)}; {hint}")

    # -- state --------------------------------------------------------------------------------------
    def _raise_if_faulted(self) -> None:
        if self._stream_error is not None and self.fault is None:
            error, self._stream_error = self._stream_error, None
            if isinstance(error, DriverFault):
                self._fault(error)
            raise error
        if self.fault is not None:
            raise self.fault

    def _fault(self, fault: DriverFault) -> None:
        """Record a fault and make the arm safe by policy; the caller raises it."""
        if self.fault is None:
            self.fault = fault
        self._stop_stream()
        if isinstance(fault, PortLost) or self.bus.lost:
            return  # nothing can be sent any more
        try:
            if self.on_fault == "torque-off":
                self.bus.sync_write(TORQUE_ENABLE, 1, {i: b"\x00" for i in self.cal.all_ids})
                self._torque = False
            else:
                self._hold(skip_errors=True)
        except DriverFault:
            pass

    def read_state(self) -> ServoState:
        """One sync read of moving/current/velocity/position from all seven servos."""
        ids = self.cal.all_ids
        try:
            data, errors = self.bus.sync_read(STATE_ADDR, STATE_LEN, ids, fast=self.fast_read)
            for dxl_id in ids:
                if errors.get(dxl_id, 0) & 0x80:
                    status = self.bus.read(dxl_id, HARDWARE_ERROR_STATUS, 1)[0][0]
                    raise HardwareFault(self._hardware_message(dxl_id, status), dxl_id, status)
        except DriverFault as fault:
            self._fault(fault)
            raise
        state = ServoState(
            time=time.monotonic(),
            ticks={i: _s(d, 12, 4) for i, d in data.items()},
            velocity={i: _s(d, 8, 4) for i, d in data.items()},
            current={i: _s(d, 6, 2) for i, d in data.items()},
            moving={i: bool(d[2]) for i, d in data.items()},
        )
        self._last_state = state
        self._release_gripper_at_limit(state)
        return state

    def _state(self) -> ServoState:
        self._raise_if_faulted()
        return self.read_state()

    def joint_positions(self) -> np.ndarray:
        s = self._state()
        return self.cal.to_angles([s.ticks[i] for i in self.cal.joint_ids])

    def joint_velocities(self) -> np.ndarray:
        s = self._state()
        return self.cal.signs * np.array([s.velocity[i] for i in self.cal.joint_ids], dtype=float) * VELOCITY_UNIT

    @property
    def counters(self) -> Counter:
        """Bus statistics: ok, timeout, corrupt, status_crc, stale, retries, gave_up, sync_read, sync_write,
        port_lost."""
        return self.bus.counters

    def counters_line(self) -> str:
        return self.bus.counters_line()

    # -- torque ---------------------------------------------------------------------------------------
    def _hold(self, skip_errors: bool = False, state: ServoState | None = None) -> None:
        """Goal := present position for every joint (short profile), torque untouched."""
        if state is None:
            try:
                data, _ = self.bus.sync_read(PRESENT_POSITION, 4, self.cal.joint_ids)
                ticks = {i: _s(d, 0, 4) for i, d in data.items()}
            except DriverFault:
                if not skip_errors or self._last_state is None:
                    raise
                ticks = self._last_state.ticks
        else:
            ticks = state.ticks
        payload = {i: _u32(0) + _u32(100) + _u32(ticks[i]) for i in self.cal.joint_ids}
        self.bus.sync_write(PROFILE_ACCELERATION, 12, payload)

    def set_torque(self, enabled: bool) -> None:
        """Torque on (first goal := present, so nothing jumps) or off (limp, for teaching)."""
        self._raise_if_faulted()
        self._stop_stream()
        if enabled:
            self._hold()
            self.bus.sync_write(TORQUE_ENABLE, 1, {i: b"\x01" for i in self.cal.all_ids})
        else:
            self.bus.sync_write(TORQUE_ENABLE, 1, {i: b"\x00" for i in self.cal.all_ids})
        self._torque = enabled
        self.read_state()  # surfaces any servo that refused (latched error)

    def set_gripper_torque(self, enabled: bool) -> None:
        self.bus.write(self.cal.gripper_id, TORQUE_ENABLE, b"\x01" if enabled else b"\x00")

    # -- motion -----------------------------------------------------------------------------------------
    def check(self, trajectory: JointTrajectory) -> None:
        """The safety checks of :meth:`execute` alone (pure: touches no bus)."""
        check_motion(self.model, self.safety, trajectory, self.calibrated)

    def execute(self, trajectory: JointTrajectory) -> None:
        self._raise_if_faulted()
        check_motion(self.model, self.safety, trajectory, self.calibrated)  # before anything goes on the bus
        check_start(self.model, self.safety, trajectory, self.joint_positions(), self._commanded())
        self._stop_stream()
        if not self._torque:
            self.set_torque(True)
        self._start_stream(trajectory)

    def _commanded(self) -> np.ndarray | None:
        """Where the trajectory being streamed puts the joints now, or None when none is (or a stop ramp
        runs): a trajectory that takes the motion over starts there, not at the joints, which follow late."""
        stream = self._stream
        if stream is None or stream.ramp or not stream.thread.is_alive():
            return None
        return stream.trajectory.sample(time.monotonic() - stream.start)

    def _start_stream(self, trajectory: JointTrajectory, ramp: bool = False) -> None:
        self._stream_error = None
        self._stream = self.stream_class(self, trajectory, ramp)
        self._motion_end = self._stream.start + trajectory.duration
        self._stream.thread.start()

    def _goal_due(self) -> None:
        """Bus hook, run with the bus lock held before every transaction: a goal due within half the
        look-ahead goes out first, so back-to-back reads (slow at 16 ms latency) never starve the stream."""
        stream = self._stream
        if stream is not None:
            stream.send_if_due(within=stream.horizon / 2)

    def _stop_stream(self) -> None:
        stream = self._stream
        if stream is not None:
            mine = stream.thread is threading.current_thread()
            if stream.ramp and not mine:
                stream.thread.join(timeout=1.0)  # a stop ramp runs to its end: cutting it short is the jolt it avoids
            stream.stop.set()
            if not mine:
                stream.thread.join(timeout=1.0)
            self._stream = None

    def is_moving(self) -> bool:
        state = self._state()
        now = time.monotonic()
        streaming = self._stream is not None and self._stream.thread.is_alive()
        settling = now < self._motion_end + 1.0 and any(state.moving[i] for i in self.cal.joint_ids)
        return streaming or now < self._motion_end or settling or self._gripper_moving(state, now)

    def halt(self) -> None:
        """Stop now and hold (torque stays on; the gripper keeps its grip).

        A moving arm decelerates along its own path at the acceleration limits (no jolt, never off the
        checked path); a still one holds its present position."""
        stream = self._stream if self._stream is not None and self._stream.thread.is_alive() else None
        self._stop_stream()
        self._motion_end = 0.0
        if self.fault is not None or self.bus.lost:
            return  # already made safe by the fault policy
        try:
            if stream is not None and not stream.ramp:
                self._start_stream(stop_ramp(stream.trajectory, time.monotonic() - stream.start,
                                             self.model.accel_limits), ramp=True)
            else:
                self._hold()
        except DriverFault as fault:
            self._fault(fault)

    # -- gripper ------------------------------------------------------------------------------------------
    def _gripper_pwm(self, direction: str) -> None:
        self._raise_if_faulted()
        g = self.cal.gripper
        gid = self.cal.gripper_id
        if not self.bus.read(gid, TORQUE_ENABLE, 1)[0][0]:
            self.bus.write(gid, TORQUE_ENABLE, b"\x01")
        sign = float(g.get("open_sign", 1)) * (1 if direction == "open" else -1)
        value = int(sign * int(g.get("pwm", 350)))
        self.bus.write(gid, GOAL_PWM, (value & 0xFFFF).to_bytes(2, "little"))
        self._gripper_cmd = (direction, time.monotonic())
        self._gripper_pushing = True

    def _release_gripper_at_limit(self, state: ServoState) -> None:
        """Goal PWM 0 once the fingers reach the end of their stroke in the commanded direction (like the
        vendor's driver): a gripper pushing its end stop heats up and latches an overload. Closed on an
        object it keeps its (PWM-Limit-bounded) grip."""
        if not self._gripper_pushing or self._gripper_cmd is None:
            return
        g = self.cal.gripper
        opening = self.cal.gripper_opening(state.ticks[self.cal.gripper_id])
        margin = float(g.get("limit_margin", 0.001))
        if self._gripper_cmd[0] == "open":
            at_limit = opening >= float(g["max_opening"]) - margin
        else:
            at_limit = opening <= float(g["min_opening"]) + margin
        if at_limit:
            self.bus.write(self.cal.gripper_id, GOAL_PWM, b"\x00\x00")
            self._gripper_pushing = False

    @property
    def finger_speed(self) -> float | None:
        """m/s per finger, at the most: the calibration's ``gripper.finger_speed`` if measured, else the
        gripper servo's no-load speed at full PWM through the stroke (ticks to opening) -- an upper bound
        whatever the grasp PWM, so a close timed by it never starts too early. None for an unknown model."""
        g = self.cal.gripper
        if g.get("finger_speed") is not None:
            return float(g["finger_speed"])
        rpm = NO_LOAD_RPM.get(str(g.get("model", "")))
        if rpm is None:
            return None
        metres_per_tick = (float(g["max_opening"]) - float(g["min_opening"])) / abs(
            float(g["open_ticks"]) - float(g["closed_ticks"]))
        return rpm / 60.0 * 4096 * metres_per_tick / 2.0

    def open_gripper(self) -> None:
        self._gripper_pwm("open")

    def close_gripper(self) -> None:
        self._gripper_pwm("close")

    def _gripper_moving(self, state: ServoState, now: float) -> bool:
        if self._gripper_cmd is None:
            return False
        _, since = self._gripper_cmd
        age = now - since
        if age < 0.15:
            return True  # give it time to start
        if age > float(self.cal.gripper.get("timeout", 2.0)):
            return False
        return abs(state.velocity[self.cal.gripper_id]) > 2  # > ~0.05 rad/s

    def gripper_opening(self) -> float:
        s = self._state()
        return self.cal.gripper_opening(s.ticks[self.cal.gripper_id])

    def is_holding(self) -> bool:
        """Closed, stopped, and stopped well short of fully closed: something is between the fingers.

        Fingers that still read as moving get ``HOLD_SETTLE`` s to come to rest. A held block rocks them as
        the arm stops after the lift (their velocity then passes the moving threshold for a while, the
        opening stays within a millimetre); that is resting on the block, not a grasp still closing --
        judged by velocity alone, a held block read as a missed grasp over the bus (event1-l1 seed 1 with
        faults, issue 15) and the tree went on with the block in the hand."""
        if self._gripper_cmd is None or self._gripper_cmd[0] != "close":
            return False
        s = self._state()
        first, start = self.cal.gripper_opening(s.ticks[self.cal.gripper_id]), time.monotonic()
        while self._gripper_moving(s, time.monotonic()) and time.monotonic() - start < HOLD_SETTLE:
            time.sleep(0.01)
            s = self._state()
        opening = self.cal.gripper_opening(s.ticks[self.cal.gripper_id])
        if self._gripper_moving(s, time.monotonic()) and abs(opening - first) > HOLD_STILL:
            return False  # still closing (or opening): nothing to tell yet
        return opening > float(self.cal.gripper["min_opening"]) + float(self.cal.gripper.get("holding_margin", 0.0015))

    # -- maintenance ----------------------------------------------------------------------------------------
    def reboot(self, dxl_id: int) -> None:
        """Clear a latched hardware error (torque comes back off)."""
        self._stop_stream()
        self.bus.reboot(dxl_id)
        if dxl_id in self.cal.joint_ids or dxl_id == self.cal.gripper_id:
            self._torque = False
        self.fault = None

    def close(self) -> None:
        """Stop streaming, let go of the gripper's PWM (nothing keeps pushing once armbt is gone), close."""
        if self._closed:
            return
        self._closed = True
        self._stop_stream()
        if not self.bus.lost:
            try:
                self.bus.write(self.cal.gripper_id, GOAL_PWM, b"\x00\x00")
            except DriverFault:
                pass
        self.bus.close()


# ------------------------------------------------------------------------------------------------
# without an Arm: inspection and reboot (work even when a servo has latched an error)
# ------------------------------------------------------------------------------------------------
def bus_info(port: str, calibration=None, retries: int = 1) -> tuple[list[dict], str]:
    """One row per expected servo (id, name, expected/found model, accepted, firmware, mode, torque, error,
    ...) and the bus counters of the inspection (timeouts and retries say how healthy the bus is)."""
    cal = calibration if isinstance(calibration, Calibration) else Calibration.load(calibration)
    bus = Bus(port, cal.baudrate, retries, names=cal.servo_name)
    rows = []
    try:
        for dxl_id, (name, model_name) in cal.expected_models().items():
            model, error = bus.ping(dxl_id)
            row = {"id": dxl_id, "name": name, "expected": model_name, "model": model,
                   "model_name": MODEL_NAMES.get(model, "?") if model is not None else "no answer",
                   "accepted": model in X_SERIES_12V}
            if model is not None:
                t = bus.read(dxl_id, 0, 147)[0]
                row.update(firmware=t[6], operating_mode=t[OPERATING_MODE], drive_mode=t[DRIVE_MODE],
                           secondary_id=t[SECONDARY_ID], torque=bool(t[TORQUE_ENABLE]),
                           hardware_error=t[HARDWARE_ERROR_STATUS], position=_s(t, PRESENT_POSITION, 4),
                           voltage=int.from_bytes(t[PRESENT_INPUT_VOLTAGE:PRESENT_INPUT_VOLTAGE + 2], "little") / 10.0,
                           temperature=t[PRESENT_TEMPERATURE])
            rows.append(row)
        counters = bus.counters_line()
    finally:
        bus.close()
    return rows, counters


def reboot_servos(port: str, ids: list[int] | None = None, calibration=None) -> list[int]:
    """Reboot the given servos (default: every servo reporting a hardware error). Returns those rebooted."""
    cal = calibration if isinstance(calibration, Calibration) else Calibration.load(calibration)
    bus = Bus(port, cal.baudrate, 2, names=cal.servo_name)
    try:
        if ids is None:
            ids = [i for i in cal.all_ids if bus.ping(i)[0] is not None and bus.read(i, HARDWARE_ERROR_STATUS, 1)[0][0]]
        for dxl_id in ids:
            bus.reboot(dxl_id)
        time.sleep(0.05)
        return list(ids)
    finally:
        bus.close()


def open_backend(port: str | None = None, calibration=None, on_fault: str = "hold", camera=None,
                 fast_read: bool = False, **_ignored) -> Backend:
    """``open_backend("rx200", port=..., on_fault="hold"|"torque-off", camera=None)``.

    No camera driver ships for the RealSense yet: pass any :class:`armbt.drivers.Camera` (recorded or
    sim) as ``camera`` or run camera-free trees.
    """
    if not port:
        raise ArmbtError("the rx200 backend needs --port (e.g. /dev/ttyUSB0, or the path `armbt emulate` prints)")
    arm = RX200Arm(port, calibration=calibration, on_fault=on_fault, fast_read=fast_read)
    return Backend(name="rx200", arm=arm, clock=RealClock(), camera=camera,
                   options={"port": port, "on_fault": on_fault, "calibration": str(calibration or "builtin")})
