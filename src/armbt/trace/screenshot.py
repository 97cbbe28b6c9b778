"""``armbt trace screenshot``: a recording as a person sees it, rendered by the real rerun web viewer.

The recording is served by ``rerun --serve-web`` (the rerun-sdk's own viewer, so the same version that
wrote the file) and opened in a headless Chromium (Debian's ``chromium``, software GL; the viewer's
``renderer=webgl`` because WebGPU crashes under SwiftShader) that Playwright drives. The viewer itself
does the work through its control API (``window._handle.viewer_control``, which takes and returns the
protobuf messages of rerun's ``viewer_control.proto``): move the time cursor, paint and capture the
viewer or one view, and report every view's warnings and errors and its own log.

The browser is Playwright's to start, drive and end; the messages are the protobuf runtime's to encode
and decode, from the declaration of the fields used here (:data:`VIEWER_CONTROL`). Both are the
``screenshot`` extra (``pip install 'armbt[screenshot]'``), imported only when a screenshot is taken.
Nothing here imports rerun; its viewer server is a child process, ended when done.
"""

from __future__ import annotations

import base64
import os
import re
import shutil
import socket
import subprocess
import sys
import threading
import time
import urllib.parse
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

from ..errors import ArmbtError

#: Chromium's switches beyond Playwright's own (which already turn off background networking,
#: component updates, sync and the first-run page): software GL, and no QUIC, which a closed network
#: refuses slowly
CHROMIUM_FLAGS = ("--disable-gpu", "--disable-quic")
CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
INSTALL_HINT = "install Debian's chromium (`apt-get install -y chromium`) or set ARMBT_CHROMIUM to a Chromium binary"
EXTRA_HINT = "pip install 'armbt[screenshot]'"


class ViewerError(ArmbtError):
    """The viewer refused an operation (its message says why)."""


# ---------------------------------------------------------------------------------------------
# the viewer's control messages: declared here, encoded and decoded by the protobuf runtime
# ---------------------------------------------------------------------------------------------
#: The messages of rerun 0.41's ``viewer_control.proto`` (package ``rerun.viewer_control.v1alpha1``)
#: that this module sends or reads, with only the fields it uses: ``name: (number, type)``, a type
#: being a scalar, another message here, or ``[message]`` for a repeated one. The decoder skips every
#: other field of the viewer's answers. The tests check the requests against the bytes rerun's own
#: Python client sends for the same operations.
VIEWER_CONTROL: dict[str, dict[str, tuple[int, Any]]] = {
    # the envelopes: one operation each (a oneof), the answer in the field of the same name
    "ViewerControlRequest": {"get_logs": (2, "GetLogsRequest"), "get_state": (3, "GetStateRequest"),
                             "save_screenshot": (5, "SaveScreenshotRequest"),
                             "set_time_cursor": (6, "SetTimeCursorRequest")},
    "ViewerControlResponse": {"get_logs": (2, "GetLogsResponse"), "get_state": (3, "GetStateResponse"),
                              "save_screenshot": (5, "SaveScreenshotResponse"),
                              "set_time_cursor": (6, "SetTimeCursorResponse")},
    "GetLogsRequest": {"after_sequence": (1, "uint64")},
    "GetLogsResponse": {"entries": (1, ["LogEntry"])},
    "LogEntry": {"sequence": (1, "uint64"), "level": (2, "string"), "target": (3, "string"),
                 "message": (4, "string")},
    "GetStateRequest": {},
    "GetStateResponse": {"recordings": (3, ["Recording"]), "views": (5, ["View"])},
    "Recording": {"store_id": (1, "string"), "timelines": (2, ["Timeline"])},
    "Timeline": {"timeline": (1, "TimelineName"), "time_range": (3, "TimeRange")},
    "TimelineName": {"name": (1, "string")},
    "TimeRange": {"start": (1, "int64"), "end": (2, "int64")},
    "View": {"view_id": (1, "string"), "view_class": (2, "string"), "name": (3, "string"),
             "origin": (4, "string"), "visible": (5, "bool"), "reports": (6, ["ViewReport"])},
    "ViewReport": {"severity": (1, "string"), "summary": (2, "string"), "details": (3, "string")},
    "SaveScreenshotRequest": {"view_id": (1, "string")},
    "SaveScreenshotResponse": {"png": (1, "bytes")},
    "SetTimeCursorRequest": {"timeline": (2, "TimelineName"), "time": (3, "TimeInt"), "play_state": (5, "int32")},
    "TimeInt": {"time": (1, "int64")},
    "SetTimeCursorResponse": {},
}
#: ``PlayState.PLAY_STATE_PAUSED`` (an enum on the wire is its number)
PLAY_STATE_PAUSED = 1
_PACKAGE = "rerun.viewer_control.v1alpha1"
_ENVELOPES = ("ViewerControlRequest", "ViewerControlResponse")


