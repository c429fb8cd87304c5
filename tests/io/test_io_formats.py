"""Round trips through every format, written by trimesh's exporters or by small test writers."""

from __future__ import annotations

import struct

import numpy as np
import pytest
import trimesh
from io_helpers import exact_volume, write_ply

from grainshape.io import load_grain


def _same_surface(mesh, ref, *, rtol):
    """Same number of vertices/faces, same vertex set and the same volume."""
    assert len(mesh.vertices) == len(ref.vertices)
    assert len(mesh.faces) == len(ref.faces)
    a = np.sort(mesh.vertices.view([("", float)] * 3).ravel())
    b = np.sort(ref.vertices.view([("", float)] * 3).ravel())
    np.testing.assert_allclose(a.view(float).reshape(-1, 3), b.view(float).reshape(-1, 3),
                               rtol=rtol, atol=0)
    assert exact_volume(mesh.vertices, mesh.faces) == pytest.approx(
        exact_volume(ref.vertices, ref.faces), rel=max(rtol * 10, 1e-12))


EXPORTERS = {
    "binary.stl": lambda t: trimesh.exchange.stl.export_stl(t),
    "ascii.stl": lambda t: trimesh.exchange.stl.export_stl_ascii(t).encode(),
    "binary.ply": lambda t: trimesh.exchange.ply.export_ply(t, encoding="binary"),
    "ascii.ply": lambda t: trimesh.exchange.ply.export_ply(t, encoding="ascii"),
    "mesh.off": lambda t: trimesh.exchange.off.export_off(t).encode(),
    "mesh.obj": lambda t: trimesh.exchange.obj.export_obj(t).encode(),
}
FLOAT32 = {"binary.stl", "ascii.stl", "binary.ply", "ascii.ply"}  # trimesh writes float32 there


@pytest.mark.parametrize("name", sorted(EXPORTERS))
def test_trimesh_exports_round_trip(tmp_path, stone, name):
    path = tmp_path / name
    path.write_bytes(EXPORTERS[name](stone.to_trimesh()))
    mesh = load_grain(path, unit="cm")
    assert mesh.name == path.stem and mesh.source == str(path) and mesh.unit == "cm"
    _same_surface(mesh, stone, rtol=1e-6 if name in FLOAT32 else 1e-12)
    if name.endswith(".stl"):  # STL stores 3 corners per triangle: they must be merged
        assert any("merged" in n for n in mesh.notes)


@pytest.mark.parametrize("fmt", ["ascii", "binary_little_endian", "binary_big_endian"])
def test_ply_variants_with_quads_and_mixed_polygons(tmp_path, cube, fmt):
    # the cube as 6 quads (uniform lists) and as 4 quads + 4 triangles (mixed sizes)
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0],
                  [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], float) * 2.0
    quads = [(0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7)]
    mixed = quads[:4] + [(2, 3, 7), (2, 7, 6), (3, 0, 4), (3, 4, 7)]
    for label, faces in (("quads", quads), ("mixed", mixed)):
        for index_type, count_type in (("i4", "u1"), ("u2", "i4")):
            path = write_ply(tmp_path / f"{label}_{index_type}.ply", v, faces, fmt=fmt,
                             index_type=index_type, count_type=count_type)
            mesh = load_grain(path)
            assert len(mesh.faces) == 12
            assert exact_volume(mesh.vertices, mesh.faces) == pytest.approx(8.0, rel=1e-14)


def test_obj_polygons_index_forms_and_negative_indices(tmp_path):
    text = "\n".join([
        "# cube with every OBJ index form", "o cube", "mtllib none.mtl",
        "v 0 0 0", "v 2 0 0", "v 2 2 0", "v 0 2 0", "vt 0 0", "vt 1 0", "vn 0 0 1",
        "f 1/1 4/2 3/1 2/2",  # i/t
        "v 0 0 2 1.0", "v 2 0 2 1.0", "v 2 2 2", "v 0 2 2 0.5 0.5 0.5",  # w and colour columns
        "f -4//1 -3//1 -2//1 -1//1",  # negative, i//n: 5 6 7 8
        "f 1/1/1 2/2/1 6/2/1 5/1/1",  # i/t/n
        "f 2 3 \\", "  7 6",  # line continuation
        "f 3 4 8 7  # comment after a face", "f 4 1 5 8", "l 1 2", "s off",
    ]) + "\n"
    path = tmp_path / "cube.obj"
    path.write_text(text)
    mesh = load_grain(path)
    assert len(mesh.vertices) == 8 and len(mesh.faces) == 12
    assert exact_volume(mesh.vertices, mesh.faces) == pytest.approx(8.0, rel=1e-14)


def test_off_with_polygons_comments_and_colours(tmp_path):
    text = """COFF
# a cube
8 6 12
0 0 0 255 0 0 255
2 0 0 255 0 0 255
2 2 0 255 0 0 255
0 2 0 255 0 0 255

0 0 2 255 0 0 255
2 0 2 255 0 0 255
2 2 2 255 0 0 255
0 2 2 255 0 0 255
4 0 3 2 1
4 4 5 6 7 0.5 0.5 0.5
4 0 1 5 4
4 1 2 6 5
3 2 3 7
3 2 7 6
4 3 0 4 7
"""
    path = tmp_path / "cube.off"
    path.write_text(text.replace("8 6 12", "8 7 12"))
    mesh = load_grain(path)
    assert exact_volume(mesh.vertices, mesh.faces) == pytest.approx(8.0, rel=1e-14)


