"""Several coloured lights (Akleman Ch. 12–13) through the USD path: the book's Table 12.3 as a
QcShadowModel recomposes a plate made from that trilinear model, intersecting shadows of the same
light change nothing, and area lights give penumbrae as wide as the geometry says."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

import qcusd  # noqa: F401
from qcusd import schema as qc
from qcusd.algebra import nlinear
from qcusd.backend import mitsuba
from qcusd.composite import composite_frame, normalise_shadow_model
from qcusd.imageio import write_exr
from qcusd.proxy import build_gbuffer
from qcusd.shot import open_shot
from qcusd.values import AOVs, Camera, LightSpec, Receives, RenderSettings

from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, Vt

mitsuba()
from qcusd.renderer import FrameRenderer  # noqa: E402
from qcusd.renderer.synthetic import plane_gbuffer, uv_sphere  # noqa: E402

W, H = 96, 64
# Table 12.3, index k = L0 + 2 L1 + 4 L2 (8-bit)
TABLE_12_3 = np.array([(46, 37, 67), (99, 129, 222), (195, 71, 97), (204, 123, 214),
                       (87, 85, 90), (112, 142, 212), (178, 86, 95), (196, 152, 224)], float) / 255.0


def plate_masks(soft: bool):
    """Three overlapping discs of shadow (o_i = 0 inside), so all 8 combinations occur."""
    yy, xx = np.mgrid[0:H, 0:W] + 0.5
    out = []
    for cx, cy in ((38, 26), (58, 26), (48, 42)):
        d = np.hypot(xx - cx, yy - cy) - 16.0
        o = np.clip(d / 3.0 + 0.5, 0, 1) if soft else (d > 0).astype(np.float64)
        out.append(o.astype(np.float32))
    return out


def make_shot(folder, masks, colors=TABLE_12_3):
    os.makedirs(folder, exist_ok=True)
    o = np.stack(masks, -1)
    plate = nlinear(colors.astype(np.float32), o)  # F(o): the plate *is* the trilinear model
    write_exr(os.path.join(folder, "plate.exr"), {"R": plate[..., 0], "G": plate[..., 1], "B": plate[..., 2]},
              half=False, compression="zip")
    for i, m in enumerate(masks):
        write_exr(os.path.join(folder, f"L{i}.exr"), {"Y": m}, half=False, compression="zip")
    path = os.path.join(folder, "shot.usda")
    stage = Usd.Stage.CreateNew(path)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    stage.SetDefaultPrim(UsdGeom.Xform.Define(stage, "/Shot").GetPrim())
    qc.Plate.Define(stage, "/Shot/Plate").CreateFileAttr(Sdf.AssetPath("./plate.exr"))
    ground = UsdGeom.Plane.Define(stage, "/Shot/Proxies/Ground")
    ground.CreateAxisAttr(UsdGeom.Tokens.z)
    ground.CreateWidthAttr(4 * W)
    ground.CreateLengthAttr(4 * H)
    qc.ProxyAPI.Apply(ground.GetPrim()).CreateShadowModelRel().SetTargets(["/Shot/ShadowModels/Ground"])
    paths = []
    for i, pos in enumerate([(-60, 30, 200), (60, 30, 200), (0, -60, 200)]):
        light = UsdLux.SphereLight.Define(stage, f"/Shot/Lights/L{i}")
        UsdGeom.XformCommonAPI(light.GetPrim()).SetTranslate(Gf.Vec3d(*pos))
        light.CreateTreatAsPointAttr(True)
        api = qc.LightAPI.Apply(light.GetPrim())
        api.CreateIndexAttr(i)
        api.CreateShadowMaskAttr(Sdf.AssetPath(f"./L{i}.exr"))
        paths.append(light.GetPath())
    qc.LightAPI.Apply(UsdLux.DomeLight.Define(stage, "/Shot/Lights/Sky").GetPrim()).CreateGroundNormalAttr(
        Gf.Vec3f(0, 0, 1))
    model = qc.ShadowModel.Define(stage, "/Shot/ShadowModels/Ground")
    model.CreateLightsRel().SetTargets(paths)
    model.CreateColorsAttr(Vt.Vec3fArray([Gf.Vec3f(*map(float, c)) for c in colors]))
    stage.GetRootLayer().Save()
    return path, plate


def aovs_with(shadow):
    n = len(shadow)
    return AOVs(shadow=np.stack(shadow).astype(np.float32), ao=np.ones((H, W), np.float32),
                obj_alpha=np.zeros((H, W), np.float32), obj_depth=np.full((H, W), np.inf, np.float32),
                obj_material=np.full((H, W), -1, np.int32), objlight=np.zeros((n, H, W), np.float32),
                objlight_a=np.zeros((H, W), np.float32))


def composite(shot, aovs):
    gb = build_gbuffer(shot.camera, shot.proxies)
    assert gb.receives_mask(Receives.SHADOW).all()
    plate = shot.plate.pixels(shot.frames[0])
    res = composite_frame(plate, gb, aovs, shot.lights, shot.shadow_models, shot.materials, shot.proxies)
    return plate, res.comp[..., :3]


def test_table_12_3_normalised_through_usd(tmp_path):
    path, _ = make_shot(str(tmp_path), plate_masks(False))
    shot = open_shot(path)
    model = normalise_shadow_model(shot.shadow_models[0])
    assert model.light_indices == (0, 1, 2)
    assert np.array_equal(model.controls[7], np.ones(3, np.float32))  # C′_111 = white exactly
    # Table 12.4: C′_000 = (60, 62, 76) and the red of C′_110 = 265 > 255, carried, not clipped
    assert np.allclose(model.controls[0] * 255, (60, 62, 76), atol=0.5)
    assert model.controls[3][0] * 255 == pytest.approx(265.4, abs=0.1) and model.controls[3][0] > 1


def test_all_eight_combinations_occur():
    o = plate_masks(False)
    k = (o[0] + 2 * o[1] + 4 * o[2]).astype(int)
    assert set(np.unique(k)) == set(range(8))


@pytest.mark.parametrize("soft", [False, True])
def test_visibilities_equal_to_the_masks_recompose_the_plate_exactly(tmp_path, soft):
    masks = plate_masks(soft)
    path, made = make_shot(str(tmp_path), masks)
    shot = open_shot(path)
    plate, comp = composite(shot, aovs_with(masks if not soft else [np.ones((H, W))] * 3))
    assert np.array_equal(plate, made)
    assert np.array_equal(comp, plate)  # bit for bit: new = old where v = o (binary) or v = 1
    if soft:
        # soft masks, v = o: o ⊙ v = o², the ratio F′(o²)/F′(o) — exactly the model re-evaluated
        _, comp = composite(shot, aovs_with(masks))
        o = np.stack(masks, -1)
        expect = nlinear(TABLE_12_3.astype(np.float32), o * o)
        assert np.allclose(comp, expect, rtol=2e-6, atol=1e-7)


def test_a_new_shadow_recomposes_the_model_at_the_combined_state(tmp_path):
    masks = plate_masks(True)
    path, made = make_shot(str(tmp_path), masks)
    shot = open_shot(path)
    yy, xx = np.mgrid[0:H, 0:W] + 0.5
    new = [np.ones((H, W), np.float32) for _ in range(3)]
    # a soft new L1 shadow across L1's own plate shadow and the others', a hard new L2 shadow
    new[1] = np.clip((np.hypot(xx - 50, yy - 32) - 12) / 2 + 0.5, 0, 1).astype(np.float32)
    new[2] = np.where((xx > 40) & (xx < 80) & (yy > 50), 0.0, 1.0).astype(np.float32)
    plate, comp = composite(shot, aovs_with(new))
    o = np.stack(masks, -1)
    v = np.stack(new, -1)
    expect = nlinear(TABLE_12_3.astype(np.float32), o * v)  # plate × F′(o⊙v)/F′(o) = F(o⊙v)
    assert np.allclose(comp, expect, rtol=3e-6, atol=1e-7)
    # a new shadow of light i over a region already dark in light i: bit-identical
    for i in (1, 2):
        already = (masks[i] == 0) & np.all([new[j] == 1 for j in range(3) if j != i], axis=0)
        assert np.any(already & (new[i] < 1)), i
        assert np.array_equal(comp[already], plate[already])
    # where the new shadow meets a *different* light's real shadow it does change the plate
    other = (masks[0] == 0) & (masks[1] == 1) & (new[1] == 0)
    assert np.any(other) and np.all(np.any(comp[other] != plate[other], axis=-1))


# ------------------------------------------------------------------- area vs point light

def light_fraction_profile(light_pos, light_r, center, a, rho, n=40000, seed=0):
    """Exact-in-expectation visible fraction of a sphere light from ground points (rho, 0, 0)
    past a sphere occluder: uniform directions in the light's solid-angle cone (as the renderer)."""
    rng = np.random.default_rng(seed)
    out = []
    u1, u2 = rng.random(n), rng.random(n)
    for r in rho:
        q = np.array([r, 0.0, 0.0])
        v = light_pos - q
        dist = np.linalg.norm(v)
        w = v / dist
        if light_r == 0:
            d = w[None]
        else:
            cos_max = math.sqrt(1 - (light_r / dist) ** 2)
            ct = 1 - u1 * (1 - cos_max)
            st = np.sqrt(1 - ct * ct)
            e1 = np.cross(w, [0.0, 1.0, 0.0])
            e1 /= np.linalg.norm(e1)
            e2 = np.cross(w, e1)
            d = ct[:, None] * w + st[:, None] * (np.cos(2 * np.pi * u2)[:, None] * e1
                                                 + np.sin(2 * np.pi * u2)[:, None] * e2)
        oc = q - center
        b = d @ oc
        c = oc @ oc - a * a
        hit = (b * b - c > 0) & (-b - np.sqrt(np.maximum(b * b - c, 0)) > 0)
        out.append(1.0 - hit.mean())
    return np.array(out)


