"""``armbt trace screenshot`` without a browser: the viewer-control messages it sends are the bytes rerun's own
Python client sends for the same operations, the answers it reads are read the same way by rerun's client
(both through a gRPC endpoint standing in for the viewer), and a user mistake is one line before any process
starts."""

from __future__ import annotations

import sys

import pytest

from armbt.trace.screenshot import (
    Report,
    messages,
    parse_time,
    parse_views,
    request,
    response,
    screenshot_request,
    set_time_request,
    timeline_end,
)

SERVICE = "rerun.viewer_control.v1alpha1.ViewerControlService"


class FakeViewer:
    """A gRPC endpoint serving the viewer-control RPC: it keeps every request's bytes and answers each
    with the next encoded response queued in ``answers``."""

    def __init__(self):
        from concurrent import futures

        import grpc

        self.requests: list[bytes] = []
        self.answers: list[bytes] = []

        def viewer_control(encoded: bytes, context) -> bytes:  # no (de)serializers: bytes in, bytes out
            self.requests.append(encoded)
            if not self.answers:
                context.abort(grpc.StatusCode.UNIMPLEMENTED, "no answer queued")
            return self.answers.pop(0)

        handler = grpc.method_handlers_generic_handler(
            SERVICE, {"ViewerControl": grpc.unary_unary_rpc_method_handler(viewer_control)})
        self.server = grpc.server(futures.ThreadPoolExecutor(max_workers=2))
        self.server.add_generic_rpc_handlers((handler,))
        port = self.server.add_insecure_port("127.0.0.1:0")
        self.server.start()
        self.url = f"rerun+http://127.0.0.1:{port}/proxy"

    def answer(self, op: str, **body) -> None:
        m = messages()
        kind = type(getattr(m["ViewerControlResponse"](), op))
        self.answers.append(m["ViewerControlResponse"](**{op: kind(**body)}).SerializeToString())


@pytest.fixture
def viewer():
    pytest.importorskip("grpc")
    fake = FakeViewer()
    yield fake
    fake.server.stop(None)


@pytest.fixture
def client(viewer):
    try:
        from rerun.experimental import ViewerClient
    except ImportError:  # pragma: no cover - rerun-sdk is a dependency
        pytest.skip("rerun.experimental.ViewerClient is not available")
    return ViewerClient.connect(viewer.url)


def test_requests_are_what_reruns_own_client_sends(viewer, client):
    viewer.answer("set_time_cursor")
    client.set_time("robot_time", duration=12.5, play_state="paused")
    viewer.answer("get_state")
    client.get_state()
    viewer.answer("get_logs")
    client.get_logs(after_sequence=41)
    assert viewer.requests == [set_time_request("robot_time", 12_500_000_000), request("get_state"),
                               request("get_logs", after_sequence=41)]


def test_screenshot_request_of_one_view(viewer, client):
    view = "e55bd58e-661c-48a6-8958-6a5edef8db0d"
    viewer.answer("save_screenshot", png=b"\x89PNG")
    client.take_screenshot(view)
    viewer.answer("save_screenshot", png=b"\x89PNG")
    client.take_screenshot()
    assert viewer.requests == [screenshot_request(view), screenshot_request()]
    sent = messages()["ViewerControlRequest"].FromString(viewer.requests[0])
    assert sent.WhichOneof("kind") == "save_screenshot" and sent.save_screenshot.view_id == view


def _state():
    m = messages()
    report = m["ViewReport"](severity="error", summary='No transform path from "tf#/world/board"',
                             details="the board's frame")
    views = [m["View"](view_id="id-3d", view_class="3D", name="world", origin="/world", visible=True,
                       reports=[report]),
             m["View"](view_id="id-log", view_class="TextLog", name="log", origin="/log")]
    timelines = [m["Timeline"](timeline=m["TimelineName"](name=name), time_range=m["TimeRange"](start=0, end=end))
                 for name, end in (("tick", 2195), ("robot_time", 43_900_000_000))]
    return {"recordings": [m["Recording"](store_id="Recording:armbt:1830B33B", timelines=timelines)],
            "views": views}


