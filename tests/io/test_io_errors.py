"""Every bad input gives a clear error naming the file (or the parameter) and the problem."""

from __future__ import annotations

import re
import struct

import numpy as np
import pytest
import trimesh
from io_helpers import write_ply

from grainshape.errors import GrainReadError, MeshQualityError, ParameterError
from grainshape.io import load_grain


def _raises(path, problem, exc=GrainReadError):
    """pytest.raises matching 'path: ... problem'."""
    return pytest.raises(exc, match=re.escape(str(path)) + ": .*" + problem)


def test_missing_folder_empty_and_unknown(tmp_path):
    with _raises(tmp_path / "nope.stl", "no such file"):
        load_grain(tmp_path / "nope.stl")
    with _raises(tmp_path, "is a folder"):
        load_grain(tmp_path, fmt="obj")
    empty = tmp_path / "empty.obj"
    empty.write_bytes(b"")
    with _raises(empty, "is empty"):
        load_grain(empty)
    blank = tmp_path / "blank.xyz"
    blank.write_text("\n \n")
    with _raises(blank, "is empty"):
        load_grain(blank)
    unknown = tmp_path / "grain.vtk"
    unknown.write_text("# vtk DataFile")
    with _raises(unknown, r"unknown grain file format '\.vtk'; known extensions: \.stl, \.obj"):
        load_grain(unknown)
    with pytest.raises(ParameterError, match="`fmt` must be one of .* got 'vtk'"):
        load_grain(unknown, fmt="vtk")


def test_unreadable_file(tmp_path, monkeypatch):
    # the suite may run as root, who can read any file: make reading fail as it would without rights
    import errno
    import pathlib

    path = tmp_path / "locked.obj"
    path.write_text("v 0 0 0\n")

    def refuse(self):
        raise PermissionError(errno.EACCES, "Permission denied", str(self))

    monkeypatch.setattr(pathlib.Path, "read_bytes", refuse)
    with _raises(path, r"cannot be read \(Permission denied\)"):
        load_grain(path)


def test_truncated_binary_stl(tmp_path, cube):
    data = trimesh.exchange.stl.export_stl(cube.to_trimesh())
    path = tmp_path / "cut.stl"
    path.write_bytes(data[:-20])
    with _raises(path, r"truncated binary STL: the header announces 12 triangles \(684 bytes\), "
                       r"the file has 664 bytes"):
        load_grain(path)
    path.write_bytes(data[:50])
    with _raises(path, "too short for an STL file"):
        load_grain(path)
    zero = tmp_path / "zero.stl"
    zero.write_bytes(b"\0" * 80 + struct.pack("<I", 0))
    with _raises(zero, "0 triangles"):
        load_grain(zero)


def test_truncated_ascii_stl(tmp_path, cube):
    text = trimesh.exchange.stl.export_stl_ascii(cube.to_trimesh())
    lines = text.splitlines()
    cut = next(i for i, ln in enumerate(lines) if "endfacet" in ln) + 4  # one vertex of facet 2
    path = tmp_path / "cut.stl"
    path.write_text("\n".join(lines[:cut]))
    with _raises(path, "truncated ASCII STL: 4 vertex lines is not a multiple of 3"):
        load_grain(path)


def test_ply_with_fewer_elements_than_declared(tmp_path, cube):
    for fmt in ("ascii", "binary_little_endian"):
        path = write_ply(tmp_path / f"cut_{fmt}.ply", cube.vertices, cube.faces.tolist(), fmt=fmt)
        data = path.read_bytes()
        path.write_bytes(data[: len(data) - (40 if fmt == "ascii" else 30)])
        with _raises(path, "truncated PLY: header declares 12 face elements, found only"):
            load_grain(path)
        path.write_bytes(data[: data.index(b"end_header") + 11 + (60 if fmt == "ascii" else 100)])
        with _raises(path, "truncated PLY: header declares 8 vertex elements, found only"):
            load_grain(path)
    bad = tmp_path / "bad.ply"
    bad.write_bytes(b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n")
    with _raises(bad, "no 'end_header'"):
        load_grain(bad)
    bad.write_bytes(b"plx\n")
    with _raises(bad, "not a PLY file"):
        load_grain(bad)


def test_nan_and_inf_coordinates(tmp_path):
    path = tmp_path / "nan.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 0 nan 0\nv 0 0 1\nf 1 2 3\nf 1 3 4\nf 1 4 2\nf 2 4 3\n")
    with _raises(path, r"1 vertices have NaN or infinite coordinates \(first at vertex 2"):
        load_grain(path)
    cloud = tmp_path / "inf.xyz"
    cloud.write_text("0 0 0\n1 0 0\n0 1 0\n0 0 inf\n1 1 1\n")
    with _raises(cloud, "NaN or infinite"):
        load_grain(cloud)


def test_fewer_than_four_points(tmp_path):
    path = tmp_path / "three.xyz"
    path.write_text("0 0 0\n1 0 0\n0 1 0\n1 0 0\n")
    with _raises(path, r"fewer than 4 distinct points \(3\)"):
        load_grain(path)


