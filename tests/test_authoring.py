"""The authoring commands that use the shot's 3-D (``qcusd camera``, ``qcusd proxy plane``,
``qcusd place``), against known geometry: USD's own projection (Gf.Camera), analytic planes
seen through a pinhole written by the test, and ray–plane intersections computed here."""

from __future__ import annotations

import contextlib
import io
import json
import os
import subprocess
import sys

import numpy as np
import OpenImageIO as oiio
import pytest
from pxr import Gf, Sdf, Usd, UsdGeom
from shotkit import make_shot

import qcusd  # noqa: F401
from qcusd import schema as qc
from qcusd.authoring.intrinsics import Intrinsics, read_intrinsics
from qcusd.authoring.plane_fit import fit_plane, plane_frame, plane_through
from qcusd.cli import main
from qcusd.exceptions import AuthoringError
from qcusd.shot import open_shot

W, H = 64, 48
FX, CX, CY = 60.0, 35.25, 22.5
EYE = np.array([0.0, -30.0, 24.0])


# ------------------------------------------------------------------------------------------
# the test's own pinhole (independent of qcusd's camera code)
# ------------------------------------------------------------------------------------------

def look_at(eye, target=(0.0, 0.0, 0.0), up=(0.0, 0.0, 1.0)) -> np.ndarray:
    f = np.asarray(target, float) - eye
    f /= np.linalg.norm(f)
    r = np.cross(f, up)
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = r, u, -f, eye
    return m


CAM = look_at(EYE)


def ray(px, py):
    """Unnormalised world direction through plate position (px, py): camera-space z = −1."""
    d = np.stack([(np.asarray(px) - CX) / FX, -(np.asarray(py) - CY) / FX, -np.ones_like(np.asarray(px, float))], -1)
    return d @ CAM[:3, :3].T


def project(p):
    q = (np.asarray(p, float) - EYE) @ CAM[:3, :3]
    return np.array([q[0] / -q[2] * FX + CX, -q[1] / -q[2] * FX + CY])


def perspective_shot(folder) -> str:
    """shotkit's shot (Z-up, ground plane z = 0, a cube standing at the origin) seen by the pinhole
    above: the camera written by ``qcusd camera``, then placed by the test."""
    shot = make_shot(str(folder))
    with contextlib.redirect_stdout(io.StringIO()):
        assert main(["camera", shot, "--fx", str(FX), "--cx", str(CX), "--cy", str(CY)]) == 0
    stage = Usd.Stage.Open(shot)
    cam = UsdGeom.Camera(stage.GetPrimAtPath("/Shot/Camera"))
    cam.AddTransformOp().Set(Gf.Matrix4d(CAM.T.tolist()))
    ground = UsdGeom.Plane(stage.GetPrimAtPath("/Shot/Proxies/Ground"))
    ground.CreateWidthAttr(400.0)  # to the horizon and beyond the frame
    ground.CreateLengthAttr(400.0)
    stage.GetRootLayer().Save()
    return shot


# ------------------------------------------------------------------------------------------
# intrinsics files
# ------------------------------------------------------------------------------------------

def test_opencv_yaml_shifts_integer_pixel_centres(tmp_path):
    p = tmp_path / "calib.yaml"
    p.write_text("%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ncamera_matrix: !!opencv-matrix\n"
                 "   rows: 3\n   cols: 3\n   dt: d\n   data: [ 500., 0., 319.5, 0., 501., 239.5, 0., 0., 1. ]\n"
                 "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n"
                 "   data: [ 0.1, -0.2, 0., 0., 0. ]\n")
    k = read_intrinsics(str(p))
    assert (k.fx, k.fy, k.cx, k.cy, k.width, k.height) == (500.0, 501.0, 320.0, 240.0, 640, 480)
    assert k.distortion == (0.1, -0.2, 0.0, 0.0, 0.0)
    assert read_intrinsics(str(p), pixel_centres="half").cx == 319.5


