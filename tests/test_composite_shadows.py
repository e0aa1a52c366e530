"""New shadows multiply the plate: out = plate × new / old (Ch. 10–13), checked against the
book's tables on synthetic plates built from the very model being recomposited."""

import numpy as np
import pytest

from qcusd.composite.shadows import shadow_model_map, shadow_plate
from qcusd.values import AOVs, GBuffer, LightSpec, ProxySpec, Receives, ShadowModelSpec

TABLE_12_1 = np.array([(87, 85, 90), (112, 142, 212), (178, 86, 95), (196, 152, 224)], np.float64) / 255
TABLE_12_3 = np.array(
    [(46, 37, 67), (99, 129, 222), (195, 71, 97), (204, 123, 214),
     (87, 85, 90), (112, 142, 212), (178, 86, 95), (196, 152, 224)], np.float64) / 255
R = 4  # each region is an R x R block


def gbuffer(shape, receives=Receives.SHADOW | Receives.AMBIENT, proxy_id=0):
    H, W = shape
    nan3 = np.full((H, W, 3), np.nan, np.float32)
    f = lambda v: np.full((H, W), v, np.float32)  # noqa: E731
    return GBuffer(position=nan3, normal=nan3, depth=f(1.0), coverage=f(1.0),
                   proxy_id=np.broadcast_to(np.asarray(proxy_id, np.int32), (H, W)).copy(),
                   receives=np.broadcast_to(np.asarray(receives, np.uint8), (H, W)).copy(),
                   view=nan3, ior=f(1.5), thickness=f(0.0), thickness_scale=f(1.0),
                   reflectance=f(1.0), roughness=f(0.0), holdout=np.ones((H, W), bool))


def aovs(shadow, ao=None):
    shadow = np.asarray(shadow, np.float32)
    H, W = shadow.shape[1:]
    ao = np.ones((H, W), np.float32) if ao is None else np.asarray(ao, np.float32)
    z = np.zeros((H, W), np.float32)
    return AOVs(shadow=shadow, ao=ao, obj_alpha=z, obj_depth=np.full((H, W), np.inf, np.float32),
                obj_material=np.full((H, W), -1, np.int32), objlight=np.zeros_like(shadow), objlight_a=z)


def regions(n):
    """Region index k (H, W) of 2^n R x R blocks side by side, and the masks o_i = bit i of k."""
    k = np.repeat(np.arange(1 << n), R)[np.newaxis].repeat(R, axis=0)
    o = np.stack([((k >> i) & 1).astype(np.float32) for i in range(n)])
    return k, o


def scene(table, texture=None, ambient=None):
    n = int(np.log2(len(table)))
    k, o = regions(n)
    plate = table[k].astype(np.float32)
    if texture is not None:
        plate = (plate * texture).astype(np.float32)
    lights = [LightSpec(f"/L{i}", "distant", index=i, shadow_mask=o[i]) for i in range(n)]
    model = ShadowModelSpec("/model", list(range(n)), table, ambient)
    proxies = [ProxySpec("/ground", "plane")]
    return plate, k, o, lights, [model], proxies


@pytest.mark.parametrize("table", [TABLE_12_1, TABLE_12_3], ids=["bilinear", "trilinear"])
def test_no_new_shadow_is_bit_identical(table):
    plate, k, o, lights, models, proxies = scene(table)
    g = gbuffer(k.shape)
    out = shadow_plate(plate, g, aovs(np.ones_like(o)), lights, models, proxies)
    assert out.dtype == np.float32 and np.array_equal(out, plate)
    # A new shadow exactly where the plate is already dark in that light changes nothing.
    out = shadow_plate(plate, g, aovs(o), lights, models, proxies)
    assert np.array_equal(out, plate)


@pytest.mark.parametrize("table", [TABLE_12_1, TABLE_12_3], ids=["bilinear", "trilinear"])
def test_every_new_shadow_combination_gives_the_table_colour(table):
    """out = C_o × F′(o ⊙ v) / F′(o) = F(o ⊙ v): the plate's own colour of that shadow region."""
    plate, k, o, lights, models, proxies = scene(table)
    n = o.shape[0]
    g = gbuffer(k.shape)
    for bits in range(1 << n):
        v = np.stack([np.full(k.shape, (bits >> i) & 1, np.float32) for i in range(n)])
        out = shadow_plate(plate, g, aovs(v), lights, models, proxies)
        np.testing.assert_allclose(out, table[k & bits], rtol=1e-6, atol=1e-7)
        unchanged = (k & bits) == k  # regions where every new shadow falls on an old one
        assert np.array_equal(out[unchanged], plate[unchanged])


