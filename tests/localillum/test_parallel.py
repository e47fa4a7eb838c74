"""``threads=0`` means ``$LOCALILLUM_THREADS`` when it is a positive integer, else one thread per
available core (what the distributed report sets per worker, issue 15)."""

from __future__ import annotations

import os

import pytest

from localillum.parallel import THREADS_ENV, thread_count


def test_zero_threads_follow_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    cores = len(os.sched_getaffinity(0))
    monkeypatch.delenv(THREADS_ENV, raising=False)
    assert thread_count(0) == cores
    monkeypatch.setenv(THREADS_ENV, "3")
    assert thread_count(0) == 3
    assert thread_count(5) == 5  # an explicit count wins
    for ignored in ("0", "-2", "two", ""):
        monkeypatch.setenv(THREADS_ENV, ignored)
        assert thread_count(0) == cores
