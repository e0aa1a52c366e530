"""The shot reader on real third-party material: the usd-wg Teapot (payload + variants), the
time-sampled BoxAnimated.usdz, and the ClearGrasp plate with its RealSense depth."""

from __future__ import annotations

import os

import numpy as np
import pytest
from shotkit import ASSETS, make_shot

from qcusd import schema as qc
from qcusd.imageio import read_channel
from qcusd.shot import open_shot, read_shot

from pxr import Gf, Sdf, Usd, UsdGeom

TEAPOT = os.path.join(ASSETS, "usdwg", "Teapot", "Teapot.usd")
BOX_ANIMATED = os.path.join(ASSETS, "usdwg", "BoxAnimated", "BoxAnimated.usdz")
CLEARGRASP = os.path.join(ASSETS, "cleargrasp")


def _insert_asset(shot_path, asset, prim_path, *, translate=(0, 0, 0), scale=1.0, variant=None,
                  materials=()):
    """Reference an asset as the CG object and give its materials a Barycentric API in an over."""
    stage = Usd.Stage.Open(shot_path)
    stage.RemovePrim("/Shot/CG/Object")
    obj = UsdGeom.Xform.Define(stage, prim_path)
    obj.GetPrim().GetReferences().AddReference(os.path.relpath(asset, os.path.dirname(shot_path)))
    if variant:
        obj.GetPrim().GetVariantSets().GetVariantSet(variant[0]).SetVariantSelection(variant[1])
    api = UsdGeom.XformCommonAPI(obj.GetPrim())
    api.SetTranslate(Gf.Vec3d(*translate))
    api.SetScale(Gf.Vec3f(scale, scale, scale))
    qc.InsertAPI.Apply(obj.GetPrim())
    for mat in materials:
        bary = qc.BarycentricMaterialAPI.Apply(stage.GetPrimAtPath(mat))
        for get in (bary.CreateC00Attr, bary.CreateC01Attr, bary.CreateC10Attr, bary.CreateC11Attr):
            get(Gf.Vec3f(0.5, 0.5, 0.5))
    stage.GetRootLayer().Save()
    return stage


def _reference_points(asset, mesh_path, time, xform):
    """The asset's own mesh points in world space, straight from USD (independent of qcusd)."""
    stage = Usd.Stage.Open(asset)
    prim = stage.GetPrimAtPath(mesh_path)
    pts = np.array(UsdGeom.Mesh(prim).GetPointsAttr().Get(time), dtype=np.float64)
    m = np.array(UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(time)) @ xform
    return np.c_[pts, np.ones(len(pts))] @ m


def test_teapot_payload_and_variants_triangulate_and_transform(tmp_path):
    shot = make_shot(str(tmp_path))
    stage = _insert_asset(shot, TEAPOT, "/Shot/CG/Teapot", translate=(3, -2, 1), scale=10.0,
                          materials=["/Shot/CG/Teapot/Materials/Ceramic",
                                     "/Shot/CG/Teapot/Materials/PorcelainFlowers"])
    # Read the control cage as authored (no Catmull–Clark refinement) to compare point for point.
    UsdGeom.Mesh(stage.GetPrimAtPath("/Shot/CG/Teapot/Geometry")).CreateSubdivisionSchemeAttr(
        UsdGeom.Tokens.none)
    stage.GetRootLayer().Save()
    s = open_shot(shot)
    meshes = s.cg_meshes(s.frames[0])
    assert len(meshes) == 1
    m = meshes[0]
    # The payload was loaded and the Utah variant chosen: 1286 points of the Utah cage.
    src = Usd.Stage.Open(TEAPOT)
    cage = UsdGeom.Mesh(src.GetPrimAtPath("/Teapot/Geometry"))
    counts = np.array(cage.GetFaceVertexCountsAttr().Get())
    assert len(m.points) == len(cage.GetPointsAttr().Get()) == 1286
    assert len(m.faces) == int(np.sum(counts - 2))  # fan triangulation of every polygon
    xf = np.diag([10.0, 10.0, 10.0, 1.0])
    xf[3, :3] = (3, -2, 1)  # row-vector translate, as Gf matrices are
    expected = _reference_points(TEAPOT, "/Teapot/Geometry", Usd.TimeCode.Default(), xf)[:, :3]
    np.testing.assert_allclose(m.points, expected, rtol=1e-5, atol=1e-4)
    # Triangles keep the polygons' (right-handed) winding: the enclosed signed volume
    # (divergence theorem) is positive, i.e. normals point outward.
    p = m.points.astype(np.float64)
    a, b, c = p[m.faces[:, 0]], p[m.faces[:, 1]], p[m.faces[:, 2]]
    assert np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0 > 0
    assert s.materials and s.materials[0].path.endswith("Ceramic") or s.materials[0].path.endswith("Flowers")


