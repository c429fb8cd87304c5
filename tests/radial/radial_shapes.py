"""Shapes for the radial tests: spheres, unions of disjoint parts, random rotations."""

from __future__ import annotations

import numpy as np

from grainshape import TriangleMesh


def sphere_mesh(radius: float = 1.0, centre=(0.0, 0.0, 0.0), subdivisions: int = 4,
                name: str = "sphere") -> TriangleMesh:
    import trimesh

    s = trimesh.creation.icosphere(subdivisions=subdivisions, radius=radius)
    return TriangleMesh(s.vertices + np.asarray(centre), s.faces, name=name)


def union_of_disjoint(*meshes: TriangleMesh, name: str) -> TriangleMesh:
    """One mesh with several closed components (a grain with a separate lump: not star-shaped)."""
    vertices, faces, offset = [], [], 0
    for m in meshes:
        vertices.append(m.vertices)
        faces.append(m.faces + offset)
        offset += len(m.vertices)
    return TriangleMesh(np.vstack(vertices), np.vstack(faces), name=name)


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q