def test_penumbra_width_grows_with_the_sphere_light_radius():
    cam = Camera.default(128, 128)
    gb = plane_gbuffer(cam, (0, 0, 0), (0, 0, 1), receives=Receives.SHADOW)
    center, a, lamp = np.array([0.0, 0.0, 30.0]), 12.0, np.array([0.0, 0.0, 90.0])
    px, py = np.meshgrid(np.arange(128) + 0.5, np.arange(128) + 0.5)
    o, _ = cam.pixel_rays(px, py)
    rho = np.hypot(o[..., 0], o[..., 1])
    grid = np.linspace(0, 64, 257)
    widths, expected = [], []
    for radius in (0.0, 4.0, 10.0):
        light = LightSpec("/lamp", "sphere", index=0, position=lamp, radius=radius)
        fr = FrameRenderer(cam, gb, None, [light], RenderSettings(shadow_samples=256, ao_samples=0))
        v = fr.render([uv_sphere(center, a, segments=128, rings=64)], [(0.0, 1.0)]).shadow[0]
        prof = light_fraction_profile(lamp, radius, center, a, grid)
        truth = np.interp(rho, grid, prof)
        err = np.abs(v - truth)
        # (a hard edge is anti-aliased over the pixel by the renderer, the truth is at its centre)
        assert err.mean() < 0.01 and (radius == 0 or err.max() < 0.15), (radius, err.mean(), err.max())
        band = (v > 0.02) & (v < 0.98)
        # radial width of the penumbra: its area over the circumference at its mid radius
        ann = np.count_nonzero(band)
        r_mid = rho[band].mean() if ann else 0.0
        widths.append(ann / (2 * math.pi * r_mid) if ann else 0.0)
        lo, hi = grid[np.argmax(prof > 0.02)], grid[np.argmax(prof >= 0.98)]
        expected.append(hi - lo)
    # analytic umbra / penumbra radii on the plane for the point light: r = h a / sqrt(D² − a²)
    assert expected[0] < 1.0 and widths[0] < 1.5
    assert widths[0] < widths[1] < widths[2]
    for w, e in zip(widths[1:], expected[1:]):
        assert w == pytest.approx(e, abs=1.5)
    # the outer edge of the penumbra (internal tangent cone) for R = 10, from geometry
    D, R = 60.0, 10.0
    x_p = a * D / (R + a)  # internal-tangent apex, between the spheres
    r_outer = (30.0 + x_p) * a / math.sqrt(x_p ** 2 - a ** 2)
    assert grid[np.argmax(prof >= 0.999)] == pytest.approx(r_outer, abs=1.0)


