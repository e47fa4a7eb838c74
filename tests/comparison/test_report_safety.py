"""Issue 16, problems 2, 5 and 6 (report side): sanitised unique slugs, escaped HTML, the scene
cache keyed on content and name, checksummed cache entries, and stage checkpoints.

One tiny scene (16 x 16, --quick) is analysed for real (Mitsuba, the rasterizer) once per module;
the corruption tests then damage each kind of cached file and check that the scene is recomputed.
"""

from __future__ import annotations

import html.parser
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("mitsuba")

from comparison.report.cache import CHECKSUMS, StageCheckpoints, cache_entry, verify_checksums
from comparison.report.run import environment, resolve_scenes
from comparison.report.scene import References, report_scene
from comparison.results.layout import scene_slug
from comparison.results.scene import SceneResult
from comparison.site import write_index, write_scene_page
from comparison.study.config import quick_config

ROOT = Path(__file__).resolve().parents[2]
PAYLOADS = [
    '"><img src=x onerror=alert(4)>',
    "..",
    ".",
    "...",
    "",
    "../../etc",
    "a/b",
    "<script>alert(1)</script>",
    "javascript:alert(1)",
    "' onmouseover='x",
    "stability",
    "INDEX",
    "x" * 300,
]

SPHERE = """
name = "tiny_sphere"
[camera]
origin = [0, 0, 4]
target = [0, 0, 0]
fov = 40
width = 16
height = 16
[materials.m]
k_d = 0.8
[[shapes]]
type = "sphere"
material = "m"
[[lights]]
type = "point"
position = [2, 2, 4]
intensity = 3
"""


@pytest.mark.parametrize("name", PAYLOADS)
def test_problem2_slug_is_safe(name: str) -> None:
    slug = scene_slug(name)
    assert slug and set(slug) <= set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-")
    assert slug not in (".", "..") and len(slug) <= 64
    assert slug.casefold() not in ("stability", "index")


def test_problem2_slugs_are_unique_case_insensitively() -> None:
    taken: list[str] = []
    for name in ["a b", "a_b", "A_B", "a/b", "a.b"]:
        taken.append(scene_slug(name, taken))
    assert len({t.casefold() for t in taken}) == 5


