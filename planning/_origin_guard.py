"""A checking front for a web app served on localhost: Host, Origin and a secret path are checked
before a byte reaches the app.

Drake's meshcat server answers any ``Host`` and accepts a WebSocket from any ``Origin``;
``MeshcatParams`` only choose the listen host, the port and the URL it reports. So any page the
user visits could drive it: by a cross-site WebSocket to ``ws://localhost:<port>``, or by DNS
rebinding (``evil.example`` re-resolving to 127.0.0.1, which makes the page same-origin with the
server). :class:`OriginGuard` is a small reverse proxy on its own localhost port that forwards a
request to the app only when

- ``Host`` is one of the front's own names (``127.0.0.1``, ``localhost`` or ``[::1]``, with the
  front's port): a rebound page sends its own host name;
- ``Origin``, if sent, is the front's own origin, and a WebSocket upgrade must send one (browsers
  always do): a page elsewhere sends its origin;
- the path starts with ``/<token>/``, a random secret minted per front: a second layer, since a
  page elsewhere cannot read or guess it.

Only ``GET`` without a body is forwarded, one request per connection (the forwarded request asks
the app to close after answering, so no second request can follow unchecked); a WebSocket upgrade
that the app accepts is then relayed byte for byte both ways. Everything else is answered by the
front itself (403, or 400/405/431 for requests it will not parse) and never reaches the app.

The front keeps the page working unchanged: meshcat's page opens its WebSocket at its own
``location`` (``http`` replaced by ``ws``) and loads its script by a relative path, so both carry
the token prefix, which the front strips before forwarding.
"""

from __future__ import annotations

import asyncio
import hmac
import re
import secrets
import threading
from typing import NamedTuple

from robots.errors import InvalidParameter

__all__ = ["OriginGuard", "Refused", "LOCAL_NAMES"]

LOCAL_NAMES = ("127.0.0.1", "localhost", "[::1]")
"""Host names the front answers to (with its port)."""

MAX_HEAD_BYTES = 16 * 1024
"""Longest request head (request line and headers) the front reads."""

MAX_CONNECTIONS = 64
"""Connections served at once; further ones are closed at once."""

HEAD_TIMEOUT_S = 10.0
"""Time a client has to send its request head, and the app to answer with its head [s]."""

CONNECT_TIMEOUT_S = 5.0
"""Time to connect to the app [s]."""

RESPONSE_TIMEOUT_S = 120.0
"""Longest time an HTTP (not WebSocket) response may take to relay [s]."""

MAX_PAGE_BYTES = 1024 * 1024
"""Largest page the front reads whole to add its script to (meshcat's page is ~11 kB)."""

PAGE_PATHS = ("/", "/index.html", "/meshcat.html")
"""The app's page, which gets the front's ``page_script`` before its ``</body>``."""

_TOKEN_CHARS = re.compile(r"[A-Za-z0-9_-]{16,}")
_HEADER_NAME = re.compile(r"[!#$%&'*+\-.^_`|~0-9A-Za-z]+")
_TARGET = re.compile(r"/([^/?#]*)(.*)", re.DOTALL)
_CONTROL = re.compile(r"[\x00-\x08\x0a-\x1f\x7f]")
_SECURITY_HEADERS = (
    b"X-Frame-Options: DENY",
    b"Content-Security-Policy: frame-ancestors 'none'",
    b"Referrer-Policy: no-referrer",
)
_HOP_BY_HOP = {"connection", "keep-alive", "proxy-connection", "te", "trailer", "upgrade"}


class Refused(Exception):
    """A request the front answers itself instead of forwarding it.

    Attributes:
        status: HTTP status code of the answer (403, 400, 405, 431, 308 or 502).
        reason: Why, in a few words (the body of the answer).
        location: Where a redirect (308) points, else None.
    """

    _PHRASES = {
        308: "Permanent Redirect",
        400: "Bad Request",
        403: "Forbidden",
        405: "Method Not Allowed",
        431: "Request Header Fields Too Large",
        502: "Bad Gateway",
    }

    def __init__(self, status: int, reason: str, location: str | None = None) -> None:
        self.status = status
        self.reason = reason
        self.location = location
        super().__init__(f"{status} {reason}")

    def response(self) -> bytes:
        """The complete HTTP answer."""
        body = (self.reason + "\n").encode()
        lines = [
            f"HTTP/1.1 {self.status} {self._PHRASES.get(self.status, 'Error')}".encode(),
            b"Content-Type: text/plain; charset=utf-8",
            f"Content-Length: {len(body)}".encode(),
            b"Cache-Control: no-store",
            b"Connection: close",
            *_SECURITY_HEADERS,
        ]
        if self.status == 405:
            lines.append(b"Allow: GET")
        if self.location is not None:
            lines.append(f"Location: {self.location}".encode())
        return b"\r\n".join(lines) + b"\r\n\r\n" + body


