"""Shapes for the geometry tests: exact polyhedra, an irregular grain, real stones, direction sets."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from grainshape import TriangleMesh


def box_mesh(sides, rotation=None, shift=(0.0, 0.0, 0.0)) -> TriangleMesh:
    """Box with the given side lengths along x, y, z, then rotated and shifted."""
    import trimesh

    b = trimesh.creation.box(extents=sides)
    mesh = TriangleMesh(b.vertices, b.faces, name="box")
    return mesh.transformed(np.eye(3) if rotation is None else rotation, np.asarray(shift))


def tetra_mesh(points) -> TriangleMesh:
    """Tetrahedron on 4 points, faces oriented outward whatever the order of the points."""
    p = np.asarray(points, dtype=np.float64)
    faces = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    if np.linalg.det(p[1:] - p[0]) < 0:
        faces = faces[:, ::-1]
    return TriangleMesh(p, faces, name="tetra")


def dented_cube(depth: float) -> TriangleMesh:
    """Cube [-1, 1]^3 whose top face is pushed in: apex (0, 0, 1 - depth) of a square pyramid.

    Volume 8 - 4 depth / 3, convex hull = the cube (volume 8).
    """
    import trimesh

    b = trimesh.creation.box(extents=(2.0, 2.0, 2.0))
    keep = b.face_normals[:, 2] < 0.5
    v = np.vstack([b.vertices, [[0.0, 0.0, 1.0 - depth]]])
    top = [i for i, p in enumerate(b.vertices) if p[2] > 0]
    top.sort(key=lambda i: np.arctan2(b.vertices[i, 1], b.vertices[i, 0]))
    apex = len(v) - 1
    new = [[top[k], top[(k + 1) % 4], apex] for k in range(4)]   # counter-clockwise from above
    return TriangleMesh(v, np.vstack([b.faces[keep], new]), name="dented")


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def rotation_from_quaternion(q) -> np.ndarray:
    w, x, y, z = np.asarray(q, dtype=np.float64) / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def irregular_grain(seed: int = 7, subdivisions: int = 3) -> TriangleMesh:
    """A lumpy, asymmetric, star-shaped grain: a perturbed icosphere stretched to (3, 2, 1.4)."""
    import trimesh

    rng = np.random.default_rng(seed)
    s = trimesh.creation.icosphere(subdivisions=subdivisions)
    u = s.vertices / np.linalg.norm(s.vertices, axis=1, keepdims=True)
    centres = rng.normal(size=(6, 3))
    centres /= np.linalg.norm(centres, axis=1, keepdims=True)
    bumps = rng.uniform(-0.15, 0.25, size=6)
    r = 1.0 + (bumps * np.exp(4.0 * (u @ centres.T - 1.0))).sum(axis=1)
    v = u * r[:, None] * np.array([3.0, 2.0, 1.4])
    return TriangleMesh(v, s.faces, name=f"irregular_{seed}")


def direction_set(m: int):
    """DirectionSet-like object built independently of grainshape.sphere.

    Fibonacci points, triangulated by their convex hull (faces outward), weights = solid angle
    of each spherical triangle shared equally by its corners (sum exactly 4 pi).
    """
    from scipy.spatial import ConvexHull

    k = np.arange(m) + 0.5
    z = 1.0 - 2.0 * k / m
    phi = np.pi * (1.0 + 5.0 ** 0.5) * k
    d = np.column_stack([np.sqrt(1 - z * z) * np.cos(phi), np.sqrt(1 - z * z) * np.sin(phi), z])
    faces = ConvexHull(d).simplices.astype(np.int64)
    a, b, c = d[faces[:, 0]], d[faces[:, 1]], d[faces[:, 2]]
    det = np.einsum("fi,fi->f", a, np.cross(b, c))
    faces[det < 0] = faces[det < 0][:, ::-1]
    a, b, c = d[faces[:, 0]], d[faces[:, 1]], d[faces[:, 2]]
    det = np.abs(np.einsum("fi,fi->f", a, np.cross(b, c)))
    denom = 1 + np.einsum("fi,fi->f", a, b) + np.einsum("fi,fi->f", b, c) \
        + np.einsum("fi,fi->f", c, a)
    omega = 2 * np.arctan2(det, denom)            # Van Oosterom-Strackee solid angle
    w = np.bincount(faces.ravel(), weights=np.repeat(omega / 3, 3), minlength=m)
    return SimpleNamespace(directions=d, faces=faces, weights=w)


def ellipsoid_area(a: float, b: float, c: float) -> float:
    """Exact area (Legendre's elliptic-integral formula), a > b > c."""
    from scipy.special import ellipeinc, ellipkinc

    phi = np.arccos(c / a)
    m = a * a * (b * b - c * c) / (b * b * (a * a - c * c))
    return 2 * np.pi * c * c + 2 * np.pi * a * b / np.sin(phi) * (
        ellipeinc(phi, m) * np.sin(phi) ** 2 + ellipkinc(phi, m) * np.cos(phi) ** 2)


@pytest.fixture(scope="session")
def stones12() -> list[TriangleMesh]:
    """The first 12 real stones of the embedded dataset."""
    from grainshape.datasets import stones

    return list(stones()[:12])


@pytest.fixture(scope="session")
def grain() -> TriangleMesh:
    return irregular_grain()


@pytest.fixture(scope="session")
def shapes() -> SimpleNamespace:
    """The shape builders of this file, for tests that need them with their own parameters."""
    return SimpleNamespace(box=box_mesh, tetra=tetra_mesh, dented_cube=dented_cube,
                           random_rotation=random_rotation,
                           rotation_from_quaternion=rotation_from_quaternion,
                           irregular=irregular_grain, direction_set=direction_set,
                           ellipsoid_area=ellipsoid_area)


@pytest.fixture(scope="session")
def stone_radii():
    """(radii (36, 500), DirectionSet): radial functions of 12 real stones (B2, 500 directions)
    followed by 24 random convex combinations of them ("generated-like" grains)."""
    from grainshape.datasets import stones
    from grainshape.radial import build_dataset

    ds = build_dataset(stones()[:12])
    rng = np.random.default_rng(99)
    mix = rng.dirichlet(np.full(12, 0.5), size=24)
    return np.vstack([ds.radii, mix @ ds.radii]), ds.directions
