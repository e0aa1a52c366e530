"""Colour bleeding from the CG object onto the real scene (beyond the book; qcusd.composite.bleed and
renderer/bleed_pass.py): ρ ⊙ G added to the re-lit plate, ρ = P / F′(o) estimated from the plate.

Analytic: a receiver under a sphere of uniform colour c gathers c times the sphere's form factor
(r/d)²·cos ω (the cosine-weighted fraction of its hemisphere the sphere covers). Against
path-traced truth: sunlit_box's ground near the torus is closer to the truth with bleeding on.
"""

from __future__ import annotations

import os

import numpy as np
import pytest
from shotkit import REPO

from qcusd.colour import plate_spaces
from qcusd.composite.bleed import bleed_light, hidden_colour, receiver_reflectance
from qcusd.values import Camera, LightSpec, ProxySpec, Receives, RenderSettings, ShadowModelSpec


def test_receiver_reflectance_is_the_plate_over_its_irradiance():
    np.testing.assert_allclose(receiver_reflectance(np.float32([0.3, 0.2, 0.1]), np.float32([0.5, 1.0, 0.25])),
                               [0.6, 0.2, 0.4], rtol=1e-6)
    out = receiver_reflectance(np.ones((2, 3, 3), np.float32), np.float32([1, 2, 4]))
    assert out.shape == (2, 3, 3) and out[1, 2].tolist() == [1, 0.5, 0.25]
    assert receiver_reflectance(np.float32(0.5), np.float32(2.0)) == pytest.approx(0.25)
    nan = receiver_reflectance(np.float32([np.nan, 1, 1]), np.float32([1, 0, -1]))
    assert np.isnan(nan[0]) and nan[1] == 0 and nan[2] == 0  # NaN propagates; no irradiance → 0


def _gbuffer(receives=Receives.AMBIENT):
    from qcusd.backend import mitsuba

    mitsuba()
    from qcusd.renderer.synthetic import plane_gbuffer

    return plane_gbuffer(Camera.default(3, 2), (0, 0, 0), (0, 0, 1), receives=receives)


def test_bleed_light_uses_the_shadow_models_irradiance_of_each_pixels_lit_state():
    gb = _gbuffer()
    mask = np.float32([[1, 0, 1], [1, 1, 1]])
    sun = LightSpec("/Sun", "distant", 0, direction=np.array([0.0, 0.0, 1.0]), shadow_mask=mask)
    model = ShadowModelSpec("/SM", [0], colors=np.array([[0.2, 0.2, 0.2], [0.8, 0.4, 0.8]]))
    plate = np.full((2, 3, 3), 0.4, np.float32)
    g = np.zeros((2, 3, 3), np.float32)
    g[...] = (1.0, 0.5, 0.0)  # uniform: the averaging over the surface leaves it as it is
    ground = [ProxySpec("/Ground", "plane")]
    out = bleed_light(plate, gb, g, [sun], [model], ground)
    # lit pixel: F′(1) = 1 → ρ = P; shadowed pixel: F′(0) = C_0 / C_1 = (0.25, 0.5, 0.25) → ρ = P / F′
    np.testing.assert_allclose(out[0, 0], [0.4, 0.2, 0.0], rtol=1e-6)
    np.testing.assert_allclose(out[0, 1], [1.6, 0.4, 0.0], rtol=1e-6)
    np.testing.assert_allclose(out[1], np.broadcast_to([0.4, 0.2, 0.0], (3, 3)), rtol=1e-6)
    # an "encoded" plate: sRGB-encoded, decoded at the receivers (IEC 61966-2-1's
    # ((0.4 + 0.055) / 1.055) ** 2.4 = 0.132868; OCIO's float32 evaluation is within 1e-4 relative of it)
    enc = bleed_light(plate, gb, g, [sun], [model], ground, spaces=plate_spaces("encoded"))
    np.testing.assert_allclose(enc[0, 0], ((0.4 + 0.055) / 1.055) ** 2.4 * np.float32([1, 0.5, 0]), rtol=1e-4)
    # the estimate is averaged over the surface: a lone noisy pixel is spread over its neighbours
    spike = np.zeros((2, 3, 3), np.float32)
    spike[1, 1] = 6.0
    assert 0 < bleed_light(plate, gb, spike, [sun], [model], ground)[1, 1, 0] < 0.4 * 6.0
    # only ambient receivers get it
    assert np.all(bleed_light(plate, _gbuffer(receives=Receives.SHADOW), g, [sun], [model], ground) == 0)


