"""The lab's web server (Tornado): the page, the report viewer's script and stylesheet, the saved
snapshots, and one WebSocket per browser.

Why Tornado: one package gives the HTTP server, the WebSocket server and a WebSocket client (the
browser test and the benchmark drive the real server with it), on asyncio, with nothing else
to install: it is already a dependency of Jupyter's kernel and of Dask (docs/lab.md).

Routes: ``/`` redirects to ``/lab/``, the page; ``/viewer.js`` and ``/style.css`` are the report's
own files (``comparison.site``, served from the package, not copied); ``/lab/lab.js`` and
``/lab/lab.css`` the page's; ``/lab/values/<name>.js`` registers a 1 x 1 placeholder of each viewer
image so that the viewer starts before the first frame; ``/snapshots/...`` the saved states;
``/ws`` the WebSocket (messages: ``lab.engine``). Every message is parsed and validated; a bad one
is answered with an error message and the connection stays open. At most :data:`MAX_CLIENTS`
browsers at once.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import socket
from importlib import resources
from typing import Any

import tornado.httpserver
import tornado.netutil
import tornado.web
import tornado.websocket

from comparison.site.viewer_block import viewer_script

from .engine import ClientSession, LabEngine
from .page import lab_page

__all__ = ["MAX_CLIENTS", "MAX_MESSAGE_BYTES", "LabServer", "make_app"]

#: Browsers served at once; one more is refused (close code 1013, "try again later").
MAX_CLIENTS = 32
#: Largest message accepted from a browser (a whole state is far below this).
MAX_MESSAGE_BYTES = 16384


def _package_text(package: str, name: str) -> str:
    return resources.files(package).joinpath(name).read_text(encoding="utf-8")


class _Text(tornado.web.RequestHandler):
    def initialize(self, body: Any, content_type: str) -> None:
        self._body = body
        self._type = content_type

    def get(self) -> None:
        self.set_header("Content-Type", self._type)
        self.set_header("Cache-Control", "no-store")
        self.write(self._body() if callable(self._body) else self._body)


class _Placeholder(tornado.web.RequestHandler):
    def get(self, name: str) -> None:
        self.set_header("Content-Type", "application/javascript")
        self.write(f'LocalillumViewer.register("{name}", 1, 1, "AAAAAAAAAAAAAAAA");\n')


class _Socket(tornado.websocket.WebSocketHandler):
    def initialize(self, engine: LabEngine, clients: set) -> None:
        self.engine = engine
        self.clients = clients
        self.session: ClientSession | None = None
        self.loop = asyncio.get_event_loop()

    def check_origin(self, origin: str) -> bool:
        # Only pages served by this server may connect (a page elsewhere cannot drive the lab).
        host = self.request.headers.get("Host", "")
        return origin in (f"http://{host}", f"https://{host}")

    def open(self) -> None:
        if len(self.clients) >= MAX_CLIENTS:
            self.close(1013, f"the lab serves at most {MAX_CLIENTS} browsers at once")
            return
        self.clients.add(self)
        scene = self.get_argument("scene", None)
        if scene is not None and scene not in self.engine.library.names:
            scene = None
        self.session = self.engine.session(self._send_threadsafe, scene)

    def _send_threadsafe(self, message: dict[str, Any]) -> None:
        text = json.dumps(message, allow_nan=False, default=float)
        self.loop.call_soon_threadsafe(self._write, text)

    def _write(self, text: str) -> None:
        if self.ws_connection is None or self.ws_connection.is_closing():
            return
        with contextlib.suppress(tornado.websocket.WebSocketClosedError):  # closed meanwhile
            self.write_message(text)

    def on_message(self, raw: str | bytes) -> None:
        if self.session is None:
            return
        if isinstance(raw, bytes) or len(raw) > MAX_MESSAGE_BYTES:
            self._error(f"message: expected JSON text of at most {MAX_MESSAGE_BYTES} bytes")
            return
        try:
            message = json.loads(raw, parse_constant=_refuse_constant)
        except ValueError as error:
            self._error(f"message: not valid JSON ({error})")
            return
        try:
            self.session.handle(message)
        except Exception as error:  # never let one message end the server or the connection
            line = str(error).splitlines()[0] if str(error) else ""
            self._error(f"{type(error).__name__}: {line}", kind="internal")

    def _error(self, text: str, kind: str = "input") -> None:
        self._send_threadsafe({"type": "error", "kind": kind, "message": text})

    def on_close(self) -> None:
        self.clients.discard(self)
        if self.session is not None:
            self.engine.forget(self.session)


def _refuse_constant(name: str) -> Any:
    raise ValueError(f"{name} is not a number JSON allows")


def make_app(engine: LabEngine) -> tornado.web.Application:
    """The Tornado application serving ``engine`` (module docstring)."""
    clients: set = set()
    snapshots = engine.snapshot_dir
    snapshots.mkdir(parents=True, exist_ok=True)
    return tornado.web.Application(
        [
            (r"/", tornado.web.RedirectHandler, {"url": "/lab/"}),
            (r"/lab/", _Text, {"body": lab_page, "content_type": "text/html; charset=utf-8"}),
            (
                r"/lab/lab\.js",
                _Text,
                {"body": _package_text("lab", "static/lab.js"), "content_type": "application/javascript"},
            ),
            (
                r"/lab/lab\.css",
                _Text,
                {"body": _package_text("lab", "static/lab.css"), "content_type": "text/css"},
            ),
            (r"/lab/values/(raster|reference|error)\.js", _Placeholder),
            (r"/viewer\.js", _Text, {"body": viewer_script(), "content_type": "application/javascript"}),
            (
                r"/style\.css",
                _Text,
                {"body": _package_text("comparison.site", "style.css"), "content_type": "text/css"},
            ),
            (r"/snapshots/(.*)", tornado.web.StaticFileHandler, {"path": str(snapshots)}),
            (r"/ws", _Socket, {"engine": engine, "clients": clients}),
        ],
        websocket_max_message_size=MAX_MESSAGE_BYTES,
    )


def free_port(host: str = "127.0.0.1") -> int:
    """A TCP port free on ``host`` now (for tests and ``--port 0``)."""
    with socket.socket() as probe:
        probe.bind((host, 0))
        return int(probe.getsockname()[1])


class LabServer:
    """The app listening on ``host:port`` (port 0: a free one), on the running asyncio loop."""

    def __init__(self, engine: LabEngine, host: str = "127.0.0.1", port: int = 0) -> None:
        self.engine = engine
        self.host = host
        self.app = make_app(engine)
        sockets = tornado.netutil.bind_sockets(port, address=host)
        self.sockets = sockets
        self.port = int(sockets[0].getsockname()[1])
        self.server = tornado.httpserver.HTTPServer(self.app)
        self.server.add_sockets(sockets)

    @property
    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}/lab/"

    def stop(self) -> None:
        self.server.stop()
