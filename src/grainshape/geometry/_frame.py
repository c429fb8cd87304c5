"""Principal frame of a grain: centre, axes order and axis signs (docs/architecture.md,
"Principal frame").

The frame of a grain is its centroid and the eigenvectors of its inertia tensor about the
centroid (:mod:`grainshape.geometry._mass`), stored as the rows of ``rotation`` so that the
aligned coordinates are ``(v - centroid) @ rotation.T``.

Order
    Increasing principal moment: **x is the axis of smallest moment (the longest extent), z the
    axis of largest moment (the shortest)**; ``Frame.moments`` are increasing.

Signs
    Each axis is oriented so that the third volume moment ``m3_i = ∫ x_i^3 dV`` about the
    centroid is positive. The moment is *negligible* when ``|m3_i| < 1e-8 * V * d_eq^3``
    (``V`` the volume, ``d_eq = (6 V / pi)^(1/3)`` the equivalent diameter; both sides scale as
    length^6, so the test is unit-free). A negligible axis is oriented so that the vertex farthest
    from the centroid along it (largest ``|x_i|``) lies on the positive side; when the two extreme
    vertices are at the same distance within ``1e-9 * d_eq`` (a symmetric grain), the axis gets
    the fixed orientation "+1": its component of largest magnitude in the input coordinates is
    made positive.

    The rule makes the transform improper (a reflection) when needed, so a mirrored copy of a
    grain aligns onto exactly the same coordinates as the original; ``Frame.reflected`` tells.

What is and is not guaranteed
    * For a grain with three distinct principal moments and non-negligible third moments (every
      real stone), the aligned vertices are invariant under rotation, translation and mirroring
      of the input, up to round-off (about 1e-12 relative with well separated moments; the error
      grows like ``eps * moment / gap`` as two moments approach each other).
    * When two principal moments are (nearly) equal (a sphere, a cylinder, a cube), the
      eigenvectors are arbitrary within their plane: the frame is still a valid principal frame
      and is *deterministic* (the same input array gives bit-identical output, since
      :func:`numpy.linalg.eigh` is deterministic), but it is *not* invariant: a rotated copy may
      align differently within the degenerate plane. The same holds for a grain whose third
      moment or extreme-vertex test sits right at a threshold.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..mesh import TriangleMesh
from ._mass import (
    MassProperties,
    _chunks,
    _flat_batch,
    _flat_mass,
    _flat_third_moments,
    _is_shared,
    _shared_arrays,
    shared_mass_properties,
    third_moments,
)

__all__ = ["Frame", "principal_frame", "principal_frames", "align", "align_all"]

#: |m3| below this times V * d_eq^3 is negligible (docs/architecture.md, "Principal frame").
M3_TOLERANCE = 1e-8
#: Extreme vertices closer than this times d_eq in distance count as a tie.
VERTEX_TOLERANCE = 1e-9


@dataclass(frozen=True, eq=False)
class Frame:
    """The principal frame of one grain.

    Attributes
    ----------
    rotation : (3, 3) float64 array
        Orthogonal matrix whose rows are the principal axes x, y, z in input coordinates;
        aligned points are ``(p - centroid) @ rotation.T``. Its determinant is -1 when
        ``reflected``.
    centroid : (3,) float64 array
        Centroid of the grain, in input coordinates.
    moments : (3,) float64 array
        Principal moments of inertia (unit density), increasing: x has the smallest.
    reflected : bool
        True when ``rotation`` is improper (determinant < 0), i.e. the alignment mirrors the grain.
    extents : (3,) float64 array
        Ranges ``max - min`` of the aligned vertex coordinates along x, y, z.
    """

    rotation: np.ndarray
    centroid: np.ndarray
    moments: np.ndarray
    reflected: bool
    extents: np.ndarray

    def __post_init__(self):
        for name, shape in (("rotation", (3, 3)), ("centroid", (3,)), ("moments", (3,)),
                            ("extents", (3,))):
            value = np.array(getattr(self, name), dtype=np.float64)
            if value.shape != shape:
                raise ParameterError(f"`{name}` must have shape {shape}, got {value.shape}")
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "reflected", bool(self.reflected))

    def apply(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) points in input coordinates -> (N, 3) aligned coordinates."""
        points = np.asarray(points, dtype=np.float64)
        if points.ndim != 2 or points.shape[1] != 3:
            raise ParameterError(f"`points` must be an (N, 3) array, got shape {points.shape}")
        return (points - self.centroid) @ self.rotation.T

    def to_dict(self) -> dict:
        """JSON-ready dictionary of plain lists."""
        return {"rotation": self.rotation.tolist(), "centroid": self.centroid.tolist(),
                "moments": self.moments.tolist(), "reflected": self.reflected,
                "extents": self.extents.tolist()}