class _Tags(html.parser.HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.attributes: list[tuple[str, str, str | None]] = []
        self.scripts: list[list[tuple[str, str | None]]] = []  # the attributes of every <script>

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.attributes += [(tag, k, v) for k, v in attrs]
        if tag == "script":
            self.scripts.append(attrs)


#: The only scripts the pages may load: the report's own viewer, by a relative path.
OWN_SCRIPTS = ("viewer.js", "../viewer.js")


def _attributes(text: str) -> list[tuple[str, str, str | None]]:
    parser = _Tags()
    parser.feed(text)
    return parser.attributes


@pytest.mark.parametrize("payload", PAYLOADS[:1] + PAYLOADS[7:10])
def test_problem2_payload_in_a_result_is_escaped_on_both_pages(payload: str, tmp_path: Path) -> None:
    # The payload as a scene name (folder and link), source, description and error: the pages must
    # contain no attribute the payload opened and no tag it injected.
    result = SceneResult(
        scene=payload,
        source=payload,
        status="failed",
        error=payload,
        traceback=payload,
        description=payload,
        versions={},
        config={},
    )
    scene_dir = tmp_path / "scene"
    scene_dir.mkdir()
    write_scene_page(scene_dir, result)
    write_index(tmp_path, [result], quick_config(size=16), {}, seconds=0.0)
    for page in (tmp_path / "index.html", scene_dir / "index.html"):
        attributes = _attributes(page.read_text(encoding="utf-8"))
        assert not [a for a in attributes if a[1].startswith("on")], page
        parser = _Tags()
        parser.feed(page.read_text(encoding="utf-8"))
        # No script but the viewer's own file (no inline script, none the payload opened).
        assert all(
            len(attrs) == 1 and attrs[0][0] == "src" and attrs[0][1] in OWN_SCRIPTS
            for attrs in parser.scripts
        ), parser.scripts
        hrefs = [v for tag, k, v in attributes if k in ("href", "src")]
        assert all(v is not None and not v.lower().startswith("javascript:") for v in hrefs)


def test_problem2_dotdot_file_name_writes_inside_out(tmp_path: Path) -> None:
    # Before: a scene file named "...toml" (stem "..") wrote its page into the parent of --out.
    scenes = tmp_path / "scenes"
    scenes.mkdir()
    (scenes / "...toml").write_text("not a scene")
    (scenes / '"><img src=x onerror=alert(4)>.toml').write_text("not a scene either")
    out = tmp_path / "site"
    jobs = resolve_scenes([scenes / "...toml", scenes / '"><img src=x onerror=alert(4)>.toml'])
    references = References(None, progress=False)
    for job in jobs:
        report_scene(job, quick_config(size=16), out, references, environment())
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scenes", "site"]
    assert sorted(p.name for p in out.iterdir()) == sorted(job.name for job in jobs)
    assert all(job.name and "." not in job.name and "<" not in job.name for job in jobs)


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    root = tmp_path_factory.mktemp("safety_report")
    (root / "lambert.toml").write_text(SPHERE)
    (root / "my_experiment.toml").write_text(SPHERE)  # the same content under another name
    cache = root / "cache"
    (job,) = resolve_scenes([root / "lambert.toml"])
    result = report_scene(job, quick_config(size=16), root / "out", References(cache, False), environment())
    assert result.ok, result.error
    return {"root": root, "cache": cache, "job": job, "result": result}


def _rerun(finished, out: Path, name: str = "lambert.toml") -> SceneResult:
    (job,) = resolve_scenes([finished["root"] / name])
    return report_scene(job, quick_config(size=16), out, References(finished["cache"], False), environment())


def test_problem2_copy_under_another_name_is_not_the_originals_entry(finished) -> None:
    # Before: the cache was keyed on content only, so my_experiment appeared as lambert_sphere.
    copy = _rerun(finished, finished["root"] / "copy_out", "my_experiment.toml")
    assert copy.ok and copy.scene == "my_experiment" and not copy.restored_from_cache
    assert copy.inputs_hash != finished["result"].inputs_hash
    page = (finished["root"] / "copy_out" / "my_experiment" / "index.html").read_text()
    assert "my_experiment" in page


def test_problem5_every_finished_folder_has_verified_checksums(finished) -> None:
    folder = finished["root"] / "out" / "lambert"
    entry = cache_entry(finished["cache"], finished["result"].inputs_hash)
    assert verify_checksums(folder) and verify_checksums(entry)
    kinds = {p.suffix for p in folder.iterdir()}
    assert {".png", ".svg", ".html", ".json"} <= kinds
    # the stage checkpoints of a finished scene are gone
    assert StageCheckpoints(finished["cache"], finished["result"].inputs_hash).load("analysis") is None


@pytest.mark.parametrize("kind", [".png", ".svg", ".html", "results.json", CHECKSUMS])
def test_problem5_corrupt_cache_entry_is_not_reused(finished, kind: str, tmp_path: Path) -> None:
    # Before: a truncated PNG or index.html in the cache entry was copied into a new report.
    entry = cache_entry(finished["cache"], finished["result"].inputs_hash)
    backup = tmp_path / "backup"
    shutil.copytree(entry, backup)
    try:
        victim = next(p for p in sorted(entry.iterdir()) if p.name == kind or p.suffix == kind)
        victim.write_bytes(victim.read_bytes()[: len(victim.read_bytes()) // 2])  # truncated
        from comparison.report.cache import restore_folder

        assert (
            restore_folder(finished["cache"], finished["result"].inputs_hash, tmp_path / "restored") is None
        )
        assert not entry.exists()  # the corrupt entry is dropped, to be stored again when recomputed
    finally:
        if not entry.exists():
            shutil.copytree(backup, entry)


def test_problem5_zero_length_png_in_out_is_recomputed(finished) -> None:
    out = finished["root"] / "out"
    png = out / "lambert" / "img_gi.png"
    png.write_bytes(b"")
    # Before: the folder was reused in place, the PNG left broken. Now it fails its checksum and
    # is repaired from the (verified) cache entry, or recomputed.
    again = _rerun(finished, out)
    assert again.ok and (again.restored_from_cache or not again.skipped)
    assert png.stat().st_size > 100 and verify_checksums(out / "lambert")


def test_problem6_killed_scene_resumes_after_its_finished_stages(finished, tmp_path: Path) -> None:
    # Before: a scene was saved only when it finished, so a batch killed every few seconds never
    # got past its first scene. Kill (SIGKILL) a real run once its analysis stage is checkpointed;
    # the rerun must resume from there (no references / gap / sweep laps in its timings).
    (root := tmp_path / "scenes").mkdir()
    scene = root / "other.toml"
    scene.write_text(SPHERE.replace("intensity = 3", "intensity = 2"))
    cache, out = finished["cache"], tmp_path / "out"
    code = (
        "import sys; from pathlib import Path\n"
        "from comparison.study.config import quick_config\n"
        "from comparison.report.run import environment, resolve_scenes\n"
        "from comparison.report.scene import References, report_scene\n"
        f"(job,) = resolve_scenes([{str(scene)!r}])\n"
        f"report_scene(job, quick_config(size=16), Path({str(out)!r}), "
        f"References(Path({str(cache)!r}), False), "
        "environment())\n"
    )
    process = subprocess.Popen(
        [sys.executable, "-c", code], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    deadline = time.monotonic() + 600
    checkpoints = cache / "comparison" / "checkpoints"
    while time.monotonic() < deadline and process.poll() is None:
        if list(checkpoints.glob("*/analysis.sha256")):
            break
        time.sleep(0.05)
    process.send_signal(signal.SIGKILL)
    process.wait()
    assert list(checkpoints.glob("*/analysis.sha256")), "the analysis stage was never checkpointed"
    (job,) = resolve_scenes([scene])
    result = report_scene(job, quick_config(size=16), out, References(cache, False), environment())
    assert result.ok, result.error
    assert not {"references", "empirical", "gap", "sweep"} & set(result.timings), result.timings
    assert not list(checkpoints.glob("*/analysis.sha256"))  # cleared once the scene is finished


def test_a_copy_under_another_name_is_its_own_cache_entry():
    """Issue 16's note: two scene files with equal content must not share a cached folder (the
    restored pages would link to the other scene's folder under the wrong name)."""
    from comparison.report.scene import scene_inputs_hash
    from localillum.scenefile import load_scene

    scene = load_scene(Path(__file__).parents[2] / "scenes" / "lambert_sphere.toml")
    config = quick_config()
    env, info = {"mitsuba": "3"}, {"variant": "scalar_rgb"}
    original = scene_inputs_hash("lambert_sphere", scene, config, env, info)
    assert scene_inputs_hash("lambert_sphere", scene, config, env, info) == original
    assert scene_inputs_hash("lambert_sphere_copy", scene, config, env, info) != original