def test_new_shadow_of_light_0_on_fully_lit_region_is_C011():
    plate, k, o, lights, models, proxies = scene(TABLE_12_3)
    v = np.ones_like(o)
    v[0, :, 7 * R:] = 0  # light 0 blocked over the region lit by all three lights
    out = shadow_plate(plate, gbuffer(k.shape), aovs(v), lights, models, proxies)
    np.testing.assert_allclose(out[:, 7 * R:], np.broadcast_to(TABLE_12_3[6], (R, R, 3)), rtol=1e-6)
    assert tuple(np.rint(out[0, -1] * 255).astype(int)) == (178, 86, 95)  # Table 12.3, F(0,1,1)
    assert np.array_equal(out[:, :7 * R], plate[:, :7 * R])


def test_texture_survives_and_lit_pixels_are_untouched():
    rng = np.random.default_rng(7)
    k, _ = regions(3)
    texture = rng.uniform(0.4, 1.2, k.shape + (3,)).astype(np.float32)
    plate, k, o, lights, models, proxies = scene(TABLE_12_3, texture=texture)
    v = np.ones_like(o)
    v[1, :, :] = 0  # light 1 blocked everywhere in the left half ...
    v[1, :, plate.shape[1] // 2:] = 1
    v[0, :2, :] = 0  # ... and light 0 in the top rows
    out = shadow_plate(plate, gbuffer(k.shape), aovs(v), lights, models, proxies)
    ov = (o * v).astype(np.int64)
    new_k = ov[0] + 2 * ov[1] + 4 * ov[2]
    # Inside the new shadow the ratio out/plate is the region's constant F′(o⊙v)/F′(o) per channel.
    ratio = out / plate
    expected = (TABLE_12_3[new_k] / TABLE_12_3[k]).astype(np.float32)
    np.testing.assert_allclose(ratio, expected, rtol=2e-6)
    for region in range(8):
        for nk in np.unique(new_k[k == region]):
            sel = (k == region) & (new_k == nk)
            assert np.ptp(ratio[sel], axis=0).max() < 1e-6
    same = new_k == k
    assert np.array_equal(out[same], plate[same])


def test_soft_masks_are_continuous():
    n = 3
    W = 2001
    o = np.ones((n, 1, W), np.float32)
    o[0, 0] = np.linspace(0, 1, W, dtype=np.float32)  # a soft shadow edge of light 0 in the plate
    lights = [LightSpec(f"/L{i}", "distant", index=i, shadow_mask=o[i]) for i in range(n)]
    models = [ShadowModelSpec("/m", [0, 1, 2], TABLE_12_3)]
    plate = np.full((1, W, 3), 0.5, np.float32)
    v = np.ones_like(o)
    v[0] = 0.25
    out = shadow_plate(plate, gbuffer((1, W)), aovs(v), lights, models, [ProxySpec("/p", "plane")])
    C = TABLE_12_3 / TABLE_12_3[7]
    F = lambda l0: C[6] * (1 - l0) + C[7] * l0  # noqa: E731  (L1 = L2 = 1)
    l0 = o[0, 0].astype(np.float64)[:, None]
    np.testing.assert_allclose(out[0], 0.5 * F(0.25 * l0) / F(l0), rtol=2e-6)
    assert np.max(np.abs(np.diff(out[0], axis=0))) < 1e-3


def test_ambient_pyramid_on_the_plate():
    amb = np.array((30, 20, 60)) / 255
    plate, k, o, lights, models, proxies = scene(TABLE_12_3, ambient=amb)
    lit = k == 7
    A = np.ones(k.shape, np.float32)
    A[lit] = 0
    out = shadow_plate(plate, gbuffer(k.shape), aovs(np.ones_like(o), A), lights, models, proxies)
    np.testing.assert_allclose(out[lit], np.broadcast_to(amb, (lit.sum(), 3)), rtol=1e-6)  # C111 · C'_A = C_A
    # No ambient colour: A = 0 gives the fully shadowed colour F(0…0).
    plate, k, o, lights, models, proxies = scene(TABLE_12_3)
    out = shadow_plate(plate, gbuffer(k.shape), aovs(np.ones_like(o), A), lights, models, proxies)
    np.testing.assert_allclose(out[lit], np.broadcast_to(TABLE_12_3[0], (lit.sum(), 3)), rtol=1e-6)
    # A monotone along a row: the output is monotone per channel between the two ends.
    plate, k, o, lights, models, proxies = scene(TABLE_12_3, ambient=amb)
    A = np.broadcast_to(np.linspace(0, 1, k.shape[1], dtype=np.float32), k.shape).copy()
    out = shadow_plate(plate, gbuffer(k.shape), aovs(np.ones_like(o), A), lights, models, proxies)
    row = out[0, lit[0]]
    sign = np.sign(row[-1] - row[0])
    assert np.all(np.diff(row, axis=0) * sign >= 0)
    assert np.all((row - row[0]) * sign >= 0) and np.all((row[-1] - row) * sign >= 0)


def test_receives_flags():
    plate, k, o, lights, models, proxies = scene(TABLE_12_3)
    v = np.zeros_like(o)
    A = np.zeros(k.shape, np.float32)
    none = shadow_plate(plate, gbuffer(k.shape, Receives.NONE), aovs(v, A), lights, models, proxies)
    assert np.array_equal(none, plate)
    no_proxy = shadow_plate(plate, gbuffer(k.shape, Receives.NONE, -1), aovs(v, A), lights, models, proxies)
    assert np.array_equal(no_proxy, plate)
    only_shadow = shadow_plate(plate, gbuffer(k.shape, Receives.SHADOW), aovs(v, A), lights, models, proxies)
    np.testing.assert_allclose(only_shadow, np.broadcast_to(TABLE_12_3[0], plate.shape), rtol=1e-6)
    only_ambient = shadow_plate(plate, gbuffer(k.shape, Receives.AMBIENT), aovs(v, A), lights, models, proxies)
    # A = 0, v ignored: out = plate × C'_A / F'(o) with C'_A = F'(0…0).
    np.testing.assert_allclose(only_ambient, np.broadcast_to(TABLE_12_3[0], plate.shape), rtol=1e-6)


def test_zero_channel_of_old_keeps_the_plate_channel():
    table = TABLE_12_1.copy()
    table[0] = (0.0, 0.1, 0.2)  # the fully shadowed region has no red
    plate, k, o, lights, models, proxies = scene(table, ambient=np.array((0.3, 0.3, 0.3)))
    A = np.zeros(k.shape, np.float32)
    out = shadow_plate(plate, gbuffer(k.shape), aovs(np.ones_like(o), A), lights, models, proxies)
    dark = k == 0
    assert np.array_equal(out[dark][:, 0], plate[dark][:, 0])
    np.testing.assert_allclose(out[dark][:, 1:], np.broadcast_to((0.3, 0.3), (dark.sum(), 2)), rtol=1e-6)
    assert np.all(np.isfinite(out))


def test_model_selection_proxy_link_region_default():
    H, W = 2, 3
    cols = [np.array([(0.1, 0.1, 0.1), (s, s, s)]) for s in (0.5, 0.25, 0.2)]  # F'(0) = 0.2, 0.4, 0.5
    region = np.zeros((H, W), np.float32)
    region[:, 1] = 1.0
    models = [ShadowModelSpec("/m0", [0], cols[0]), ShadowModelSpec("/m1", [0], cols[1]),
              ShadowModelSpec("/m2", [0], cols[2], region=region)]
    proxies = [ProxySpec("/a", "plane"), ProxySpec("/b", "plane", shadow_model=1)]
    pid = np.zeros((H, W), np.int32)
    pid[0, :] = 1  # top row: the proxy that names model 1 (it wins over the region)
    g = gbuffer((H, W), proxy_id=pid)
    index = shadow_model_map(g, models, proxies)
    assert index.tolist() == [[1, 1, 1], [0, 2, 0]]
    lights = [LightSpec("/L0", "distant", index=0)]
    plate = np.ones((H, W, 3), np.float32)
    out = shadow_plate(plate, g, aovs(np.zeros((1, H, W))), lights, models, proxies)
    expect = np.array([[0.4, 0.4, 0.4], [0.2, 0.5, 0.2]], np.float32)
    np.testing.assert_allclose(out[..., 0], expect, rtol=1e-6)


def test_errors():
    plate, k, o, lights, models, proxies = scene(TABLE_12_1)
    g = gbuffer(k.shape)
    with pytest.raises(ValueError):
        shadow_plate(plate, g, aovs(o[:1]), lights, models, proxies)  # no AOV plane for light 1
    with pytest.raises(ValueError):
        shadow_plate(plate, g, aovs(o), lights[:1], models, proxies)  # light 1 missing
    with pytest.raises(ValueError):
        shadow_plate(plate, g, aovs(np.zeros_like(o)), lights, [], proxies)  # shadows, no model
    assert np.array_equal(shadow_plate(plate, g, aovs(np.ones_like(o)), lights, [], proxies), plate)
    with pytest.raises(ValueError):
        shadow_plate(plate[:, :-1], g, aovs(o), lights, models, proxies)


def test_ratio_is_exactly_one_without_new_shadow_even_for_soft_masks():
    from qcusd.composite.shadow_model import normalise_shadow_model
    from qcusd.composite.shadows import shadow_ratio

    model = normalise_shadow_model(ShadowModelSpec("/m", [0, 1, 2], TABLE_12_3, np.array((0.1, 0.2, 0.1))))
    o = np.random.default_rng(9).random((10000, 3)).astype(np.float32)
    ratio = shadow_ratio(model, o, np.ones_like(o), np.ones(len(o), np.float32))
    assert np.all(ratio == 1.0)
    # A new shadow of a light the plate is already dark in (o_i = 0) is no change either.
    o[:, 1] = 0
    v = np.ones_like(o)
    v[:, 1] = np.random.default_rng(10).random(len(o))
    assert np.all(shadow_ratio(model, o, v, np.ones(len(o), np.float32)) == 1.0)


# --- anti-aliased mask edges: the proxy under the winner gets its own shadow -------------------

BOX = np.array([(0.20, 0.15, 0.10), (0.80, 0.60, 0.40)])  # a box face: in the sun's shadow, lit
GROUND = np.array([(0.25, 0.27, 0.33), (0.70, 0.69, 0.66)])  # the ground


def _edge_scene(alpha, box_vis, ground_vis):
    """One row of pixels: a box face (proxy 1, coverage α) over the ground (proxy 0); the plate
    pixel is their coverage mix of lit colours; the new shadow gives the box ``box_vis`` and
    the ground ``ground_vis``."""
    a = np.asarray(alpha, np.float32)[np.newaxis]
    shape = a.shape
    plate = (a[..., None] * BOX[1] + (1 - a[..., None]) * GROUND[1]).astype(np.float32)
    top = gbuffer(shape, proxy_id=1)
    top.coverage = a.copy()
    under = gbuffer(shape, proxy_id=0)
    under.proxy_id[a >= 1.0] = -1
    under.receives[a >= 1.0] = 0
    top.under = under
    lights = [LightSpec("/sun", "distant", index=0)]
    models = [ShadowModelSpec("/ground", [0], GROUND), ShadowModelSpec("/box", [0], BOX)]
    proxies = [ProxySpec("/ground", "plane", shadow_model=0), ProxySpec("/box", "cube", shadow_model=1)]
    av = aovs(np.full((1,) + shape, box_vis, np.float32))
    av.shadow_under = np.full((1,) + shape, ground_vis, np.float32)
    av.ao_under = np.ones(shape, np.float32)
    return plate, top, av, lights, models, proxies, a


@pytest.mark.parametrize("box_vis,ground_vis", [(1.0, 0.0), (0.0, 1.0), (0.0, 0.0), (0.5, 0.25)])
def test_an_edge_pixel_relights_each_part_with_its_own_shadow(box_vis, ground_vis):
    """Truth: the pixel is α·box + (1 − α)·ground, each part in its own new light."""
    plate, g, av, lights, models, proxies, a = _edge_scene([0.0, 0.25, 0.5, 0.9, 1.0], box_vis, ground_vis)
    out = shadow_plate(plate, g, av, lights, models, proxies)

    def lit(c, v):  # the bilinear model along v: C(0) + v (C(1) − C(0))
        return c[0] + v * (c[1] - c[0])

    expect = a[..., None] * lit(BOX, box_vis) + (1 - a[..., None]) * lit(GROUND, ground_vis)
    inner = a[0] > 0  # α = 0 is no box at all: the pixel belongs to the ground (proxy 1 still wins here)
    np.testing.assert_allclose(out[0][inner[...]], expect[0][inner], rtol=1e-5, atol=1e-6)


def test_an_edge_without_new_shadow_is_bit_identical():
    plate, g, av, lights, models, proxies, a = _edge_scene([0.25, 0.5, 0.9], 1.0, 1.0)
    assert np.array_equal(shadow_plate(plate, g, av, lights, models, proxies), plate)
    # and without the under AOVs (an old frame, or no edge) the winner's ratio is used
    av.shadow_under = None
    plate2, g2, av2, *_ = _edge_scene([0.5], 0.0, 0.0)
    av2.shadow_under = av2.ao_under = None
    out = shadow_plate(plate2, g2, av2, lights, models, proxies)
    np.testing.assert_allclose(out[0, 0], plate2[0, 0] * BOX[0] / BOX[1], rtol=1e-6)


@pytest.mark.parametrize("o_t,o_u,v_t,v_u", [(1, 0, 1, 0), (1, 0, 0, 1), (0, 1, 1, 0), (0, 1, 0, 0), (1, 1, 0, 1),
                                             (0, 0, 0, 0)])
def test_edge_parts_keep_their_own_lit_states(o_t, o_u, v_t, v_u):
    """The plate's shadow mask mixes the two parts' lit states at the edge (o = α o_t + (1 − α) o_u):
    a lit box face over ground already in a real shadow, a new shadow on the ground only, changes
    nothing (Ch. 11.2), and every case re-lights each part from its own state."""
    alpha = np.array([1, 1, 1, 0.75, 0.5, 0.25, 1, 1, 1], np.float32)[np.newaxis]
    shape = alpha.shape
    edge = alpha < 1

    def lit(c, x):  # the bilinear model along its light: C(0) + x (C(1) − C(0))
        return c[0] + np.asarray(x, np.float64)[..., None] * (c[1] - c[0])

    o = np.where(edge, alpha * o_t + (1 - alpha) * o_u, o_t).astype(np.float32)
    plate = (alpha[..., None] * lit(BOX, np.full(shape, o_t)) + (1 - alpha[..., None]) * lit(GROUND, np.full(shape, o_u)))
    top = gbuffer(shape, proxy_id=1)
    top.coverage = alpha.copy()
    under = gbuffer(shape, proxy_id=0)
    under.coverage = np.where(edge, 1.0, 0.0).astype(np.float32)
    top.under = under
    lights = [LightSpec("/sun", "distant", index=0, shadow_mask=o)]
    models = [ShadowModelSpec("/ground", [0], GROUND), ShadowModelSpec("/box", [0], BOX)]
    proxies = [ProxySpec("/ground", "plane", shadow_model=0), ProxySpec("/box", "cube", shadow_model=1)]
    av = aovs(np.full((1,) + shape, v_t, np.float32))
    av.shadow_under = np.full((1,) + shape, v_u, np.float32)
    av.ao_under = np.ones(shape, np.float32)
    out = shadow_plate(plate.astype(np.float32), top, av, lights, models, proxies)
    expect = (alpha[..., None] * lit(BOX, np.full(shape, o_t * v_t))
              + (1 - alpha[..., None]) * lit(GROUND, np.full(shape, o_u * v_u)))
    np.testing.assert_allclose(out, expect, rtol=1e-5, atol=1e-6)
    if o_u == 0 and v_t == 1:  # nothing the plate does not already show
        assert np.array_equal(out, plate.astype(np.float32))


def test_edge_over_a_winner_without_its_own_shadow_model():
    """A winner that falls back to the default model (glass, a mirror's frame): the under part's
    share comes from the plate pixel, not from the default model's colour."""
    plate, g, av, lights, _, _, a = _edge_scene([0.25], 1.0, 0.0)
    dark = np.float32(0.1)
    plate[:] = a[..., None] * dark + (1 - a[..., None]) * GROUND[1]
    models = [ShadowModelSpec("/ground", [0], GROUND)]
    proxies = [ProxySpec("/ground", "plane", shadow_model=0), ProxySpec("/glass", "sphere")]
    out = shadow_plate(plate, g, av, lights, models, proxies)
    np.testing.assert_allclose(out[0, 0], 0.25 * dark + 0.75 * GROUND[0], rtol=1e-5)


def test_pixel_visibility_blends_edges_by_coverage():
    from qcusd.composite.shadows import pixel_visibility

    plate, g, av, *_ = _edge_scene([0.25, 1.0], 1.0, 0.0)
    v = pixel_visibility(g, av, 0)
    assert v[0, 0] == pytest.approx(0.25) and v[0, 1] == 1.0
    av.shadow_under = None
    assert np.array_equal(pixel_visibility(g, av, 0), av.shadow[0])
