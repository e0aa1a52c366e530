"""Ch. 7.1: shadows on normal maps — the height along the line to the light.

Truth: a spherical cap's exact heights (analytic), and the same cap as a masked sphere gprim
proxy, whose positions are exact, receiving a CG cube's shadow under a low sun.
"""

from __future__ import annotations

import numpy as np
import pytest
from pxr import Gf, Sdf, UsdGeom, UsdShade
from shotkit import cube_mesh, edit, make_shot

from qcusd import schema as qc
from qcusd.imageio import write_png
from qcusd.pipeline import ShotContext
from qcusd.proxy import encode_normal_map
from qcusd.proxy.lightpath import light_image_directions, light_path_height
from qcusd.shot import open_shot
from qcusd.values import Camera, LightSpec


def _cap(h=160, w=200, radius=80.0, beta=60.0, centre=(100.0, 80.0)):
    """A spherical cap (sphere of ``radius`` px cut where its slope is tan β) on the image:
    camera-space normals, its region and its exact height (px)."""
    ys, xs = np.mgrid[0:h, 0:w]
    x, y = xs + 0.5 - centre[0], -(ys + 0.5 - centre[1])
    r2 = x * x + y * y
    rim = radius * np.sin(np.radians(beta))
    region = r2 < rim * rim
    zs = np.sqrt(np.clip(radius * radius - r2, 0.0, None))
    height = np.where(region, zs - radius * np.cos(np.radians(beta)), np.nan)
    normals = np.stack([x, y, zs], -1) / radius
    return normals, region, height


@pytest.mark.parametrize("degrees", [0, 30, 90, 135, 200, 300])
def test_the_caps_heights_from_any_light(degrees):
    normals, region, truth = _cap()
    u = np.array([np.cos(np.radians(degrees)), np.sin(np.radians(degrees))])
    z = light_path_height(normals, region, u)
    err = np.abs(z - truth)[region]
    top = np.nanmax(truth)  # 40 px
    # the mask's pixel boundary is ±½ px at a rim of slope tan 60° = 1.7
    assert err.mean() < 0.015 * top and err.max() < 0.05 * top
    assert np.all(np.isnan(z[~region]))


def test_a_non_conservative_field_gives_each_light_its_own_height():
    """A swirl (N = k(−y, x), no height field has it) — the book's impossible shapes: heights
    depend on the light, while the conservative cap's do not."""
    h, w = 80, 80
    ys, xs = np.mgrid[0:h, 0:w]
    x, y = xs + 0.5 - 40, -(ys + 0.5 - 40)
    region = x * x + y * y < 30 ** 2
    k = 0.02
    swirl = np.stack([-k * y, k * x, np.ones_like(x)], -1)
    swirl /= np.linalg.norm(swirl, axis=-1, keepdims=True)
    a = light_path_height(swirl, region, (1.0, 0.0))
    b = light_path_height(swirl, region, (-1.0, 0.0))
    assert np.nanmax(np.abs(a - b)) > 5.0
    normals, cap_region, _ = _cap()
    c = light_path_height(normals, cap_region, (1.0, 0.0))
    d = light_path_height(normals, cap_region, (0.0, -1.0))
    assert np.nanmean(np.abs(c - d)) < 1.0


def test_scale_nan_and_end_on_lights():
    normals, region, truth = _cap(h=60, w=60, radius=30.0, centre=(30.0, 30.0))
    one = light_path_height(normals, region, (1.0, 0.0))
    assert np.allclose(light_path_height(normals, region, (1.0, 0.0), pixel_size=0.01), one * 0.01,
                       equal_nan=True)
    # the light straight along the view: nothing to walk, the boundary's height (0)
    assert np.all(light_path_height(normals, region, (0.0, 0.0))[region] == 0.0)
    # a NaN normal stops the walks that reach it (they take the boundary's height there)
    bad = normals.copy()
    bad[30, 40] = np.nan
    z = light_path_height(bad, region, (1.0, 0.0))
    assert z[30, 40] == 0.0 and np.isfinite(z[region]).all()
    # from pixel 20 the walk now ends at pixel 40's edge: it misses that pixel's half step and all
    # of the walk from pixel 40 on
    slope40 = normals[30, 40, 0] / normals[30, 40, 2]
    assert z[30, 20] == pytest.approx(one[30, 20] - one[30, 40] - 0.5 * slope40, abs=1e-9)


