"""EXR conventions (issue 14, part 2): the composite as unprefixed R, G, B, A in the first part,
depth.Z finite with the camera's far clip where no object is, worldToCamera/worldToNDC as
OpenEXR's M44f (checked against USD's own Gf.Frustum projection), framesPerSecond as a Rational,
software, the shot, and per-light channels named after the UsdLux lights — read back with
OpenImageIO."""

from __future__ import annotations

import json
import os
import types
from fractions import Fraction

import numpy as np
import OpenImageIO as oiio
import pytest

from qcusd.colour import OutputColour
from qcusd.output import in_working_space
from pxr import Gf, Usd, UsdGeom

from qcusd import aovs
from qcusd.camera_matrices import world_to_camera, world_to_ndc
from qcusd.exceptions import QcusdError
from qcusd.exr_channels import VarRequest, channel_names, source_problem
from qcusd.exr_header import FrameInfo, frame_rate, header_attributes, index_channels, time_code
from qcusd.imageio import read_exr
from qcusd.output import frame_layers, write_frame
from qcusd.usdgeom import plate_camera
from qcusd.values import AOVs, Camera, Receives

H, W = 6, 8


def _frame(n_lights=2, depth=None):
    from qcusd.pipeline import FrameResult

    rng = np.random.default_rng(3)
    r = lambda *s: rng.random(s).astype(np.float32)  # noqa: E731
    if depth is None:
        depth = np.full((H, W), np.inf, np.float32)
        depth[2:4, 3:6] = 5.0
    a = AOVs(shadow=r(n_lights, H, W), ao=r(H, W), obj_alpha=np.isfinite(depth).astype(np.float32),
             obj_depth=depth, obj_material=np.zeros((H, W), np.int32), objlight=r(n_lights, H, W),
             objlight_a=r(H, W), fresnel=r(H, W), thickness=r(H, W))
    gb = types.SimpleNamespace(receives=np.zeros((H, W), np.int32), thickness=r(H, W), position=r(H, W, 3),
                               normal=r(H, W, 3))
    comp = r(H, W, 4)
    comp[..., 3] = 1.0  # the composite is opaque: the plate is under everything
    return FrameResult(7.0, r(H, W, 3), a, comp, r(H, W, 4), {}, False), gb


def _perspective_camera(width=W, height=H):
    stage = Usd.Stage.CreateInMemory()
    cam = UsdGeom.Camera.Define(stage, "/Cam")
    cam.CreateFocalLengthAttr(35.0)
    cam.CreateHorizontalApertureAttr(36.0)
    cam.CreateVerticalApertureAttr(36.0 * height / width)
    cam.CreateHorizontalApertureOffsetAttr(1.5)
    cam.CreateVerticalApertureOffsetAttr(-0.75)
    cam.CreateClippingRangeAttr(Gf.Vec2f(0.1, 500.0))
    xf = UsdGeom.XformCommonAPI(cam.GetPrim())
    xf.SetTranslate(Gf.Vec3d(1.0, 2.0, 10.0))
    xf.SetRotate(Gf.Vec3f(-10.0, 25.0, 5.0))
    # the Gf.Camera (USD's own projection) outlives the in-memory stage
    return cam.GetCamera(Usd.TimeCode.Default()), plate_camera(cam.GetPrim(), width, height, Usd.TimeCode.Default())


def _row_project(m: np.ndarray, p) -> np.ndarray:
    h = np.append(np.asarray(p, np.float64), 1.0) @ np.asarray(m, np.float64)
    return h[:3] / h[3]


# ---------------------------------------------------------------------------------------------
# Light channel names
# ---------------------------------------------------------------------------------------------

def test_light_channel_names_follow_the_prims_sanitised_and_unique():
    names = aovs.light_channel_names(["/Shot/Lights/Sun", "/A/Key light", "/B/Sun", "/C/L0", "/D/a", "/E/Lamp-2",
                                      "/F/3rd"])
    assert names == ["Sun", "Key_light", "Sun_2", "L0_2", "a_2", "Lamp_2", "_3rd"]
    # a light named like its own index keeps it; order is the lights' order
    assert aovs.light_channel_names(["/L/L0", "/L/Fill"]) == ["L0", "Fill"]
    assert aovs.light_channel_names([]) == []


