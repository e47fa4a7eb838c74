"""``localillum lab [SCENE ...] [--port N] [--host ADDR] [--open]``: start the lab's server, print
its URL, serve until Ctrl-C (exit 130, as every command)."""

from __future__ import annotations

import argparse
import asyncio
import os
import webbrowser
from pathlib import Path

from localillum.errors import InputError

__all__ = ["add_lab_parser", "run_lab"]


def add_lab_parser(commands: argparse._SubParsersAction) -> argparse.ArgumentParser:  # type: ignore[type-arg]
    """The ``lab`` subcommand's arguments."""
    p = commands.add_parser(
        "lab", help="the lecture's models on sliders, live beside a converging Mitsuba render (web page)"
    )
    p.add_argument(
        "scenes",
        nargs="*",
        type=Path,
        help="scene TOML files offered beside the built-ins (the first one opens; default: phong_highlights)",
    )
    p.add_argument(
        "--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1: this machine only)"
    )
    p.add_argument("--port", type=int, default=8765, help="TCP port (0: any free one; default 8765)")
    p.add_argument("--open", action="store_true", help="open the page in the default web browser")
    p.add_argument("--size", type=int, default=256, help="images of about SIZE^2 pixels (default 256)")
    p.add_argument(
        "--cache", type=Path, default=None, help="reference cache directory (default: $LOCALILLUM_CACHE)"
    )
    p.add_argument(
        "--snapshots", type=Path, default=Path("lab-snapshots"), help="folder for 'save this state' pages"
    )
    p.add_argument(
        "--mitsuba-threads",
        type=int,
        default=max(1, (os.cpu_count() or 2) - 1),
        help="Dr.Jit threads of the Mitsuba worker (default: cores - 1, leaving one to the raster)",
    )
    p.add_argument("--no-reference", action="store_true", help="the raster alone, without Mitsuba")
    return p


def run_lab(args: argparse.Namespace) -> int:
    """Serve until interrupted (KeyboardInterrupt propagates: ``localillum_cli.main`` exits 130)."""
    from reference.cache import default_cache_dir  # lazy: the server stack loads only for `lab`

    from .engine import LabEngine
    from .server import LabServer
    from .state import SceneLibrary

    if not 16 <= args.size <= 512:
        raise InputError(f"--size: expected an integer in [16, 512], got {args.size}")
    if not 0 <= args.port <= 65535:
        raise InputError(f"--port: expected 0..65535, got {args.port}")
    if args.mitsuba_threads < 1:
        raise InputError(f"--mitsuba-threads: expected an integer >= 1, got {args.mitsuba_threads}")
    library = SceneLibrary(list(args.scenes))
    first = library.added[0] if library.added else "phong_highlights"
    engine = LabEngine(
        library,
        cache_dir=args.cache or default_cache_dir(),
        snapshot_dir=args.snapshots,
        mitsuba_threads=args.mitsuba_threads,
        reference=not args.no_reference,
        size=args.size,
        default_scene=first,
    )

    async def serve() -> None:
        try:
            server = LabServer(engine, args.host, args.port)
        except OSError as error:
            raise InputError(
                f"--host/--port: cannot listen on {args.host}:{args.port} ({error.strerror})"
            ) from None
        print(f"localillum lab: serving {server.url}  (Ctrl-C to stop)", flush=True)
        if args.open:
            webbrowser.open(server.url)
        await asyncio.Event().wait()

    try:
        asyncio.run(serve())
    finally:
        engine.close()
    return 0  # pragma: no cover (serve() only ends by an exception)