def test_teapot_fancy_variant_changes_geometry(tmp_path):
    shot = make_shot(str(tmp_path))
    _insert_asset(shot, TEAPOT, "/Shot/CG/Teapot", variant=("modelVariant", "Fancy"),
                  materials=["/Shot/CG/Teapot/Materials/Ceramic", "/Shot/CG/Teapot/Materials/PorcelainFlowers"])
    s = read_shot(shot)
    meshes = s.cg_meshes(s.frames[0])
    # the Fancy variant's own meshes, read from the asset with that variant selected: the shot
    # must show exactly them (not the Utah cage, and not nothing)
    src = Usd.Stage.Open(TEAPOT)
    src.GetDefaultPrim().GetVariantSets().GetVariantSet("modelVariant").SetVariantSelection("Fancy")
    fancy = [UsdGeom.Mesh(p) for p in Usd.PrimRange(src.GetDefaultPrim()) if p.IsA(UsdGeom.Mesh)
             and UsdGeom.Imageable(p).ComputePurpose() in (UsdGeom.Tokens.default_, UsdGeom.Tokens.render)]
    assert meshes and len(meshes) == len(fancy)
    assert sorted(len(m.points) for m in meshes) != [1286]
    cages = sorted(len(m.GetPointsAttr().Get()) for m in fancy)
    # subdivided on read (Catmull–Clark) unless a mesh says none: at least the cage's points
    assert all(n >= c for n, c in zip(sorted(len(m.points) for m in meshes), cages))


def test_box_animated_transforms_differ_over_time(tmp_path):
    shot = make_shot(str(tmp_path))
    stage = _insert_asset(shot, BOX_ANIMATED, "/Shot/CG/Box",
                          materials=["/Shot/CG/Box/Materials/inner", "/Shot/CG/Box/Materials/outer"])
    stage.SetStartTimeCode(0)
    stage.SetEndTimeCode(89)
    stage.GetRootLayer().Save()
    s = open_shot(shot)
    assert s.frames[0] == 0 and s.frames[-1] == 89 and len(s.frames) == 90
    a = {m.path: m.points for m in s.cg_meshes(10.0)}
    b = {m.path: m.points for m in s.cg_meshes(40.0)}
    moving = "/Shot/CG/Box/Geom/node_0/node_1/node_2"
    assert not np.allclose(a[moving], b[moving])
    still = "/Shot/CG/Box/Geom/node_3"
    np.testing.assert_array_equal(a[still], b[still])
    # Against USD's own evaluation of the animated transform at t = 40.
    src = Usd.Stage.Open(BOX_ANIMATED)
    prim = src.GetPrimAtPath("/BoxAnimated/Geom/node_0/node_1/node_2")
    m = np.array(UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(40.0))
    pts = np.array(UsdGeom.Mesh(prim).GetPointsAttr().Get(40.0), dtype=np.float64)
    np.testing.assert_allclose(b[moving], (np.c_[pts, np.ones(len(pts))] @ m)[:, :3], atol=1e-5)


