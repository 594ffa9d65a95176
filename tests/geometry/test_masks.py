import numpy as np
import pytest
from scipy import ndimage

from voronav.geometry.masks import disk_offsets, inflate


@pytest.mark.parametrize("radius", [0.5, 1.0, 1.5, 2.3, 0.18 / 0.05, 5.0, 7.9])
@pytest.mark.parametrize("density", [0.002, 0.05, 0.4])
def test_inflate_is_the_distance_threshold(radius, density):
    """The row-run dilation gives exactly the cells within ``radius`` of a True cell, as a
    distance transform measures them, borders included."""
    rng = np.random.default_rng(int(radius * 10) + int(density * 1000))
    mask = rng.random((61, 47)) < density
    expected = ndimage.distance_transform_edt(~mask) <= radius
    np.testing.assert_array_equal(inflate(mask, radius), expected)


def test_inflate_edge_cases():
    empty = np.zeros((5, 6), bool)
    assert not inflate(empty, 2.0).any()
    full = np.ones((5, 6), bool)
    assert inflate(full, 2.0).all()
    one = np.zeros((9, 9), bool)
    one[4, 4] = True
    grown = inflate(one, 2.0)
    assert grown.sum() == len(disk_offsets(2.0)) == 13
    assert inflate(one, 0.0).sum() == 1
    # a thin strip: the radius is larger than the array's height
    strip = np.zeros((2, 30), bool)
    strip[0, 10] = True
    np.testing.assert_array_equal(inflate(strip, 4.0), ndimage.distance_transform_edt(~strip) <= 4.0)
