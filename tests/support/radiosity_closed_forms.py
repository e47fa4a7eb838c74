"""Closed forms and an independent fine-grid solver for the radiosity tests.

Nothing here imports ``localillum.radiosity``: these are the oracles the solver is compared against,
written from the literature.

- :func:`rectangle_solid_angle`: the solid angle of an axis-aligned rectangle seen from a point
  (the sum of the four corner rectangles, each atan(a b / (d sqrt(a^2 + b^2 + d^2)))), so a point
  light of radiant intensity I puts I * Omega on it.
- :func:`parallel_squares`, :func:`perpendicular_squares`: Howell's catalogue C-11 (two directly
  opposed parallel rectangles) and C-14 (two rectangles at 90 degrees sharing an edge).
- :func:`point_to_polygon`: Lambert's contour formula for the form factor from a differential area
  to a polygon above its plane.
- :func:`open_box_solution`: the radiosity of a cube whose faces are split into n x n squares,
  with square-to-square form factors from :func:`point_to_polygon` integrated by Gauss-Legendre
  quadrature over the emitting square (no occlusion: the cube is convex), solved directly. A fine
  grid converges to the exact answer; it is the reference the coarse hemicube solution is held to.
"""

from __future__ import annotations

import math

import numpy as np

# The six faces of the unit cube [0, 1]^3 as (origin, edge u, edge v, inward normal).
CUBE_FACES = {
    "floor": ((0, 0, 0), (1, 0, 0), (0, 0, 1), (0, 1, 0)),
    "ceiling": ((0, 1, 0), (0, 0, 1), (1, 0, 0), (0, -1, 0)),
    "x0": ((0, 0, 0), (0, 0, 1), (0, 1, 0), (1, 0, 0)),
    "x1": ((1, 0, 0), (0, 1, 0), (0, 0, 1), (-1, 0, 0)),
    "z0": ((0, 0, 0), (0, 1, 0), (1, 0, 0), (0, 0, 1)),
    "z1": ((0, 0, 1), (1, 0, 0), (0, 1, 0), (0, 0, -1)),
}


def _corner(a: float, b: float, d: float) -> float:
    """Solid angle of the rectangle [0, a] x [0, b] at distance d from a point above its corner
    (signed in a and b)."""
    return math.atan(a * b / (d * math.sqrt(a * a + b * b + d * d)))


def rectangle_solid_angle(point, origin, u, v) -> float:
    """Solid angle [sr] of the rectangle origin + s u + t v (s, t in [0, 1], u perpendicular to
    v) seen from ``point`` (not in its plane)."""
    p, o, u, v = (np.asarray(x, dtype=np.float64) for x in (point, origin, u, v))
    lu, lv = np.linalg.norm(u), np.linalg.norm(v)
    eu, ev = u / lu, v / lv
    n = np.cross(eu, ev)
    d = abs(float((p - o) @ n))
    x, y = float((p - o) @ eu), float((p - o) @ ev)
    # Signed sum over the rectangle's corners relative to the foot of the perpendicular.
    total = 0.0
    for sx, ax in ((1.0, lu - x), (-1.0, -x)):
        for sy, ay in ((1.0, lv - y), (-1.0, -y)):
            total += sx * sy * _corner(ax, ay, d)
    return abs(total)


def parallel_squares(a: float, b: float, c: float) -> float:
    """Howell C-11: two directly opposed parallel a x b rectangles at distance c."""
    x, y = a / c, b / c
    return (2.0 / (math.pi * x * y)) * (
        math.log(math.sqrt((1 + x * x) * (1 + y * y) / (1 + x * x + y * y)))
        + x * math.sqrt(1 + y * y) * math.atan(x / math.sqrt(1 + y * y))
        + y * math.sqrt(1 + x * x) * math.atan(y / math.sqrt(1 + x * x))
        - x * math.atan(x)
        - y * math.atan(y)
    )


def perpendicular_squares(l: float, w: float, h: float) -> float:
    """Howell C-14: from a w x l rectangle to an h x l rectangle sharing the edge of length l."""
    W, H = w / l, h / l
    s = H * H + W * W
    log_term = 0.25 * math.log(
        ((1 + W * W) * (1 + H * H) / (1 + s))
        * (W * W * (1 + s) / ((1 + W * W) * s)) ** (W * W)
        * (H * H * (1 + s) / ((1 + H * H) * s)) ** (H * H)
    )
    return (1.0 / (math.pi * W)) * (
        W * math.atan(1 / W) + H * math.atan(1 / H) - math.sqrt(s) * math.atan(1 / math.sqrt(s)) + log_term
    )


