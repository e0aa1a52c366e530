"""Bounce light from the real scene onto the CG object (beyond the book; qcusd.composite.bounce and
qc_aov's bounce.RGB), and the "ray" illumination form (Ch. 5's [0, ∞) form of F above cos θ1).

Analytic: a sphere above a ground of uniform radiance L gathers, at a point whose normal makes
the angle θ with the ground normal, the cosine-weighted fraction of its hemisphere below the
horizon, (1 − cos θ)/2, times L. Against path-traced truth: sunlit_box's torus is closer to the
truth with bounce light on than off, and with the ray form than with the book's segment.
"""

from __future__ import annotations

import os
import shutil

import numpy as np
import pytest
from shotkit import REPO

from qcusd.colour import plate_spaces
from qcusd.composite.bounce import bounce_color, ground_normal, lit_colors, real_radiance
from qcusd.values import AOVs, Camera, LightSpec, MaterialSpec, RealRadiance, Receives, RenderSettings, ShadowModelSpec

L = np.array([0.2, 0.4, 0.6])


# --------------------------------------------------------------------------- the renderer's gather

def _sphere_bounce(image_scale=1.0, ground=L, proxy=True):
    from qcusd.backend import mitsuba

    mitsuba()
    from qcusd.proxy import build_proxy_mesh
    from qcusd.renderer import FrameRenderer
    from qcusd.renderer.synthetic import plane_gbuffer, uv_sphere

    w = h = 96
    cam = Camera.default(w, h)
    gb = plane_gbuffer(cam, (0, 0, 0), (0, 0, 1), receives=Receives.SHADOW | Receives.AMBIENT)
    dome = LightSpec("/Sky", "dome", ground_normal=np.array([0.0, 0.0, 1.0]))
    fr = FrameRenderer(cam, gb, build_proxy_mesh(gb) if proxy else None, [dome],
                       RenderSettings(ao_samples=256, spp=1, ao_radius=1e4))
    centre, radius = np.array([0.0, 0.0, 30.0]), 20.0
    passes = fr.begin([uv_sphere(centre, radius, pole_axis=(0, 0, 1))], [(0.0, 1.0)])
    image = np.broadcast_to(L * image_scale, (h, w, 3)).astype(np.float32)
    aovs = fr.finish(passes, RealRadiance(image, np.asarray(ground, np.float64)))
    px, py = np.meshgrid(np.arange(w) + 0.5 - w / 2, h / 2 - (np.arange(h) + 0.5))
    r2 = (px ** 2 + py ** 2) / radius ** 2
    n_z = np.sqrt(np.clip(1.0 - r2, 0.0, 1.0))
    inner = (r2 < 0.85) & (aovs.obj_alpha == 1.0)
    return aovs, n_z, inner


def test_a_sphere_over_uniform_ground_gathers_the_fraction_of_its_hemisphere_below_the_horizon():
    aovs, n_z, inner = _sphere_bounce()
    assert inner.sum() > 500
    truth = L * ((1.0 - n_z) / 2.0)[..., None]
    err = np.abs(aovs.bounce - truth)[inner]
    assert err.mean() < 0.004 and err.max() < 0.03, (err.mean(), err.max())
    # the object's pixels only; elsewhere nothing is gathered
    assert np.all(aovs.bounce[aovs.obj_alpha == 0] == 0)


def test_rays_leaving_the_proxy_mesh_below_the_horizon_gather_the_unseen_ground():
    # no proxy mesh at all: every downward ray takes the unseen ground's radiance
    aovs, n_z, inner = _sphere_bounce(image_scale=0.0, ground=2 * L, proxy=False)
    truth = 2 * L * ((1.0 - n_z) / 2.0)[..., None]
    assert np.abs(aovs.bounce - truth)[inner].mean() < 0.008