def test_cleargrasp_plate_and_depth_load_as_plate_and_mock3d(tmp_path):
    from qcusd.usdgeom import plate_camera  # noqa: F401

    folder = str(tmp_path)
    path = os.path.join(folder, "shot.usda")
    stage = Usd.Stage.CreateNew(path)
    rel = os.path.relpath(CLEARGRASP, folder)
    plate = qc.Plate.Define(stage, "/Shot/Plate")
    plate.CreateFileAttr(Sdf.AssetPath(f"{rel}/000000153-opaque-rgb-img.jpg"))
    cam = UsdGeom.Camera.Define(stage, "/Shot/Camera")
    # D435 intrinsics: fx = fy = 921 px, cx = 642, cy = 359 on 1280x720 (camera_intrinsics.yaml)
    ha = 20.955
    cam.CreateHorizontalApertureAttr(ha)
    cam.CreateVerticalApertureAttr(ha * 720 / 1280)
    cam.CreateFocalLengthAttr(921.0 / 1280 * ha)
    # USD shifts the film back by the offsets (the optical axis at W/2 − offH/ha·W, H/2 + offV/va·H)
    cam.CreateHorizontalApertureOffsetAttr(-(642 - 640) / 1280 * ha)
    cam.CreateVerticalApertureOffsetAttr((359 - 360) / 720 * ha * 720 / 1280)
    plate.CreateCameraRel().SetTargets([cam.GetPath()])
    mock = qc.Mock3D.Define(stage, "/Shot/Proxies/Table")
    mock.CreateMapAttr(Sdf.AssetPath(f"{rel}/000000153-opaque-depth-img.exr"))
    qc.ProxyAPI.Apply(mock.GetPrim())
    stage.GetRootLayer().Save()

    s = open_shot(path)
    assert (s.plate.width, s.plate.height) == (1280, 720)
    assert s.camera.projection == "perspective"
    assert s.camera.fx == pytest.approx(921.0) and s.camera.fy == pytest.approx(921.0)
    assert s.camera.cx == pytest.approx(642.0) and s.camera.cy == pytest.approx(359.0)
    (proxy,) = s.proxies
    assert proxy.kind == "depth" and proxy.map.shape == (720, 1280)
    raw = read_channel(os.path.join(CLEARGRASP, "000000153-opaque-depth-img.exr"))
    valid = raw > 0
    assert 0.3 < valid.mean() < 0.7  # a real depth camera: large holes on the white sheet
    np.testing.assert_allclose(proxy.map[valid], raw[valid], rtol=1e-6)
    assert s.plate.pixels(s.frames[0]).shape == (720, 1280, 3)


def test_teapot_is_refined_as_a_catmull_clark_surface(tmp_path):
    """USD's fallback subdivision scheme is catmullClark: the cage is refined (two levels)."""
    from qcusd.usdgeom import SUBDIVISION_LEVELS

    shot = make_shot(str(tmp_path))
    _insert_asset(shot, TEAPOT, "/Shot/CG/Teapot",
                  materials=["/Shot/CG/Teapot/Materials/Ceramic", "/Shot/CG/Teapot/Materials/PorcelainFlowers"])
    s = open_shot(shot)
    (m,) = s.cg_meshes(s.frames[0])
    src_stage = Usd.Stage.Open(TEAPOT)
    src = UsdGeom.Mesh(src_stage.GetPrimAtPath("/Teapot/Geometry"))
    counts = np.array(src.GetFaceVertexCountsAttr().Get())
    assert src.GetSubdivisionSchemeAttr().Get() == UsdGeom.Tokens.catmullClark
    # each level turns every n-gon into n quads: sum(counts) quads, then ×4 per further level
    quads = int(counts.sum()) * 4 ** (SUBDIVISION_LEVELS - 1)
    assert len(m.faces) == 2 * quads
    cage = np.array(src.GetPointsAttr().Get())
    lo, hi = cage.min(axis=0), cage.max(axis=0)
    assert np.all(m.points >= lo - 1e-6) and np.all(m.points <= hi + 1e-6)  # convex hull property