def point_to_polygon(points: np.ndarray, normals: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """(N, M) form factors from differential areas at ``points`` (N, 3) with unit ``normals``
    (N, 3) to the M convex polygons ``polygon`` (M, K, 3) (Lambert: sum over the edges of the
    angle they subtend times the normal's component along the edge plane's normal, over 2 pi)."""
    r = polygon[None, :, :, :] - points[:, None, None, :]  # (N, M, K, 3)
    r = r / np.linalg.norm(r, axis=-1, keepdims=True)
    nxt = np.roll(r, -1, axis=2)
    cross = np.cross(r, nxt)
    sine = np.linalg.norm(cross, axis=-1)
    angle = np.arctan2(sine, np.einsum("nmkc,nmkc->nmk", r, nxt))
    g = np.einsum("nmkc,nc->nmk", cross, normals) / np.where(sine > 0, sine, 1.0)
    return np.abs((angle * g).sum(axis=-1)) / (2.0 * math.pi)


def _squares(faces: dict, n: int):
    centres, normals, polygons, face_of, frames = [], [], [], [], []
    for name, (o, u, v, normal) in faces.items():
        o, u, v = (np.asarray(x, dtype=np.float64) for x in (o, u, v))
        for i in range(n):
            for j in range(n):
                a = o + (i / n) * u + (j / n) * v
                quad = np.array([a, a + u / n, a + u / n + v / n, a + v / n])
                polygons.append(quad)
                centres.append(quad.mean(axis=0))
                normals.append(np.asarray(normal, dtype=np.float64))
                face_of.append(name)
                frames.append((a, u / n, v / n))
    return np.array(centres), np.array(normals), np.array(polygons), np.array(face_of), frames


def open_box_solution(
    n: int, rho: dict, emitted: dict, direct: dict | None = None, order: int = 4, near_order: int = 12
) -> dict:
    """Per-face area-mean radiance leaving each face of the unit cube (dict name -> float).

    n: squares per face side. rho: name -> reflectance. emitted: name -> emitted radiance of the
    face (uniform). direct: name -> callable(points (K, 3)) -> irradiance (K,) of a point light on
    that face (visibility is total in a convex cube), or None. Square-to-square form factors by
    Gauss-Legendre of ``order`` points per side over the emitter, ``near_order`` for squares that
    share an edge or a corner across a cube edge (where the kernel is steep).
    """
    faces = {name: CUBE_FACES[name] for name in rho}
    centres, normals, polygons, face_of, frames = _squares(faces, n)
    count = centres.shape[0]
    area = 1.0 / (n * n)

    def gauss(k: int) -> tuple[np.ndarray, np.ndarray]:
        x, w = np.polynomial.legendre.leggauss(k)
        return 0.5 * (x + 1.0), 0.5 * w

    def quadrature_points(k: int) -> tuple[np.ndarray, np.ndarray]:
        x, w = gauss(k)
        s, t = np.meshgrid(x, x, indexing="ij")
        ww = np.outer(w, w).ravel()
        pts = np.array(
            [
                a + si * du + ti * dv
                for (a, du, dv) in frames
                for si, ti in zip(s.ravel(), t.ravel(), strict=True)
            ]
        )
        return pts.reshape(count, k * k, 3), ww

    matrix = np.zeros((count, count))
    points, weights = quadrature_points(order)
    for i in range(count):
        f = point_to_polygon(points[i], np.repeat(normals[i][None], points.shape[1], axis=0), polygons)
        matrix[i] = weights @ f
    # Refine the pairs that touch across a cube edge (a shared edge or corner).
    near_points, near_weights = quadrature_points(near_order)
    distance = np.linalg.norm(centres[:, None] - centres[None], axis=-1)
    touching = (distance < 1.5 / n) & (face_of[:, None] != face_of[None, :])
    for i in range(count):
        js = np.flatnonzero(touching[i])
        if js.size:
            f = point_to_polygon(
                near_points[i], np.repeat(normals[i][None], near_points.shape[1], axis=0), polygons[js]
            )
            matrix[i, js] = near_weights @ f
    matrix[face_of[:, None] == face_of[None, :]] = 0.0  # coplanar squares do not exchange
    r = np.array([rho[name] for name in face_of])
    e = np.array([emitted.get(name, 0.0) for name in face_of])
    h = np.zeros(count)
    if direct:
        for name, irradiance in direct.items():
            members = np.flatnonzero(face_of == name)
            h[members] = weights @ irradiance(points[members].reshape(-1, 3)).reshape(members.size, -1).T
    # L_i = E_i + rho_i (H_i / pi + sum_j F_ij L_j), F_ij the form factor from i to j.
    radiance = np.linalg.solve(np.eye(count) - r[:, None] * matrix, e + r * h / math.pi)
    out = {name: float(radiance[face_of == name].mean()) for name in faces}
    out["_row_sums"] = matrix.sum(axis=1)
    out["_area"] = area
    return out
