"""Inputs of the illumination tests (``tests/localillum/test_illumination*.py``): material
tables, lights and one call of :func:`localillum.illumination.illuminate`, written out here."""

from __future__ import annotations

import math

import numpy as np

from localillum.database import MaterialTable
from localillum.illumination import illuminate
from localillum.scene import Light

UP = np.array([0.0, 0.0, 1.0])


def table(*materials: dict) -> MaterialTable:
    """A MaterialTable from dicts with keys k_a, k_d, k_s (scalars or RGB), n, blinn, physical."""

    def rgb(value):
        return np.broadcast_to(np.asarray(value, dtype=np.float64), (3,)).copy()

    return MaterialTable(
        names=tuple(f"m{i}" for i in range(len(materials))),
        k_a=np.array([rgb(m.get("k_a", 0.0)) for m in materials]),
        k_d=np.array([rgb(m.get("k_d", 0.0)) for m in materials]),
        k_s=np.array([rgb(m.get("k_s", 0.0)) for m in materials]),
        shininess=np.array([float(m.get("n", 1.0)) for m in materials]),
        blinn=np.array([bool(m.get("blinn", False)) for m in materials]),
        physical=np.array([bool(m.get("physical", False)) for m in materials]),
        two_sided=np.array([bool(m.get("two_sided", False)) for m in materials]),
    )


def point(position, intensity=1.0, **kw) -> Light:
    return Light(
        "point",
        np.broadcast_to(np.asarray(intensity, float), (3,)).copy(),
        position=np.asarray(position, float),
        **kw,
    )


def directional(direction, intensity=1.0) -> Light:
    d = np.asarray(direction, float)
    return Light(
        "directional",
        np.broadcast_to(np.asarray(intensity, float), (3,)).copy(),
        direction=d / np.linalg.norm(d),
    )


def spot(position, axis, intensity=1.0, **kw) -> Light:
    a = np.asarray(axis, float)
    return Light(
        "spot",
        np.broadcast_to(np.asarray(intensity, float), (3,)).copy(),
        position=np.asarray(position, float),
        direction=a / np.linalg.norm(a),
        **kw,
    )


def run(p, n, v, mats, lights, ambient=(0.0, 0.0, 0.0), mid=None, **kw):
    p = np.atleast_2d(np.asarray(p, float))
    n = np.broadcast_to(np.asarray(n, float), p.shape).copy()
    v = None if v is None else np.broadcast_to(np.asarray(v, float), p.shape).copy()
    mid = np.zeros(p.shape[0], np.int64) if mid is None else np.asarray(mid)
    return illuminate(
        p, n, v, mid, mats, tuple(lights), np.broadcast_to(np.asarray(ambient, float), (3,)).copy(), **kw
    )


def unit(x):
    x = np.asarray(x, float)
    return x / np.linalg.norm(x)


def polar(theta_deg, phi_deg=0.0):
    """Unit vector at polar angle theta from +z, azimuth phi (degrees)."""
    t, f = math.radians(theta_deg), math.radians(phi_deg)
    return np.array([math.sin(t) * math.cos(f), math.sin(t) * math.sin(f), math.cos(t)])