def test_the_state_is_read_as_reruns_own_client_reads_it(viewer, client):
    viewer.answer("get_state", **_state())
    theirs = client.get_state()
    ours = response("get_state", messages()["ViewerControlResponse"](get_state=_state()).SerializeToString())
    views = parse_views(ours)
    assert [(v.view_id, v.kind, v.name, v.origin, v.visible) for v in views] == \
        [(v.view_id, v.view_class, v.name, v.origin, v.visible) for v in theirs.views] == \
        [("id-3d", "3D", "world", "/world", True), ("id-log", "TextLog", "log", "/log", False)]
    assert views[0].reports == [Report(r.severity, r.summary, r.details) for r in theirs.views[0].reports] == \
        [Report("error", 'No transform path from "tf#/world/board"', "the board's frame")]
    assert views[1].reports == [] == theirs.views[1].reports
    [recording] = theirs.recordings
    assert [r.store_id for r in ours.recordings] == [recording.store_id]
    assert timeline_end(ours, "robot_time") == next(t.end for t in recording.timelines if t.name == "robot_time") \
        == 43_900_000_000
    assert timeline_end(ours, "tick") == 2195 and timeline_end(ours, "log_time") is None


def test_the_png_and_the_log_are_read_as_reruns_own_client_reads_them(viewer, client):
    png = b"\x89PNG\r\n\x1a\n" + bytes(range(256)) * 4
    viewer.answer("save_screenshot", png=png)
    assert client.take_screenshot() == png == response(
        "save_screenshot", messages()["ViewerControlResponse"](save_screenshot={"png": png}).SerializeToString()).png
    entries = [{"sequence": 7, "level": "WARN", "target": "re_viewer", "message": "Unhandled egui viewport command"},
               {"sequence": 9, "level": "ERROR", "target": "re_renderer", "message": "shader compile"}]
    viewer.answer("get_logs", entries=entries)
    theirs = client.get_logs()
    ours = response("get_logs", messages()["ViewerControlResponse"](get_logs={"entries": entries}).SerializeToString())
    assert [(e.sequence, e.level, e.target, e.message) for e in ours.entries] == \
        [(e.sequence, e.level, e.target, e.message) for e in theirs] == [tuple(e.values()) for e in entries]


def test_an_answer_to_another_operation_is_an_error():
    from armbt.trace.screenshot import ViewerError

    encoded = messages()["ViewerControlResponse"](get_state={}).SerializeToString()
    with pytest.raises(ViewerError, match="answered save_screenshot with get_state"):
        response("save_screenshot", encoded)


def test_times():
    assert parse_time("start", 0.0, 43.9) == 0.0
    assert parse_time("end", 0.0, 43.9) == 43.9
    assert parse_time("12.5", 0.0, 43.9) == 12.5 and parse_time("12.5s", 0.0, 43.9) == 12.5
    assert parse_time("99", 0.0, 43.9) == 43.9  # clamped to the recording
    from armbt.errors import ArmbtError

    with pytest.raises(ArmbtError, match="expected start, end or seconds"):
        parse_time("noon", 0.0, 43.9)


def test_missing_browser_is_one_line_before_anything_starts(tmp_path, monkeypatch, capsys):
    from armbt.cli import main

    monkeypatch.setenv("ARMBT_CHROMIUM", str(tmp_path / "no-such-chromium"))
    assert main(["trace", "screenshot", str(tmp_path / "run.rrd"), "--out", str(tmp_path / "shots")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no-such-chromium is not an executable" in err[0]
    assert not (tmp_path / "shots").exists()


def test_missing_playwright_is_one_line_naming_the_extra(tmp_path, monkeypatch, capsys):
    from armbt.cli import main

    monkeypatch.setenv("ARMBT_CHROMIUM", sys.executable)  # an executable, so the library is what is missing
    monkeypatch.setitem(sys.modules, "playwright.sync_api", None)  # import fails as if not installed
    assert main(["trace", "screenshot", str(tmp_path / "run.rrd"), "--out", str(tmp_path / "shots")]) != 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "needs Playwright" in err[0] and "armbt[screenshot]" in err[0]
    assert not (tmp_path / "shots").exists()


def test_help_says_what_it_needs(capsys):
    from armbt.cli import main

    with pytest.raises(SystemExit):
        main(["trace", "screenshot", "--help"])
    out = capsys.readouterr().out
    assert "apt-get install -y chromium" in out and "renderer=webgl" in out and "--time" in out
    assert "armbt[screenshot]" in out


def test_pngs_are_recompressed_without_loss():
    import cv2
    import numpy as np

    from armbt.trace.screenshot import smaller_png

    image = np.zeros((120, 200, 3), np.uint8)
    image[20:60, 30:150] = (40, 200, 90)
    image[70:110, ::7] = (250, 250, 250)
    ok, loose = cv2.imencode(".png", image, [cv2.IMWRITE_PNG_COMPRESSION, 0])
    tight = smaller_png(loose.tobytes())
    assert len(tight) < len(loose)
    assert np.array_equal(cv2.imdecode(np.frombuffer(tight, np.uint8), cv2.IMREAD_UNCHANGED), image)