def test_light_image_directions():
    cam = Camera.default(100, 80)
    sun = LightSpec("/Sun", "distant", 0, direction=np.array([0.6, 0.0, 0.8]))
    d = light_image_directions(cam, np.array([[0.0, 0.0, 0.0], [10.0, -5.0, 0.0]]), sun)
    assert np.allclose(d / np.linalg.norm(d, axis=-1, keepdims=True), [[1, 0], [1, 0]])
    lamp = LightSpec("/Lamp", "sphere", 1, position=np.array([0.0, 20.0, 50.0]))
    d = light_image_directions(cam, np.array([[0.0, -10.0, 0.0]]), lamp)
    assert np.allclose(d[0] / np.linalg.norm(d[0]), [0, 1])
    overhead = LightSpec("/Top", "distant", 2, direction=np.array([0.0, 0.0, 1.0]))
    assert np.allclose(light_image_directions(cam, np.zeros((1, 3)), overhead), 0.0)


# --- the renderer: a cube's shadow across a bump, with exact positions as the truth ------------

PW, PH = 200, 120
R, BETA = 46.2, 60.0  # the cap: 40 px across its rim, 23 px high (ortho camera: 1 unit = 1 px)


def _bump_shot(folder, how):
    """Ground plane z = 0 (ortho default camera looks down −Z), a cap bump at the origin as a
    masked sphere gprim ("sphere": exact positions) or a normal map ("plane"/"lightPath"), and
    a cube above and to the left; the sun low from the left puts the cube's shadow on the bump."""
    shot = make_shot(folder, plate_size=(PW, PH), with_object=False)
    normals, region, _ = _cap(h=PH, w=PW, radius=R, beta=BETA, centre=(PW / 2, PH / 2))
    write_png(f"{folder}/bump_mask.png", np.repeat(region[..., None].astype(float), 3, -1))
    stage = edit(shot)
    if how == "sphere":
        ball = UsdGeom.Sphere.Define(stage, "/Shot/Proxies/Bump")
        ball.CreateRadiusAttr(R)
        UsdGeom.XformCommonAPI(ball.GetPrim()).SetTranslate(Gf.Vec3d(0, 0, -R * np.cos(np.radians(BETA))))
        api = qc.ProxyAPI.Apply(ball.GetPrim())
        api.CreateMaskAttr(Sdf.AssetPath("./bump_mask.png"))
    else:
        write_png(f"{folder}/bump_normals.png", encode_normal_map(np.where(region[..., None], normals, [0, 0, 1])))
        mock = qc.Mock3D.Define(stage, "/Shot/Proxies/Bump")
        mock.CreateMapTypeAttr(qc.MAP_TYPE_NORMAL)
        mock.CreateMapAttr(Sdf.AssetPath("./bump_normals.png"))
        mock.CreateMaskAttr(Sdf.AssetPath("./bump_mask.png"))
        mock.CreateNormalPositionsAttr(how)
        api = qc.ProxyAPI.Apply(mock.GetPrim())
    api.CreateLayerAttr(1)
    api.CreateShadowModelRel().SetTargets(["/Shot/ShadowModels/Ground"])
    from qcusd.lights.authoring import set_light_direction

    set_light_direction(stage.GetPrimAtPath("/Shot/Lights/Sun"), np.array([-0.8, 0.0, 0.6]))
    obj = UsdGeom.Xform.Define(stage, "/Shot/CG/Object")
    qc.InsertAPI.Apply(obj.GetPrim())
    mesh = cube_mesh(stage, "/Shot/CG/Object/Cube", size=14.0, center=(-45.0, 0.0, 45.0))
    UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(UsdShade.Material.Get(stage, "/Shot/Materials/Object"))
    stage.GetRootLayer().Save()
    return shot