def _protobuf():
    try:
        from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
    except ImportError:
        raise ArmbtError(f"armbt trace screenshot needs the protobuf runtime: {EXTRA_HINT}") from None
    return descriptor_pb2, descriptor_pool, message_factory


@lru_cache(maxsize=1)
def messages() -> dict[str, type]:
    """The message classes of :data:`VIEWER_CONTROL`, by name (built once, in a pool of their own)."""
    descriptor_pb2, descriptor_pool, message_factory = _protobuf()
    F = descriptor_pb2.FieldDescriptorProto
    scalars = {"string": F.TYPE_STRING, "bytes": F.TYPE_BYTES, "bool": F.TYPE_BOOL, "int32": F.TYPE_INT32,
               "int64": F.TYPE_INT64, "uint64": F.TYPE_UINT64}
    proto = descriptor_pb2.FileDescriptorProto(name="armbt/viewer_control.proto", package=_PACKAGE,
                                               syntax="proto3")
    for name, fields in VIEWER_CONTROL.items():
        message = proto.message_type.add(name=name)
        if name in _ENVELOPES:
            message.oneof_decl.add(name="kind")
        for field_name, (number, kind) in fields.items():
            repeated = isinstance(kind, list)
            kind = kind[0] if repeated else kind
            f = message.field.add(name=field_name, number=number,
                                  label=F.LABEL_REPEATED if repeated else F.LABEL_OPTIONAL)
            if kind in scalars:
                f.type = scalars[kind]
            else:
                f.type, f.type_name = F.TYPE_MESSAGE, f".{_PACKAGE}.{kind}"
            if name in _ENVELOPES:
                f.oneof_index = 0
    pool = descriptor_pool.DescriptorPool()
    pool.Add(proto)
    return {name: message_factory.GetMessageClass(pool.FindMessageTypeByName(f"{_PACKAGE}.{name}"))
            for name in VIEWER_CONTROL}


def request(op: str, **body: Any) -> bytes:
    """An encoded ViewerControlRequest: operation ``op`` (a field of the envelope) with its request."""
    m = messages()
    kind = VIEWER_CONTROL["ViewerControlRequest"][op][1]
    return m["ViewerControlRequest"](**{op: m[kind](**body)}).SerializeToString()


def set_time_request(timeline: str, value: int) -> bytes:
    """SetTimeCursorRequest: the cursor at ``value`` (nanoseconds on a duration timeline), paused."""
    m = messages()
    return request("set_time_cursor", timeline=m["TimelineName"](name=timeline), time=m["TimeInt"](time=int(value)),
                   play_state=PLAY_STATE_PAUSED)


def screenshot_request(view_id: str | None = None) -> bytes:
    """SaveScreenshotRequest of the whole viewer or one view (the web viewer answers with the PNG)."""
    return request("save_screenshot", **({"view_id": view_id} if view_id else {}))


def response(op: str, encoded: bytes):
    """The decoded answer to operation ``op`` out of an encoded ViewerControlResponse."""
    reply = messages()["ViewerControlResponse"].FromString(encoded)
    if reply.WhichOneof("kind") != op:
        raise ViewerError(f"the viewer answered {op} with {reply.WhichOneof('kind')}")
    return getattr(reply, op)