# ------------------------------------------------------------------- the example shots end to end

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_three_lights_beats_paste_by_6_db(tmp_path, capsys):
    from qcusd.cli import main
    from qcusd.evaluate import evaluate
    from qcusd.imageio import read_image

    folder = os.path.join(REPO, "shots", "three_lights")
    assert main(["render", os.path.join(folder, "shot.usda"), "-o", str(tmp_path), "-q"]) == 0
    comp = read_image(str(tmp_path / "three_lights.0001.png"), channels=3)
    truth = read_image(os.path.join(folder, "truth.png"), channels=3)
    plate = read_image(os.path.join(folder, "plate.png"), channels=3)
    mask = read_image(os.path.join(folder, "truth_object_mask.png"))[..., 0] > 0.5
    res = evaluate(comp, truth, plate, mask)
    gain = res.row("composite").psnr_changed - res.row("paste").psnr_changed
    assert gain >= 6.0, (res.row("composite"), res.row("paste"))
    # intersecting shadows: where the plate is already dark in a light (the cylinder's shadows, the
    # outside of the spot cone), the sphere's new shadow of that light alone changes nothing
    from qcusd.exr_header import index_channels
    from qcusd.imageio import read_exr

    ch = index_channels(*read_exr(str(tmp_path / "three_lights.0001.exr")))  # per-light channels by index
    v = [ch[f"shadow.L{i}"] for i in range(3)]
    quiet = (ch["ao.A"] == 1) & (ch["obj.A"] == 0)
    quiet &= np.all([ch[f"bleed.{c}"] == 0 for c in "RGB"], axis=0) if "bleed.R" in ch else True
    hits = 0
    for i in range(3):
        o = read_image(os.path.join(folder, f"L{i}_shadow_mask.png"))[..., 0]
        sel = quiet & (o == 0) & (v[i] < 1) & np.all([v[j] == 1 for j in range(3) if j != i], axis=0)
        hits += np.count_nonzero(sel)
        assert np.abs(comp[sel] - plate[sel]).max(initial=0) <= 1.5 / 255  # linear round trip, 8 bit
    assert hits > 20


