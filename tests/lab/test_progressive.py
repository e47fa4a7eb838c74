"""The lab's Mitsuba worker: after K passes it holds exactly ``render_reference(..., batches=K)``; a
raster-only change keeps its passes, a physical one restarts; a finished reference is cached and
served at once to a fresh worker; a failed render reports one line and the worker carries on."""

from __future__ import annotations

import threading
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mitsuba")

from lab.progressive import ReferenceSpec, ReferenceUpdate, ReferenceWorker
from lab.state import (
    SceneLibrary,
    apply_changes,
    initial_state,
    lab_scene,
    reference_identity,
    render_settings,
)
from reference.render import render_reference


class Inbox:
    """What the worker published, per client, with a wait for a condition."""

    def __init__(self) -> None:
        self.updates: dict[object, list[ReferenceUpdate]] = {}
        self.changed = threading.Condition()

    def __call__(self, client: object, update: ReferenceUpdate) -> None:
        with self.changed:
            self.updates.setdefault(client, []).append(update)
            self.changed.notify_all()

    def wait(self, client: object, test, timeout: float = 60.0) -> ReferenceUpdate:
        with self.changed:
            ok = self.changed.wait_for(lambda: any(test(u) for u in self.updates.get(client, [])), timeout)
        assert ok, [(u.spp, u.done, u.error) for u in self.updates.get(client, [])]
        return next(u for u in self.updates[client] if test(u))


@pytest.fixture(scope="module")
def library() -> SceneLibrary:
    return SceneLibrary()


def _same(got, expected) -> None:
    """Bitwise the same arrays, the same cache key and counts (the render times differ)."""
    for name in ("radiance", "variance_of_mean", "coverage"):
        assert getattr(got, name).tobytes() == getattr(expected, name).tobytes(), name
    assert (got.key, got.spp, got.batches, got.seed) == (
        expected.key,
        expected.spp,
        expected.batches,
        expected.seed,
    )


def _spec(library: SceneLibrary, state) -> ReferenceSpec:
    scene = lab_scene(library, state)
    ref = state.reference
    return ReferenceSpec(
        reference_identity(scene, state),
        scene,
        ref["rung"],
        ref["seed"],
        ref["pass_spp"],
        ref["spp"],
        render_settings(state),
    )


def test_passes_are_render_reference_and_the_result_is_cached(library, tmp_path: Path) -> None:
    state = apply_changes(
        library,
        initial_state(library, "phong_highlights", 32),
        {"spp": 64, "pass_spp": 8, "seed": 3, "k_s": 0.6},
    )
    spec = _spec(library, state)
    # The expected references first: while a worker holds a loaded Mitsuba scene, no other thread
    # may drive Mitsuba (lab.progressive's docstring; interleaved, the worker's next pass crashed).
    after_three = render_reference(spec.scene, "gi", 24, 3, batches=3, progress=False)
    after_eight = render_reference(spec.scene, "gi", 64, 3, batches=8, progress=False)
    inbox = Inbox()
    worker = ReferenceWorker(inbox, cache_dir=tmp_path / "cache", threads=1, min_interval=0.0)
    worker.start()
    try:
        worker.request("a", spec)
        first = inbox.wait("a", lambda u: u.passes == 1)
        assert first.variance is None and first.spp == 8 and not first.done
        third = inbox.wait("a", lambda u: u.passes == 3)
        _same(third.reference, after_three)
        done = inbox.wait("a", lambda u: u.done)
        assert done.spp == 64 and done.passes == 8 and not done.cache_hit
        _same(done.reference, after_eight)
        assert list((tmp_path / "cache").rglob("*.exr"))
    finally:
        worker.stop()
    # A fresh worker (a restarted lab) serves the revisited state from the cache at once.
    again = Inbox()
    fresh = ReferenceWorker(again, cache_dir=tmp_path / "cache", threads=1)
    fresh.start()
    try:
        fresh.request("b", spec)
        hit = again.wait("b", lambda u: u.done)
        assert hit.cache_hit and hit.spp == 64 and [u.passes for u in again.updates["b"]] == [8]
        np.testing.assert_array_equal(hit.radiance, done.radiance)
    finally:
        fresh.stop()


def test_raster_only_changes_keep_the_passes_physical_ones_restart(library) -> None:
    state = apply_changes(library, initial_state(library, "lambert_sphere", 32), {"spp": 1024, "pass_spp": 2})
    inbox = Inbox()
    worker = ReferenceWorker(inbox, cache_dir=None, threads=1, min_interval=0.0)
    worker.start()
    try:
        worker.request("a", _spec(library, state))
        inbox.wait("a", lambda u: u.passes >= 4)
        raster_only = apply_changes(library, state, {"shading": "flat", "tessellation": 5})
        assert _spec(library, raster_only).identity == _spec(library, state).identity
        seen = len(inbox.updates["a"])
        worker.request("a", _spec(library, raster_only))
        later = inbox.wait("a", lambda u: u.passes >= 6)
        assert all(u.passes >= 4 for u in inbox.updates["a"][seen:])  # continued, not restarted
        physical = apply_changes(library, raster_only, {"k_d": 0.3})
        seen = len(inbox.updates["a"])
        worker.request("a", _spec(library, physical))
        restarted = inbox.wait(
            "a", lambda u: u.identity == _spec(library, physical).identity and u.passes == 1
        )
        assert restarted.spp == 2 and later.identity != restarted.identity
        assert all(u.identity == restarted.identity for u in inbox.updates["a"][seen + 1 :])
    finally:
        worker.stop()


def test_a_failed_render_reports_one_line_and_others_go_on(library) -> None:
    # A mirror material mixed with a diffuse term has no Mitsuba counterpart (reference.translate).
    from comparison.study.variants import scene_variant

    good = apply_changes(library, initial_state(library, "lambert_sphere", 24), {"spp": 64, "pass_spp": 8})
    spec = _spec(library, good)

    def mixed(table: dict) -> None:
        for material in table["materials"].values():
            material["k_m"] = [0.5, 0.5, 0.5]

    bad_scene = scene_variant(spec.scene, "mixed", mixed)
    bad = ReferenceSpec(("bad",), bad_scene, "gi", 0, 8, 64, spec.settings)
    inbox = Inbox()
    worker = ReferenceWorker(inbox, cache_dir=None, threads=1)
    worker.start()
    try:
        worker.request("x", bad)
        failed = inbox.wait("x", lambda u: u.error is not None)
        assert "\n" not in failed.error and failed.radiance is None
        worker.request("y", spec)
        assert inbox.wait("y", lambda u: u.done).spp == 64
    finally:
        worker.stop()
