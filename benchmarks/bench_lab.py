"""Latency of ``localillum lab`` (issue 22), measured on the real server through its WebSocket.

Starts ``localillum lab`` in a subprocess (an empty reference cache in a temporary folder, so every
Mitsuba image is rendered), connects one client (Tornado's WebSocket client) to
``phong_highlights`` at --size (default 256: 467 x 140 pixels, about 256^2) and prints

1. raster update, the lecture's naive model (Gouraud, tessellation 16, no shadows, no
   radiosity, 1 sample per pixel): for --drags values of k_s, the time from sending the slider
   position to receiving the new image (round trip) and the server's own frame time; median and
   90th percentile. Target: median <= 100 ms.
2. first Mitsuba image after a physical change (GI, passes of 4 spp): from sending k_s to the
   first reference image of the new state, median over the drags; and the very first image after
   the server started (Mitsuba imported, variant probed, kernels compiled). Target: <= 1 s.
3. refinement while idle: the intervals between reference updates during --idle seconds with no
   input; largest and median. Target: one refinement at least every 2 s.

Printed as ratios as well: the raster round trip against the server's own frame time, and the
lab's first image against a plain ``render_reference`` of one pass in this process (the peer).
Timings on a shared machine are not figures; rerun on a quiet one:

    PYTHONPATH=. python3 benchmarks/bench_lab.py [--size 256] [--drags 15] [--idle 10]
"""

from __future__ import annotations

import argparse
import asyncio
import itertools
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from tornado.httpclient import HTTPRequest
from tornado.websocket import websocket_connect

ROOT = Path(__file__).resolve().parents[1]


def _start(size: int, folder: Path) -> tuple[subprocess.Popen, str, float]:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    command = [sys.executable, "-m", "localillum_cli", "lab", "--port", "0", "--size", str(size)]
    command += ["--cache", str(folder / "cache"), "--snapshots", str(folder / "snaps")]
    start = time.perf_counter()
    server = subprocess.Popen(command, env=env, cwd=folder, stdout=subprocess.PIPE, text=True)
    line = server.stdout.readline() if server.stdout else ""
    found = re.search(r"http://([\d.]+:\d+)/lab/", line)
    if not found:
        server.kill()
        raise SystemExit(f"the lab did not start: {line!r}")
    return server, found.group(1), start


async def _measure(address: str, started: float, drags: int, idle: float) -> dict:
    request = HTTPRequest(
        f"ws://{address}/ws?scene=phong_highlights", headers={"Origin": f"http://{address}"}
    )
    ws = await websocket_connect(request, max_message_size=1 << 28)
    first_reference = None
    stamps: list[tuple[float, dict]] = []

    async def next_message(kind: str, timeout: float = 60.0) -> tuple[float, dict]:
        while True:
            raw = await asyncio.wait_for(ws.read_message(), timeout)
            if raw is None:
                raise SystemExit("the lab closed the connection")
            message = json.loads(raw)
            now = time.perf_counter()
            stamps.append((now, message))
            if message["type"] == "error":
                raise SystemExit(f"the lab answered an error: {message['message']}")
            if message["type"] == kind:
                return now, message

    when, _ = await next_message("reference", 120.0)
    first_reference = when - started
    raster_round, raster_frame, mitsuba_first = [], [], []
    for i in range(drags):
        value = round(0.1 + 0.8 * i / max(1, drags - 1), 3)
        sent = time.perf_counter()
        await ws.write_message(json.dumps({"type": "set", "values": {"k_s": value}}))
        got, raster = await next_message("raster")
        raster_round.append(got - sent)
        raster_frame.append(raster["ms"] / 1e3)
        while True:
            got, reference = await next_message("reference")
            if reference["passes"] == 1:
                mitsuba_first.append(got - sent)
                break
        await asyncio.sleep(0.3)
    # Idle: no input, the reference of the last state refines.
    await ws.write_message(json.dumps({"type": "set", "values": {"k_s": 0.55}}))
    begin = time.perf_counter()
    refinements = []
    while time.perf_counter() - begin < idle:
        try:
            got, reference = await next_message("reference", timeout=idle)
        except TimeoutError:
            break
        refinements.append((got, reference["spp"], reference["done"]))
        if reference["done"]:
            break
    ws.close()
    gaps = [b[0] - a[0] for a, b in itertools.pairwise(refinements)]
    return {
        "first_reference_after_start": first_reference,
        "raster_round": raster_round,
        "raster_frame": raster_frame,
        "mitsuba_first": mitsuba_first,
        "gaps": gaps,
        "final_spp": refinements[-1][1] if refinements else 0,
    }


def _peer_one_pass(size: int) -> float:
    """A one-pass (4 spp, 2 batches of 2) GI render_reference of the same scene in this process
    (Mitsuba warmed up by a first call), the plain API's time for a first image."""
    from comparison.study.variants import resized_scene
    from localillum import load_scene, scenes
    from reference.render import render_reference

    scene = resized_scene(load_scene(scenes.path("phong_highlights")), size)
    render_reference(scene, "gi", 4, 1, batches=2, progress=False)
    times = []
    for seed in range(2, 7):
        start = time.perf_counter()
        render_reference(scene, "gi", 4, seed, batches=2, progress=False)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=256)
    parser.add_argument("--drags", type=int, default=15)
    parser.add_argument("--idle", type=float, default=10.0)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        server, address, started = _start(args.size, Path(tmp))
        try:
            result = asyncio.run(_measure(address, started, args.drags, args.idle))
        finally:
            server.terminate()
            server.wait(20)
    peer = _peer_one_pass(args.size)

    def q(values: list[float], p: float) -> float:
        ordered = sorted(values)
        return ordered[min(len(ordered) - 1, round(p * (len(ordered) - 1)))]

    rr, rf, mf, gaps = result["raster_round"], result["raster_frame"], result["mitsuba_first"], result["gaps"]
    print(f"localillum lab, phong_highlights at about {args.size}^2, {os.cpu_count()} cores")
    print(
        f"raster update (naive model: Gouraud, tessellation 16): round trip median {1e3 * statistics.median(rr):.1f} ms, "
        f"p90 {1e3 * q(rr, 0.9):.1f} ms; server frame median {1e3 * statistics.median(rf):.1f} ms "
        f"[target: median <= 100 ms: {'met' if statistics.median(rr) <= 0.1 else 'MISSED'}]"
    )
    print(
        f"first Mitsuba image after a physical change: median {1e3 * statistics.median(mf):.0f} ms, "
        f"max {1e3 * max(mf):.0f} ms [target <= 1 s: {'met' if statistics.median(mf) <= 1.0 else 'MISSED'}]; "
        f"after a cold start (import, probe, JIT): {result['first_reference_after_start']:.2f} s"
    )
    if gaps:
        print(
            f"refinement while idle: {len(gaps) + 1} updates to {result['final_spp']} spp, interval median "
            f"{1e3 * statistics.median(gaps):.0f} ms, max {1e3 * max(gaps):.0f} ms "
            f"[target: every <= 2 s: {'met' if max(gaps) <= 2.0 else 'MISSED'}]"
        )
    print(
        f"ratios: raster round trip / server frame {statistics.median(rr) / statistics.median(rf):.2f}; "
        f"lab first image / plain render_reference of 4 spp in-process ({1e3 * peer:.0f} ms) "
        f"{statistics.median(mf) / peer:.2f}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