def _principal_axes(inertia: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Batched eigh: (G, 3) increasing moments and (G, 3, 3) axes as rows (signs arbitrary)."""
    moments, vectors = np.linalg.eigh(inertia)
    return moments, np.ascontiguousarray(vectors.transpose(0, 2, 1))


def _orient(axes: np.ndarray, m3: np.ndarray, upper: np.ndarray, lower: np.ndarray,
            volume: np.ndarray) -> np.ndarray:
    """Apply the sign rule to (G, 3, 3) axes given their third moments and vertex ranges.

    ``upper`` and ``lower`` (G, 3) are the largest and smallest aligned vertex coordinates in
    the unsigned frame ``axes``.
    """
    d_eq = np.cbrt(6.0 * volume / np.pi)[:, None]
    by_m3 = np.abs(m3) >= M3_TOLERANCE * volume[:, None] * d_eq ** 3
    reach = upper + lower                     # > 0: farthest vertex on the positive side
    by_vertex = np.abs(reach) > VERTEX_TOLERANCE * d_eq
    g = np.arange(len(axes))[:, None]
    largest = np.argmax(np.abs(axes), axis=2)
    fixed = np.sign(axes[g, np.arange(3)[None, :], largest])
    sign = np.where(by_m3, np.sign(m3), np.where(by_vertex, np.sign(reach), fixed))
    return axes * sign[:, :, None]


def _frames(rotation, centroid, moments, extents) -> list[Frame]:
    det = np.linalg.det(rotation)
    return [Frame(rotation=rotation[i], centroid=centroid[i], moments=moments[i],
                  reflected=bool(det[i] < 0), extents=extents[i]) for i in range(len(rotation))]


def principal_frames(meshes, faces: np.ndarray | None = None, *,
                     mass: MassProperties | None = None) -> list[Frame]:
    """Principal frames of many grains, all at once (batched ``eigh`` on (G, 3, 3)).

    Order and sign rules and their guarantees: module docstring and docs/architecture.md,
    "Principal frame".

    Parameters
    ----------
    meshes : TriangleMesh, sequence of G TriangleMesh, or (G, V, 3) float array
        The grains; an array means vertices of grains sharing the triangulation ``faces``.
    faces : (F, 3) int array, optional
        Shared triangulation, required when ``meshes`` is an array.
    mass : MassProperties, optional
        Already computed mass properties of the same grains (saves one pass).

    Returns
    -------
    list of G Frame
    """
    shared = _is_shared(meshes, faces)
    if shared:
        vertices, faces = _shared_arrays(meshes, faces)
        n = len(vertices)
    else:
        batch = _flat_batch(meshes)
        n = batch.n_grains
    if mass is None:
        mass = shared_mass_properties(vertices, faces) if shared else _flat_mass(batch)
    elif not isinstance(mass, MassProperties):
        raise ParameterError(f"`mass` must be a MassProperties, got {type(mass).__name__}")
    elif len(mass) != n:
        raise ParameterError(f"`mass` must describe the {n} grains, got {len(mass)} grains")
    if shared:
        moments, axes = _principal_axes(mass.inertia)
        m3 = third_moments(vertices, faces, centroids=mass.centroid, rotations=axes)
        upper = np.empty((n, 3))
        lower = np.empty((n, 3))
        for sl in _chunks(n, max(1, (1 << 20) // vertices.shape[1])):
            x = np.einsum("gij,gvj->gvi", axes[sl], vertices[sl] - mass.centroid[sl, None, :])
            upper[sl], lower[sl] = x.max(axis=1), x.min(axis=1)
        rotation = _orient(axes, m3, upper, lower, mass.volume)
        # Flipping an axis swaps and negates its bounds: the range is unchanged.
        return _frames(rotation, mass.centroid, moments, upper - lower)
    return _flat_frames(batch, mass)


def _flat_frames(batch, mass: MassProperties) -> list[Frame]:
    """Frames of a flat batch of meshes whose mass properties are known."""
    moments, axes = _principal_axes(mass.inertia)
    m3 = _flat_third_moments(batch, mass.centroid, axes)
    gid = batch.vertex_grain
    x = np.empty_like(batch.vertices)
    for sl in _chunks(len(x), 1 << 17):
        x[sl] = np.einsum("nij,nj->ni", axes[gid[sl]],
                          batch.vertices[sl] - mass.centroid[gid[sl]])
    upper = np.maximum.reduceat(x, batch.vertex_start[:-1], axis=0)
    lower = np.minimum.reduceat(x, batch.vertex_start[:-1], axis=0)
    rotation = _orient(axes, m3, upper, lower, mass.volume)
    return _frames(rotation, mass.centroid, moments, upper - lower)


def principal_frame(mesh: TriangleMesh, *, mass: MassProperties | None = None) -> Frame:
    """Principal frame of one grain (see :func:`principal_frames`).

    Parameters
    ----------
    mesh : TriangleMesh
        A closed, outward-oriented surface.
    mass : MassProperties, optional
        Its mass properties (length 1), if already computed.

    Returns
    -------
    Frame
    """
    if not isinstance(mesh, TriangleMesh):
        raise ParameterError(f"`mesh` must be a TriangleMesh, got {type(mesh).__name__}")
    return principal_frames(mesh, mass=mass)[0]


def _apply(mesh: TriangleMesh, frame: Frame) -> TriangleMesh:
    # Centre first, then rotate: TriangleMesh.transformed reverses the faces of improper frames.
    return mesh.with_(vertices=mesh.vertices - frame.centroid).transformed(frame.rotation)


def align(mesh: TriangleMesh) -> tuple[TriangleMesh, Frame]:
    """Centre and rotate a grain into its principal frame.

    Parameters
    ----------
    mesh : TriangleMesh
        A closed, outward-oriented surface.

    Returns
    -------
    aligned : TriangleMesh
        Vertices ``(v - frame.centroid) @ frame.rotation.T`` in the same order; faces reversed
        when the frame is a reflection, so that they stay outward. Name, unit, source and
        notes are kept.
    frame : Frame
    """
    frame = principal_frame(mesh)
    return _apply(mesh, frame), frame


def align_all(meshes: Sequence[TriangleMesh]) -> tuple[list[TriangleMesh], list[Frame]]:
    """Align many grains (frames computed in one batch, see :func:`principal_frames`).

    Returns
    -------
    aligned : list of G TriangleMesh
    frames : list of G Frame
    """
    frames = principal_frames(meshes)
    meshes = [meshes] if isinstance(meshes, TriangleMesh) else list(meshes)
    return [_apply(m, f) for m, f in zip(meshes, frames, strict=True)], frames
