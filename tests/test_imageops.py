"""qcusd.imageops: the one dilation, erosion, box sum and box mean (on a point, an n-d image and NaN)."""

import numpy as np
import pytest

from qcusd.imageops import box_mean, box_sum, dilate, erode


def test_square_dilation_of_a_point():
    m = np.zeros((7, 9), bool)
    m[3, 4] = True
    d = dilate(m, 2)
    assert d.sum() == 25 and d[1:6, 2:7].all()


def test_diamond_dilation_is_the_l1_ball():
    m = np.zeros((21, 21), bool)
    m[10, 10] = True
    d = dilate(m, 3, footprint="diamond")
    yy, xx = np.mgrid[:21, :21]
    assert np.array_equal(d, np.abs(yy - 10) + np.abs(xx - 10) <= 3)


@pytest.mark.parametrize("footprint", ["square", "diamond"])
def test_dilation_never_wraps_around_the_border(footprint):
    m = np.zeros((10, 12), bool)
    m[0, 0] = True
    d = dilate(m, 3, footprint=footprint)
    assert not d[-3:, :].any() and not d[:, -3:].any()


def test_erosion_is_the_dual_and_radius_zero_is_a_copy():
    m = np.zeros((9, 9), bool)
    m[2:7, 2:7] = True
    e = erode(m, 1)
    assert e.sum() == 9 and e[3:6, 3:6].all()
    same = dilate(m, 0)
    assert np.array_equal(same, m) and same is not m


def test_unknown_footprint_is_refused():
    with pytest.raises(ValueError, match="footprint"):
        dilate(np.zeros((3, 3), bool), 1, footprint="round")


def test_box_sum_clips_at_the_border_on_an_nd_image():
    img = np.ones((5, 6, 3))
    s = box_sum(img, 1)
    assert s.shape == (5, 6, 3)
    assert s[0, 0, 0] == 4 and s[2, 2, 1] == 9 and s[4, 5, 2] == 4


def test_box_mean_is_nan_where_the_window_does_not_fit():
    img = np.arange(5 * 5 * 3, dtype=np.float64).reshape(5, 5, 3)
    m = box_mean(img, 3)
    assert np.isnan(m[0]).all() and np.isnan(m[:, 0]).all()
    assert m[2, 2, 1] == pytest.approx(img[1:4, 1:4, 1].mean())
    assert np.isnan(box_mean(np.ones((2, 2)), 3)).all()  # an image smaller than the window


def test_nan_spreads_to_every_window_that_holds_it():
    img = np.ones((7, 7))
    img[3, 3] = np.nan
    m = box_mean(img, 3)
    assert np.isnan(m[2:5, 2:5]).all() and m[1, 1] == 1.0
    assert np.isnan(box_sum(img, 1)[2:5, 2:5]).all()
