"""What the report's browser tests share: the Chromium executable and a small lit box scene."""

from __future__ import annotations

import shutil
from pathlib import Path

CHROMIUM = shutil.which("chromium") or ("/usr/bin/chromium" if Path("/usr/bin/chromium").exists() else None)

_BOX = """
name = "@NAME@"
[camera]
origin = [0, 1, 3.2]
target = [0, 1, 0]
fov = 45
[materials.white]
k_d = 0.7
[materials.red]
k_d = [0.6, 0.05, 0.05]
[[shapes]]
type = "rectangle"
material = "white"
transform = [{rotate = {axis = [1, 0, 0], angle = -90}}]
[[shapes]]
type = "rectangle"
material = "red"
transform = [{rotate = {axis = [0, 1, 0], angle = 90}}, {translate = [-1, 1, 0]}]
[[shapes]]
type = "sphere"
material = "white"
center = [0.2, 0.4, 0.0]
radius = 0.4
[[lights]]
type = "point"
position = [0, 1.8, 0.6]
intensity = 1.0
"""


def box_scene(name: str) -> str:
    """The TOML of a floor, a red wall and a sphere under a point light, named ``name``."""
    return _BOX.replace("@NAME@", name)
