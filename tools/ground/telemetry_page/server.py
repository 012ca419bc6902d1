"""Serve the telemetry page on 127.0.0.1 with Bokeh's own server (tornado, websockets).

Bokeh is already installed with Dask's dashboard and serves BokehJS from the Python package, so the
page needs no internet and no JavaScript build step. Sessions not connected for
``SESSION_LIFETIME_MS`` are discarded with their periodic callbacks: a closed tab costs nothing.
"""
from __future__ import annotations

import asyncio
import threading

from bokeh.application import Application
from bokeh.application.handlers.function import FunctionHandler
from bokeh.server.server import Server
from tornado.ioloop import IOLoop

from tools.ground.telemetry_page.page import make_document
from tools.ground.telemetry_page.store import TelemetryStore
from tools.loopback import HOST, free_port

SESSION_CHECK_MS = 1000
SESSION_LIFETIME_MS = 3000


class PageServer:
    """The page of ``store`` on http://127.0.0.1:PORT/ (port 0: a free one), served in its own thread."""

    def __init__(self, store: TelemetryStore, replay: bool, port: int = 0) -> None:
        if not 0 <= port <= 65535:
            raise ValueError(f"--port {port}: expected 0..65535 (0 picks a free port)")
        self.store, self.replay, self.requested_port = store, replay, port
        self.port = 0
        self._ready = threading.Event()
        self._error: BaseException | None = None
        self._loop: IOLoop | None = None
        self._server: Server | None = None
        self._thread = threading.Thread(target=self._run, name="telemetry-page-server", daemon=True)

    @property
    def url(self) -> str:
        return f"http://{HOST}:{self.port}/"

    def _run(self) -> None:
        asyncio.set_event_loop(asyncio.new_event_loop())
        try:
            self._loop = IOLoop.current()
            app = Application(FunctionHandler(make_document(self.store, self.replay)))
            port = self.requested_port or free_port()        # Bokeh's origin check needs the number up front
            self._server = Server({"/": app}, io_loop=self._loop, address=HOST, port=port,
                                  allow_websocket_origin=[f"{HOST}:{port}", f"localhost:{port}"],
                                  check_unused_sessions_milliseconds=SESSION_CHECK_MS,
                                  unused_session_lifetime_milliseconds=SESSION_LIFETIME_MS)
            self._server.start()
            self.port = self._server.port
        except BaseException as exc:              # noqa: BLE001 - handed to start()'s caller
            self._error = exc
            self._ready.set()
            return
        self._ready.set()
        self._loop.start()
        self._server.stop()

    def start(self, timeout_s: float = 10.0) -> str:
        self._thread.start()
        if not self._ready.wait(timeout_s):
            raise RuntimeError(f"the page server did not start within {timeout_s:g} s")
        if self._error is not None:
            err = self._error
            if isinstance(err, OSError):
                raise ValueError(f"--port {self.requested_port}: cannot listen on {HOST} ({err.strerror}); "
                                 "expected a free port (0 picks one)") from None
            raise err
        return self.url

    def sessions(self) -> int:
        """Sessions (tabs) the server holds now."""
        if self._server is None:
            return 0
        return len(self._server.get_sessions())

    def stop(self) -> None:
        if self._loop is not None:
            self._loop.add_callback(self._loop.stop)
        self._thread.join(timeout=5.0)
