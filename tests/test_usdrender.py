"""UsdRender honoured (issue 14, part 3): what qcusd cannot honour is a `check` problem naming the
attribute and what is supported; Settings.camera stands in for an unset qc:camera; a
time-sampled productName is read at each frame's time; RenderVars name their channels; every
product of ``products`` is written."""

from __future__ import annotations

import io

import numpy as np
import pytest
from pxr import Gf, Sdf, UsdGeom, UsdRender
from shotkit import edit, make_shot

from qcusd import schema as qc
from qcusd.check import run_check
from qcusd.cli import main
from qcusd.exr_header import index_channels
from qcusd.imageio import read_exr
from qcusd.shot import read_shot


def _product(stage, name, vars_=(), product_name=None):
    product = UsdRender.Product.Define(stage, f"/Render/Products/{name}")
    if product_name is not None:
        product.CreateProductNameAttr(product_name)
    for var_name, source in vars_:
        var = UsdRender.Var.Define(stage, f"/Render/Vars/{var_name}")
        var.CreateSourceNameAttr(source)
        product.CreateOrderedVarsRel().AddTarget(var.GetPath())
    settings = UsdRender.Settings(stage.GetPrimAtPath("/Render/Settings"))
    settings.CreateProductsRel().AddTarget(product.GetPath())
    return product


def _camera(stage, path="/Shot/Cam", z=40.0):
    cam = UsdGeom.Camera.Define(stage, path)
    cam.CreateProjectionAttr(UsdGeom.Tokens.perspective)
    cam.CreateFocalLengthAttr(30.0)
    cam.CreateHorizontalApertureAttr(36.0)
    UsdGeom.XformCommonAPI(cam.GetPrim()).SetTranslate(Gf.Vec3d(0, 0, z))
    return cam


def _check(path, capsys):
    code = run_check(path, out=io.StringIO())
    return code, capsys.readouterr().err


def test_unsupported_settings_are_check_problems_naming_the_attribute(tmp_path, capsys):
    path = make_shot(str(tmp_path / "s"))
    stage = edit(path)
    product = _product(stage, "Deep", [("depth", "depth.Z")], "deep.exr")
    product.CreateProductTypeAttr("deepRaster")
    product.CreatePixelAspectRatioAttr(2.0)
    product.CreateResolutionAttr(Gf.Vec2i(1920, 1080))
    var = UsdRender.Var(stage.GetPrimAtPath("/Render/Vars/depth"))
    var.CreateSourceTypeAttr("lpe")
    var.CreateDataTypeAttr("int")
    settings = UsdRender.Settings(stage.GetPrimAtPath("/Render/Settings"))
    settings.CreateDataWindowNDCAttr(Gf.Vec4f(0, 0, 0.5, 1))
    stage.GetRootLayer().Save()
    code, err = _check(path, capsys)
    assert code == 2
    lines = err.splitlines()
    expected = {"</Render/Products/Deep>.productType: 'deepRaster' (expected one of raster",
                "</Render/Vars/depth>.sourceType: 'lpe' (expected one of raw",
                "</Render/Vars/depth>.dataType: 'int' (expected a floating-point type",
                "</Render/Products/Deep>.pixelAspectRatio: 2 (expected 1",
                "</Render/Settings>.dataWindowNDC: (0.0, 0.0, 0.5, 1.0) (expected (0, 0, 1, 1)",
                "</Render/Products/Deep>.resolution: 1920x1080 (expected the plate's 64x48"}
    for want in expected:
        assert any(want in line for line in lines), (want, lines)
    assert all(line.startswith("qcusd: error: ") for line in lines)
    # render refuses it too, with one line and nothing written
    out = tmp_path / "out"
    assert main(["render", path, "-o", str(out), "-q"]) == 2
    assert len(capsys.readouterr().err.splitlines()) == 1 and not out.exists()