@dataclass
class Report:
    """A warning or error one view reported the last time it was drawn (the viewer's "!")."""

    severity: str
    summary: str
    details: str = ""


@dataclass
class ViewState:
    view_id: str
    kind: str
    name: str
    origin: str
    visible: bool
    reports: list[Report] = field(default_factory=list)


@dataclass
class LogLine:
    sequence: int
    level: str
    target: str
    message: str


def parse_views(state) -> list[ViewState]:
    """The views of a decoded GetStateResponse, with their reports."""
    return [ViewState(v.view_id, v.view_class, v.name, v.origin, v.visible,
                      [Report(r.severity, r.summary, r.details) for r in v.reports]) for v in state.views]


def timeline_end(state, timeline: str) -> int | None:
    """The last time a decoded GetStateResponse holds on ``timeline`` (over its open recordings)."""
    ends = [t.time_range.end for r in state.recordings for t in r.timelines
            if t.timeline.name == timeline and t.HasField("time_range")]
    return max(ends) if ends else None


# ---------------------------------------------------------------------------------------------
# child processes: the viewer's web server; the browser, through Playwright
# ---------------------------------------------------------------------------------------------
def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class _Child:
    """A child process whose output is collected by a thread (so it never blocks on a full pipe)."""

    def __init__(self, argv: list[str], what: str):
        self.what = what
        try:
            # its own session: stop() ends the whole group (the binary a launcher script may have
            # started) and nothing else
            self.proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                                         errors="replace", start_new_session=True)
        except OSError as error:
            raise ArmbtError(f"cannot start {what} ({argv[0]}): {error.strerror}") from None
        self.lines: list[str] = []
        self._cv = threading.Condition()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.proc.stderr:
            with self._cv:
                self.lines.append(line.rstrip("\n"))
                self._cv.notify_all()
        with self._cv:
            self._cv.notify_all()

    def wait_for(self, pattern: str, timeout: float) -> re.Match:
        """The first stderr line matching ``pattern``; the process dying or ``timeout`` is an error."""
        rx = re.compile(pattern)
        deadline = time.monotonic() + timeout
        seen = 0
        with self._cv:
            while True:
                for line in self.lines[seen:]:
                    m = rx.search(line)
                    if m:
                        return m
                seen = len(self.lines)
                if self.proc.poll() is not None:
                    tail = " | ".join(self.lines[-3:])
                    raise ArmbtError(f"{self.what} exited ({self.proc.returncode}) before it was ready: {tail}")
                left = deadline - time.monotonic()
                if left <= 0:
                    raise ArmbtError(f"{self.what} was not ready after {timeout:.0f} s")
                self._cv.wait(min(left, 0.5))

    def stop(self) -> None:
        import signal

        for sig in (signal.SIGTERM, signal.SIGKILL):
            try:
                os.killpg(self.proc.pid, sig)  # the group this child leads (start_new_session)
            except ProcessLookupError:
                break
            try:
                self.proc.wait(timeout=10)
                break
            except subprocess.TimeoutExpired:
                continue
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)  # helpers left behind by the leader, if any
        except (ProcessLookupError, PermissionError):
            pass


def find_chromium() -> str:
    """The Chromium binary's path: ``$ARMBT_CHROMIUM``, else the first of :data:`CHROMIUM_NAMES` on PATH."""
    env = os.environ.get("ARMBT_CHROMIUM")
    if env:
        path = shutil.which(env)
        if path is None:
            raise ArmbtError(f"ARMBT_CHROMIUM={env} is not an executable")
        return path
    for name in CHROMIUM_NAMES:
        path = shutil.which(name)
        if path:
            return path
    raise ArmbtError(f"no Chromium found: {INSTALL_HINT}")


def rerun_command() -> list[str]:
    """The rerun CLI of the installed rerun-sdk (the viewer of the version that wrote the file): its
    binary itself when it can be found, so no launcher process sits in between."""
    try:
        import rerun_cli

        exe = Path(rerun_cli.__file__).with_name("rerun")
        if os.access(exe, os.X_OK):
            return [str(exe)]
    except ImportError:
        pass
    exe = shutil.which("rerun")
    return [exe] if exe else [sys.executable, "-m", "rerun"]