def test_face_indices_out_of_range(tmp_path):
    obj = tmp_path / "far.obj"
    obj.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 3 9\nf 1 4 2\nf 2 4 3\n")
    with _raises(obj, r"face indices out of range: got 1\.\.9 \(1-based\) for 4 vertices"):
        load_grain(obj)
    obj.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 0 2 3\n")
    with _raises(obj, "OBJ indices start at 1, got 0"):
        load_grain(obj)
    obj.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf -5 2 3\n")
    with _raises(obj, "face indices out of range"):
        load_grain(obj)
    off = tmp_path / "far.off"
    off.write_text("OFF\n4 2 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 2\n3 0 1 4\n")
    with _raises(off, r"face indices out of range: got 0\.\.4 \(0-based\) for 4 vertices"):
        load_grain(off)
    ply = write_ply(tmp_path / "far.ply", np.eye(4, 3), [(0, 1, 2), (0, 1, 7)], fmt="ascii")
    with _raises(ply, "face indices out of range"):
        load_grain(ply)


def test_malformed_records(tmp_path):
    obj = tmp_path / "text.obj"
    obj.write_text("v 0 0 zero\n")
    with _raises(obj, "bad vertex line"):
        load_grain(obj)
    obj.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n")
    with _raises(obj, "face 1 has 2 vertices"):
        load_grain(obj)
    obj.write_text("# nothing\nvn 0 0 1\n")
    with _raises(obj, "contains no vertices"):
        load_grain(obj)
    off = tmp_path / "short.off"
    off.write_text("OFF\n8 6 0\n0 0 0\n")
    with _raises(off, "truncated OFF file: header declares 8 vertices and 6 faces"):
        load_grain(off)
    off.write_text("PLY\n")
    with _raises(off, "not an OFF file"):
        load_grain(off)
    txt = tmp_path / "words.txt"
    txt.write_text("hello world\nno numbers here\n")
    with _raises(txt, "contains no point"):
        load_grain(txt)
    binary = tmp_path / "bin.xyz"
    binary.write_bytes(b"\x00\x01\x02" * 100)
    with _raises(binary, "looks like a binary file"):
        load_grain(binary)


def test_open_mesh_beyond_the_hole_limit_is_refused_with_figures(tmp_path, cube):
    # one triangle of 12 missing: 1/12 of the area is a hole; filled by default (limit 10 %),
    # refused with the figures below a lower limit
    path = tmp_path / "open.obj"
    f = cube.faces[1:] + 1
    path.write_text("".join(f"v {x} {y} {z}\n" for x, y, z in cube.vertices.tolist())
                    + "".join(f"f {a} {b} {c}\n" for a, b, c in f.tolist()))
    with _raises(path, r"holes over 8\.3% of its surface \(1 holes, the largest 8\.3%\), more "
                       r"than the limit of 5%", MeshQualityError):
        load_grain(path, max_hole=0.05)
    closed = load_grain(path)
    a, b, c = (closed.vertices[closed.faces[:, i]] for i in range(3))
    assert np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6 == pytest.approx(8.0, rel=1e-12)
    assert any("1 holes filled" in n for n in closed.notes)


@pytest.mark.parametrize("scale", [0.0, -1.0, float("nan"), float("inf"), "big", None])
def test_bad_scale(tmp_path, scale):
    with pytest.raises(ParameterError, match=r"`scale` must be a finite number > 0, got"):
        load_grain(tmp_path / "x.obj", scale=scale)


def test_bad_point_row(tmp_path):
    path = tmp_path / "cloud.csv"
    path.write_text("x,y,z\n1,2,3\n4,5,six\n")
    with _raises(path, r"bad point data \(the data start at line 2.*'six'"):
        load_grain(path)


@pytest.mark.parametrize("fmt", ["ascii", "binary_little_endian"])
def test_ply_with_no_vertex_names_the_file_and_warns_nothing(tmp_path, fmt):
    import warnings

    path = tmp_path / "empty.ply"
    path.write_bytes(f"ply\nformat {fmt} 1.0\nelement vertex 0\nproperty float x\nproperty float y\n"
                     "property float z\nend_header\n".encode())
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # numpy's "loadtxt: input contained no data" would raise
        with _raises(path, "contains no vertices"):
            load_grain(path)


def test_a_property_table_of_one_grain_is_named_with_the_reason(tmp_path):
    from grainshape.validate import compare_sets

    one, many = tmp_path / "one" / "properties.csv", tmp_path / "many.csv"
    one.parent.mkdir()
    one.write_text("name,volume,area\na,1.0,5.0\n")
    many.write_text("name,volume,area\n" + "".join(f"g{i},{1 + i / 10},{5 + i / 9}\n"
                                                   for i in range(10)))
    with _raises(one, r"has 1 grain\(s\) with a value of (area|volume): comparing two sets of "
                      r"grains needs at least 2 grains in each"):
        compare_sets(many, one)