def test_ros_json_colmap_and_flat_files(tmp_path):
    ros = tmp_path / "camera_info.yaml"
    ros.write_text("width: 1280\nheight: 720\nK: [900, 0, 639.5, 0, 900, 359.5, 0, 0, 1]\nD: [0, 0, 0, 0, 0]\n")
    assert read_intrinsics(str(ros)).cx == 640.0
    js = tmp_path / "k.json"
    js.write_text(json.dumps({"K": [[700, 0, 100], [0, 700, 80], [0, 0, 1]], "width": 200, "height": 160}))
    assert (read_intrinsics(str(js)).cx, read_intrinsics(str(js)).cy) == (100.5, 80.5)
    colmap = tmp_path / "cameras.txt"
    colmap.write_text("# Camera list\n1 SIMPLE_RADIAL 3072 2304 2559.81 1536 1152 -0.0204\n")
    k = read_intrinsics(str(colmap))
    assert (k.fx, k.fy, k.cx, k.cy, k.width, k.distortion) == (2559.81, 2559.81, 1536.0, 1152.0, 3072, (-0.0204,))
    flat = tmp_path / "camera_intrinsics.yaml"
    flat.write_text("camera_name: 'D435'\nxres: 1280  # w\nyres: 720\nfx: 921\nfy: 921\ncx: 642\ncy: 359\n")
    k = read_intrinsics(str(flat))
    assert (k.fx, k.cx, k.cy, k.width, k.height) == (921.0, 642.0, 359.0, 1280, 720)


@pytest.mark.parametrize("text, expected", [
    ("K: [500, 1, 320, 0, 500, 240, 0, 0, 1]\n", "no skew"),
    ("K: [500, 0, 320]\n", "9 numbers"),
    ("fx: 500\n", "no cx, cy"),
    ("fx: -5\ncx: 1\ncy: 1\n", "focal lengths > 0"),
    ("1 PINHOLE 640 480 500 500 320\n", "expected 4"),
    ("[1, 2]\n", "expected a mapping"),
])
def test_bad_intrinsics_name_the_file_and_what_was_expected(tmp_path, text, expected):
    p = tmp_path / ("cameras.txt" if "PINHOLE" in text else "bad.yaml")
    p.write_text(text)
    with pytest.raises(AuthoringError, match=expected) as e:
        read_intrinsics(str(p))
    assert str(p) in str(e.value) and "\n" not in str(e.value)


def test_scaling_and_square_pixels():
    k = Intrinsics(1000.0, 1000.0, 960.0, 540.0, 1920, 1080).at_size(960, 540)
    assert (k.fx, k.cx, k.cy) == (500.0, 480.0, 270.0)
    with pytest.raises(AuthoringError, match="same aspect"):
        Intrinsics(1000.0, 1000.0, 960.0, 540.0, 1920, 1080).at_size(640, 480)
    assert Intrinsics(1000.0, 1004.0, 1.0, 1.0).square() == (1002.0, pytest.approx(0.004 / 1.004))
    with pytest.raises(AuthoringError, match="square pixels"):
        Intrinsics(1000.0, 1100.0, 1.0, 1.0).square()


# ------------------------------------------------------------------------------------------
# qcusd camera
# ------------------------------------------------------------------------------------------