def test_wrongly_typed_usdrender_attributes_are_problems_not_tracebacks(tmp_path, capsys):
    path = make_shot(str(tmp_path / "s"))
    stage = edit(path)
    _product(stage, "P", [("v", "ao")])
    layer = stage.GetRootLayer()  # authored in the layer: USD refuses to set a mistyped value

    def author(prim, name, type_name, value, time=None):
        spec = Sdf.AttributeSpec(layer.GetPrimAtPath(prim), name, type_name)
        if time is None:
            spec.default = value
        else:
            layer.SetTimeSample(spec.path, time, value)

    author("/Render/Products/P", "resolution", Sdf.ValueTypeNames.String, "big")
    author("/Render/Products/P", "pixelAspectRatio", Sdf.ValueTypeNames.String, "x")
    author("/Render/Products/P", "productName", Sdf.ValueTypeNames.Int, 5, 2.0)
    author("/Render/Vars/v", "driver:parameters:aov:name", Sdf.ValueTypeNames.Int, 7)
    author("/Render/Vars/v", "dataType", Sdf.ValueTypeNames.Float, 1.0)
    stage.GetRootLayer().Save()
    code, err = _check(path, capsys)
    assert code == 2
    for want in ("</Render/Products/P>.resolution: authored as string (expected int2)",
                 "</Render/Products/P>.pixelAspectRatio: authored as string (expected float)",
                 "</Render/Products/P>.productName: authored as int (at time 2) (expected token or string)",
                 "</Render/Vars/v>.driver:parameters:aov:name: authored as int (expected string or token)",
                 "</Render/Vars/v>.dataType: authored as float (expected token)"):
        assert want in err, (want, err)
    assert "Traceback" not in err
    out = tmp_path / "out"
    assert main(["render", path, "-o", str(out), "-q"]) == 2 and not out.exists()


def test_supported_values_are_no_problem(tmp_path, capsys):
    path = make_shot(str(tmp_path / "s"))
    stage = edit(path)
    product = _product(stage, "Beauty", [("beauty", "rgba")], "beauty.exr")
    product.CreateProductTypeAttr("raster")
    product.CreateResolutionAttr(Gf.Vec2i(64, 48))
    product.CreatePixelAspectRatioAttr(1.0)
    UsdRender.Var(stage.GetPrimAtPath("/Render/Vars/beauty")).CreateDataTypeAttr("color4f")
    stage.GetRootLayer().Save()
    code, err = _check(path, capsys)
    assert code == 0, err


def test_settings_camera_is_the_plate_camera_when_qc_camera_is_unset(tmp_path, capsys):
    path = make_shot(str(tmp_path / "s"))
    stage = edit(path)
    _camera(stage)
    UsdRender.Settings(stage.GetPrimAtPath("/Render/Settings")).CreateCameraRel().SetTargets([Sdf.Path("/Shot/Cam")])
    stage.GetRootLayer().Save()
    shot = read_shot(path)
    assert shot.camera.projection == "perspective"
    np.testing.assert_allclose(shot.camera.position, [0, 0, 40])
    assert _check(path, capsys)[0] == 0


def test_a_settings_camera_contradicting_qc_camera_is_a_problem(tmp_path, capsys):
    path = make_shot(str(tmp_path / "s"))
    stage = edit(path)
    _camera(stage, "/Shot/Cam")
    _camera(stage, "/Shot/Other", z=60.0)
    qc.Plate(stage.GetPrimAtPath("/Shot/Plate")).CreateCameraRel().SetTargets([Sdf.Path("/Shot/Cam")])
    UsdRender.Settings(stage.GetPrimAtPath("/Render/Settings")).CreateCameraRel().SetTargets(
        [Sdf.Path("/Shot/Other")])
    stage.GetRootLayer().Save()
    code, err = _check(path, capsys)
    assert code == 2
    assert "</Render/Settings>.camera: </Shot/Other> is not the plate camera (</Shot/Plate>.qc:camera is " \
           "</Shot/Cam>" in err
    # the same camera on both is fine
    stage = edit(path)
    UsdRender.Settings(stage.GetPrimAtPath("/Render/Settings")).GetCameraRel().SetTargets([Sdf.Path("/Shot/Cam")])
    stage.GetRootLayer().Save()
    assert _check(path, capsys)[0] == 0


