"""The direct shear box's geometry (no engine): a box longer than wide, periodic in y."""

import numpy as np

from grainshape.mechanics._liggghts_shear import shear_geometry, write_shear_meshes
from grainshape.mechanics._setup import Parameter


class _Grains:
    n = 300
    density = 2700.0
    mass_kg = np.full(300, 0.14)


def _params(**kw):
    values = {"shear_box": 0.2, "shear_gap": 0.01, "shear_displacement": 0.15, **kw}
    return {k: Parameter(k, v, "-", "test") for k, v in values.items()}


def _vertices(path):
    return np.array([[float(x) for x in s.split()[1:]] for s in path.read_text().splitlines()
                     if s.strip().startswith("vertex")])


def test_a_periodic_box_twice_as_long_as_wide(tmp_path):
    geo = shear_geometry(_Grains(), _params(shear_aspect=2.0, shear_periodic=1), 0.05, 0.01)
    assert geo["L"] == 0.4 and geo["W"] == 0.2 and geo["periodic_y"]
    # the bed of 42 kg at a solid fraction of 0.6 on the box's footprint
    assert np.isclose(geo["h_bed_expected"], 42.0 / 2700.0 / (0.6 * 0.4 * 0.2))
    # the domain's y extent is the period
    assert geo["domain"][2:4] == (0.0, 0.2)
    assert np.isclose(geo["u_max"], 0.15 * 0.4)
    write_shear_meshes(tmp_path, geo)
    lower, upper, lid = (_vertices(tmp_path / f"{n}.stl") for n in ("lower", "upper", "lid"))
    # no side walls: every vertical facet of the box lies at x = 0 or x = L
    for v in (lower, upper):
        tri = v.reshape(-1, 3, 3)
        vertical = np.ptp(tri[:, :, 2], axis=1) > 0
        xs = tri[vertical][:, :, 0]
        assert np.all((np.ptp(xs, axis=1) == 0) & np.isin(xs[:, 0], [0.0, 0.4]))
    # the lid spans the period in y and is inset in x
    assert lid[:, 1].min() == 0.0 and np.isclose(lid[:, 1].max(), 0.2)
    assert 0.0 < lid[:, 0].min() and lid[:, 0].max() < 0.4


def test_the_square_box_with_side_walls_by_default(tmp_path):
    geo = shear_geometry(_Grains(), _params(), 0.05, 0.01)
    assert geo["L"] == geo["W"] == 0.2 and not geo["periodic_y"]
    assert geo["domain"][2] < 0.0 and geo["domain"][3] > 0.2
    write_shear_meshes(tmp_path, geo)
    tri = _vertices(tmp_path / "upper.stl").reshape(-1, 3, 3)
    ys = tri[:, :, 1]
    assert np.any((np.ptp(ys, axis=1) == 0) & (ys[:, 0] == 0.2))      # the wall at y = W