def _sync_playwright():
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        raise ArmbtError(f"armbt trace screenshot needs Playwright: {EXTRA_HINT}") from None
    return sync_playwright


def _one_line(error: BaseException) -> str:
    """Playwright's message without its call log (the lines after the first)."""
    return (str(error).strip().splitlines() or [type(error).__name__])[0]


class Browser:
    """Headless Chromium (the system's binary, launched by Playwright on a throw-away profile) with
    one page; ``timeout``: seconds any one browser operation may take."""

    def __init__(self, width: int, height: int, timeout: float):
        chromium = find_chromium()
        self._playwright = _sync_playwright()().start()
        self.timeout = timeout
        try:
            self.browser = self._playwright.chromium.launch(executable_path=chromium, args=list(CHROMIUM_FLAGS),
                                                            timeout=timeout * 1000)
            self.page = self.browser.new_page(viewport={"width": width, "height": height}, device_scale_factor=1)
            self.page.set_default_timeout(timeout * 1000)
        except Exception as error:
            self.close()
            raise ArmbtError(f"cannot start chromium ({chromium}): {_one_line(error)}") from None

    def open(self, url: str) -> None:
        """Navigate the page to ``url``, waiting only until the server answered ("commit": the page's own
        load event waits on web fonts a closed network never serves)."""
        from playwright.sync_api import Error

        try:
            self.page.goto(url, wait_until="commit")
        except Error as error:
            raise ArmbtError(f"chromium could not open {url}: {_one_line(error)}") from None

    def set_size(self, width: int, height: int) -> None:
        """The page's size in CSS pixels (one device pixel each)."""
        self.page.set_viewport_size({"width": width, "height": height})

    def evaluate(self, expression: str, arg: Any = None) -> Any:
        """The value of a JavaScript expression (or of a function called with ``arg``) in the page."""
        from playwright.sync_api import Error

        try:
            return self.page.evaluate(expression, arg)
        except Error as error:
            raise ViewerError(_one_line(error).removeprefix("Error: ")) from None

    def close(self) -> None:
        try:
            if getattr(self, "browser", None) is not None:
                self.browser.close()
        finally:
            self._playwright.stop()


class WebViewerServer:
    """``rerun --serve-web FILE``: the web viewer's files and a gRPC proxy holding the recording."""

    def __init__(self, rrd: Path, timeout: float):
        self.grpc_port, self.web_port = _free_port(), _free_port()
        self.child = _Child([*rerun_command(), "--serve-web", "--port", str(self.grpc_port),
                             "--web-viewer-port", str(self.web_port), "--bind", "127.0.0.1", str(rrd)],
                            "rerun --serve-web")
        self.child.wait_for(r"Hosting a web-viewer", timeout)

    def url(self) -> str:
        data = f"rerun+http://127.0.0.1:{self.grpc_port}/proxy"
        # renderer=webgl: WebGPU crashes under SwiftShader; persist=0: never reuse a stored layout
        return (f"http://127.0.0.1:{self.web_port}/?url={urllib.parse.quote(data, safe='')}"
                "&renderer=webgl&persist=0")

    def close(self) -> None:
        self.child.stop()


# ---------------------------------------------------------------------------------------------
# the viewer's control API, called in the page
# ---------------------------------------------------------------------------------------------
#: one call of the handle: the request and the answer cross as base64 (a Uint8Array does not cross
#: Playwright's bridge as bytes); a viewer that never answers is an error after ``ms``
_CALL = """async ([request, ms]) => {
  const req = Uint8Array.from(atob(request), c => c.charCodeAt(0));
  const late = new Promise((_, no) => setTimeout(() => no(new Error(`no answer within ${ms / 1000} s`)), ms));
  let res;
  try { res = await Promise.race([window._handle.viewer_control(req), late]); }
  catch (e) { throw new Error(e.message || String(e)); }
  let s = '';
  for (let i = 0; i < res.length; i += 32768) s += String.fromCharCode.apply(null, res.subarray(i, i + 32768));
  return btoa(s);
}"""