async def _read_bounded(reader: asyncio.StreamReader, limit: int) -> tuple[bytes, bool]:
    """Read to the end of the stream or ``limit`` bytes; return the bytes and whether the end
    was reached."""
    data = bytearray()
    while len(data) < limit:
        chunk = await reader.read(limit - len(data))
        if not chunk:
            return bytes(data), True
        data += chunk
    return bytes(data), False


def _with_script(head: bytes, body: bytes, script: bytes) -> tuple[bytes, bytes]:
    """``script`` inserted before ``</body>`` of an HTML ``body``; its Content-Length fixed."""
    end = body.rfind(b"</body>")
    if end < 0:
        return head, body
    body = body[:end] + script + body[end:]
    lines = [
        line
        for line in head[:-4].split(b"\r\n")
        if line.partition(b":")[0].strip().lower() != b"content-length"
    ]
    lines.append(b"Content-Length: " + str(len(body)).encode())
    return b"\r\n".join(lines) + b"\r\n\r\n", body


class Screened(NamedTuple):
    """A request that passed the checks.

    Attributes:
        head: The request head to send to the app (Host rewritten, token stripped).
        upgrade: Whether it asks for a WebSocket.
        page: Whether it asks for the app's page (which may get the front's script).
    """

    head: bytes
    upgrade: bool
    page: bool = False


def _parse_head(raw: bytes) -> tuple[str, str, str, list[tuple[str, str]]]:
    """(method, target, version, [(lower-case name, value)]) of a request head."""
    text = raw.decode("latin-1")
    if not text.endswith("\r\n\r\n"):
        raise Refused(400, "incomplete request head")
    lines = text[:-4].split("\r\n")
    parts = lines[0].split(" ")
    if len(parts) != 3 or _CONTROL.search(lines[0]):
        raise Refused(400, "malformed request line")
    method, target, version = parts
    if version != "HTTP/1.1":
        raise Refused(400, "only HTTP/1.1 is served")
    headers = []
    for line in lines[1:]:
        name, colon, value = line.partition(":")
        if not colon or not _HEADER_NAME.fullmatch(name) or _CONTROL.search(value):
            raise Refused(400, "malformed header line")
        headers.append((name.lower(), value.strip(" \t")))
    return method, target, version, headers