def test_off_counts_on_the_header_line(tmp_path):
    t = trimesh.creation.box(extents=(1.0, 2.0, 3.0))
    body = trimesh.exchange.off.export_off(t).split("\n", 2)
    path = tmp_path / "box.off"
    path.write_text(f"OFF {body[1]}\n{body[2]}")
    assert exact_volume(*_vf(load_grain(path))) == pytest.approx(6.0, rel=1e-12)


def _vf(mesh):
    return mesh.vertices, mesh.faces


def test_real_stone_volume_matches_trimesh(tmp_path, stone):
    from grainshape.datasets import write_stones

    paths = write_stones(tmp_path)
    for path in paths[::33]:
        mesh = load_grain(path)
        ref = trimesh.load(path, process=False)
        assert exact_volume(mesh.vertices, mesh.faces) == pytest.approx(ref.volume, rel=1e-12)
        assert exact_volume(mesh.vertices, mesh.faces) > 0


@pytest.mark.parametrize("ext", ["xyz", "txt", "csv"])
def test_text_point_clouds(tmp_path, ext, rng):
    u = rng.normal(size=(500, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    pts = u * [3.0, 2.0, 1.0]
    sep = "," if ext == "csv" else " "
    extra = rng.uniform(size=(500, 2))  # ignored columns (intensity, label...)
    rows = [sep.join(map(repr, r)) for r in np.hstack([pts, extra]).tolist()]
    text = f"x{sep}y{sep}z{sep}i{sep}k\n# a comment\n" + "\n".join(rows) + "\n"
    path = tmp_path / f"cloud.{ext}"
    path.write_text(text)
    mesh = load_grain(path)
    assert len(mesh.vertices) == 500
    np.testing.assert_array_equal(np.unique(mesh.vertices, axis=0), np.unique(pts, axis=0))
    assert any("triangulated from 500 points" in n for n in mesh.notes)


def test_ply_point_cloud_and_semicolons(tmp_path, rng):
    u = rng.normal(size=(400, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    pts = u * [2.0, 1.5, 1.0] + [10.0, -3.0, 4.0]
    for fmt in ("ascii", "binary_big_endian"):
        mesh = load_grain(write_ply(tmp_path / f"pc_{fmt}.ply", pts, None, fmt=fmt))
        assert len(mesh.vertices) == 400
        assert 0 < exact_volume(mesh.vertices, mesh.faces) < 4 / 3 * np.pi * 3.0
    path = tmp_path / "semi.txt"
    path.write_text("\n".join(";".join(map(repr, r)) for r in pts.tolist()))
    assert len(load_grain(path).vertices) == 400


def test_fmt_overrides_the_extension(tmp_path, stone):
    path = tmp_path / "scan.dat"
    path.write_bytes(trimesh.exchange.stl.export_stl(stone.to_trimesh()))
    assert len(load_grain(path, fmt="STL").faces) == len(stone.faces)


def test_scale_multiplies_coordinates(tmp_path, stone):
    path = tmp_path / "s.obj"
    path.write_bytes(EXPORTERS["mesh.obj"](stone.to_trimesh()))
    a, b = load_grain(path), load_grain(path, scale=0.1, unit="dm")
    np.testing.assert_allclose(b.vertices, a.vertices * 0.1, rtol=1e-15)
    assert b.unit == "dm"


def test_stl_pitfalls_upper_case_ascii_and_binary_header_starting_with_solid(tmp_path, cube):
    text = trimesh.exchange.stl.export_stl_ascii(cube.to_trimesh()).upper()
    path = tmp_path / "upper.stl"
    path.write_text(text)
    assert exact_volume(*_vf(load_grain(path))) == pytest.approx(8.0, rel=1e-6)
    data = bytearray(trimesh.exchange.stl.export_stl(cube.to_trimesh()))
    data[:80] = b"solid binary file whose header looks like ASCII, facet".ljust(80, b" ")
    path = tmp_path / "solid_header.stl"
    path.write_bytes(bytes(data))
    assert exact_volume(*_vf(load_grain(path))) == pytest.approx(8.0, rel=1e-6)


@pytest.mark.parametrize("fmt", ["ascii", "binary_little_endian"])
def test_ply_vertex_index_name_and_extra_elements(tmp_path, cube, fmt):
    path = write_ply(tmp_path / "c.ply", cube.vertices, cube.faces.tolist(), fmt=fmt)
    data = path.read_bytes()
    head, body = data.split(b"end_header\n", 1)
    head = head.replace(b"vertex_indices", b"vertex_index")
    # an extra element after the faces (edges with a list), which must be skipped
    head += b"element edge 2\nproperty list uchar int vertex_pair\nproperty uchar flag\n"
    if fmt == "ascii":
        body += b"2 0 1 9\n2 1 2 9\n"
    else:
        body += struct.pack("<BiiB", 2, 0, 1, 9) + struct.pack("<BiiB", 2, 1, 2, 9)
    path.write_bytes(head + b"end_header\n" + body)
    assert exact_volume(*_vf(load_grain(path))) == pytest.approx(8.0, rel=1e-14)


def test_obj_mixed_polygon_sizes(tmp_path):
    v = "".join(f"v {x} {y} {z}\n" for x, y, z in
                [(0, 0, 0), (2, 0, 0), (2, 2, 0), (0, 2, 0), (0, 0, 2), (2, 0, 2), (2, 2, 2), (0, 2, 2)])
    f = "f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8\nf 3 8 7\nf 4 1 5\nf 4 5 8\n"
    path = tmp_path / "mixed.obj"
    path.write_text(v + f)
    mesh = load_grain(path)
    assert len(mesh.faces) == 12
    assert exact_volume(mesh.vertices, mesh.faces) == pytest.approx(8.0, rel=1e-14)
