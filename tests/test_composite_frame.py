"""A frame's composite: the object over the shadowed plate (Ch. 4), encoded and linear."""

import numpy as np
import pytest

from qcusd.composite.frame import composite_frame, over_plate
from qcusd.values import AOVs, GBuffer, LightSpec, MaterialSpec, ProxySpec, Receives, ShadowModelSpec
from qcusd.colour import linear_to_srgb, srgb_to_linear  # OCIO's sRGB curves

TABLE_12_3 = np.array(
    [(46, 37, 67), (99, 129, 222), (195, 71, 97), (204, 123, 214),
     (87, 85, 90), (112, 142, 212), (178, 86, 95), (196, 152, 224)], np.float64) / 255
R = 4


def gbuffer(shape, receives=Receives.SHADOW | Receives.AMBIENT):
    H, W = shape
    nan3 = np.full((H, W, 3), np.nan, np.float32)
    f = lambda v: np.full((H, W), v, np.float32)  # noqa: E731
    return GBuffer(position=nan3, normal=nan3, depth=f(1.0), coverage=f(1.0),
                   proxy_id=np.zeros((H, W), np.int32), receives=np.full((H, W), int(receives), np.uint8),
                   view=nan3, ior=f(1.5), thickness=f(0.0), thickness_scale=f(1.0),
                   reflectance=f(1.0), roughness=f(0.0), holdout=np.ones((H, W), bool))


def scene():
    k = np.repeat(np.arange(8), R)[np.newaxis].repeat(R, axis=0)
    o = np.stack([((k >> i) & 1).astype(np.float32) for i in range(3)])
    plate = TABLE_12_3[k].astype(np.float32)
    lights = [LightSpec(f"/L{i}", "distant", index=i, shadow_mask=o[i]) for i in range(3)]
    models = [ShadowModelSpec("/model", [0, 1, 2], TABLE_12_3)]
    material = MaterialSpec("/cardboard", "diffuse", c00=np.array((50, 30, 20)) / 255,
                            c01=np.array((100, 90, 90)) / 255, c10=np.array((170, 140, 110)) / 255,
                            c11=np.array((220, 200, 180)) / 255)
    return plate, k, o, lights, models, [material], [ProxySpec("/ground", "plane")]


def aovs(shape, v=None, ao=None, alpha=None, t=0.0, a=1.0):
    H, W = shape
    v = np.ones((3, H, W), np.float32) if v is None else np.asarray(v, np.float32)
    alpha = np.zeros((H, W), np.float32) if alpha is None else np.asarray(alpha, np.float32)
    return AOVs(shadow=v, ao=np.ones((H, W), np.float32) if ao is None else ao, obj_alpha=alpha,
                obj_depth=np.ones((H, W), np.float32),
                obj_material=np.where(alpha > 0, 0, -1).astype(np.int32),
                objlight=np.full((3, H, W), t, np.float32), objlight_a=np.full((H, W), a, np.float32))


def test_over_alpha_0_half_1():
    rng = np.random.default_rng(2)
    plate = rng.random((8, 8, 3), dtype=np.float32)
    rgb = rng.random((8, 8, 3), dtype=np.float32)
    out = over_plate(plate, rgb, np.zeros((8, 8), np.float32))
    assert np.array_equal(out[..., :3], plate) and np.all(out[..., 3] == 1)
    out = over_plate(plate, rgb, np.ones((8, 8), np.float32))
    assert np.array_equal(out[..., :3], rgb) and np.all(out[..., 3] == 1)
    out = over_plate(plate, rgb, np.full((8, 8), 0.5, np.float32))
    np.testing.assert_allclose(out[..., :3], (plate + rgb) / 2, rtol=1e-6, atol=1e-7)
    assert np.all(out[..., 3] == 1)
    # Barycentric: a half-covered white pixel over white stays white.
    out = over_plate(np.ones((1, 1, 3), np.float32), np.ones((1, 1, 3), np.float32), np.full((1, 1), 0.5, np.float32))
    assert np.array_equal(out, np.ones((1, 1, 4), np.float32))
    alpha = rng.random((8, 8), dtype=np.float32)
    assert np.all(over_plate(plate, rgb, alpha)[..., 3] == 1)