def test_mls_boxes_new_shadows_only_darken_the_table(tmp_path):
    from qcusd.cli import main
    from qcusd.exr_header import index_channels
    from qcusd.imageio import read_exr, read_image

    folder = os.path.join(REPO, "shots", "mls_boxes")
    assert main(["render", os.path.join(folder, "shot.usda"), "-o", str(tmp_path), "-q"]) == 0
    comp = read_image(str(tmp_path / "mls_boxes.0001.png"), channels=3)
    plate = read_image(os.path.join(folder, "plate.png"), channels=3)
    ch = index_channels(*read_exr(str(tmp_path / "mls_boxes.0001.exr")))  # per-light channels by index
    table = (ch["obj.A"] == 0) & (read_image(os.path.join(folder, "floor_mask.png"))[..., 0] > 0.5)
    # the 2-light model is monotone here: the table only darkens, but for the ball's own light (bleed)
    from qcusd.colour import LINEAR_REC709, SRGB_ENCODED, convert

    bleed = np.stack([ch[f"bleed.{c}"] for c in "RGB"], -1)  # in the EXR's working space, linear Rec.709
    lit_by_ball = convert(convert(plate, SRGB_ENCODED, LINEAR_REC709) + bleed, LINEAR_REC709, SRGB_ENCODED)
    assert not np.any(comp[table] > lit_by_ball[table] + 1.5 / 255)
    assert not np.any(comp[table & np.all(bleed == 0, axis=-1)] > plate[table & np.all(bleed == 0, axis=-1)] + 1.5 / 255)
    for k in ("shadow.L0", "shadow.L1"):
        new = table & (ch[k] < 0.05) & (ch["shadow.L0" if k.endswith("1") else "shadow.L1"] > 0.95)
        assert np.count_nonzero(new) > 50
        assert np.mean(plate[new] - comp[new]) > 10 / 255  # the new shadow is visible
