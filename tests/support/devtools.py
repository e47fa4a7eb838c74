"""A headless Chromium driven over the DevTools protocol (for tests of live pages such as
``localillum lab``, whose state changes over a WebSocket and cannot be read by ``--dump-dom``).

:class:`Chromium` starts ``support.browser.CHROMIUM`` with its own profile and a remote-debugging
port, opens one page and evaluates JavaScript in it (``Runtime.evaluate``, promises awaited,
values returned as JSON). The protocol's WebSocket is Tornado's client, on a private event loop.
"""

from __future__ import annotations

import asyncio
import json
import subprocess
import time
import urllib.request
from pathlib import Path
from typing import Any

from tornado.websocket import websocket_connect

from .browser import CHROMIUM

__all__ = ["Chromium"]


class Chromium:
    """One headless Chromium process showing ``url``; :meth:`evaluate` runs JavaScript in it."""

    def __init__(self, url: str, profile: Path, *, width: int = 1400, height: int = 1100) -> None:
        if CHROMIUM is None:
            raise RuntimeError("Chromium is not installed")
        profile.mkdir(parents=True, exist_ok=True)
        (profile / "DevToolsActivePort").unlink(missing_ok=True)  # a previous run's port
        self.process = subprocess.Popen(
            [
                CHROMIUM,
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--no-first-run",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--disable-background-timer-throttling",
                "--disable-renderer-backgrounding",
                "--hide-scrollbars",
                "--remote-debugging-port=0",
                f"--window-size={width},{height}",
                f"--user-data-dir={profile}",
                url,
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        self.loop = asyncio.new_event_loop()
        self._id = 0
        try:
            self._connect(profile)
        except BaseException:
            self.close()  # never leave a browser running behind a failed start
            raise

    def _connect(self, profile: Path) -> None:
        port_file = profile / "DevToolsActivePort"
        deadline = time.monotonic() + 30
        while not (port_file.is_file() and port_file.read_text().strip()):
            if time.monotonic() > deadline or self.process.poll() is not None:
                raise RuntimeError("Chromium did not open its DevTools port")
            time.sleep(0.05)
        port = int(port_file.read_text().split()[0])
        page = None
        while page is None:
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=10) as answer:
                    targets = json.loads(answer.read())
            except OSError:
                if time.monotonic() > deadline:
                    raise
                targets = []
            page = next((t for t in targets if t.get("type") == "page"), None)
            if page is None:
                time.sleep(0.05)

        async def connect() -> Any:
            return await websocket_connect(page["webSocketDebuggerUrl"], max_message_size=1 << 28)

        self.socket = self.loop.run_until_complete(connect())
        self._wait_loaded(deadline=time.monotonic() + 30)

    def _wait_loaded(self, deadline: float) -> None:
        """Until the page's document has loaded (a navigation in flight destroys the context)."""
        while True:
            try:
                if self.evaluate("document.readyState", timeout=10) == "complete":
                    return
            except RuntimeError:
                if time.monotonic() > deadline:
                    raise
            time.sleep(0.05)

    def _call(self, method: str, params: dict[str, Any], timeout: float) -> dict[str, Any]:
        self._id += 1
        ident = self._id

        async def exchange() -> dict[str, Any]:
            await self.socket.write_message(json.dumps({"id": ident, "method": method, "params": params}))
            while True:
                raw = await asyncio.wait_for(self.socket.read_message(), timeout)
                if raw is None:
                    raise RuntimeError("the DevTools connection closed")
                answer = json.loads(raw)
                if answer.get("id") == ident:
                    return answer

        return self.loop.run_until_complete(exchange())

    def evaluate(self, expression: str, timeout: float = 30.0) -> Any:
        """The JSON value of ``expression`` (a promise is awaited); JavaScript errors raise."""
        answer = self._call(
            "Runtime.evaluate",
            {"expression": expression, "awaitPromise": True, "returnByValue": True},
            timeout,
        )
        result = answer.get("result", {})
        if "exceptionDetails" in result or "error" in answer:
            raise RuntimeError(f"JavaScript failed: {json.dumps(answer)[:2000]}")
        return result["result"].get("value")

    def screenshot(self, path: Path) -> Path:
        """A PNG of the page (the whole document) at ``path``."""
        import base64

        answer = self._call("Page.captureScreenshot", {"format": "png", "captureBeyondViewport": True}, 60.0)
        path.write_bytes(base64.b64decode(answer["result"]["data"]))
        return path

    def close(self) -> None:
        try:
            if hasattr(self, "socket"):
                self.socket.close()
        finally:
            self.process.terminate()
            try:
                self.process.wait(10)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(10)
            self.loop.close()