def test_without_a_bounce_source_the_renderer_gathers_nothing_and_is_unchanged():
    from qcusd.backend import mitsuba

    mitsuba()
    from qcusd.renderer import FrameRenderer
    from qcusd.renderer.synthetic import plane_gbuffer, uv_sphere

    cam = Camera.default(48, 48)
    gb = plane_gbuffer(cam, (0, 0, 0), (0, 0, 1))
    fr = FrameRenderer(cam, gb, None, [], RenderSettings(ao_samples=16, spp=1))
    a = fr.render([uv_sphere((0, 0, 12.0), 8.0)], [(0.0, 1.0)])
    b = fr.finish(fr.begin([uv_sphere((0, 0, 12.0), 8.0)], [(0.0, 1.0)]), None)
    assert a.bounce is None and b.bounce is None
    for field in ("obj_alpha", "objlight", "objlight_a", "shadow", "ao"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))


def test_bad_bounce_sources_name_the_parameter():
    from qcusd.backend import mitsuba

    mi = mitsuba()
    from qcusd import renderer  # noqa: F401
    from qcusd.exceptions import RendererParameterError
    from qcusd.renderer.mirror_lights import camera_projection

    integ = mi.load_dict({"type": "qc_aov"})
    proj = camera_projection(Camera.default(4, 3))
    with pytest.raises(RendererParameterError, match="'bounce' image"):
        integ.set_frame(None, [0], [(0.0, 1.0)], 1.0, None, (np.zeros((2, 2, 3)), L, proj))
    with pytest.raises(RendererParameterError, match="'bounce' radiance must be finite"):
        integ.set_frame(None, [0], [(0.0, 1.0)], 1.0, None, (np.full((3, 4, 3), np.nan), L, proj))
    with pytest.raises(RendererParameterError, match="'shape_ray'"):
        integ.set_frame(None, [0], [(0.0, 1.0)], 1.0, [True, False])


# --------------------------------------------------------------------------- the compositor's side

def _gbuffer(h=4, w=5):
    import types

    normal = np.zeros((h, w, 3))
    normal[..., 1] = 1.0
    normal[:, -1] = (1.0, 0.0, 0.0)  # a wall column
    pid = np.zeros((h, w), np.int32)
    pid[0, 0] = -1
    mirror = np.zeros((h, w), bool)
    mirror[3, 0] = True  # a mirror pixel
    return types.SimpleNamespace(shape=(h, w), proxy_id=pid, normal=normal,
                                 receives_mask=lambda bit: mirror if bit == Receives.REFLECTION else ~mirror & False)


def test_real_radiance_takes_the_unseen_ground_from_ground_facing_proxy_pixels():
    gb = _gbuffer()
    img = np.zeros((4, 5, 3), np.float32)
    img[..., :] = (0.5, 0.25, 0.125)
    img[:, -1] = 9.0  # the wall does not count
    img[0, 0] = 7.0  # no proxy there
    img[1, 1] = np.nan  # a non-finite pixel counts as black
    img[3, 0] = 5.0  # the mirror shows the camera's reflected view
    r = real_radiance(img, gb, [LightSpec("/Sky", "dome", ground_normal=np.array([0.0, 2.0, 0.0]))])
    # the mirror pixel takes the mean of the other proxy pixels (walls included)
    others = [(y, x) for y in range(4) for x in range(5) if (y, x) not in ((0, 0), (3, 0))]
    expect = np.mean([np.nan_to_num(img[p], nan=0.0) for p in others], axis=0)
    np.testing.assert_allclose(r.image[3, 0], expect, rtol=1e-5)
    n = 4 * 4 - 2  # ground pixels: not the empty one, not the mirror; the NaN one counts as black
    np.testing.assert_allclose(r.ground, np.array([0.5, 0.25, 0.125]) * (n - 1) / n, rtol=1e-6)
    assert r.image[1, 1].tolist() == [0, 0, 0]
    assert r.image.dtype == np.float32
    from qcusd.composite import CompositeInputError

    with pytest.raises(CompositeInputError, match="G-buffer's size"):
        real_radiance(img[:2], gb, [])


def test_ground_normal_is_the_first_domes_else_up():
    assert ground_normal([]).tolist() == [0.0, 1.0, 0.0]
    sun = LightSpec("/Sun", "distant", 0, direction=np.array([0.0, 1.0, 0.0]))
    assert ground_normal([sun, LightSpec("/Sky", "dome", ground_normal=np.array([0.0, 0.0, 3.0]))]).tolist() == [0, 0, 1]


