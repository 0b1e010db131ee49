"""The studio's page is bound to its own origin: raw HTTP and WebSocket clients, written by hand
with ``socket``, probe it the way a hostile web page (cross-site WebSocket, DNS rebinding) would.

Every socket has a 5 s timeout; no test waits longer than that for the server.
"""

from __future__ import annotations

import base64
import math
import os
import re
import socket
import struct
import time
import urllib.parse
import urllib.request

import pytest

from planning.studio import SLIDERS, VALIDATE_BUTTON, Studio
from robots.errors import PlanningFailed

LAYOUT = ((9.4, 0.0, "opp"),)
TIMEOUT_S = 5.0


class Recorder:
    """A stand-in for the Drake validation: records the throws it gets, raises ``error``."""

    def __init__(self) -> None:
        self.throws = []
        self.error: BaseException | None = None

    def __call__(self, throw, layout):
        self.throws.append(throw)
        if self.error is not None:
            raise self.error
        return "validated", None


@pytest.fixture(scope="module")
def recorder():
    return Recorder()


@pytest.fixture(scope="module")
def studio(recorder):
    with Studio(LAYOUT, validate=recorder) as s:
        yield s


def address(studio) -> tuple[int, str]:
    """(port, path with the token) of the studio's page."""
    url = urllib.parse.urlsplit(studio.url)
    return url.port, url.path


def request(port: int, head: str) -> tuple[socket.socket, bytes]:
    """Send a request head to 127.0.0.1:``port``; return the socket and the response head."""
    sock = socket.create_connection(("127.0.0.1", port), timeout=TIMEOUT_S)
    sock.sendall(head.encode("latin-1"))
    data = b""
    while not data.endswith(b"\r\n\r\n"):  # byte by byte: a WebSocket frame may follow
        chunk = sock.recv(1)
        if not chunk:
            break
        data += chunk
    return sock, data


def status(response: bytes) -> int:
    match = re.match(rb"HTTP/1\.1 (\d{3}) ", response)
    assert match, f"not an HTTP response: {response[:80]!r}"
    return int(match.group(1))


def get(port: int, path: str, host: str) -> bytes:
    sock, response = request(port, f"GET {path} HTTP/1.1\r\nHost: {host}\r\n\r\n")
    sock.close()
    return response


def ws_open(port: int, path: str, host: str, origin: str | None) -> tuple[socket.socket, bytes]:
    """A WebSocket handshake as a browser sends it (with ``Origin``, unless None)."""
    key = base64.b64encode(os.urandom(16)).decode()
    head = (
        f"GET {path} HTTP/1.1\r\nHost: {host}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
        f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n"
    )
    if origin is not None:
        head += f"Origin: {origin}\r\n"
    return request(port, head + "\r\n")


def ws_send(sock: socket.socket, payload: bytes) -> None:
    """One masked binary frame (client to server)."""
    mask = os.urandom(4)
    size = len(payload)
    header = bytes([0x82]) + (
        bytes([0x80 | size]) if size < 126 else bytes([0x80 | 126]) + struct.pack(">H", size)
    )
    sock.sendall(header + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(payload)))


def ws_receive(sock: socket.socket) -> tuple[int, bytes]:
    """(opcode, payload) of one unmasked frame from the server."""

    def exactly(n: int) -> bytes:
        data = b""
        while len(data) < n:
            chunk = sock.recv(n - len(data))
            assert chunk, "connection closed mid-frame"
            data += chunk
        return data

    first, second = exactly(2)
    size = second & 0x7F
    if size == 126:
        size = struct.unpack(">H", exactly(2))[0]
    elif size == 127:
        size = struct.unpack(">Q", exactly(8))[0]
    return first & 0x0F, exactly(size)


def msgpack_map(items: dict) -> bytes:
    """The msgpack encoding of a small map of short strings and floats (what meshcat's page
    sends for a slider or a button)."""
    out = bytes([0x80 | len(items)])
    for key, value in items.items():
        for x in (key, value):
            if isinstance(x, str):
                out += bytes([0xA0 | len(x.encode())]) + x.encode()
            else:
                out += b"\xcb" + struct.pack(">d", x)
    return out


def page_connection(studio) -> socket.socket:
    """A WebSocket as the studio's own page opens it; the handshake must succeed."""
    port, path = address(studio)
    sock, response = ws_open(port, path, f"127.0.0.1:{port}", f"http://127.0.0.1:{port}")
    assert status(response) == 101
    return sock


def wait_until(condition, what: str) -> None:
    deadline = time.monotonic() + TIMEOUT_S
    while not condition():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.01)