def test_camera_matches_usd_projection_of_known_points(tmp_path, capsys):
    shot = make_shot(str(tmp_path))
    assert main(["camera", shot, "--fx", "60", "--fy", "60.2", "--cx", "35.25", "--cy", "22.5", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["written"] and report["camera"] == "/Shot/Camera"
    stage = Usd.Stage.Open(shot)
    assert qc.Plate(stage.GetPrimAtPath("/Shot/Plate")).GetCameraRel().GetTargets() == [Sdf.Path("/Shot/Camera")]
    gf = UsdGeom.Camera(stage.GetPrimAtPath("/Shot/Camera")).GetCamera(Usd.TimeCode.Default())
    proj = gf.frustum.ComputeProjectionMatrix()
    f = 60.1  # the one focal length of square pixels
    for p in [(0.0, 0.0, -5.0), (1.0, -0.5, -3.0), (-2.0, 1.5, -7.5)]:
        ndc = proj.Transform(Gf.Vec3d(*p))
        got = ((ndc[0] + 1) / 2 * W, (1 - ndc[1]) / 2 * H)
        want = (p[0] / -p[2] * f + 35.25, -p[1] / -p[2] * f + 22.5)
        assert np.allclose(got, want, atol=2e-4), (p, got, want)
    cam = open_shot(shot).camera  # and qcusd's reader sees the same pinhole
    assert cam.projection == "perspective"
    assert np.allclose([cam.fx, cam.fy, cam.cx, cam.cy], [f, f, 35.25, 22.5], atol=1e-4)


def test_camera_from_a_file_keeps_the_transform_and_scales_to_the_plate(tmp_path, capsys):
    shot = perspective_shot(tmp_path)
    calib = tmp_path / "cameras.txt"
    calib.write_text(f"1 PINHOLE {2 * W} {2 * H} {2 * FX} {2 * FX} {2 * CX} {2 * CY}\n")  # calibrated at 2x
    assert main(["camera", shot, "--intrinsics", str(calib)]) == 0
    cam = open_shot(shot).camera
    assert np.allclose([cam.fx, cam.cx, cam.cy], [FX, CX, CY], atol=1e-4)
    assert np.allclose(cam.cam_to_world, CAM, atol=1e-6)  # the transform the test set is kept
    assert "reprojects" in capsys.readouterr().out


def test_camera_bad_input_exits_2_and_writes_nothing(tmp_path, capsys):
    shot = make_shot(str(tmp_path))
    before = open(shot, "rb").read()
    for argv, expected in ((["--fx", "60"], "--cx, --cy: missing"),
                           (["--fx", "60", "--fy", "80", "--cx", "1", "--cy", "1"], "square pixels"),
                           (["--fx", "60", "--cx", "1", "--cy", "1", "--camera", "/Shot/Plate"], "expected a UsdGeom Camera"),
                           (["--intrinsics", str(tmp_path / "none.yaml")], "cannot read")):
        assert main(["camera", shot, *argv]) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith("qcusd: error:") and expected in err and "\n" not in err, err
    assert open(shot, "rb").read() == before


def test_camera_dry_run_writes_nothing(tmp_path, capsys):
    shot = make_shot(str(tmp_path))
    before = open(shot, "rb").read()
    assert main(["camera", shot, "--fx", "60", "--cx", "32", "--cy", "24", "--dry-run"]) == 0
    assert "dry run" in capsys.readouterr().out and open(shot, "rb").read() == before


# ------------------------------------------------------------------------------------------
# plane fits
# ------------------------------------------------------------------------------------------

def _angle(a, b):
    return np.degrees(np.arccos(np.clip(abs(np.dot(a, b)) / np.linalg.norm(a) / np.linalg.norm(b), -1, 1)))


def test_robust_fit_ignores_objects_on_the_table():
    rng = np.random.default_rng(3)
    n = np.array([0.1, 0.95, 0.2])
    n /= np.linalg.norm(n)
    u = np.cross(n, [1.0, 0, 0])
    u /= np.linalg.norm(u)
    v = np.cross(n, u)
    ab = rng.uniform(-1, 1, (4000, 2))
    table = ab[:, :1] * u + ab[:, 1:] * v - 0.5 * n + rng.normal(0, 0.002, (4000, 1)) * n  # n·p + 0.5 = 0
    # boxes on one side of the table (which tilts a least-squares plane), 2-30 cm tall
    boxes = (0.7 + 0.2 * ab[:1500, :1]) * u + (0.7 + 0.2 * ab[:1500, 1:]) * v - 0.5 * n \
        + rng.uniform(0.02, 0.3, (1500, 1)) * n
    fit = fit_plane(np.vstack([table, boxes]), threshold=0.01, seed=1, toward=np.zeros(3))
    assert _angle(fit.normal, n) < 0.1
    assert fit.normal @ n > 0 and abs(fit.offset - 0.5) < 0.001  # oriented toward the origin
    assert 0.0017 < fit.inlier_rms < 0.0023 and fit.sigma < 0.005 and fit.inlier_fraction == pytest.approx(4000 / 5500, abs=0.01)
    assert np.linalg.norm(fit.centroid - (-0.5 * n)) < 0.05
    plain = np.linalg.svd(np.vstack([table, boxes]) - np.vstack([table, boxes]).mean(0))[2][-1]
    assert _angle(plain, n) > 1.0  # least squares would be pulled off (the test would catch that)
    again = fit_plane(np.vstack([table, boxes]), threshold=0.01, seed=1, toward=np.zeros(3))
    assert np.array_equal(again.normal, fit.normal)  # deterministic


def test_plane_through_three_points_and_degenerate_input():
    fit = plane_through([[0, 0, 1.0], [1, 0, 1], [0, 1, 1]], toward=[0, 0, 5])
    assert np.allclose(fit.normal, [0, 0, 1]) and fit.offset == pytest.approx(-1.0)
    with pytest.raises(AuthoringError, match="collinear"):
        plane_through([[0, 0, 0], [1, 1, 1], [2, 2, 2]])
    with pytest.raises(AuthoringError, match="at least 3"):
        fit_plane([[0, 0, 0], [np.nan, 0, 0]], threshold=0.1)
    with pytest.raises(AuthoringError, match="collinear"):
        fit_plane([[i, i, i] for i in range(10)], threshold=0.1)


def test_plane_frame_is_right_handed_and_follows_the_camera_right():
    x, y, z = plane_frame([0, 0, 2.0], [1, 0, 0.5])
    assert np.allclose(np.column_stack([x, y, z]) @ np.column_stack([x, y, z]).T, np.eye(3))
    assert np.allclose(np.cross(x, y), z) and np.allclose(y, [0, 0, 1]) and np.allclose(x, [1, 0, 0])
    x90, _, _ = plane_frame([0, 0, 1.0], [1, 0, 0], 90.0)
    assert np.allclose(x90, -z)  # counter-clockwise seen from above: +X turns to −Z of yaw 0


# ------------------------------------------------------------------------------------------
# qcusd proxy plane
# ------------------------------------------------------------------------------------------

def add_depth_map(shot: str, folder, *, noise=0.0, box=True):
    """A QcMock3D depth map of the ground z = 0 seen by the test's pinhole, with a box standing on
    it (pixels 10..25 x 8..20 at 2 units above the ground) and Gaussian noise (world units)."""
    px, py = np.meshgrid(np.arange(W) + 0.5, np.arange(H) + 0.5)
    d = ray(px, py)
    t = -EYE[2] / d[..., 2]  # camera-space z = −1 per unit t: t is the view depth
    if box:
        t[8:20, 10:25] = (2.0 - EYE[2]) / d[8:20, 10:25, 2]
    t = t + np.random.default_rng(5).normal(0, noise, t.shape)
    spec = oiio.ImageSpec(W, H, 1, oiio.FLOAT)
    spec.channelnames = ("Z",)
    out = oiio.ImageOutput.create(str(folder / "depth.exr"))
    out.open(str(folder / "depth.exr"), spec)
    out.write_image(t.astype(np.float32)[:, :, None])  # (H, W, 1): a 2-D array is taken as (W, H) here
    out.close()
    stage = Usd.Stage.Open(shot)
    m = qc.Mock3D.Define(stage, "/Shot/Proxies/Depth")
    m.CreateMapTypeAttr(qc.MAP_TYPE_DEPTH)
    m.CreateMapAttr(Sdf.AssetPath("./depth.exr"))
    qc.ProxyAPI.Apply(m.GetPrim()).CreateLayerAttr(1)
    stage.GetRootLayer().Save()


def _plane_of(shot, path):
    stage = Usd.Stage.Open(shot)
    prim = stage.GetPrimAtPath(path)
    m = np.array(UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(Usd.TimeCode.Default())).T
    assert UsdGeom.Plane(prim).GetAxisAttr().Get() == "Y" and "QcProxyAPI" in prim.GetAppliedSchemas()
    return m[:3, 1] / np.linalg.norm(m[:3, 1]), m[:3, 3]


def test_proxy_plane_recovers_the_ground_from_noisy_depth(tmp_path, capsys):
    shot = perspective_shot(tmp_path)
    add_depth_map(shot, tmp_path, noise=0.02)
    assert main(["proxy", "plane", shot, "--name", "Fitted", "--threshold", "0.1", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["prim"] == "/Shot/Proxies/Fitted" and report["written"]
    assert report["fit"]["inlier_fraction"] < 0.97  # the box's pixels are outliers
    normal, origin = _plane_of(shot, "/Shot/Proxies/Fitted")
    assert _angle(normal, [0, 0, 1]) < 0.5 and normal[2] > 0  # up, toward the camera
    assert abs(origin[2]) < 0.01 and report["fit"]["camera_height"] == pytest.approx(EYE[2], abs=0.01)
    assert open_shot(shot).proxies  # still a valid shot


def test_proxy_plane_through_three_clicks_is_exact(tmp_path, capsys):
    shot = perspective_shot(tmp_path)
    add_depth_map(shot, tmp_path)
    assert main(["proxy", "plane", shot, "--name", "/Shot/Proxies/Clicked", "--points", "5,40", "60,44",
                 "40,30"]) == 0
    normal, origin = _plane_of(shot, "/Shot/Proxies/Clicked")
    assert _angle(normal, [0, 0, 1]) < 1e-3 and abs(origin[2]) < 1e-4


def test_proxy_plane_region_and_errors(tmp_path, capsys):
    shot = perspective_shot(tmp_path)
    before = open(shot, "rb").read()
    assert main(["proxy", "plane", shot, "--name", "P"]) == 2
    assert "no QcMock3D depth map" in capsys.readouterr().err
    add_depth_map(shot, tmp_path)
    before = open(shot, "rb").read()
    for argv, expected in ((["--region", "10,8,25,20", "--name", "Top"], None),
                           (["--region", "0,0,99,10", "--name", "P"], "--region 0,0,99,10"),
                           (["--points", "1,1", "2,2", "300,1", "--name", "P"], "outside the 64x48 plate"),
                           (["--from", "/Shot/Nope", "--name", "P"], "not a proxy of the shot"),
                           (["--name", "/Shot/Plate"], "expected a UsdGeom Plane")):
        rc = main(["proxy", "plane", shot, "--dry-run", *argv])
        if expected is None:  # the box top alone: a plane 2 units up
            assert rc == 0 and "camera 22 units above" in capsys.readouterr().out
            continue
        err = capsys.readouterr().err.strip()
        assert rc == 2 and expected in err and err.startswith("qcusd: error:") and "\n" not in err, err
    assert open(shot, "rb").read() == before


# ------------------------------------------------------------------------------------------
# qcusd place
# ------------------------------------------------------------------------------------------

def _object_world(shot, path="/Shot/CG/Object"):
    stage = Usd.Stage.Open(shot)
    return np.array(UsdGeom.Xformable(stage.GetPrimAtPath(path)).ComputeLocalToWorldTransform(
        Usd.TimeCode.Default())).T


def test_place_stands_the_object_on_the_clicked_ground_pixel(tmp_path, capsys):
    shot = perspective_shot(tmp_path)
    assert main(["place", shot, "/Shot/CG/Object", "--at", "40.5,30.25", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    m = _object_world(shot)
    # the cube's bottom centre (object space (0, 0, 0): cube 8 centred at z = 4) at the ray's ground hit
    d = ray(40.5, 30.25)
    hit = EYE + d * (-EYE[2] / d[2])
    assert np.allclose(m[:3, 3], hit, atol=1e-6) and np.allclose(project(m[:3, 3]), [40.5, 30.25], atol=1e-6)
    assert np.allclose(m[:3, 2], [0, 0, 1], atol=1e-9)  # Z-up stage: the object's up is the ground normal
    assert np.allclose(m[:3, :3].T @ m[:3, :3], np.eye(3), atol=1e-9)  # scale kept (1)
    cam_right = CAM[:3, 0] - CAM[:3, 0] @ [0, 0, 1] * np.array([0, 0, 1.0])
    assert _angle(m[:3, 0], cam_right) < 1e-6  # yaw 0: X along the camera's right
    assert report["on"] == "/Shot/Proxies/Ground" and abs(report["lowest_corner_height"]) < 1e-6
    assert report["top_height"] == pytest.approx(8.0)


def test_place_yaw_scale_and_origin_anchor(tmp_path):
    shot = perspective_shot(tmp_path)
    stage = Usd.Stage.Open(shot)  # lift the cube's geometry: its origin is now 4 below its bottom
    UsdGeom.Xformable(stage.GetPrimAtPath("/Shot/CG/Object/Cube")).AddTranslateOp().Set(Gf.Vec3d(0, 0, 4))
    stage.GetRootLayer().Save()
    assert main(["place", shot, "/Shot/CG/Object", "--at", "30,28", "--yaw", "90", "--scale", "0.5"]) == 0
    m = _object_world(shot)
    d = ray(30, 28)
    hit = EYE + d * (-EYE[2] / d[2])
    assert np.allclose(m[:3, :3] @ [0, 0, 4] + m[:3, 3], hit, atol=1e-6)  # the bottom centre, scaled
    assert np.allclose(np.linalg.norm(m[:3, :3], axis=0), 0.5)
    assert main(["place", shot, "/Shot/CG/Object", "--at", "30,28", "--anchor", "origin"]) == 0
    m2 = _object_world(shot)
    assert np.allclose(m2[:3, 3], hit, atol=1e-6) and np.allclose(np.linalg.norm(m2[:3, :3], axis=0), 0.5)
    yaw0 = np.cross(np.cross([0, 0, 1.0], CAM[:3, 0]), [0, 0, 1.0])  # right projected into the ground
    assert _angle(m2[:3, 0], yaw0) < 1e-6 and _angle(m[:3, 0], yaw0) == pytest.approx(90.0)


def test_place_on_a_depth_map_and_a_reference(tmp_path):
    shot = perspective_shot(tmp_path)
    add_depth_map(shot, tmp_path, noise=0.005, box=False)
    stage = Usd.Stage.Open(shot)  # an asset file to reference: a cube 2 units tall, origin at its bottom
    asset = Usd.Stage.CreateNew(str(tmp_path / "asset.usda"))
    root = UsdGeom.Xform.Define(asset, "/Asset")
    asset.SetDefaultPrim(root.GetPrim())
    UsdGeom.Cube.Define(asset, "/Asset/Box").AddTranslateOp().Set(Gf.Vec3d(0, 0, 1))
    asset.GetRootLayer().Save()
    del stage
    assert main(["place", shot, "/Shot/CG/Box", "--at", "20,30", "--on", "/Shot/Proxies/Depth",
                 "--reference", "./asset.usda"]) == 0
    m = _object_world(shot, "/Shot/CG/Box")
    d = ray(20, 30)
    hit = EYE + d * (-EYE[2] / d[2])
    assert np.linalg.norm(m[:3, 3] - hit) < 0.05 and _angle(m[:3, 2], [0, 0, 1]) < 1.0  # noisy depth: near
    assert Usd.Stage.Open(shot).GetPrimAtPath("/Shot/CG/Box").GetAppliedSchemas() == ["QcInsertAPI"]


def test_place_errors_exit_2_and_write_nothing(tmp_path, capsys):
    shot = perspective_shot(tmp_path)
    stage = Usd.Stage.Open(shot)  # a ground 40 units square: the frame's top rows see past it
    UsdGeom.Plane(stage.GetPrimAtPath("/Shot/Proxies/Ground")).CreateWidthAttr(40.0)
    UsdGeom.Plane(stage.GetPrimAtPath("/Shot/Proxies/Ground")).CreateLengthAttr(40.0)
    stage.GetRootLayer().Save()
    before = open(shot, "rb").read()
    for argv, expected in ((["/Shot/CG/Object", "--at", "70,10"], "outside the 64x48 plate"),
                           (["/Shot/CG/Object", "--at", "30,2"], "no proxy there"),
                           (["/Shot/CG/Nope", "--at", "30,30"], "no such prim"),
                           (["/Shot/CG/Object", "--at", "30,30", "--on", "/Shot/Plate"], "not a proxy"),
                           (["/Shot/CG/Object", "--at", "30,30", "--scale", "0"], "--scale 0"),
                           (["/Shot/CG/Object", "--at", "30;30"], "expected x,y")):
        assert main(["place", shot, *argv]) == 2, argv
        err = capsys.readouterr().err.strip()
        assert err.startswith("qcusd: error:") and expected in err and "\n" not in err, err
    assert main(["place", shot, "/Shot/CG/Object", "--at", "30,30", "--dry-run"]) == 0
    assert open(shot, "rb").read() == before


def test_commands_as_subprocesses(tmp_path):
    shot = perspective_shot(tmp_path)
    exe = os.path.join(os.path.dirname(sys.executable), "qcusd")
    ok = subprocess.run([exe, "place", shot, "/Shot/CG/Object", "--at", "40,30"], capture_output=True, text=True)
    assert ok.returncode == 0 and "stands on /Shot/Proxies/Ground" in ok.stdout
    bad = subprocess.run([exe, "camera", shot, "--fx", "nan", "--cx", "1", "--cy", "1"], capture_output=True, text=True)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "fx = nan" in bad.stderr