def test_frame_encoded():
    plate, k, o, lights, models, materials, proxies = scene()
    shape = k.shape
    res = composite_frame(plate, gbuffer(shape), aovs(shape), lights, models, materials, proxies)
    assert res.comp.shape == shape + (4,) and res.comp.dtype == np.float32
    assert np.array_equal(res.comp[..., :3], plate) and np.all(res.comp[..., 3] == 1)
    assert np.array_equal(res.shadowed, plate) and np.array_equal(res.obj, np.zeros(shape + (4,)))
    # A new shadow of light 0 over the fully lit region and the object (t = 1, a = 1) on one pixel.
    v = np.ones((3,) + shape, np.float32)
    v[0][k == 7] = 0
    alpha = np.zeros(shape, np.float32)
    alpha[0, 0], alpha[1, 0] = 1.0, 0.5
    res = composite_frame(plate, gbuffer(shape), aovs(shape, v, alpha=alpha, t=1.0), lights, models, materials, proxies)
    lit = k == 7
    np.testing.assert_allclose(res.shadowed[lit], np.broadcast_to(TABLE_12_3[6], (lit.sum(), 3)), rtol=1e-6)
    np.testing.assert_allclose(res.comp[0, 0, :3], np.array((220, 200, 180)) / 255, rtol=1e-6)
    np.testing.assert_allclose(res.comp[1, 0, :3], (plate[1, 0] + np.array((220, 200, 180)) / 255) / 2, rtol=1e-6)
    np.testing.assert_allclose(res.obj[1, 0], np.append(np.array((110, 100, 90)) / 255, 0.5), rtol=1e-6)
    untouched = ~lit & (alpha == 0)
    assert np.array_equal(res.comp[untouched][:, :3], plate[untouched])


def test_frame_linear():
    plate, k, o, lights, models, materials, proxies = scene()
    shape = k.shape
    res = composite_frame(plate, gbuffer(shape), aovs(shape), lights, models, materials, proxies, color_space="linear")
    # decoded by OCIO; pixels the algebra leaves as they were are the plate's own values, not
    # OCIO's float32 round trip (within 3e-5)
    np.testing.assert_array_equal(res.comp[..., :3], plate)
    np.testing.assert_array_equal(res.shadowed, plate)
    # Plate and control colours are decoded alike, so the table identity holds in linear too.
    v = np.ones((3,) + shape, np.float32)
    lit = k == 7
    v[0][lit] = 0
    res = composite_frame(plate, gbuffer(shape), aovs(shape, v), lights, models, materials, proxies, color_space="linear")
    np.testing.assert_allclose(res.comp[lit][:, :3], np.broadcast_to(TABLE_12_3[6], (lit.sum(), 3)), rtol=0, atol=3e-5)
    # A half shadow: the interpolation happens on linear values, then is encoded.
    v[0][lit] = 0.5
    alpha = np.zeros(shape, np.float32)
    alpha[0, 0] = 0.5
    res = composite_frame(plate, gbuffer(shape), aovs(shape, v, alpha=alpha, t=1.0), lights, models, materials, proxies,
                          color_space="linear")
    half = linear_to_srgb(0.5 * srgb_to_linear(TABLE_12_3[6]) + 0.5 * srgb_to_linear(TABLE_12_3[7]))
    np.testing.assert_allclose(res.shadowed[lit], np.broadcast_to(half, (lit.sum(), 3)), rtol=0, atol=3e-5)
    encoded = composite_frame(plate, gbuffer(shape), aovs(shape, v), lights, models, materials, proxies)
    assert not np.allclose(encoded.shadowed[lit], res.shadowed[lit], rtol=1e-3)
    obj_lin = srgb_to_linear(np.array((220, 200, 180)) / 255)
    expect = linear_to_srgb(0.5 * obj_lin + 0.5 * srgb_to_linear(plate[0, 0].astype(np.float64)))
    np.testing.assert_allclose(res.comp[0, 0, :3], expect, rtol=0, atol=3e-5)
    np.testing.assert_allclose(res.obj[0, 0], np.append(0.5 * np.array((220, 200, 180)) / 255, 0.5), rtol=1e-5)


def test_bad_color_space():
    plate, k, o, lights, models, materials, proxies = scene()
    with pytest.raises(ValueError):
        composite_frame(plate, gbuffer(k.shape), aovs(k.shape), lights, models, materials, proxies, color_space="not a colour space")
