"""The lab's sessions without the web server: one render queue, stale slider positions dropped, one
job per client, bad messages refused without a change, a failed frame reported in one line, and
"save this state" writing a page with the images, numbers and settings."""

from __future__ import annotations

import base64
import json
import threading
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mitsuba")

import comparison
from lab.engine import LabEngine
from lab.state import SceneLibrary


class Client:
    def __init__(self) -> None:
        self.messages: list[dict] = []
        self.changed = threading.Condition()

    def __call__(self, message: dict) -> None:
        json.dumps(message, allow_nan=False)  # what the server would send must be valid JSON
        with self.changed:
            self.messages.append(message)
            self.changed.notify_all()

    def of(self, kind: str) -> list[dict]:
        return [m for m in self.messages if m["type"] == kind]

    def wait(self, test, timeout: float = 60.0) -> dict:
        with self.changed:
            assert self.changed.wait_for(lambda: any(test(m) for m in self.messages), timeout), [
                (m["type"], m.get("message")) for m in self.messages
            ]
        return next(m for m in reversed(self.messages) if test(m))


def _array(message: dict, key: str = "data") -> np.ndarray:
    data = np.frombuffer(base64.b64decode(message[key]), dtype="<f4")
    return data.reshape(message["height"], message["width"], -1)


@pytest.fixture
def engine(tmp_path: Path):
    lab = LabEngine(SceneLibrary(), cache_dir=tmp_path / "cache", snapshot_dir=tmp_path / "snaps", size=48)
    yield lab
    lab.close()


def test_stale_positions_are_dropped_and_the_last_one_rendered(engine) -> None:
    client = Client()
    session = engine.session(client, "phong_highlights")
    client.wait(lambda m: m["type"] == "raster")
    blocker = threading.Event()
    engine.queue.submit(blocker.wait)  # hold the one render queue while the slider moves
    for i in range(1, 21):
        session.handle({"type": "set", "values": {"k_s": i / 20}})
    before = len(client.of("raster"))
    blocker.set()
    last = client.wait(lambda m: m["type"] == "raster" and m["seq"] > before)
    client.wait(lambda m: m["type"] == "measures" and m["raster_seq"] == last["seq"])
    engine.queue.submit(lambda: None).result(10)
    assert len(client.of("raster")) == before + 1  # 20 positions, one frame: the last
    assert session.state.materials["n1"]["k_s"] == 1.0


def test_two_clients_measured_as_the_api_measures(engine) -> None:
    a, b = Client(), Client()
    sa = engine.session(a, "phong_highlights")
    engine.session(b, "phong_highlights")
    sa.handle({"type": "set", "values": {"spp": 64}})
    sa.handle({"type": "set", "values": {"n": 40.0}})
    done = a.wait(lambda m: m["type"] == "reference" and m["done"])
    engine.queue.submit(lambda: None).result(30)  # every frame asked for so far is rendered
    last = a.of("raster")[-1]
    final = a.wait(
        lambda m: m["type"] == "measures" and m["spp"] == done["spp"] and m["raster_seq"] == last["seq"]
    )
    raster = _array(last)
    reference = _array(done)
    assert final["relmse"] == comparison.compare(reference, raster).metrics["relmse"]
    b_measures = b.wait(lambda m: m["type"] == "measures")
    assert b_measures["relmse"] != final["relmse"]
    # The chart holds the point of the parameter just dragged.
    assert final["chart"]["param"] == "n" and [p[0] for p in final["chart"]["points"]] == [40.0]


def test_bad_messages_are_refused_and_change_nothing(engine) -> None:
    client = Client()
    session = engine.session(client, "lambert_sphere")
    state = session.state
    for message in (
        {"type": "set", "values": {"k_d": 2.0}},
        {"type": "set", "values": {"scene": "/etc/passwd"}},
        {"type": "set", "values": {"k_d": 0.5}, "path": "x"},
        {"type": "preset", "name": "nope"},
        {"type": 3},
        "set k_d",
    ):
        session.handle(message)
    errors = client.of("error")
    assert len(errors) == 6 and all(e["kind"] == "input" for e in errors)
    assert session.state == state


def test_a_failed_frame_is_one_line_and_the_session_goes_on(engine, monkeypatch) -> None:
    client = Client()
    session = engine.session(client, "lambert_sphere")
    client.wait(lambda m: m["type"] == "raster")

    def out_of_memory(state):
        raise MemoryError("no room for the\nframe buffer")

    monkeypatch.setattr(engine, "raster", out_of_memory)
    session.handle({"type": "set", "values": {"tessellation": 40}})
    error = client.wait(lambda m: m["type"] == "error" and m["kind"] == "render")
    assert error["message"] == "MemoryError: no room for the"
    monkeypatch.undo()
    seq = client.of("raster")[-1]["seq"]
    session.handle({"type": "set", "values": {"tessellation": 41}})
    client.wait(lambda m: m["type"] == "raster" and m["seq"] > seq)


def test_snapshot_writes_images_numbers_and_settings(engine, tmp_path: Path) -> None:
    client = Client()
    blocker = threading.Event()
    engine.queue.submit(blocker.wait)  # no frame yet
    session = engine.session(client, "phong_highlights")
    session.handle({"type": "snapshot"})  # before the first images: refused
    assert "wait for the first raster" in client.wait(lambda m: m["type"] == "error")["message"]
    blocker.set()
    session.handle({"type": "set", "values": {"spp": 64, "k_s": 0.7}})
    client.wait(lambda m: m["type"] == "measures" and m["spp"] == 64)
    session.handle({"type": "snapshot"})
    saved = client.wait(lambda m: m["type"] == "snapshot")
    folder = Path(saved["folder"])
    assert folder.parent == tmp_path / "snaps" and saved["url"] == f"/snapshots/{folder.name}/index.html"
    page = (folder / "index.html").read_text()
    for name in ("raster.png", "reference.png", "error.png", "img_raster.values.js", "state.json"):
        assert (folder / name).stat().st_size > 0, name
        assert name in page or name.endswith(".values.js") or name == "error.png"
    assert (tmp_path / "snaps" / "viewer.js").is_file() and (tmp_path / "snaps" / "style.css").is_file()
    record = json.loads((folder / "state.json").read_text())
    assert record["values"]["k_s"] == pytest.approx(0.7) and record["materials"]["n1"]["k_s"] == 0.7
    assert f"{record['measures']['relmse']:.4g}" in page
    assert not [p for p in (tmp_path / "snaps").iterdir() if p.name.startswith(".snapshot-")]


def test_a_late_pass_of_a_left_reference_is_ignored(engine) -> None:
    from lab.progressive import ReferenceUpdate

    client = Client()
    session = engine.session(client, "lambert_sphere")
    client.wait(lambda m: m["type"] == "raster")
    before = (session.reference, len(client.of("reference")))
    stale = np.zeros((4, 4, 3), np.float32)
    session.on_reference(ReferenceUpdate(("a state left behind",), stale, None, 4, 1, False, False, 0.1))
    assert (session.reference, len(client.of("reference"))) == before