@pytest.mark.parametrize("projection, ha, va, off_h, off_v, size", [
    ("perspective", 20.0, 10.0, 2.0, 1.0, (200, 100)),
    ("perspective", 36.0, 15.2908, 0.5, -0.3, (192, 108)),   # apertures conformed (expandAperture)
    ("perspective", 24.0, 24.0, 0.0, 0.0, (160, 90)),
    ("orthographic", 200.0, 100.0, 10.0, -5.0, (200, 100)),
])
def test_plate_camera_projects_like_usd(projection, ha, va, off_h, off_v, size):
    """Camera.project agrees with Gf.Camera's own frustum for offsets, conformed apertures and
    orthographic cameras (truth: USD's projection matrix, conformed like UsdRender does)."""
    from qcusd.usdgeom import plate_camera

    w, h = size
    stage = Usd.Stage.CreateInMemory()
    cam = UsdGeom.Camera.Define(stage, "/Cam")
    cam.CreateProjectionAttr(projection)
    cam.CreateHorizontalApertureAttr(ha)
    cam.CreateVerticalApertureAttr(va)
    cam.CreateHorizontalApertureOffsetAttr(off_h)
    cam.CreateVerticalApertureOffsetAttr(off_v)
    cam.CreateFocalLengthAttr(30.0)
    UsdGeom.XformCommonAPI(cam.GetPrim()).SetTranslate(Gf.Vec3d(0.3, -0.2, 5.0))
    UsdGeom.XformCommonAPI(cam.GetPrim()).SetRotate(Gf.Vec3f(10, -20, 5))
    qc_cam = plate_camera(cam.GetPrim(), w, h, Usd.TimeCode.Default())
    gf = cam.GetCamera(Usd.TimeCode.Default())
    # CameraUtil's expandAperture (not in usd-core's Python): grow one aperture to the plate's
    # aspect, keeping the other and the offsets
    if ha / va < w / h:
        gf.horizontalAperture = va * w / h
    else:
        gf.verticalAperture = ha * h / w
    proj = gf.frustum.ComputeProjectionMatrix()
    view = gf.frustum.ComputeViewMatrix()
    rng = np.random.default_rng(3)
    pts = rng.uniform(-1, 1, (20, 3)) + np.array([0.3, -0.2, 0.0])
    px, py, depth = qc_cam.project(pts)
    for p, x, y in zip(pts, px, py):
        ndc = proj.Transform(view.Transform(Gf.Vec3d(*p)))
        assert x == pytest.approx((ndc[0] * 0.5 + 0.5) * w, abs=1e-4)  # Gf stores apertures as float
        assert y == pytest.approx((0.5 - ndc[1] * 0.5) * h, abs=1e-4)


def test_authored_face_varying_normals_keep_hard_edges(tmp_path):
    """A polygonal cube with faceVarying normals shades flat per face: every triangle's three
    normals equal its face's geometric normal (hard edges stay hard)."""
    from shotkit import edit

    shot = make_shot(str(tmp_path))
    stage = edit(shot)
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/Shot/CG/Object/Cube"))
    pts = np.array(mesh.GetPointsAttr().Get(), dtype=np.float64)
    counts = np.array(mesh.GetFaceVertexCountsAttr().Get())
    idx = np.array(mesh.GetFaceVertexIndicesAttr().Get()).reshape(-1, 4)
    fn = np.cross(pts[idx[:, 1]] - pts[idx[:, 0]], pts[idx[:, 3]] - pts[idx[:, 0]])
    fn /= np.linalg.norm(fn, axis=1, keepdims=True)
    primvar = UsdGeom.PrimvarsAPI(mesh.GetPrim()).CreatePrimvar(
        "normals", Sdf.ValueTypeNames.Normal3fArray, UsdGeom.Tokens.faceVarying)
    primvar.Set([Gf.Vec3f(*n) for n in np.repeat(fn, counts, axis=0)])
    stage.GetRootLayer().Save()
    s = open_shot(shot)
    (m,) = s.cg_meshes(s.frames[0])
    p = m.points.astype(np.float64)
    geo = np.cross(p[m.faces[:, 1]] - p[m.faces[:, 0]], p[m.faces[:, 2]] - p[m.faces[:, 0]])
    geo /= np.linalg.norm(geo, axis=1, keepdims=True)
    for k in range(3):
        np.testing.assert_allclose(m.normals[m.faces[:, k]], geo, atol=1e-6)