def _aovs(material, bounce):
    mat = np.asarray(material, np.int32)
    z = np.zeros(mat.shape, np.float32)
    return AOVs(shadow=z[None], ao=z, obj_alpha=z, obj_depth=z, obj_material=mat, objlight=z[None], objlight_a=z,
                bounce=None if bounce is None else np.asarray(bounce, np.float32))


def test_bounce_color_is_gain_times_the_lit_colour_times_the_gathered_light():
    diffuse = MaterialSpec("/A", c11=np.array([0.8, 0.5, 0.2]), bounce_gain=0.5)
    model = ShadowModelSpec("/SM", [0], colors=np.array([[0.1, 0.1, 0.1], [0.6, 0.4, 0.2]]))
    shadowed = MaterialSpec("/B", model="shadowModel", shadow_model=0, tint=np.array([1.0, 2.0, 0.5]))
    bounce = np.array([[[1.0, 1.0, 1.0], [0.5, 0.5, 0.5], [np.nan, 1, 1]]])
    out = bounce_color(_aovs([[0, 1, -1]], bounce), [diffuse, shadowed], [model])
    np.testing.assert_allclose(out[0, 0], [0.4, 0.25, 0.1], rtol=1e-6)
    np.testing.assert_allclose(out[0, 1], [0.3, 0.4, 0.05], rtol=1e-6)
    assert np.all(np.isnan(out[0, 2, :1]))  # NaN propagates (no clamping), 0 × NaN stays NaN
    # an "encoded" plate: the lit colours are its sRGB values, decoded (IEC 61966-2-1:
    # ((c + 0.055) / 1.055) ** 2.4; OCIO's float32 evaluation is within 1e-4 relative of it)
    enc = lit_colors([diffuse], [model], spaces=plate_spaces("encoded"))
    c = np.array([0.8, 0.5, 0.2])
    np.testing.assert_allclose(enc[0], ((c + 0.055) / 1.055) ** 2.4, rtol=1e-4)
    assert bounce_color(_aovs([[0]], None), [diffuse], []) is None


def test_bounce_color_scalar_and_nd_shapes_and_errors():
    from qcusd.composite import CompositeInputError

    m = MaterialSpec("/A", c11=np.array([1.0, 1.0, 1.0]))
    one = bounce_color(_aovs(np.zeros((1, 1)), np.full((1, 1, 3), 0.25)), [m], [])
    assert one.shape == (1, 1, 3) and one.tolist() == [[[0.25, 0.25, 0.25]]]
    big = bounce_color(_aovs(np.zeros((3, 4)), np.ones((3, 4, 3))), [m], [])
    assert big.shape == (3, 4, 3)
    with pytest.raises(CompositeInputError, match="bounce must be"):
        bounce_color(_aovs(np.zeros((3, 4)), np.ones((4, 3, 3))), [m], [])
    with pytest.raises(CompositeInputError, match="shadow model 2"):
        lit_colors([MaterialSpec("/B", model="shadowModel", shadow_model=2)], [])


def test_filter_bounce_averages_over_the_same_surface_only():
    from qcusd.composite.bounce import filter_bounce

    rng = np.random.default_rng(3)
    h, w = 20, 30
    noisy = (0.5 + 0.2 * rng.standard_normal((h, w, 3))).astype(np.float32)
    alpha = np.ones((h, w), np.float32)
    depth = np.full((h, w), 10.0)
    depth[:, 15:] = 20.0  # a depth step: the two sides never mix
    material = np.zeros((h, w), np.int32)
    material[:10] = 1  # nor do two materials
    noisy[:, 15:] += 1.0
    noisy[:10] += 2.0
    out = filter_bounce(noisy, alpha, depth, material)
    for rows in (slice(0, 10), slice(10, 20)):
        for cols in (slice(0, 15), slice(15, 30)):
            assert abs(out[rows, cols].mean() - noisy[rows, cols].mean()) < 0.03
            assert out[rows, cols].std() < 0.5 * noisy[rows, cols].std()
    # outside the object nothing changes; a constant stays exactly constant; NaN stays put
    alpha[0, 0] = 0
    const = np.full((h, w, 3), 0.25, np.float32)
    const[5, 5] = np.nan
    got = filter_bounce(const, alpha, depth, material)
    assert np.isnan(got[5, 5]).all() and np.all(got[~np.isnan(got)] == 0.25)
    one = filter_bounce(np.float32([[[1, 2, 3]]]), np.ones((1, 1)), np.ones((1, 1)), np.zeros((1, 1)))
    assert one.tolist() == [[[1, 2, 3]]]
    assert filter_bounce(noisy, np.zeros((h, w)), depth, material).tolist() == noisy.tolist()


