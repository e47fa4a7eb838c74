"""Tessellation of the analytic shapes: vertices on the surface, outward CCW winding, closed
surfaces closed, exact normals; and the vertex-normal averaging modes."""

import numpy as np
import pytest

from localillum.database import face_normals, vertex_normals
from localillum.tessellation import box, cylinder, disk, rectangle, sphere


def edge_counts(faces):
    edges = np.sort(faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    return counts


@pytest.mark.parametrize("n", [3, 8, 33])
def test_sphere_inscribed_closed_outward(n):
    mesh = sphere(n, center=np.array([1.0, 2.0, 3.0]), radius=2.0)
    np.testing.assert_allclose(np.linalg.norm(mesh.positions - [1, 2, 3], axis=1), 2.0)
    np.testing.assert_allclose(mesh.normals, (mesh.positions - [1, 2, 3]) / 2.0, atol=1e-12)
    assert np.all(edge_counts(mesh.faces) == 2)
    n_face, _ = face_normals(mesh.positions, mesh.faces)
    centroids = mesh.positions[mesh.faces].mean(axis=1) - [1, 2, 3]
    assert np.all(np.einsum("ij,ij->i", n_face, centroids) > 0)


def test_box_and_flat_shapes_wind_along_their_normals():
    for mesh in (box(8), rectangle(8), disk(16), cylinder(16)):
        n_face, area = face_normals(mesh.positions, mesh.faces)
        corner_normal = mesh.normals[mesh.faces].mean(axis=1)
        assert np.all(area > 0)
        assert np.all(np.einsum("ij,ij->i", n_face, corner_normal) > 0.5)
    b = box(4)
    _, area = face_normals(b.positions, b.faces)
    assert area.sum() == pytest.approx(24.0)  # six faces of 2 x 2


def test_averaged_normals_of_a_box_misrepresent_it():
    b = box(4)
    corner = np.all(np.abs(b.positions) == 1, axis=1)
    # Angle weighting: each of the three faces meets a cube corner with a total angle of 90
    # degrees, so the normal is the diagonal (1, 1, 1)/sqrt(3) up to signs.
    smooth = vertex_normals(b.positions, b.faces, "angle")
    np.testing.assert_allclose(np.abs(smooth[corner]), 1 / np.sqrt(3), atol=1e-12)
    # Counting faces instead depends on how the square faces were split into triangles: the
    # result is not symmetric (one face counts twice at some corners).
    counted = vertex_normals(b.positions, b.faces, "average")
    assert np.max(np.abs(np.abs(counted[corner]) - 1 / np.sqrt(3))) > 0.1


def test_angle_weighted_normal_of_a_fan_is_the_closed_form():
    # Two faces meet at the origin with corner angles 90 and 45 degrees.
    p = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, -1], [0, 1, -1]], dtype=float)
    faces = np.array([[0, 1, 2], [0, 4, 3]])
    n_face, _ = face_normals(p, faces)
    angle = [np.pi / 2, np.pi / 4]
    expected = angle[0] * n_face[0] + angle[1] * n_face[1]
    expected /= np.linalg.norm(expected)
    np.testing.assert_allclose(vertex_normals(p, faces, "angle")[0], expected, atol=1e-12)
