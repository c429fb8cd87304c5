"""Reference kernels that size the fixes suggested in docs/performance.md.

They are not used by grainshape; the benchmark table reports their time beside the library's so
that a suggested fast path comes with a measured gain.
"""

from __future__ import annotations

import numpy as np


def radial_volume_area(radii: np.ndarray, directions: np.ndarray, faces: np.ndarray,
                       *, chunk: int = 2048) -> tuple[np.ndarray, np.ndarray]:
    """Volume and area of radial meshes only (no inertia), batched over grains.

    ``radii (G, M)``, unit ``directions (M, 3)``, outward ``faces (F, 3)`` shared by all grains.
    With corners ``r_a d_a, r_b d_b, r_c d_c`` the doubled face normal is
    ``r_b r_c (d_b x d_c) + r_c r_a (d_c x d_a) + r_a r_b (d_a x d_b)``: three (F, 3) constant
    cross products of the unit directions, so the per-grain work is a few (g, F) products.
    Volume ``sum_f r_a r_b r_c det(d_a, d_b, d_c) / 6``. Returns two ``(G,)`` arrays.
    """
    da, db, dc = directions[faces[:, 0]], directions[faces[:, 1]], directions[faces[:, 2]]
    c_bc = np.ascontiguousarray(np.cross(db, dc).T)           # (3, F)
    c_ca = np.ascontiguousarray(np.cross(dc, da).T)
    c_ab = np.ascontiguousarray(np.cross(da, db).T)
    det = np.einsum("ij,ji->i", da, c_bc)                       # (F,)
    fa, fb, fc = faces[:, 0], faces[:, 1], faces[:, 2]
    volume = np.empty(len(radii))
    area = np.empty(len(radii))
    for start in range(0, len(radii), chunk):
        r = radii[start:start + chunk]
        ra, rb, rc = r[:, fa], r[:, fb], r[:, fc]                 # (g, F)
        bc, ca, ab = rb * rc, rc * ra, ra * rb
        volume[start:start + chunk] = (ra * bc) @ det / 6.0
        sq = np.zeros_like(bc)
        for k in range(3):
            n = bc * c_bc[k] + ca * c_ca[k] + ab * c_ab[k]
            sq += n * n
        area[start:start + chunk] = 0.5 * np.sqrt(sq).sum(axis=1)
    return volume, area


def embree_breakdown(vertices: np.ndarray, faces: np.ndarray, directions: np.ndarray
                     ) -> dict[str, float]:
    """Wall seconds of the parts of one Embree cast (embreex directly): scene, BVH, queries.

    ``build``: scene + triangle buffers; ``commit``: the first query, which builds the BVH;
    ``query``: two further passes of ``M`` rays (outward and inward, as cast_radii does).
    """
    import time

    from embreex import mesh_construction, rtcore_scene

    t0 = time.perf_counter()
    scene = rtcore_scene.EmbreeScene()
    mesh_construction.TriangleMesh(scene, vertices.astype(np.float32), faces.astype(np.int32))
    t1 = time.perf_counter()
    d32 = directions.astype(np.float32)
    zeros = np.zeros_like(d32)
    scene.run(zeros[:1], d32[:1], output=1)
    t2 = time.perf_counter()
    scene.run(zeros, d32, output=1)
    scene.run(zeros, -d32, output=1)
    t3 = time.perf_counter()
    return {"build": t1 - t0, "commit": t2 - t1, "query": t3 - t2}