def _shadow_on_bump(tmp_path, how):
    folder = str(tmp_path / how)
    shot = open_shot(_bump_shot(folder, how))
    ctx = ShotContext(shot, spp=1)
    bump = ctx.gbuffer.proxy_id == next(i for i, p in enumerate(shot.proxies) if p.path.endswith("/Bump"))
    return ctx.render(1.0).aovs.shadow[0] < 0.5, bump


def test_a_shadow_across_a_normal_map_bump_lands_where_the_real_bump_has_it(tmp_path):
    truth, bump = _shadow_on_bump(tmp_path, "sphere")
    assert truth[bump].sum() > 150  # the cube's shadow falls on the bump
    light_path, bump2 = _shadow_on_bump(tmp_path, "lightPath")
    flat, _ = _shadow_on_bump(tmp_path, "plane")
    assert np.array_equal(bump, bump2)

    def iou(a, b):
        return (a & b)[bump].sum() / max(1, (a | b)[bump].sum())

    assert iou(light_path, truth) > 0.85, iou(light_path, truth)
    assert iou(flat, truth) < iou(light_path, truth) - 0.2  # heights of 0: the shadow in the wrong place


def test_per_light_positions_cull_exactly(tmp_path):
    """With each light's own shadow-ray origins, the culled render still equals the unculled one
    bit for bit (the culling bounds use the same per-light positions)."""
    from qcusd.renderer import FrameRenderer

    shot = open_shot(_bump_shot(str(tmp_path), "lightPath"))
    ctx = ShotContext(shot, spp=1)
    g = ctx.gbuffer
    assert g.light_points is not None and g.light_points.shape == (1, len(g.light_pixels), 3)
    assert len(g.light_pixels) == int((g.proxy_id == g.proxy_id[PH // 2, PW // 2]).sum())  # the bump only
    meshes = shot.cg_meshes(1.0)
    ranges = [m.illumination_range for m in shot.materials]
    args = (shot.camera, ctx.gbuffer, ctx.proxy_mesh, shot.lights, ctx.settings)
    culled = FrameRenderer(*args, cull=True).render(meshes, ranges, 3)
    full = FrameRenderer(*args, cull=False).render(meshes, ranges, 3)
    assert np.array_equal(culled.shadow, full.shadow) and (culled.shadow < 0.5).any()
    assert culled.stats["shadow_pixels"] < full.stats["shadow_pixels"]


def test_a_shape_cropped_by_the_frame_walks_to_its_boundary_on_the_other_side():
    """The cap cut by the image's right edge: walks toward a light on the right leave through the
    frame, not the shape's boundary; they walk left instead and still find the cap's heights."""
    normals, region, truth = _cap(h=160, w=200, radius=80.0, centre=(170.0, 80.0))  # rim at x = 239
    assert region[:, -1].any()  # the frame cuts the shape
    z = light_path_height(normals, region, (1.0, 0.0))
    err = np.abs(z - truth)[region]
    assert err.mean() < 0.6 and err.max() < 2.0


def test_a_light_path_normal_map_needs_a_mask(tmp_path):
    from qcusd.shot import read_shot

    shot = _bump_shot(str(tmp_path), "lightPath")
    stage = edit(shot)
    stage.GetPrimAtPath("/Shot/Proxies/Bump").GetAttribute("qc:mask").Clear()
    stage.GetRootLayer().Save()
    items = [str(p) for p in read_shot(shot).problems.items]
    assert any(i.startswith("</Shot/Proxies/Bump>.qc:normalPositions: 'lightPath' without a mask") for i in items)