# --------------------------------------------------------------------------- against path-traced truth

SHOT = os.path.join(REPO, "shots", "sunlit_box")


def _object_psnr(folder):
    from qcusd.evaluate import psnr
    from qcusd.imageio import read_image
    from qcusd.imageops import erode

    comp = read_image(os.path.join(folder, "sunlit_box.0001.png"), channels=3)
    truth = read_image(os.path.join(SHOT, "truth.png"), channels=3)
    obj = erode(read_image(os.path.join(SHOT, "truth_object_mask.png"))[..., 0] > 0.5, 2)
    return psnr(comp, truth, obj)


def _render_variant(tmp_path, name, **attrs):
    from pxr import Usd

    from qcusd import schema as qc
    from qcusd.cli import main

    folder = tmp_path / name
    shutil.copytree(SHOT, folder)
    stage = Usd.Stage.Open(str(folder / "shot.usda"))
    api = qc.BarycentricMaterialAPI(stage.GetPrimAtPath("/World/Looks/TorusDiffuse"))
    if "gain" in attrs:
        api.CreateBounceGainAttr(attrs["gain"])
    if "form" in attrs:
        api.CreateIlluminationFormAttr(attrs["form"])
    stage.Save()
    out = folder / "out"
    assert main(["render", str(folder / "shot.usda"), "-o", str(out), "-q"]) == 0
    return _object_psnr(out)


@pytest.fixture(scope="module")
def torus_psnr(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("bounce")
    return {"off": _render_variant(tmp, "off", gain=0.0, form="segment"),
            "bounce": _render_variant(tmp, "bounce", gain=1.0, form="segment"),
            "bounce+ray": _render_variant(tmp, "ray", gain=1.0, form="ray")}


def test_bounce_light_brings_the_torus_closer_to_the_truth(torus_psnr):
    # measured (4 spp): 24.4 dB without, 27.5 dB with bounce light on the torus's own pixels
    assert torus_psnr["bounce"] >= torus_psnr["off"] + 1.5, torus_psnr


def test_the_ray_form_brightens_the_sunward_side_as_the_truth_does(torus_psnr):
    # measured (4 spp): 27.5 → 32.6 dB
    assert torus_psnr["bounce+ray"] >= torus_psnr["bounce"] + 2.5, torus_psnr


def test_the_ray_form_continues_f_above_cos_theta1():
    from qcusd.backend import mitsuba

    mi = mitsuba()
    from qcusd.renderer.control import illumination_control

    c = mi.Float([-0.5, 0.0, 0.25, 0.5, 1.0, 1.0])
    ray = mi.Bool([True, True, True, True, True, False])
    t = np.asarray(illumination_control(c, 0.0, 0.5, ray))
    np.testing.assert_allclose(t, [0.0, 0.0, 0.5, 1.0, 2.0, 1.0])  # segment: clipped at 1
    np.testing.assert_array_equal(np.asarray(illumination_control(c, 0.0, 0.5)), [0, 0, 0.5, 1, 1, 1])


def test_a_bad_illumination_form_is_a_problem_naming_the_attribute(tmp_path):
    from pxr import Usd
    from shotkit import make_shot

    from qcusd import schema as qc
    from qcusd.cli import main

    path = make_shot(str(tmp_path / "s"))
    stage = Usd.Stage.Open(path)
    mat = next(p for p in stage.Traverse() if "QcBarycentricMaterialAPI" in p.GetAppliedSchemas())
    qc.BarycentricMaterialAPI(mat).CreateIlluminationFormAttr("clamp")
    stage.Save()
    out = tmp_path / "out"
    out.mkdir()
    assert main(["render", path, "-o", str(out), "-q"]) == 2
    assert os.listdir(out) == []
    assert main(["check", path]) != 0
