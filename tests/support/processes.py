"""Helpers for tests that drive a command in a subprocess."""

from __future__ import annotations

import queue
import subprocess
import threading


def wait_for_line(process: subprocess.Popen, prefix: str, timeout: float) -> str:
    """Read ``process``'s stderr (text mode) until a line starting with ``prefix`` arrives; returns
    what was read (the rest stays in the pipe for ``communicate``). Fails the test
    (AssertionError, the process killed) if the process ends or ``timeout`` seconds pass first."""
    assert process.stderr is not None
    lines: queue.Queue[str] = queue.Queue()
    stop = threading.Event()

    def reader() -> None:
        # One line at a time, and nothing past the readiness line: communicate() reads the rest.
        assert process.stderr is not None
        for line in iter(process.stderr.readline, ""):
            lines.put(line)
            if line.startswith(prefix) or stop.is_set():
                return
        lines.put("")

    thread = threading.Thread(target=reader, daemon=True)
    thread.start()
    seen: list[str] = []
    try:
        while True:
            line = lines.get(timeout=timeout)
            if not line:
                break
            seen.append(line)
            if line.startswith(prefix):
                thread.join()
                return "".join(seen)
    except queue.Empty:
        pass
    stop.set()
    process.kill()
    process.wait()
    raise AssertionError(
        f"no line starting with {prefix!r} within {timeout} s; stderr: {''.join(seen)[-2000:]}"
    )
