import re

import numpy as np
import pytest

import grainshape
from grainshape import TriangleMesh


def test_version_is_semantic():
    assert re.fullmatch(r"\d+\.\d+\.\d+", grainshape.__version__)


def test_triangle_mesh_rejects_bad_shapes():
    with pytest.raises(ValueError, match=r"\(V, 3\)"):
        TriangleMesh(np.zeros((4, 2)), np.zeros((1, 3), dtype=int))
    with pytest.raises(ValueError, match="index vertices 0..3"):
        TriangleMesh(np.zeros((4, 3)), np.array([[0, 1, 7]]))


def test_triangle_mesh_is_read_only(cube):
    with pytest.raises(ValueError):
        cube.vertices[0, 0] = 1.0


def test_improper_transform_keeps_normals_outward(cube):
    mirrored = cube.transformed(np.diag([-1.0, 1.0, 1.0]))
    a, b, c = (mirrored.triangles[:, i] for i in range(3))
    signed_volume = np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0
    assert signed_volume == pytest.approx(8.0)


@pytest.mark.parametrize("cls", [grainshape.GrainReadError, grainshape.MeshQualityError,
                                 grainshape.StarShapeError, grainshape.ModelFileError,
                                 grainshape.OutputError])
def test_file_errors_pickle_with_path_and_problem(cls):
    import pickle

    err = pickle.loads(pickle.dumps(cls("/data/a.stl", "is empty")))
    assert type(err) is cls
    assert (err.path, err.problem, str(err)) == ("/data/a.stl", "is empty", "/data/a.stl: is empty")