def test_default_channel_names():
    result, gb = _frame()
    keys = list(frame_layers(result, gb))
    assert {"R", "G", "B", "A", "depth.Z", "obj.R", "shadow.L0", "objlight.L1", "objlight.a"} <= set(keys)
    assert "comp.R" not in keys and "obj.Z" not in keys
    names = channel_names(keys, None, ("Sun", "Lamp"))
    assert names["shadow.Sun"] == "shadow.L0" and names["objlight.Lamp"] == "objlight.L1"
    assert names["R"] == "R" and names["depth.Z"] == "depth.Z" and names["objlight.a"] == "objlight.a"


def test_render_vars_select_and_name_channels():
    result, gb = _frame()
    keys = list(frame_layers(result, gb))
    lights = ("Sun", "Lamp")
    # the RenderVar's name names what it writes; comp and obj.Z are aliases of rgba and depth.Z
    got = channel_names(keys, (VarRequest("obj.Z", "zdepth"), VarRequest("comp", "beauty"),
                               VarRequest("shadow.L1", "key.vis"), VarRequest("shadow.Sun")), lights)
    assert got == {"zdepth.Z": "depth.Z", "beauty.R": "R", "beauty.G": "G", "beauty.B": "B", "beauty.A": "A",
                   "key.vis": "shadow.L1", "shadow.Sun": "shadow.L0"}
    # "comp" (the old name) and a name equal to the sourceName select without renaming
    got = channel_names(keys, (VarRequest("comp"), VarRequest("depth", "depth"), VarRequest("obj.Z", "comp")),
                        lights)
    assert list(got) == ["R", "G", "B", "A", "depth.Z"]
    # a layer renamed to rgba is written bare
    assert list(channel_names(keys, (VarRequest("obj", "rgba"),), lights)) == ["R", "G", "B", "A"]
    with pytest.raises(QcusdError, match="writes R, which another RenderVar"):
        channel_names(keys, (VarRequest("comp"), VarRequest("obj", "rgba", "/Render/Vars/Obj")), lights)
    with pytest.raises(QcusdError, match="names one channel"):
        channel_names(keys, (VarRequest("obj", "o.x"),), lights)
    with pytest.raises(QcusdError, match="not a valid channel name"):
        channel_names(keys, (VarRequest("ao", "my ao"),), lights)


@pytest.mark.parametrize("source,ok", [("comp", True), ("rgba", True), ("obj.Z", True), ("depth.Z", True),
                                       ("shadow.Sun", True), ("shadow.L1", True), ("shadow.L2", False),
                                       ("shadow.Moon", False), ("beauty", False), ("comp.Z", False)])
def test_source_problem(source, ok):
    assert (source_problem(source, ("Sun", "Lamp")) is None) == ok


# ---------------------------------------------------------------------------------------------
# Camera matrices against USD's own projection
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("point", [(0.5, 1.0, -3.0), (-2.0, 0.0, -20.0), (3.0, 4.0, 2.0)])
def test_world_to_ndc_maps_a_world_point_to_its_pixel(point):
    usd_cam, camera = _perspective_camera(640, 360)
    m = world_to_ndc(camera)
    assert m.dtype == np.float32 and m.shape == (4, 4)
    ndc = _row_project(m, point)
    # USD's truth: Gf.Frustum's view and projection matrices (row vectors) give clip space
    # x, y ∈ [−1, 1] with y up; OpenEXR's NDC is [0, 1] with y down
    frustum = usd_cam.frustum
    clip = (frustum.ComputeViewMatrix() * frustum.ComputeProjectionMatrix()).Transform(Gf.Vec3d(*point))
    np.testing.assert_allclose(ndc[:2], [(clip[0] + 1) / 2, (1 - clip[1]) / 2], rtol=1e-5, atol=1e-6)
    # and the renderer's own projection (pixel units)
    px, py, depth = camera.project(np.array([point]))
    np.testing.assert_allclose(ndc[:2] * [640, 360], [px[0], py[0]], rtol=1e-5, atol=1e-4)
    # the z coordinate: 0 at the near, 1 at the far clip
    near = _row_project(m, camera.position + camera.forward * camera.near)
    far = _row_project(m, camera.position + camera.forward * camera.far)
    assert near[2] == pytest.approx(0.0, abs=1e-5) and far[2] == pytest.approx(1.0, abs=1e-4)