def test_normal_map_positions_chosen_per_proxy(tmp_path):
    """qc:normalPositions picks p_S on z = 0 ("plane", Ch. 7.2) or a Poisson height from the
    normals ("poisson", Ch. 6.5.3): a hemisphere's normal map gets real height in the middle."""
    from shotkit import edit

    from qcusd.imageio import write_png
    from qcusd.proxy import build_gbuffer, encode_normal_map

    shot = make_shot(str(tmp_path))
    h, w = 48, 64
    y, x = np.mgrid[0:h, 0:w] + 0.5
    r = 18.0
    dx, dy = (x - w / 2) / r, -(y - h / 2) / r
    inside = dx * dx + dy * dy < 0.97
    nz = np.sqrt(np.clip(1 - dx * dx - dy * dy, 0, 1))
    n = np.where(inside[..., None], np.stack([dx, dy, nz], -1), [0, 0, 1])
    write_png(str(tmp_path / "normals.png"), encode_normal_map(n))
    write_png(str(tmp_path / "ball_mask.png"), np.repeat(inside[..., None].astype(float), 3, -1))
    stage = edit(shot)
    for mode in ("plane", "poisson"):
        mock = qc.Mock3D.Define(stage, f"/Shot/Proxies/Ball_{mode}")
        mock.CreateMapTypeAttr(qc.MAP_TYPE_NORMAL)
        mock.CreateMapAttr(Sdf.AssetPath("./normals.png"))
        mock.CreateMaskAttr(Sdf.AssetPath("./ball_mask.png"))
        mock.CreateNormalPositionsAttr(mode)
        qc.ProxyAPI.Apply(mock.GetPrim())
    stage.GetRootLayer().Save()
    s = open_shot(shot)
    specs = {p.path.rsplit("_", 1)[-1]: p for p in s.proxies if p.kind == "normal"}
    assert specs["plane"].normal_positions == "plane" and specs["poisson"].normal_positions == "poisson"
    flat = build_gbuffer(s.camera, [specs["plane"]])
    tall = build_gbuffer(s.camera, [specs["poisson"]])
    c = (h // 2, w // 2)
    assert flat.position[c][2] == pytest.approx(0.0, abs=1e-4)
    # the Poisson height of a hemisphere of radius r px rises toward r at its centre (2 % per the issue's
    # cap test elsewhere; here it must clearly be a raised surface, above the silhouette's height)
    assert tall.position[c][2] > 0.5 * r


def test_define_camera_round_trips_intrinsics():
    from qcusd.usdgeom import define_camera, plate_camera

    stage = Usd.Stage.CreateInMemory()
    cam = define_camera(stage, "/Cam", 1280, 720, 921.0, 921.0, 642.0, 359.0)
    back = plate_camera(cam.GetPrim(), 1280, 720, Usd.TimeCode.Default())
    assert (back.fx, back.fy, back.cx, back.cy) == pytest.approx((921.0, 921.0, 642.0, 359.0), abs=1e-3)
    with pytest.raises(ValueError, match="square pixels"):
        define_camera(stage, "/Bad", 100, 100, 100.0, 120.0, 50.0, 50.0)