def test_hidden_colour_prefers_the_unlit_visible_pixels():
    c = np.float32([[[1, 0, 0], [0, 1, 0], [0, 0, 1]]])
    alpha = np.float32([[1, 1, 0]])
    t = np.float32([[[1, 0, 0]]])
    np.testing.assert_allclose(hidden_colour(c, alpha, t), [[0, 1, 0], [1, 0, 0]])  # unlit, lit
    np.testing.assert_allclose(hidden_colour(c, alpha), [[0.5, 0.5, 0]] * 2)
    np.testing.assert_allclose(hidden_colour(c, alpha, np.zeros((1, 1, 3))), [[0.5, 0.5, 0], [0.5, 0.5, 0]])
    assert hidden_colour(c, np.zeros((1, 3))).tolist() == [[0, 0, 0]] * 2


def test_a_receiver_under_a_uniform_sphere_gathers_its_colour_times_the_form_factor():
    from qcusd.backend import mitsuba

    mitsuba()
    from qcusd.renderer import FrameRenderer
    from qcusd.renderer.synthetic import plane_gbuffer, uv_sphere

    w = h = 96
    cam = Camera.default(w, h)
    gb = plane_gbuffer(cam, (0, 0, 0), (0, 0, 1), receives=Receives.SHADOW | Receives.AMBIENT)
    centre, radius = np.array([-20.0, 0.0, 17.0]), 16.0
    fr = FrameRenderer(cam, gb, None, [], RenderSettings(ao_samples=64, spp=1, ao_radius=1e4))
    passes = fr.begin([uv_sphere(centre, radius)], [(0.0, 1.0)])
    colour = np.broadcast_to(np.float32([0.5, 0.25, 1.0]), (h, w, 3))
    # the camera sees the sphere's top: its view depth is the distance below the eye (z = 1e4)
    g = fr.bleed(passes, np.ascontiguousarray(colour), np.full((h, w), 1e4 - 17.0, np.float32), (0.5, 0.25, 1.0))
    p = gb.position.astype(np.float64)
    d = np.linalg.norm(centre - p, axis=-1)
    ff = (radius / d) ** 2 * (centre[2] / d)
    # away from the contact, where the sphere covers enough of the sky that the ambient pass's 64
    # rays meet it (the bleed pass skips receivers whose ambient rays all missed: ≤ 0.5 % here)
    far = (d > radius + 4) & (ff > 0.08)
    assert far.sum() > 1000
    err = (g[..., 2] - ff)[far]
    assert abs(err.mean()) < 0.003, err.mean()  # unbiased: 16 rays a pixel only make it noisy
    rows = np.abs(np.where(far, g[..., 2] - ff, 0).sum(axis=0) / np.maximum(far.sum(axis=0), 1))
    assert np.percentile(rows[far.sum(axis=0) > 10], 90) < 0.03  # column means: the noise averages out
    np.testing.assert_allclose(g[..., 0][far], 0.5 * g[..., 2][far], rtol=1e-5)


SHOT = os.path.join(REPO, "shots", "sunlit_box")


def _ambient_psnr(tmp_path, bleed: bool):
    import shutil

    from pxr import Usd, UsdRender

    from qcusd import schema as qc
    from qcusd.cli import main
    from qcusd.evaluate import psnr
    from qcusd.exr_header import index_channels
    from qcusd.imageio import read_exr, read_image
    from qcusd.imageops import dilate

    folder = tmp_path / ("on" if bleed else "off")
    shutil.copytree(SHOT, folder)
    if not bleed:  # the book's composite: no light between the real scene and the object
        stage = Usd.Stage.Open(str(folder / "shot.usda"))
        settings = UsdRender.Settings.Define(stage, "/Render/Settings")
        qc.RenderSettingsAPI.Apply(settings.GetPrim()).CreateBounceAttr(False)
        stage.Save()
    out = folder / "out"
    assert main(["render", str(folder / "shot.usda"), "-o", str(out), "-q"]) == 0
    comp = read_image(str(out / "sunlit_box.0001.png"), channels=3)
    truth = read_image(os.path.join(SHOT, "truth.png"), channels=3)
    ch = index_channels(*read_exr(str(out / "sunlit_box.0001.exr")))  # per-light channels by index
    obj = read_image(os.path.join(SHOT, "truth_object_mask.png"))[..., 0] > 0.05
    # the ground the torus darkens only by ambient occlusion (no sun shadow), away from its edge
    # (the torus's own bounce light, off with it, does not reach these pixels)
    region = (ch["shadow.L0"] >= 0.999) & (ch["ao.A"] < 0.97) & ~dilate(obj, 3)
    assert region.sum() > 5000
    return psnr(comp, truth, region), ch


def test_bleeding_brings_the_ground_around_the_torus_closer_to_the_truth(tmp_path):
    off, ch_off = _ambient_psnr(tmp_path, False)
    on, ch_on = _ambient_psnr(tmp_path, True)
    assert "bleed.G" in ch_on and "bleed.G" not in ch_off and "bounce.G" not in ch_off
    # measured (4 spp): 29.8 → 31.9 dB
    assert on >= off + 1.0, (off, on)
