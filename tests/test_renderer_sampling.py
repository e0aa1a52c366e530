"""The renderer's building blocks: light sampling, Eq. 8.1, the spot cone, stratification, the
counter-based streams."""

from __future__ import annotations

import math

import numpy as np
import pytest

from qcusd.exceptions import ShotError

from qcusd.backend import mitsuba
from qcusd.values import LightSpec

mi = mitsuba()
import drjit as dr  # noqa: E402

from qcusd.renderer.control import illumination_control  # noqa: E402
from qcusd.renderer.lights import LightModel, shot_lights  # noqa: E402
from qcusd.renderer.rng import lane_rng, stream_key  # noqa: E402
from qcusd.renderer.stratify import coprime_multiplier, grid_sample, grid_shape, permuted_stratum  # noqa: E402

N = 4096


def uniform2(seed=0):
    r = np.random.default_rng(seed).uniform(size=(2, N))
    return mi.Point2f(mi.Float(r[0]), mi.Float(r[1]))


def vec(a):
    return np.asarray(a, dtype=np.float64).T


def test_distant_light_samples_its_cone():
    d = np.array([0.3, -0.2, 0.9])
    d /= np.linalg.norm(d)
    p = mi.Point3f(mi.Float(np.zeros(N)), 0.0, 0.0)
    for angle in (0.0, 0.53, 20.0):
        m = LightModel(LightSpec("/s", "distant", index=0, direction=d, angle=angle))
        w, t = m.sample(p, uniform2())
        w = vec(w)
        assert np.all(np.isinf(np.asarray(t)))
        cosang = w @ d
        if angle == 0.0:
            assert np.array_equal(w, np.broadcast_to(d.astype(np.float32), w.shape))
        else:
            assert cosang.min() >= math.cos(math.radians(angle / 2)) - 1e-6
            # uniform in solid angle: mean cos = (1 + cos_max) / 2
            assert cosang.mean() == pytest.approx((1 + math.cos(math.radians(angle / 2))) / 2, abs=1e-4)


def test_sphere_light_samples_the_visible_cap_and_rays_end_on_it():
    c, r = np.array([10.0, 20.0, 30.0]), 4.0
    m = LightModel(LightSpec("/l", "sphere", index=0, position=c, radius=r))
    p = mi.Point3f(1.0, -2.0, 0.5)
    w, t = m.sample(p + dr.zeros(mi.Point3f, N), uniform2(1))
    w, t = vec(w), np.asarray(t, dtype=np.float64)
    end = np.array([1.0, -2.0, 0.5]) + t[:, None] * w
    np.testing.assert_allclose(np.linalg.norm(end - c, axis=1), r, rtol=2e-3)
    dist = np.linalg.norm(c - np.array([1.0, -2.0, 0.5]))
    axis = (c - np.array([1.0, -2.0, 0.5])) / dist
    cos_max = math.sqrt(1 - (r / dist) ** 2)
    assert (w @ axis).min() >= cos_max - 1e-6
    assert (w @ axis).mean() == pytest.approx((1 + cos_max) / 2, abs=2e-5)
    # a point light (radius 0 or treat_as_point): exactly toward the centre, ending there
    for spec in (LightSpec("/l", "sphere", index=0, position=c, radius=0.0),
                 LightSpec("/l", "sphere", index=0, position=c, radius=r, treat_as_point=True)):
        w, t = LightModel(spec).sample(p + dr.zeros(mi.Point3f, 8), mi.Point2f(0.5, 0.5))
        w = vec(w)
        np.testing.assert_allclose(w, np.broadcast_to(axis, w.shape), atol=1e-6)
        np.testing.assert_allclose(np.asarray(t), dist, rtol=2e-5)


def test_illumination_control_is_eq_8_1():
    c = mi.Float([-1.0, -0.5, 0.0, 0.25, 0.5, 0.75, 1.0])
    np.testing.assert_allclose(np.asarray(illumination_control(c, 0.0, 1.0)), [0, 0, 0, 0.25, 0.5, 0.75, 1])
    np.testing.assert_allclose(np.asarray(illumination_control(c, -1.0, 1.0)),
                               [0, 0.25, 0.5, 0.625, 0.75, 0.875, 1])
    # cos θ0 == cos θ1: a step, 0 at and below cos θ0
    np.testing.assert_array_equal(np.asarray(illumination_control(c, 0.25, 0.25)), [0, 0, 0, 0, 1, 1, 1])