def test_websocket_from_a_foreign_origin_is_refused(studio):
    """A page on evil.example opening a WebSocket to the studio gets 403, not an upgrade."""
    port, path = address(studio)
    sock, response = ws_open(port, path, f"127.0.0.1:{port}", "http://evil.example")
    sock.close()
    assert status(response) == 403


def test_websocket_from_the_served_origin_is_accepted(studio):
    """The studio's own page gets its WebSocket (101) and the scene arrives through it."""
    port, path = address(studio)
    for name in ("127.0.0.1", "localhost"):
        host = f"{name}:{port}"
        sock, response = ws_open(port, path, host, f"http://{host}")
        assert status(response) == 101
        opcode, payload = ws_receive(sock)
        sock.close()
        assert opcode in (1, 2) and payload  # a meshcat message (msgpack)


def test_websocket_without_origin_is_refused(studio):
    """Browsers always state the Origin of a WebSocket; a handshake without one is refused."""
    port, path = address(studio)
    sock, response = ws_open(port, path, f"127.0.0.1:{port}", None)
    sock.close()
    assert status(response) == 403


@pytest.mark.parametrize("host", ["evil.example", "evil.example:{port}", "127.0.0.1:1"])
def test_dns_rebinding_host_is_refused(studio, host):
    """A request naming another host (a rebound domain, or another port) is refused, both for
    the page and for the WebSocket, even with the right token."""
    port, path = address(studio)
    host = host.format(port=port)
    assert status(get(port, path, host)) == 403
    sock, response = ws_open(port, path, host, f"http://{host}")
    sock.close()
    assert status(response) == 403


@pytest.mark.parametrize("path", ["/", "/index.html", "/{wrong}/", "/{token}x/"])
def test_path_without_the_token_is_refused(studio, path):
    """The page is served only under its secret path."""
    port, token_path = address(studio)
    token = token_path.strip("/")
    wrong = "A" * len(token)
    assert status(get(port, path.format(wrong=wrong, token=token), f"127.0.0.1:{port}")) == 403


def test_page_and_its_script_are_served_through_the_front(studio):
    """The page loads (with headers that forbid framing) and so does the script it references
    by a relative path; the address without its last slash redirects to the page."""
    with urllib.request.urlopen(studio.url, timeout=TIMEOUT_S) as response:
        html = response.read().decode()
        assert response.headers["X-Frame-Options"] == "DENY"
    assert "MeshCat" in html
    script = re.search(r'<script[^>]*src="([^"]+)"', html).group(1)
    assert not script.startswith(("/", "http"))
    with urllib.request.urlopen(studio.url + script, timeout=TIMEOUT_S) as response:
        assert response.status == 200 and len(response.read()) > 1000
    port, path = address(studio)
    response = get(port, path.rstrip("/"), f"localhost:{port}")
    assert status(response) == 308 and f"Location: {path}\r\n".encode() in response


def test_the_page_opens_its_controls(studio):
    """meshcat starts with the sliders collapsed behind "Open Controls"; the front adds the
    studio's script to the page, just before </body>, with the Content-Length of the new page."""
    from planning.studio import OPEN_CONTROLS

    with urllib.request.urlopen(studio.url, timeout=TIMEOUT_S) as response:
        body = response.read()
        length = int(response.headers["Content-Length"])
    assert length == len(body)
    assert body.count(OPEN_CONTROLS) == 1
    assert body.index(OPEN_CONTROLS) + len(OPEN_CONTROLS) == body.rindex(b"</body>")


def test_only_get_is_forwarded(studio):
    """A POST (a cross-site form could send one) is refused with 405."""
    port, path = address(studio)
    sock, response = request(
        port, f"POST {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nContent-Length: 0\r\n\r\n"
    )
    sock.close()
    assert status(response) == 405


def test_meshcat_itself_listens_on_loopback_behind_the_front(studio):
    """Meshcat's own port is not the page's, and it listens on 127.0.0.1 only."""
    port, _ = address(studio)
    inner = studio.meshcat.port()
    assert inner != port
    if not os.path.exists("/proc/net/tcp"):
        pytest.skip("needs Linux's /proc/net/tcp")
    listening = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        if os.path.exists(table):
            with open(table) as f:
                for line in f.readlines()[1:]:
                    local, state = line.split()[1], line.split()[3]
                    ip, hex_port = local.split(":")
                    if state == "0A" and int(hex_port, 16) == inner:
                        listening.add(ip)
    assert listening == {"0100007F"}  # 127.0.0.1, little-endian hex