class ViewerControl:
    """The web viewer's control API, called in the page through Playwright."""

    def __init__(self, browser: Browser):
        self.browser = browser

    def ready(self) -> bool:
        return bool(self.browser.evaluate("typeof window._handle === 'object' && window._handle !== null"))

    def panic(self) -> str | None:
        """The viewer's panic message if it crashed (the page then shows "Rerun has crashed")."""
        return self.browser.evaluate("window._handle && window._handle.has_panicked() ? "
                                     "(window._handle.panic_message() || 'panic') : null")

    def send(self, op: str, encoded: bytes):
        """Send an encoded request of operation ``op``; the decoded answer of the same operation."""
        ms = int(self.browser.timeout * 1000)
        reply = self.browser.evaluate(_CALL, [base64.b64encode(encoded).decode(), ms])
        return response(op, base64.b64decode(reply or ""))

    def call(self, op: str, **body: Any):
        return self.send(op, request(op, **body))

    def views(self) -> list[ViewState]:
        """Every view of the active blueprint with what it reports."""
        return parse_views(self.call("get_state"))

    def timeline_end(self, timeline: str) -> int | None:
        return timeline_end(self.call("get_state"), timeline)

    def recordings(self) -> list[str]:
        return [r.store_id for r in self.call("get_state").recordings]

    def set_time(self, timeline: str, value: int) -> None:
        self.send("set_time_cursor", set_time_request(timeline, value))

    def screenshot(self, view_id: str | None = None) -> bytes:
        """A PNG of the whole viewer or of one view, painted by the viewer after the call."""
        png = self.send("save_screenshot", screenshot_request(view_id)).png
        if not png.startswith(b"\x89PNG"):
            raise ViewerError("the viewer returned no PNG")
        return png

    def logs(self, after: int = 0) -> list[LogLine]:
        reply = self.call("get_logs", after_sequence=after)
        return [LogLine(e.sequence, e.level, e.target, e.message) for e in reply.entries]


# ---------------------------------------------------------------------------------------------
# the command
# ---------------------------------------------------------------------------------------------
@dataclass
class Shot:
    path: Path
    time: float
    view: str  # "" for the whole viewer
    reports: dict[str, list[Report]]  # view name -> its reports at that time


def parse_time(text: str, start: float, end: float) -> float:
    """``start``, ``end``, or seconds of robot time (``12.5`` or ``12.5s``), clamped to the recording."""
    word = text.strip().lower()
    if word == "start":
        return start
    if word == "end":
        return end
    try:
        value = float(word[:-1] if word.endswith("s") else word)
    except ValueError:
        raise ArmbtError(f"--time {text!r}: expected start, end or seconds of robot time (e.g. 12.5)") from None
    return min(max(value, start), end)


def smaller_png(png: bytes) -> bytes:
    """The same image, losslessly recompressed at zlib's highest level (about 30 % smaller than the
    viewer's own encoding: screenshots meant for a repository stay small)."""
    try:
        import cv2
        import numpy as np

        image = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_UNCHANGED)
        ok, buf = cv2.imencode(".png", image, [cv2.IMWRITE_PNG_COMPRESSION, 9])
    except Exception:  # pragma: no cover - opencv is a dependency; keep the viewer's bytes
        return png
    return buf.tobytes() if ok and len(buf) < len(png) else png


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "-", text).strip("-").lower() or "view"