def test_time_sampled_product_names_and_every_product_written(tmp_path):
    """productName authored only as time samples (the Solaris habit) names each frame at its own
    time; every product is written, each with its RenderVars under their names."""
    path = make_shot(str(tmp_path / "s"))
    stage = edit(path)
    stage.SetStartTimeCode(1)
    stage.SetEndTimeCode(2)
    stage.GetPrimAtPath("/Render/Settings").GetAttribute("qc:render:shadowSamples").Set(4)
    stage.GetPrimAtPath("/Render/Settings").GetAttribute("qc:render:aoSamples").Set(4)
    beauty = _product(stage, "Beauty")
    for t in (1, 2):
        beauty.CreateProductNameAttr().Set(f"beauty/frame_{t}.exr", t)
    aovs = _product(stage, "Aovs", [("depth", "obj.Z"), ("shadow", "shadow"), ("comp", "comp")], "aovs.####.exr")
    vis = UsdRender.Var.Define(stage, "/Render/Vars/vis")
    vis.CreateSourceNameAttr("ao.A")
    vis.GetPrim().CreateAttribute("driver:parameters:aov:name", Sdf.ValueTypeNames.String).Set("occlusion")
    aovs.GetOrderedVarsRel().AddTarget(vis.GetPath())
    stage.GetRootLayer().Save()
    out = tmp_path / "out"
    assert main(["render", path, "-o", str(out), "-q", "--spp", "1"]) == 0
    for t in (1, 2):
        chans, header = read_exr(str(out / "beauty" / f"frame_{t}.exr"))
        assert {"R", "G", "B", "A", "depth.Z", "shadow.Sun", "ao.A"} <= set(chans)
        chans, header = read_exr(str(out / f"aovs.{t:04d}.exr"))
        # Var "depth" (sourceName obj.Z, the old name) writes depth.Z, the prim name "occlusion"
        # (driver:parameters:aov:name) renames ao.A, the shadow layer takes the light's name
        assert sorted(chans) == ["A", "B", "G", "R", "depth.Z", "occlusion.A", "shadow.Sun"]
        assert np.all(np.isfinite(chans["depth.Z"]))
        assert "shadow.L0" in index_channels(chans, header)
        assert (out / f"aovs.{t:04d}.png").exists() and (out / "beauty" / f"frame_{t}.png").exists()
    # the first product's sidecar lists every product's files: --resume finds the frames complete
    # and renders nothing; with one product's file gone it renders that frame again
    written = {p: p.stat().st_mtime_ns for p in out.rglob("*.exr")}
    assert main(["render", path, "-o", str(out), "-q", "--spp", "1", "--resume"]) == 0
    assert {p: p.stat().st_mtime_ns for p in out.rglob("*.exr")} == written
    (out / "aovs.0002.exr").unlink()
    assert main(["render", path, "-o", str(out), "-q", "--spp", "1", "--resume"]) == 0
    assert (out / "aovs.0002.exr").exists()
    assert (out / "beauty" / "frame_1.exr").stat().st_mtime_ns == written[out / "beauty" / "frame_1.exr"]


def test_product_names_that_collide_are_a_check_problem(tmp_path, capsys):
    path = make_shot(str(tmp_path / "s"))
    stage = edit(path)
    stage.SetStartTimeCode(1)
    stage.SetEndTimeCode(3)
    attr = _product(stage, "A").CreateProductNameAttr()
    attr.Set("a.exr", 1)
    attr.Set("b.exr", 3)  # frames 1 and 2 both get a.exr
    _product(stage, "B", product_name="b.exr")  # and product B's frame 3 would be b.0003, not b.exr
    stage.GetRootLayer().Save()
    code, err = _check(path, capsys)
    assert code == 2 and "</Render/Products/A>.productName: frames do not get distinct output names" in err


# USD's value resolution: a sample holds until the next, the first holds before it, samples win
# over the default; a name without frame tokens gets .#### in a shot of several frames unless
# its samples hold several names (names per frame)
@pytest.mark.parametrize("samples,default,frames", [
    ({1: "a.exr", 2: "b.exr", 3: "c.####.exr"}, None, {1: "a", 2: "b", 3: "c.0003"}),
    ({2: "b.exr"}, "d.exr", {1: "b.0001", 2: "b.0002", 3: "b.0003"}),
    ({}, "d.<F>.exr", {1: "d.1", 2: "d.2", 3: "d.3"})])
def test_product_name_at_each_frame(tmp_path, samples, default, frames):
    from qcusd.batch.naming import product_stems

    path = make_shot(str(tmp_path / "s"))
    stage = edit(path)
    stage.SetStartTimeCode(1)
    stage.SetEndTimeCode(3)
    product = _product(stage, "P")
    attr = product.CreateProductNameAttr()
    if default is not None:
        attr.Set(default)
    for t, name in samples.items():
        attr.Set(name, t)
    stage.GetRootLayer().Save()
    stems = product_stems(read_shot(path), str(tmp_path / "out"), sorted(frames))[0]
    assert {t: s.rsplit("/", 1)[1] for t, s in stems.items()} == frames