class OriginGuard:
    """A checking reverse proxy on ``127.0.0.1`` in front of an app on a localhost port.

    It runs its own asyncio loop in a daemon thread from construction until :meth:`close`.

    Args:
        upstream_port: Port of the app on ``upstream_host``; None to set it later through the
            attribute (requests before then are answered 502).
        upstream_host: Address of the app (a loopback address).
        port: Port of the front; 0 (default): a free ephemeral port.
        token: The secret path segment; default: 32 random URL-safe characters.
        page_script: An HTML snippet (e.g. a ``<script>``) added before ``</body>`` of the app's
            page (:data:`PAGE_PATHS`), such as one that opens a collapsed control panel.

    Attributes:
        port: The front's port.
        token: The secret path segment.
        url: The address to open: ``http://127.0.0.1:<port>/<token>/``.
        allowed_hosts: The ``Host`` values accepted (lower case).
        allowed_origins: The ``Origin`` values accepted (lower case).
    """

    def __init__(
        self,
        upstream_port: int | None,
        *,
        upstream_host: str = "127.0.0.1",
        port: int = 0,
        token: str | None = None,
        page_script: bytes | None = None,
    ) -> None:
        if upstream_port is not None and not 0 < int(upstream_port) < 65536:
            raise InvalidParameter("upstream_port", upstream_port, "in [1, 65535]")
        if not (port == 0 or 1024 <= int(port) < 65536):
            raise InvalidParameter("port", port, "0 or in [1024, 65535]")
        token = secrets.token_urlsafe(24) if token is None else token
        if not _TOKEN_CHARS.fullmatch(token):
            raise InvalidParameter("token", token, "16 or more characters of [A-Za-z0-9_-]")
        self.upstream_port = None if upstream_port is None else int(upstream_port)
        self.upstream_host = upstream_host
        self.token = token
        self.page_script = page_script
        self._tasks: set[asyncio.Task] = set()
        self._streams: set[asyncio.StreamWriter] = set()
        self._server: asyncio.Server | None = None
        self._closed = False
        self._loop = asyncio.new_event_loop()
        self._thread = threading.Thread(
            target=self._loop.run_forever, name="origin-guard", daemon=True
        )
        self._thread.start()
        try:
            future = asyncio.run_coroutine_threadsafe(self._listen(int(port)), self._loop)
            self.port = future.result(timeout=CONNECT_TIMEOUT_S)
        except OSError as e:
            self._stop_loop()
            raise InvalidParameter("port", port, "a free localhost port", str(e)) from e
        except BaseException:
            self._stop_loop()
            raise
        self.allowed_hosts = frozenset(f"{name}:{self.port}" for name in LOCAL_NAMES)
        self.allowed_origins = frozenset(f"http://{host}" for host in self.allowed_hosts)
        self.url = f"http://127.0.0.1:{self.port}/{self.token}/"

    async def _listen(self, port: int) -> int:
        self._server = await asyncio.start_server(
            self._serve, "127.0.0.1", port, limit=MAX_HEAD_BYTES
        )
        return self._server.sockets[0].getsockname()[1]

    def screen(self, raw_head: bytes) -> Screened:
        """Check a request head; return what to forward, or raise :class:`Refused`."""
        method, target, _, headers = _parse_head(raw_head)
        names = [name for name, _ in headers]
        hosts = [value for name, value in headers if name == "host"]
        if len(hosts) != 1:
            raise Refused(400, "expected exactly one Host header")
        if hosts[0].lower() not in self.allowed_hosts:
            raise Refused(403, "Host is not this server")
        origins = [value for name, value in headers if name == "origin"]
        if len(origins) > 1:
            raise Refused(400, "more than one Origin header")
        if origins and origins[0].lower() not in self.allowed_origins:
            raise Refused(403, "Origin is not this server")
        if method != "GET":
            raise Refused(405, "only GET is served")
        if "transfer-encoding" in names or any(
            name == "content-length" and value != "0" for name, value in headers
        ):
            raise Refused(400, "a GET request has no body")
        connection = {
            word.strip().lower()
            for name, value in headers
            if name == "connection"
            for word in value.split(",")
        }
        upgrade = "upgrade" in connection and any(
            name == "upgrade" and value.lower() == "websocket" for name, value in headers
        )
        if upgrade and not origins:
            raise Refused(403, "a WebSocket must state its Origin")
        match = _TARGET.fullmatch(target)
        if match is None:
            raise Refused(400, "expected a path")
        segment, rest = match.groups()
        if not hmac.compare_digest(segment.encode(), self.token.encode()):
            raise Refused(403, "unknown path")
        if not rest.startswith("/"):
            raise Refused(308, "moved", location=f"/{self.token}/{rest}")
        lines = [f"GET {rest} HTTP/1.1", f"Host: {self.upstream_host}:{self.upstream_port}"]
        if origins:
            lines.append(f"Origin: http://{self.upstream_host}:{self.upstream_port}")
        for name, value in headers:
            if name not in _HOP_BY_HOP and name not in ("host", "origin"):
                lines.append(f"{name}: {value}")
        lines += ["Connection: Upgrade", "Upgrade: websocket"] if upgrade else ["Connection: close"]
        page = not upgrade and rest.partition("?")[0] in PAGE_PATHS
        return Screened(("\r\n".join(lines) + "\r\n\r\n").encode("latin-1"), upgrade, page)

    async def _serve(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        task = asyncio.current_task()
        if len(self._tasks) >= MAX_CONNECTIONS or task is None:
            writer.close()
            return
        self._tasks.add(task)
        self._streams.add(writer)
        upstream: asyncio.StreamWriter | None = None
        try:
            try:
                raw = await asyncio.wait_for(reader.readuntil(b"\r\n\r\n"), HEAD_TIMEOUT_S)
                request = self.screen(raw)
                if self.upstream_port is None:
                    raise Refused(502, "the app is not running yet")
            except asyncio.LimitOverrunError:
                raise Refused(431, "request head too large") from None
            except (asyncio.IncompleteReadError, TimeoutError):
                return
            up_reader, upstream = await self._connect()
            self._streams.add(upstream)
            upstream.write(request.head)
            await upstream.drain()
            head = await self._response_head(up_reader)
            switching = request.upgrade and head.startswith(b"HTTP/1.1 101")
            if request.page and self.page_script and head.startswith(b"HTTP/1.1 200"):
                body, whole = await asyncio.wait_for(
                    _read_bounded(up_reader, MAX_PAGE_BYTES), RESPONSE_TIMEOUT_S
                )
                if whole:
                    head, body = _with_script(head, body, self.page_script)
                writer.write(self._rewrite_response_head(head, False) + body)
                await writer.drain()
                await asyncio.wait_for(self._pipe(up_reader, writer), RESPONSE_TIMEOUT_S)
                return
            writer.write(self._rewrite_response_head(head, switching))
            await writer.drain()
            if switching:
                await self._splice(reader, writer, up_reader, upstream)
            else:
                await asyncio.wait_for(self._pipe(up_reader, writer), RESPONSE_TIMEOUT_S)
        except Refused as refusal:
            if not self._closed:
                writer.write(refusal.response())
                try:
                    await writer.drain()
                except ConnectionError:
                    pass  # the client went away
        except (ConnectionError, TimeoutError):
            pass  # the client or the app went away
        finally:
            for w in (writer, upstream):
                if w is not None:
                    w.close()
                    self._streams.discard(w)
            self._tasks.discard(task)

    async def _connect(self) -> tuple[asyncio.StreamReader, asyncio.StreamWriter]:
        try:
            return await asyncio.wait_for(
                asyncio.open_connection(
                    self.upstream_host, self.upstream_port, limit=4 * MAX_HEAD_BYTES
                ),
                CONNECT_TIMEOUT_S,
            )
        except (OSError, TimeoutError) as e:
            raise Refused(502, f"the app does not answer ({type(e).__name__})") from e

    @staticmethod
    async def _response_head(reader: asyncio.StreamReader) -> bytes:
        try:
            return await asyncio.wait_for(reader.readuntil(b"\r\n\r\n"), HEAD_TIMEOUT_S)
        except (asyncio.IncompleteReadError, asyncio.LimitOverrunError, TimeoutError):
            raise Refused(502, "the app sent no valid answer") from None

    @staticmethod
    def _rewrite_response_head(head: bytes, switching: bool) -> bytes:
        """The app's response head, with ``Connection: close`` (unless it switches to a
        WebSocket) and headers that forbid framing and referrers."""
        lines = head[:-4].split(b"\r\n")
        kept = [lines[0]]
        for line in lines[1:]:
            name = line.partition(b":")[0].strip().lower()
            if name in (b"x-frame-options", b"content-security-policy", b"referrer-policy"):
                continue
            if not switching and name in (b"connection", b"keep-alive"):
                continue
            kept.append(line)
        if not switching:
            kept.append(b"Connection: close")
        kept += _SECURITY_HEADERS
        return b"\r\n".join(kept) + b"\r\n\r\n"

    @staticmethod
    async def _pipe(reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        while data := await reader.read(65536):
            writer.write(data)
            await writer.drain()

    async def _splice(self, reader, writer, up_reader, upstream) -> None:
        """Relay both ways until either side closes."""
        pipes = [
            asyncio.ensure_future(self._pipe(reader, upstream)),
            asyncio.ensure_future(self._pipe(up_reader, writer)),
        ]
        try:
            done, _ = await asyncio.wait(pipes, return_when=asyncio.FIRST_COMPLETED)
            for pipe in done:
                pipe.result()  # a lost connection ends the relay; anything else is a bug
        finally:
            for pipe in pipes:
                pipe.cancel()
            await asyncio.gather(*pipes, return_exceptions=True)

    def close(self) -> None:
        """Stop listening, drop every connection and end the loop's thread."""
        if self._closed:
            return
        self._closed = True

        async def stop() -> None:
            if self._server is not None:
                self._server.close()
            # Closing the streams ends every handler (its reads see the end of the stream);
            # cancelling them instead makes asyncio's stream callback log each cancellation.
            for stream in list(self._streams):
                stream.close()
            tasks = list(self._tasks)
            if tasks:
                _, pending = await asyncio.wait(tasks, timeout=1.0)
                for task in pending:
                    task.cancel()

        try:
            asyncio.run_coroutine_threadsafe(stop(), self._loop).result(timeout=CONNECT_TIMEOUT_S)
        finally:
            self._stop_loop()

    def _stop_loop(self) -> None:
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(timeout=CONNECT_TIMEOUT_S)
        if not self._thread.is_alive():
            self._loop.close()

    def __enter__(self) -> OriginGuard:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
