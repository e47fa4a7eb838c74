"""localillum: the classic empirical (local) illumination pipeline in NumPy.

Python API (usable from a notebook)::

    from localillum import load_scene, render, RenderSettings, save_image

    scene = load_scene("scenes/lambert_sphere.toml")
    image = render(scene, RenderSettings(shading="gouraud", tessellation=32))
    save_image(image, "out.exr")  # EXR + sRGB PNG preview

No Mitsuba import happens anywhere in this package; the physical side lives in ``reference``.
"""

from .output import save_image
from .render import Image, render
from .scene import Scene, SceneError
from .scenefile import load_scene, parse_scene
from .settings import RenderSettings

__all__ = [
    "Image",
    "RenderSettings",
    "Scene",
    "SceneError",
    "load_scene",
    "parse_scene",
    "render",
    "save_image",
]
__version__ = "0.1.0"