def test_slider_value_sent_by_the_page_is_clamped(studio, recorder):
    """The page (or anyone with its WebSocket) can send any slider value; U0 = 1e200 is clamped
    to the slider's 2.7 m/s, the status says so, and the validation button gets the clamped
    throw; its CurlbotError is shown in the status."""
    sock = page_connection(studio)
    try:
        ws_send(sock, msgpack_map({"type": "slider", "name": SLIDERS[1], "value": 1e200}))
        wait_until(lambda: studio.meshcat.GetSliderValue(SLIDERS[1]) > 3.0, "the slider message")
        state = studio.poll()
        assert state.throw.speed == 2.7
        assert "U0 [m/s] = 1e+200 clamped to 2.7" in state.message
        assert studio.meshcat.GetSliderValue(SLIDERS[1]) == pytest.approx(2.7)

        recorder.error = PlanningFailed("no convergence")
        clicks = studio.meshcat.GetButtonClicks(VALIDATE_BUTTON)
        ws_send(sock, msgpack_map({"type": "button", "name": VALIDATE_BUTTON}))
        wait_until(lambda: studio.meshcat.GetButtonClicks(VALIDATE_BUTTON) > clicks, "the click")
        state = studio.poll()
    finally:
        sock.close()
        recorder.error = None
    assert recorder.throws[-1].speed == 2.7
    assert "Validate in Drake: no convergence" in state.message


def test_nan_sent_by_the_page_is_an_error_in_the_status(studio):
    """U0 = NaN from the page is refused in the status; the throw and the slider keep their
    last value."""
    before = studio.set_throw(0.0, 1.1, 0.0).throw
    sock = page_connection(studio)
    try:
        ws_send(sock, msgpack_map({"type": "slider", "name": SLIDERS[1], "value": math.nan}))
        wait_until(lambda: math.isnan(studio.meshcat.GetSliderValue(SLIDERS[1])), "the message")
        state = studio.poll()
    finally:
        sock.close()
    assert state.throw == before
    assert "U0 [m/s] = nan is invalid" in state.message and "kept 1.1" in state.message
    assert studio.meshcat.GetSliderValue(SLIDERS[1]) == pytest.approx(1.1)


def test_unexpected_error_of_a_button_is_shown_and_the_studio_keeps_serving(
    studio, recorder, capfd
):
    """A bug in a button's handler (not a CurlbotError) does not end the loop: its traceback
    goes to stderr and its summary to the status."""
    recorder.error = RuntimeError("a bug")
    sock = page_connection(studio)
    try:
        clicks = studio.meshcat.GetButtonClicks(VALIDATE_BUTTON)
        ws_send(sock, msgpack_map({"type": "button", "name": VALIDATE_BUTTON}))
        wait_until(lambda: studio.meshcat.GetButtonClicks(VALIDATE_BUTTON) > clicks, "the click")
        studio.run(period_s=0.01, duration_s=0.2)
    finally:
        sock.close()
        recorder.error = None
    assert "internal error RuntimeError: a bug" in studio.state().message
    err = capfd.readouterr().err
    assert "Traceback" in err and "RuntimeError: a bug" in err
    assert studio.set_throw(0.0, 1.0, 0.0).message == ""  # and it still serves


def test_guard_screens_request_heads():
    """The checks on their own: the forwarded head names the app, without the token."""
    from planning._origin_guard import OriginGuard, Refused

    with OriginGuard(9, token="t" * 20) as guard:
        p = guard.port
        ok = guard.screen(f"GET /{'t' * 20}/x?y=1 HTTP/1.1\r\nHost: [::1]:{p}\r\n\r\n".encode())
        assert ok.head.startswith(b"GET /x?y=1 HTTP/1.1\r\nHost: 127.0.0.1:9\r\n")
        assert b"Connection: close" in ok.head and not ok.upgrade
        for head, code in [
            (f"GET /{'t' * 20}/ HTTP/1.1\r\nHost: localhost:{p}\r\nHost: x\r\n\r\n", 400),
            (f"GET /{'t' * 20}/ HTTP/1.1\r\n Host: localhost:{p}\r\n\r\n", 400),
            (f"GET /{'t' * 20}/ HTTP/1.0\r\nHost: localhost:{p}\r\n\r\n", 400),
            (f"GET /{'t' * 20}/ HTTP/1.1\r\nHost: localhost:{p}\r\nOrigin: null\r\n\r\n", 403),
            (
                f"GET /{'t' * 20}/ HTTP/1.1\r\nHost: localhost:{p}\r\n"
                "Transfer-Encoding: chunked\r\n\r\n",
                400,
            ),
        ]:
            with pytest.raises(Refused) as refused:
                guard.screen(head.encode())
            assert refused.value.status == code
