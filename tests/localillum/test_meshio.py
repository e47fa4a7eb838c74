"""OBJ and PLY reading: polygons, negative indices, binary/ascii PLY, truncation, real meshes."""

import struct
from pathlib import Path

import numpy as np
import pytest

from localillum.meshio import MeshError, read_mesh

EXTERNAL = Path(__file__).resolve().parents[2] / ".." / "shared" / "external"


def test_obj_quads_negative_indices_and_normals(tmp_path):
    path = tmp_path / "q.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 1\nf -4//1 -3//1 -2//1 -1//1\n")
    mesh = read_mesh(path)
    np.testing.assert_array_equal(mesh.faces, [[0, 1, 2], [0, 2, 3]])
    np.testing.assert_allclose(mesh.normals, [[0, 0, 1]] * 4)


def binary_ply(path, vertices, faces, truncate=0):
    header = (
        "ply\nformat binary_little_endian 1.0\n"
        f"element vertex {len(vertices)}\nproperty float x\nproperty float y\nproperty float z\n"
        f"element face {len(faces)}\nproperty list uchar int vertex_indices\nend_header\n"
    )
    body = b"".join(struct.pack("<3f", *v) for v in vertices)
    body += b"".join(struct.pack("<B3i", 3, *f) for f in faces)
    path.write_bytes(header.encode() + (body[:-truncate] if truncate else body))


def test_binary_and_ascii_ply_agree(tmp_path):
    vertices = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)]
    faces = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]
    binary_ply(tmp_path / "b.ply", vertices, faces)
    text = (
        "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
        "property float z\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n"
        + "".join(" ".join(map(str, v)) + "\n" for v in vertices)
        + "".join("3 " + " ".join(map(str, f)) + "\n" for f in faces)
    )
    (tmp_path / "a.ply").write_text(text)
    a, b = read_mesh(tmp_path / "a.ply"), read_mesh(tmp_path / "b.ply")
    np.testing.assert_array_equal(a.faces, b.faces)
    np.testing.assert_allclose(a.positions, b.positions)


def test_truncated_ply_names_the_file(tmp_path):
    binary_ply(tmp_path / "t.ply", [(0, 0, 0), (1, 0, 0), (0, 1, 0)], [(0, 1, 2)], truncate=4)
    with pytest.raises(MeshError, match=r"t\.ply.*truncated"):
        read_mesh(tmp_path / "t.ply")


def test_out_of_range_index(tmp_path):
    (tmp_path / "o.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n")
    with pytest.raises(MeshError, match=r"o\.obj: face 0 refers to a vertex outside"):
        read_mesh(tmp_path / "o.obj")


@pytest.mark.skipif(not EXTERNAL.is_dir(), reason="../shared/external is not present (fresh clone)")
@pytest.mark.parametrize(
    ("name", "vertices", "faces"),
    [("bunny.ply", 35947, 69451), ("teapot.ply", 1177, 2256), ("sphere.ply", 422, 840)],
)
def test_external_meshes_load(name, vertices, faces):
    mesh = read_mesh(EXTERNAL / "meshes" / name)
    assert mesh.positions.shape == (vertices, 3) and mesh.faces.shape == (faces, 3)


def test_non_finite_file_normal_is_an_error(tmp_path):
    (tmp_path / "n.ply").write_text(
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
        "property float z\nproperty float nx\nproperty float ny\nproperty float nz\n"
        "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
        "0 0 0 0 0 nan\n1 0 0 0 0 1\n0 1 0 0 0 1\n3 0 1 2\n"
    )
    with pytest.raises(MeshError, match=r"n\.ply: vertex normal 0 has a non-finite component"):
        read_mesh(tmp_path / "n.ply")
    (tmp_path / "n.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nvn inf 0 0\nf 1//1 2//1 3//2\n")
    with pytest.raises(MeshError, match=r"n\.obj: vertex normal 1 has a non-finite component"):
        read_mesh(tmp_path / "n.obj")
