"""Ending a reference render on time: the default budget, the watchdog and the signal stop.

``reference.render`` runs every Mitsuba call under a :class:`Watchdog` (its time budget, by default
:func:`default_time_budget`) and a :class:`SignalStop` (SIGINT and SIGTERM end the process within
``SIGNAL_GRACE`` seconds even inside a Mitsuba call); its module docstring says why.
"""

from __future__ import annotations

import os
import select
import signal
import socket
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager, suppress

from localillum.errors import EXIT_FAILURE, EXIT_INTERRUPTED, RunFailure

__all__ = [
    "BUDGET_BASE",
    "BUDGET_PER_SAMPLE",
    "SIGNAL_GRACE",
    "ReferenceTimeout",
    "SignalStop",
    "Watchdog",
    "default_time_budget",
]


#: The default time budget [s]: a fixed part (Mitsuba's import, scene translation, kernel
#: compilation; ~0.5-10 s here) plus a part per pixel-sample, per variant family. Generous: the
#: Cornell box takes ~5e-7 s per pixel-sample with LLVM on 2 cores, the Python BSDF plugins are
#: 300-1400x slower in the scalar variants (docs/FACTS.md).
BUDGET_BASE = 120.0
BUDGET_PER_SAMPLE = {"llvm": 2e-5, "cuda": 2e-5, "scalar": 1e-3}
#: Seconds a Mitsuba call may go on after SIGINT or SIGTERM before the process is ended.
SIGNAL_GRACE = 2.0


def default_time_budget(pixels: int, spp: int, variant: str) -> float:
    """Seconds a reference of ``pixels`` pixels at ``spp`` samples in Mitsuba ``variant`` may take
    by default: BUDGET_BASE + BUDGET_PER_SAMPLE[family] * pixels * spp."""
    family = next((name for name in BUDGET_PER_SAMPLE if variant.startswith(name)), "scalar")
    return BUDGET_BASE + BUDGET_PER_SAMPLE[family] * int(pixels) * int(spp)


class ReferenceTimeout(RunFailure):
    """A reference render that would exceed its time budget (module docstring)."""


class Watchdog:
    """Ends the process (exit 1, one line on stderr) if a render is still running when its
    ``budget`` is spent: a C++ loop cannot be interrupted, and running on is worse than an exit."""

    def __init__(self, budget: float, message: str) -> None:
        self._done = threading.Event()
        self._thread = threading.Thread(target=self._watch, args=(budget, message), daemon=True)

    def _watch(self, limit: float, message: str) -> None:
        if not self._done.wait(limit):
            print(f"localillum reference: error: {message}", file=sys.stderr, flush=True)
            os._exit(EXIT_FAILURE)

    def __enter__(self) -> Watchdog:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._done.set()


class SignalStop:
    """Ends the process (exit 130) if SIGINT or SIGTERM arrives during a Mitsuba call that does
    not return within ``SIGNAL_GRACE`` seconds (module docstring). Use :meth:`call` around each
    call; a no-op outside the main thread or without Python handlers for the signals."""

    def __init__(self, what: str) -> None:
        self._what = what
        self._inside = threading.Event()
        self._active = False

    def __enter__(self) -> SignalStop:
        handled = [s for s in (signal.SIGINT, signal.SIGTERM) if callable(signal.getsignal(s))]
        if threading.current_thread() is not threading.main_thread() or not handled:
            return self
        self._read, self._write = socket.socketpair()
        self._write.setblocking(False)
        try:
            self._previous = signal.set_wakeup_fd(self._write.fileno(), warn_on_full_buffer=False)
        except ValueError:  # not the main interpreter's main thread after all
            self._read.close()
            self._write.close()
            return self
        self._active = True
        self._thread = threading.Thread(target=self._listen, daemon=True)
        self._thread.start()
        return self

    def _listen(self) -> None:
        while True:
            select.select([self._read], [], [])
            data = self._read.recv(64)
            if not data or 0 in data:  # closed, or the stop byte of __exit__
                return
            if not any(b in (signal.SIGINT, signal.SIGTERM) for b in data):
                continue
            deadline = time.monotonic() + SIGNAL_GRACE
            while self._inside.is_set() and time.monotonic() < deadline:
                time.sleep(0.05)
            if self._inside.is_set():
                print(f"{self._what}: interrupted during the Mitsuba render", file=sys.stderr, flush=True)
                os._exit(EXIT_INTERRUPTED)

    @contextmanager
    def call(self) -> Iterator[None]:
        """Mark the main thread as inside a Mitsuba call."""
        self._inside.set()
        try:
            yield
        finally:
            self._inside.clear()

    def __exit__(self, *exc: object) -> None:
        if not self._active:
            return
        signal.set_wakeup_fd(self._previous)
        with suppress(OSError):
            self._write.send(b"\x00")
        self._thread.join(timeout=1.0)
        self._read.close()
        self._write.close()