class Screenshotter:
    """Opens one recording in the web viewer (its server, a browser, the page) and captures it.

    ``timeout``: seconds each wait (viewer start, recording fully loaded) may take.
    ``max_captures``: see :meth:`capture`.
    """

    def __init__(self, rrd: Path, *, width: int = 1600, height: int = 1000, timeout: float = 300.0,
                 max_captures: int = 6):
        self.rrd, self.timeout, self.max_captures = rrd, timeout, max_captures
        self.server = self.browser = None
        try:
            self.server = WebViewerServer(rrd, timeout=60.0)
            # one browser call may take a fifth of --timeout on a machine that starves the browser, a
            # minute at the least; a tiny page while the recording streams in: the viewer repaints on
            # every message, and a software-rendered full-size frame costs seconds
            self.browser = Browser(320, 200, timeout=max(60.0, timeout / 5))
            self.size = (width, height)
            self.browser.open(self.server.url())
            self.viewer = ViewerControl(self.browser)
        except BaseException:
            self.close()
            raise

    def _until(self, what: str, check) -> Any:
        deadline = time.monotonic() + self.timeout
        while True:
            panic = self.viewer.panic() if self.viewer.ready() else None
            if panic:
                raise ViewerError(f"the viewer crashed: {panic.splitlines()[0]}")
            value = check()
            if value:
                return value
            if time.monotonic() > deadline:
                raise ArmbtError(f"the viewer did not {what} within {self.timeout:.0f} s")
            time.sleep(1.0)

    def wait_loaded(self, last_time_ns: int, timeline: str) -> None:
        """Wait until the viewer runs, shows the recording and holds all of it: the proxy streams the
        file in, and the timeline grows until it reaches the file's last time."""
        self._until("start", self.viewer.ready)
        self._until("open the recording", lambda: self.viewer.recordings() and self.viewer.views())
        self._until("load the whole recording", lambda: (self.viewer.timeline_end(timeline) or -1) >= last_time_ns)
        self.browser.set_size(*self.size)

    def capture(self, view_id: str | None) -> bytes:
        """The viewer (or one view) once it has settled: images decode and panels lay out over a few
        frames after the cursor moves, so capture until two in a row are the same (at most
        ``max_captures`` times; then the last)."""
        last = None
        for _ in range(self.max_captures):
            png = self.viewer.screenshot(view_id)
            if png == last:
                return png
            last = png
            time.sleep(0.5)
        return last

    def close(self) -> None:
        for part in (self.browser, self.server):
            if part is not None:
                try:
                    part.close()
                except Exception:  # pragma: no cover - best effort at teardown
                    pass


def take(rrd: str | Path, out: str | Path, times: list[str], views: list[str], *, width: int = 1600,
         height: int = 1000, timeout: float = 300.0, log=print) -> tuple[list[Shot], list[LogLine]]:
    """Write one PNG per time and view (whole viewer when ``views`` is empty); return the shots with
    the reports of every view at each time, and the viewer's own warnings and errors."""
    from . import TIMELINE_TIME
    from .read import load

    # a missing browser, library or recording is one clear line before anything starts
    find_chromium()
    _sync_playwright()
    messages()
    rrd = Path(rrd)
    rec = load(rrd)
    start, end = rec.time_range()
    if start is None:
        raise ArmbtError(f"{rrd}: the recording has no {TIMELINE_TIME} timeline")
    wanted = [(t, parse_time(t, start, end)) for t in (times or ["end"])]
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    shooter = Screenshotter(rrd, width=width, height=height, timeout=timeout)
    shots: list[Shot] = []
    try:
        shooter.wait_loaded(int(round(end * 1e9)), TIMELINE_TIME)
        states = shooter.viewer.views()
        by_name = {v.name: v for v in states}
        missing = [v for v in views if v not in by_name]
        if missing:
            raise ArmbtError(f"no view named {missing[0]!r}; the views are: {', '.join(sorted(by_name))}")
        for text, seconds in wanted:
            shooter.viewer.set_time(TIMELINE_TIME, int(round(seconds * 1e9)))
            for name in views or [""]:
                png = shooter.capture(by_name[name].view_id if name else None)
                label = text if text in ("start", "end") else f"t{seconds:.2f}s"
                path = out / f"{rrd.stem}_{label}{'_' + _slug(name) if name else ''}.png"
                path.write_bytes(smaller_png(png))
                reports = {v.name: v.reports for v in shooter.viewer.views() if v.visible}
                shots.append(Shot(path, seconds, name, reports))
                log(f"{path}  ({seconds:.2f} s robot time{', view ' + name if name else ''}): "
                    f"{sum(len(r) for r in reports.values())} view reports")
        logs = [line for line in shooter.viewer.logs() if line.level in ("WARN", "ERROR")]
    finally:
        shooter.close()
    return shots, logs
