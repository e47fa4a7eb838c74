"""The frame buffer (stage 6.4 and output): the dense per-pixel buffers the shaders write into.

Shading is fused with the output: each shading chunk hands its covered pixels' radiance and
normals to :meth:`FrameBuffer.write`, which adds emission, applies depth cueing, refuses
non-finite values and scatters them, with the chunk's depth and ids, into the dense buffers
while the chunk is still in cache. Chunks write disjoint pixels (the fragments hold each pixel
once), so any thread count gives the same buffers bit for bit.

Precision: radiance is computed in float64 by the illumination model and stored as float32
(the EXR format of the output; a float32 radiance has a relative rounding error of 6e-8, far
below the goldens' 1e-5); depth is evaluated in float64 and stored as float32; normals float32.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from .database import WorldGeometry
from .depth_cueing import depth_cue
from .errors import RadianceOverflowWarning
from .parallel import CHUNK, rows
from .rasterizer import Fragments
from .scene import DepthCue

__all__ = ["FrameBuffer", "box_downsample"]


@dataclass(frozen=True, eq=False)
class FrameBuffer:
    """Dense output buffers of an H x W frame, flat (H * W,) leading axis, row-major.

    radiance: (H W, 3) float32 [W m^-2 sr^-1], the background where empty. normal: (H W, 3)
    float32 unit world normals, 0 where empty. depth: (H W,) float32 view depth, +inf where
    empty. face: (H W,) int32 world face index, -1 where empty. shape_id: (H W,) int32 surface
    id, -1 where empty. bad: (chunks,) int64 count of non-finite radiance pixels per chunk.
    indirect: (P,) x 3 float64 precomputed radiance per fragment (radiosity), added to the shaded
    radiance before emission and depth cueing, or None.
    Written once per covered pixel by :meth:`write`; read through :meth:`arrays`.
    """

    width: int
    height: int
    radiance: np.ndarray
    normal: np.ndarray
    depth: np.ndarray
    face: np.ndarray
    shape_id: np.ndarray
    bad: np.ndarray
    fragments: Fragments
    world: WorldGeometry
    front_facing: np.ndarray
    cue: DepthCue | None
    indirect: np.ndarray | None = None

    @classmethod
    def allocate(
        cls,
        fragments: Fragments,
        world: WorldGeometry,
        front_facing: np.ndarray,
        background: np.ndarray,
        cue: DepthCue | None,
        indirect: np.ndarray | None = None,
    ) -> FrameBuffer:
        count = fragments.width * fragments.height
        radiance = np.empty((count, 3), dtype=np.float32)
        # Filled one image row at a time from a row of background (contiguous copies, ~20x
        # faster than broadcasting the (3,) colour over the pixels).
        row = np.tile(np.asarray(background, dtype=np.float32), fragments.width)
        radiance.reshape(fragments.height, 3 * fragments.width)[:] = row
        return cls(
            fragments.width,
            fragments.height,
            radiance,
            np.zeros((count, 3), dtype=np.float32),
            np.full(count, np.inf, dtype=np.float32),
            np.full(count, -1, dtype=np.int32),
            np.full(count, -1, dtype=np.int32),
            np.zeros(1 + fragments.pixel.size // CHUNK, dtype=np.int64),
            fragments,
            world,
            front_facing,
            cue,
            indirect,
        )

    def write(self, part: slice, L: np.ndarray, n_world: np.ndarray | None) -> None:
        """Store fragments ``part``: L (C, 3) float64 reflected radiance (modified in place),
        n_world (C, 3) unit shading normals or None (the normal buffer then stays 0)."""
        fragments, world = self.fragments, self.world
        where = fragments.pixel[part]
        if where.size == 0:
            return
        faces = fragments.face[part]
        if self.indirect is not None:
            L += self.indirect[part]
        emission = world.materials.emission
        if emission is not None:
            L += emission[world.face_material[faces]] * self.front_facing[faces][:, None]
        if self.cue is not None:
            L = depth_cue(L, fragments.depth[part], self.cue)
        values = L.astype(np.float32)  # overflow to float32 inf is caught below too
        if not np.isfinite(values).all():  # one flat pass; the per-row test only when needed
            finite = np.isfinite(values).all(axis=1)
            self.bad[part.start // CHUNK] = int((~finite).sum())
            values[~finite] = 0.0
        # The fragments' pixels ascend, so a chunk's pixels lie in [lo, hi): writing through a
        # boolean mask of that range is about 5x faster than scattering by index (measured), and
        # a chunk that covers its whole range (inside a surface) is written as one slice.
        lo, hi = int(where[0]), int(where[-1]) + 1
        mask: slice | np.ndarray = slice(None)
        if hi - lo != where.size:
            mask = np.zeros(hi - lo, dtype=bool)
            mask[where - lo] = True
        rows(self.radiance[lo:hi])[mask] = rows(values)
        if n_world is not None:
            rows(self.normal[lo:hi])[mask] = rows(n_world.astype(np.float32))
        self.depth[lo:hi][mask] = fragments.depth[part]
        self.face[lo:hi][mask] = faces
        self.shape_id[lo:hi][mask] = world.face_shape[faces]

    def arrays(self) -> dict[str, np.ndarray]:
        """The (H, W, ...) views of the buffers, warning once if any pixel was non-finite."""
        if self.bad.sum():
            # Only non-finite scene input that slipped past validation can get here (or a radiance
            # beyond float32): say so; the pixels were set to 0, never NaN/Inf.
            warnings.warn(
                f"render: {int(self.bad.sum())} pixels had non-finite radiance and were set to 0",
                RadianceOverflowWarning,
                stacklevel=3,
            )
        h, w = self.height, self.width
        return {
            "radiance": self.radiance.reshape(h, w, 3),
            "depth": self.depth.reshape(h, w),
            "normal": self.normal.reshape(h, w, 3),
            "face": self.face.reshape(h, w),
            "shape_id": self.shape_id.reshape(h, w),
        }


def box_downsample(arrays: dict[str, np.ndarray], n: int) -> dict[str, np.ndarray]:
    """Reduce buffers rendered with n x n stratified samples per pixel (an (n H, n W) frame whose
    pixel centres are the sample positions) to the (H, W) frame.

    radiance: the box-filtered mean of the n^2 samples (Mitsuba's box reconstruction of the same
    pixel), summed in float64. depth, normal, face, shape_id: the sample nearest the pixel
    centre, sample (n // 2, n // 2): the centre itself for odd n, offset by +1/(2n) pixel in x and
    y for even n (ids cannot be averaged).
    """
    radiance = arrays["radiance"]
    h, w = radiance.shape[0] // n, radiance.shape[1] // n
    mean = radiance.reshape(h, n, w, n, 3).astype(np.float64).mean(axis=(1, 3))
    out = {"radiance": mean.astype(np.float32)}
    c = n // 2
    for name in ("depth", "normal", "face", "shape_id"):
        out[name] = np.ascontiguousarray(arrays[name][c::n, c::n])
    return out