def test_world_to_ndc_orthographic_and_world_to_camera():
    cam = Camera.default(W, H)
    m = world_to_ndc(cam)
    # the book's camera: 1 unit = 1 pixel, the image centre at the origin, y up
    np.testing.assert_allclose(_row_project(m, (0.0, 0.0, 0.0))[:2], [0.5, 0.5])
    np.testing.assert_allclose(_row_project(m, (-W / 2, H / 2, 3.0))[:2], [0.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(_row_project(m, (1.0, -1.0, 0.0))[:2] * [W, H], [W / 2 + 1, H / 2 + 1])
    usd_cam, camera = _perspective_camera()
    w2c = world_to_camera(camera)
    gf = usd_cam.frustum.ComputeViewMatrix()
    np.testing.assert_allclose(w2c, np.array(gf), atol=1e-5)


# ---------------------------------------------------------------------------------------------
# Header values
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("fps,expected", [(24.0, Fraction(24)), (25.0, Fraction(25)),
                                          (23.976, Fraction(24000, 1001)), (29.97, Fraction(30000, 1001)),
                                          (24000 / 1001, Fraction(24000, 1001)), (12.5, Fraction(25, 2)),
                                          # no Rational holds these (a fuzzed stage's framesPerSecond)
                                          (1e300, None), (float("inf"), None), (float("nan"), None), (0.0, None),
                                          (-24.0, None), (1e-300, None)])
def test_frame_rate(fps, expected):
    assert frame_rate(fps) == expected


@pytest.mark.parametrize("time,fps,expected", [(0.0, 24.0, (0, 0, 0, 0)), (23.0, 24.0, (0, 0, 0, 23)),
                                                (24.0, 24.0, (0, 0, 1, 0)), (86400 * 25 + 3601 * 25 + 7, 25.0, (1, 0, 1, 7)),
                                                (48.0, 23.976, (0, 0, 2, 0)), (1.5, 24.0, None), (-1.0, 24.0, None),
                                                (10.0, 60.0, None), (1.0, float("inf"), None),
                                                (float("nan"), 24.0, None)])
def test_time_code(time, fps, expected):
    assert time_code(time, fps) == expected


def test_header_attributes_without_camera_or_lights():
    h = header_attributes(FrameInfo(3.0))
    assert h == {"qcusd:time": 3.0}
    assert header_attributes(FrameInfo(3.0, fps=1e300)) == {"qcusd:time": 3.0}


def test_index_channels_renames_light_channels_back():
    chans = {"shadow.Sun": 1, "objlight.Sun": 2, "objlight.a": 3, "R": 4, "ao.A": 5}
    header = {aovs.LIGHTS_ATTRIBUTE: json.dumps({"L0": "Sun"})}
    assert index_channels(chans, header) == {"shadow.L0": 1, "objlight.L0": 2, "objlight.a": 3, "R": 4, "ao.A": 5}
    assert index_channels(chans, {}) is chans
    assert index_channels(chans, {aovs.LIGHTS_ATTRIBUTE: "not json"}) is chans
    # an EXR of an earlier version: comp.* is the composite, obj.Z the depth
    old = {"comp.R": 1, "comp.A": 2, "obj.Z": 3, "obj.R": 4, "shadow.L0": 5}
    assert index_channels(old, {}) == {"R": 1, "A": 2, "depth.Z": 3, "obj.R": 4, "shadow.L0": 5}


# ---------------------------------------------------------------------------------------------
# Everything read back with OpenImageIO
# ---------------------------------------------------------------------------------------------

def _oiio_read(path):
    inp = oiio.ImageInput.open(path)
    assert inp is not None, oiio.geterror()
    parts = []
    try:
        i = 0
        while inp.seek_subimage(i, 0):
            spec = inp.spec()
            pixels = inp.read_image(i, 0, 0, spec.nchannels, oiio.FLOAT)
            parts.append((spec.getattribute("name"), list(spec.channelnames), spec, pixels))
            i += 1
    finally:
        inp.close()
    return parts


@pytest.mark.parametrize("compression", ["dwaa", "zip"])
def test_exr_read_back_with_openimageio(tmp_path, compression):
    _, camera = _perspective_camera()
    result, gb = _frame()
    info = FrameInfo(7.0, camera, 23.976, "/shots/a/shot.usda", ("Sun", "Lamp"), "qcusd 9.9")
    exr = write_frame(result, gb, str(tmp_path), "f", compression=compression, preview=False, info=info)[0]
    parts = _oiio_read(exr)
    name0, chans0, spec0, px0 = parts[0]
    # the composite is the first part's unprefixed R, G, B, A (Nuke's rgba)
    assert {"R", "G", "B", "A"} <= set(chans0)
    comp = np.stack([px0[..., chans0.index(c)] for c in "RGBA"], -1)
    # in the EXR's scene-linear working space (qcusd.colour), like every colour layer
    linear = in_working_space(result, OutputColour.from_options().working_space).comp
    np.testing.assert_allclose(comp, linear, rtol=2e-3, atol=2e-3 if compression == "dwaa" else 1e-3)  # half floats
    every = {c: (px[..., cs.index(c)], spec) for _, cs, spec, px in parts for c in cs}
    assert not any(c.startswith("comp.") for c in every) and "obj.Z" not in every
    assert {"shadow.Sun", "shadow.Lamp", "objlight.Sun", "objlight.Lamp", "objlight.a"} <= set(every)
    np.testing.assert_allclose(every["shadow.Lamp"][0], result.aovs.shadow[1], atol=1e-3)
    # depth: finite everywhere, the camera's far clip where no object is, float32
    depth, dspec = every["depth.Z"]
    assert np.all(np.isfinite(depth))
    covered = result.aovs.obj_alpha > 0
    np.testing.assert_array_equal(depth[covered], 5.0)
    np.testing.assert_array_equal(depth[~covered], np.float32(500.0))
    assert dspec.channelformat(dspec.channelnames.index("depth.Z")) == oiio.TypeDesc("float")
    # header attributes (on every part)
    for _, _, spec, _ in parts:
        w2c = np.array(spec.getattribute("worldToCamera"), np.float64).reshape(4, 4)
        np.testing.assert_allclose(w2c, world_to_camera(camera), rtol=1e-6)
        w2ndc = np.array(spec.getattribute("worldToNDC"), np.float64).reshape(4, 4)
        np.testing.assert_allclose(w2ndc, world_to_ndc(camera), rtol=1e-6)
        types_ = {a.name: str(a.type) for a in spec.extra_attribs}
        assert types_["worldToNDC"] == types_["worldToCamera"] == "matrix"
        assert tuple(spec.getattribute("framesPerSecond")) == (24000, 1001)
        assert types_["framesPerSecond"] == "rational"
        assert spec.getattribute("software") == "qcusd 9.9"
        # SMPTE time code of frame 7 at 24 (nominal) frames a second: 00:00:00:07, OIIO's packed BCD
        assert types_["smpte:TimeCode"] == "timecode" and spec.getattribute("smpte:TimeCode")[0] == 0x07
        assert spec.getattribute("qcusd:shot") == "/shots/a/shot.usda"
        assert spec.getattribute("qcusd:time") == 7.0
        assert json.loads(spec.getattribute(aovs.LIGHTS_ATTRIBUTE)) == {"L0": "Sun", "L1": "Lamp"}
    # qcusd's own reader maps the light channels back to their indices, and qcusd eval finds them
    chans, header = read_exr(exr)
    assert "shadow.L1" in index_channels(chans, header)
    from qcusd.evaluate import _load_rgb, geometry_from_exr

    geometry = geometry_from_exr(exr)
    assert geometry.shadow.shape == (2, H, W)
    np.testing.assert_allclose(geometry.shadow[1], result.aovs.shadow[1], atol=1e-3)
    np.testing.assert_allclose(_load_rgb(exr), result.comp[..., :3], atol=2e-3)


def test_far_value_without_a_finite_far_clip(tmp_path):
    result, gb = _frame()
    cam = Camera(W, H, "perspective", np.eye(4), 10.0, 10.0, W / 2, H / 2, 0.1, float("inf"))
    exr = write_frame(result, gb, str(tmp_path), "f", compression="zip", preview=False,
                      info=FrameInfo(1.0, cam))[0]
    depth = read_exr(exr)[0]["depth.Z"]
    assert np.all(np.isfinite(depth)) and depth.max() == np.float32(aovs.FAR_DEFAULT)
