import numpy as np
import pytest
from scipy import ndimage

from voronav.geometry.masks import InflatedMask, dilate8, disk_offsets, inflate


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


@pytest.mark.parametrize("radius", [0.0, 1.0, 3.6])
def test_inflated_mask_follows_a_changing_mask_exactly(radius):
    """Cells added and removed in patches anywhere (also at the borders), as a map's
    obstacles change step by step: every step equals a whole inflate."""
    rng = np.random.default_rng(int(radius * 10))
    mask = np.zeros((60, 45), bool)
    grown = InflatedMask(radius)
    for step in range(60):
        r, c = rng.integers(0, 60), rng.integers(0, 45)
        h, w = rng.integers(1, 12, 2)
        mask[r : r + h, c : c + w] = rng.random((min(h, 60 - r), min(w, 45 - c))) < (0.6 if step % 3 else 0.1)
        out = grown.update(mask)
        np.testing.assert_array_equal(out, inflate(mask, radius))
        assert not out.flags.writeable
        rows, cols = np.nonzero(mask)
        assert grown.box == ((rows.min(), rows.max() + 1, cols.min(), cols.max() + 1) if rows.size else None)
    np.testing.assert_array_equal(grown.update(mask), inflate(mask, radius))  # unchanged mask
    other = np.ones((5, 5), bool)  # another shape starts over
    np.testing.assert_array_equal(grown.update(other), inflate(other, radius))


def test_dilate8_is_binary_dilation_with_the_eight_neighbourhood():
    rng = np.random.default_rng(3)
    for shape in [(1, 1), (1, 7), (6, 1), (23, 31)]:
        mask = rng.random(shape) < 0.2
        np.testing.assert_array_equal(dilate8(mask), ndimage.binary_dilation(mask, structure=np.ones((3, 3), bool)))


def test_inflated_mask_follows_one_map_after_another():
    """A new episode's map replaces the last one: its box is the new map's own, not the union."""
    grown = InflatedMask(2.0)
    first = np.zeros((50, 50), bool)
    first[5:10, 5:10] = True
    grown.update(first)
    second = np.zeros((50, 50), bool)
    second[30:35, 40:44] = True
    np.testing.assert_array_equal(grown.update(second), inflate(second, 2.0))
    assert grown.box == (30, 35, 40, 44)
    assert grown.update(np.zeros((50, 50), bool)).sum() == 0 and grown.box is None