def test_spot_cone_factor():
    spec = LightSpec("/spot", "sphere", index=0, position=np.zeros(3), axis=np.array([0, 0, -1.0]),
                     cone_angle=40.0, cone_softness=0.5)
    m = LightModel(spec)
    ang = np.radians([0.0, 19.0, 25.0, 30.0, 35.0, 39.9, 41.0, 120.0])
    pts = mi.Point3f(mi.Float(np.sin(ang)), 0.0, mi.Float(-np.cos(ang)))
    f = np.asarray(m.cone_factor(pts))
    assert f[0] == 1.0 and f[1] == 1.0  # inside cone·(1 − softness) = 20°
    assert np.all(np.diff(f[1:6]) < 0) and 0 < f[3] < 1
    assert f[6] == 0.0 and f[7] == 0.0
    hard = LightModel(LightSpec("/spot", "sphere", index=0, position=np.zeros(3), axis=np.array([0, 0, -1.0]),
                                cone_angle=40.0, cone_softness=0.0))
    np.testing.assert_array_equal(np.asarray(hard.cone_factor(pts)), [1, 1, 1, 1, 1, 1, 0, 0])


def test_light_spec_errors_name_the_field():
    with pytest.raises(ValueError, match="direction"):
        LightModel(LightSpec("/s", "distant", index=0))
    with pytest.raises(ValueError, match="position"):
        LightModel(LightSpec("/l", "sphere", index=0))
    with pytest.raises(ValueError, match="axis"):
        LightModel(LightSpec("/l", "sphere", index=0, position=np.zeros(3), cone_angle=30.0))
    with pytest.raises(ShotError, match="kind"):  # an unknown kind fails where it is named
        shot_lights([LightSpec("/r", "rect", index=0)])
    lights = shot_lights([LightSpec("/d", "dome", index=0, ground_normal=np.array([0, 0, 2.0])),
                          LightSpec("/s", "distant", index=-1, direction=np.array([0, 0, 1.0]))])
    assert lights.count == 0 and np.allclose(lights.ground_normal, [0, 0, 1])


@pytest.mark.parametrize("n", [1, 4, 16, 64, 256, 10])
def test_stratified_grid_has_one_sample_per_cell(n):
    k = dr.arange(mi.UInt32, n)
    u = grid_sample(k, n, mi.Point2f(mi.Float(np.full(n, 0.5)), mi.Float(np.full(n, 0.5))))
    nx, ny = grid_shape(n)
    x, y = np.asarray(u.x), np.asarray(u.y)
    assert x.max() < 1 and y.max() < 1
    if nx * ny == n:  # a square grid; other counts use equal-area rows (test_renderer_stratify.py)
        cells = np.floor(x * nx).astype(int) + nx * np.floor(y * ny).astype(int)
        assert len(set(cells.tolist())) == n
    else:
        assert len(set(zip(x.round(6).tolist(), y.round(6).tolist()))) == n
    perm = np.asarray(permuted_stratum(k, n, mi.UInt32(3 % n)))
    assert sorted(perm.tolist()) == list(range(n))
    assert math.gcd(coprime_multiplier(n), n) == 1


def test_streams_depend_on_the_lane_not_the_wavefront():
    key = stream_key(1, 2, 3)
    small = np.asarray(lane_rng(key, mi.UInt32([5, 9, 700])).next_float32())
    big = np.asarray(lane_rng(key, dr.arange(mi.UInt32, 1000)).next_float32())
    np.testing.assert_array_equal(small, big[[5, 9, 700]])
    assert stream_key(1, 2, 3) != stream_key(1, 2, 4) != stream_key(1, 3, 3)
    other = np.asarray(lane_rng(stream_key(1, 2, 4), dr.arange(mi.UInt32, 1000)).next_float32())
    assert not np.array_equal(big, other)
    assert abs(big.mean() - 0.5) < 0.03


def test_a_bad_renderer_parameter_is_a_named_qcusd_error_naming_it():
    """The renderer's bad-parameter errors are RendererParameterError (a QcusdError, so the CLI
    prints one line; a ValueError too) and name the parameter."""
    from qcusd.exceptions import QcusdError, RendererParameterError
    from qcusd.renderer.stratify import grid_shape

    with pytest.raises(RendererParameterError, match="sample count must be >= 1, got 0") as info:
        grid_shape(0)
    assert isinstance(info.value, QcusdError) and isinstance(info.value, ValueError)
