"""Packing fraction: hexagonal disk lattice (pi / (2 sqrt 3)) and shapely clipping."""

import numpy as np
import pytest
import shapely

from mldem import Ellipse, FourierShape
from mldem.analysis import packing_fraction, solid_area_in_region, world_outlines
from mldem.analysis.packing import clip_to_rectangle, polygon_area
from mldem.errors import InputError

HEX_DENSITY = np.pi / (2 * np.sqrt(3))


def hex_lattice(nx, ny, d):
    return np.array([((i + 0.5 * (j % 2)) * d, j * d * np.sqrt(3) / 2) for j in range(ny)
                     for i in range(nx)])  # fmt: skip


@pytest.mark.parametrize("offset", [(0.0, 0.0), (0.37, 0.61)])
def test_hexagonal_lattice_bulk_fraction(offset):
    d = 0.05
    pos = hex_lattice(30, 30, d)
    n = len(pos)
    # a region of whole rectangular unit cells (d x sqrt(3) d), shifted arbitrarily:
    # it cuts many disks, and its exact fraction is still pi / (2 sqrt 3)
    x0, y0 = 5 * d + offset[0] * d, 6 * d + offset[1] * d
    region = (x0, y0, x0 + 12 * d, y0 + 8 * np.sqrt(3) * d)
    phi = packing_fraction([Ellipse(1.0)], np.zeros(n, int), np.full(n, d), pos, np.zeros(n),
                           region)  # fmt: skip
    assert phi == pytest.approx(HEX_DENSITY, rel=2e-4)


def test_cut_particles_match_shapely_intersection():
    rng = np.random.default_rng(3)
    shapes = [Ellipse(0.5), FourierShape.template("grain-1")]
    n = 60
    sid = rng.integers(0, 2, n)
    sizes = rng.uniform(0.04, 0.06, n)
    pos = rng.uniform(0, 0.5, (n, 2))
    ang = rng.uniform(0, np.pi, n)
    region = (0.1, 0.05, 0.37, 0.42)
    got = solid_area_in_region(shapes, sid, sizes, pos, ang, region, n_boundary=512)
    # reference: shapely intersection of dense polygons, rescaled to the exact areas
    outlines = world_outlines(shapes, sid, sizes, pos, ang, 4096)
    box = shapely.box(*region)
    exact = np.array([s.area for s in shapes])[sid] * sizes**2
    ref = sum(exact[k] * shapely.Polygon(o).intersection(box).area / shapely.Polygon(o).area
              for k, o in enumerate(outlines))  # fmt: skip
    assert got == pytest.approx(ref, rel=1e-4)


def test_clip_to_rectangle_of_a_concave_polygon_matches_shapely():
    grain = FourierShape.template("grain-1").boundary(300) * 2.0
    for region in [(-0.3, -0.2, 0.5, 0.9), (0.1, 0.1, 0.2, 0.2), (-5, -5, 5, 5), (3, 3, 4, 4)]:
        ours = polygon_area(clip_to_rectangle(grain, region))
        ref = shapely.Polygon(grain).intersection(shapely.box(*region)).area
        assert ours == pytest.approx(ref, rel=1e-10, abs=1e-14)


def test_inside_and_outside_particles_use_exact_areas():
    shape = Ellipse(0.5)
    pos = np.array([[0.5, 0.5], [3.0, 3.0]])
    phi = packing_fraction([shape], [0, 0], [0.1, 0.1], pos, [0.3, 0.0], (0, 0, 1, 1))
    assert phi == np.pi / 4 * 0.01  # exact template area, no polygon involved
    with pytest.raises(InputError, match="region"):
        packing_fraction([shape], [0], [0.1], pos[:1], [0.0], (0, 0, -1, 1))
