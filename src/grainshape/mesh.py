"""The triangle mesh type that flows through grainshape."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["TriangleMesh", "cross_rows", "plane_bases", "subdivide_mesh", "unit_icosahedron"]


@dataclass(frozen=True, eq=False)
class TriangleMesh:
    """A closed, outward-oriented triangle mesh of one grain.

    Attributes
    ----------
    vertices : (V, 3) float64 array
        Vertex coordinates, in ``unit``.
    faces : (F, 3) int64 array
        Vertex indices of each triangle, counter-clockwise seen from outside (outward normals).
    name : str
        Grain name (file stem for files read from disk).
    unit : str
        Length unit of the coordinates ("" when unknown).
    source : str
        Where the grain comes from (a path, "embedded:stones", "generated", ...).
    notes : tuple of str
        What was repaired or assumed while reading (duplicate faces removed, largest of 2
        components kept, surface triangulated from a point cloud, ...).
    """

    vertices: np.ndarray
    faces: np.ndarray
    name: str = ""
    unit: str = ""
    source: str = ""
    notes: tuple[str, ...] = field(default_factory=tuple)

    def __post_init__(self):
        v = np.ascontiguousarray(self.vertices, dtype=np.float64)
        f = np.ascontiguousarray(self.faces, dtype=np.int64)
        if v.ndim != 2 or v.shape[1] != 3:
            raise ValueError(f"`vertices` must be a (V, 3) array, got shape {v.shape}")
        if f.ndim != 2 or f.shape[1] != 3:
            raise ValueError(f"`faces` must be a (F, 3) array, got shape {f.shape}")
        if f.size and (f.min() < 0 or f.max() >= len(v)):
            raise ValueError(
                f"`faces` index vertices 0..{len(v) - 1}, got indices {f.min()}..{f.max()}"
            )
        v.setflags(write=False)
        f.setflags(write=False)
        object.__setattr__(self, "vertices", v)
        object.__setattr__(self, "faces", f)
        object.__setattr__(self, "notes", tuple(self.notes))

    @property
    def triangles(self) -> np.ndarray:
        """(F, 3, 3) float64 array: the coordinates of each triangle's corners."""
        return self.vertices[self.faces]

    def transformed(self, rotation: np.ndarray, translation: np.ndarray | None = None,
                    **changes) -> TriangleMesh:
        """Return ``x -> x @ rotation.T + translation`` applied to the vertices.

        An improper ``rotation`` (determinant < 0) reverses the face order so that normals stay outward.
        """
        rotation = np.asarray(rotation, dtype=np.float64)
        v = self.vertices @ rotation.T
        if translation is not None:
            v = v + np.asarray(translation, dtype=np.float64)
        f = self.faces if np.linalg.det(rotation) > 0 else self.faces[:, ::-1]
        return self.with_(vertices=v, faces=f, **changes)

    def with_(self, **changes) -> TriangleMesh:
        """A copy with some fields replaced."""
        fields = dict(vertices=self.vertices, faces=self.faces, name=self.name, unit=self.unit,
                      source=self.source, notes=self.notes)
        fields.update(changes)
        return TriangleMesh(**fields)

    def to_trimesh(self):
        """This mesh as a :class:`trimesh.Trimesh` (no processing, no merging).

        Needs the optional package trimesh (``pip install 'grainshape[trimesh]'``); grainshape
        itself does not use it.
        """
        try:
            import trimesh
        except ImportError as exc:
            raise ImportError("TriangleMesh.to_trimesh() needs the optional package trimesh: "
                              "pip install 'grainshape[trimesh]'") from exc

        return trimesh.Trimesh(self.vertices, self.faces, process=False, validate=False)

    def __repr__(self) -> str:
        return (f"TriangleMesh(name={self.name!r}, vertices={len(self.vertices)}, "
                f"faces={len(self.faces)}, unit={self.unit!r})")


def cross_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of two (K, 3) arrays: numpy.cross's arithmetic (the same
    results, bit for bit) without its axis handling, which costs more than the products on
    the small arrays of loops that call it thousands of times."""
    a0, a1, a2 = a[:, 0], a[:, 1], a[:, 2]
    b0, b1, b2 = b[:, 0], b[:, 1], b[:, 2]
    return np.column_stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def plane_bases(normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(e1, e2)``, (K, 3) each: an orthonormal basis of the plane normal to each unit row of
    ``normals`` (K, 3), ``e1 = n x a / |n x a|`` with ``a`` the x axis (the y axis where ``n``
    is within 26 degrees of x) and ``e2 = n x e1``."""
    helper = np.where(np.abs(normals[:, [0]]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    e1 = cross_rows(normals, helper)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    return e1, cross_rows(normals, e1)


def unit_icosahedron() -> tuple[np.ndarray, np.ndarray]:
    """The regular icosahedron: (12, 3) vertices on the unit sphere, (20, 3) outward faces."""
    t = (1.0 + 5 ** 0.5) / 2.0
    v = np.array([[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t],
                  [0, -1, -t], [0, 1, -t], [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]],
                 dtype=np.float64)
    f = np.array([[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9],
                  [5, 11, 4], [11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2],
                  [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10],
                  [8, 6, 7], [9, 8, 1]], dtype=np.int64)
    return v / np.linalg.norm(v, axis=1, keepdims=True), f


def subdivide_mesh(vertices: np.ndarray, faces: np.ndarray, times: int = 1):
    """Midpoint subdivision (each triangle into 4; shared edges split once); same geometry."""
    v, f = np.asarray(vertices, float), np.asarray(faces, np.int64)
    for _ in range(times):
        edges = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
        uniq, inv = np.unique(edges, axis=0, return_inverse=True)
        inv = inv.reshape(-1)
        mid = len(v) + inv.reshape(3, -1).T  # (F, 3): midpoints of edges 01, 12, 20
        v = np.vstack([v, 0.5 * (v[uniq[:, 0]] + v[uniq[:, 1]])])
        a, b, c = f[:, 0], f[:, 1], f[:, 2]
        m01, m12, m20 = mid[:, 0], mid[:, 1], mid[:, 2]
        f = np.concatenate([np.stack([a, m01, m20], 1), np.stack([m01, b, m12], 1),
                            np.stack([m20, m12, c], 1), np.stack([m01, m12, m20], 1)])
    return v, f
