"""``qcusd check``: a clean shot exits 0; each listed problem prints its line and exits 2.

Tested in-process (``qcusd.cli.main``) and, for the contract of the console tool, as a
subprocess too (OpenTimelineIO style).
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
from shotkit import edit, make_shot

from qcusd import schema as qc
from qcusd.cli import main
from qcusd.imageio import write_exr, write_png

from pxr import Gf, Sdf, UsdGeom, UsdLux, UsdShade, Vt


def run(path, capsys):
    code = main(["check", path])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture
def shot(tmp_path):
    return make_shot(str(tmp_path))


def test_clean_shot_exits_0(shot, capsys):
    code, out, err = run(shot, capsys)
    assert code == 0, err
    assert "plate:" in out and "64x48" in out
    assert "L0 distant" in out
    assert "12 triangles" in out
    assert err == ""


def expect_problem(shot, capsys, *fragments):
    code, out, err = run(shot, capsys)
    assert code == 2
    lines = [l for l in err.splitlines() if l.startswith("qcusd: error: ")]
    assert lines, err
    assert any(all(f in l for f in fragments) for l in lines), err
    assert "Traceback" not in err
    return lines


def test_missing_plate_file(shot, capsys):
    os.remove(os.path.join(os.path.dirname(shot), "plate.png"))
    expect_problem(shot, capsys, "</Shot/Plate>.qc:file", "cannot resolve @./plate.png@")


def test_unreadable_plate(shot, capsys):
    with open(os.path.join(os.path.dirname(shot), "plate.png"), "wb") as f:
        f.write(b"not an image at all")
    expect_problem(shot, capsys, "</Shot/Plate>.qc:file", "not a readable image")


def test_truncated_plate_is_bad_input_for_check_and_render(shot, tmp_path):
    """A plate whose header reads but whose pixels do not (a truncated PNG): check says so,
    render refuses it before anything is written — one line each on stderr, exit 2."""
    plate = os.path.join(os.path.dirname(shot), "plate.png")
    with open(plate, "rb") as f:
        data = f.read()
    with open(plate, "wb") as f:
        f.write(data[: len(data) // 2])
    out = tmp_path / "renders"
    for args in (["check", shot], ["render", shot, "-o", str(out)]):
        run = subprocess.run([sys.executable, "-m", "qcusd"] + args, capture_output=True, text=True, check=False)
        assert run.returncode == 2, run.stderr
        err = run.stderr.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("qcusd: error: </Shot/Plate>.qc:file:"), run.stderr
        assert "could not read its pixels" in err[0]
    assert not out.exists()


def test_no_plate_prim(tmp_path, capsys):
    path = make_shot(str(tmp_path))
    stage = edit(path)
    stage.RemovePrim("/Shot/Plate")
    stage.GetRootLayer().Save()
    expect_problem(path, capsys, "no QcPlate prim")


def test_mask_resolution_differs_from_plate(shot, capsys):
    write_png(os.path.join(os.path.dirname(shot), "sunmask.png"), np.ones((10, 10, 3)))
    expect_problem(shot, capsys, "</Shot/Lights/Sun>.qc:light:shadowMask", "10x10", "plate's 64x48")


def test_light_index_gap(shot, capsys):
    stage = edit(shot)
    qc.LightAPI(stage.GetPrimAtPath("/Shot/Lights/Sun")).GetIndexAttr().Set(2)
    stage.GetRootLayer().Save()
    expect_problem(shot, capsys, "qc:light:index", "gap")


def test_light_index_duplicate(shot, capsys):
    stage = edit(shot)
    lamp = UsdLux.SphereLight.Define(stage, "/Shot/Lights/Lamp")
    qc.LightAPI.Apply(lamp.GetPrim()).CreateIndexAttr(0)
    stage.GetRootLayer().Save()
    expect_problem(shot, capsys, "qc:light:index", "unique")


def test_shadow_model_color_count(shot, capsys):
    stage = edit(shot)
    qc.ShadowModel(stage.GetPrimAtPath("/Shot/ShadowModels/Ground")).GetColorsAttr().Set(
        Vt.Vec3fArray([Gf.Vec3f(0.1, 0.1, 0.1)] * 3))
    stage.GetRootLayer().Save()
    expect_problem(shot, capsys, "</Shot/ShadowModels/Ground>.qc:colors", "3 colours for 1 light", "2^1 = 2")


def test_broken_relationship_target(shot, capsys):
    stage = edit(shot)
    qc.ProxyAPI(stage.GetPrimAtPath("/Shot/Proxies/Ground")).GetShadowModelRel().SetTargets(
        ["/Shot/ShadowModels/Nope"])
    stage.GetRootLayer().Save()
    expect_problem(shot, capsys, "</Shot/Proxies/Ground>.qc:proxy:shadowModel", "</Shot/ShadowModels/Nope>",
                   "does not exist")


def test_camera_target_not_a_camera(shot, capsys):
    stage = edit(shot)
    qc.Plate(stage.GetPrimAtPath("/Shot/Plate")).CreateCameraRel().SetTargets(["/Shot/Lights/Sun"])
    stage.GetRootLayer().Save()
    expect_problem(shot, capsys, "</Shot/Plate>.qc:camera", "expected a UsdGeom.Camera")


def test_cg_object_without_barycentric_material(shot, capsys):
    stage = edit(shot)
    plain = UsdShade.Material.Define(stage, "/Shot/Materials/Plain")
    UsdShade.MaterialBindingAPI(stage.GetPrimAtPath("/Shot/CG/Object/Cube")).Bind(plain)
    stage.GetRootLayer().Save()
    expect_problem(shot, capsys, "</Shot/CG/Object/Cube>", "no QcBarycentricMaterialAPI")


def test_cg_object_without_any_material(shot, capsys):
    stage = edit(shot)
    UsdShade.MaterialBindingAPI(stage.GetPrimAtPath("/Shot/CG/Object/Cube")).UnbindAllBindings()
    stage.GetRootLayer().Save()
    expect_problem(shot, capsys, "</Shot/CG/Object/Cube>", "no material bound")


def _add_depth_proxy(shot, depth: np.ndarray):
    folder = os.path.dirname(shot)
    write_exr(os.path.join(folder, "depth.exr"), {"Z": depth}, half=False, compression="zip")
    stage = edit(shot)
    mock = qc.Mock3D.Define(stage, "/Shot/Proxies/Depth")
    mock.CreateMapAttr(Sdf.AssetPath("./depth.exr"))
    qc.ProxyAPI.Apply(mock.GetPrim())
    stage.GetRootLayer().Save()


def test_inf_in_depth_map(shot, capsys):
    d = np.full((48, 64), 5.0, np.float32)
    d[3, 4] = np.inf
    _add_depth_proxy(shot, d)
    expect_problem(shot, capsys, "</Shot/Proxies/Depth>.qc:map", "1 inf pixels")


def test_nan_in_normal_map(shot, capsys):
    folder = os.path.dirname(shot)
    n = np.full((48, 64), 0.5, np.float32)
    n[1, 1] = np.nan
    write_exr(os.path.join(folder, "normals.exr"), {"R": n, "G": n, "B": np.ones_like(n)}, half=False,
              compression="zip")
    stage = edit(shot)
    mock = qc.Mock3D.Define(stage, "/Shot/Proxies/Glass")
    mock.CreateMapTypeAttr(qc.MAP_TYPE_NORMAL)
    mock.CreateMapAttr(Sdf.AssetPath("./normals.exr"))
    qc.ProxyAPI.Apply(mock.GetPrim())
    stage.GetRootLayer().Save()
    expect_problem(shot, capsys, "</Shot/Proxies/Glass>.qc:map", "NaN/inf")


def test_nan_in_depth_map_is_no_data_not_a_problem(shot, capsys):
    # DESIGN.md: 0, negative or NaN depth = no data (outside the domain D).
    d = np.full((48, 64), 5.0, np.float32)
    d[3, 4] = np.nan
    _add_depth_proxy(shot, d)
    code, out, err = run(shot, capsys)
    assert code == 0, err


def test_attribute_of_wrong_type(shot, capsys):
    # Authored by another tool (or by hand): the layer says string where the schema says float.
    layer = Sdf.Layer.FindOrOpen(shot)
    spec = Sdf.AttributeSpec(layer.GetPrimAtPath("/Shot/Proxies/Ground"), "qc:proxy:ior",
                             Sdf.ValueTypeNames.String)
    spec.default = "glass"
    layer.Save()
    expect_problem(shot, capsys, "</Shot/Proxies/Ground>.qc:proxy:ior", "has type string", "expected float")


def test_unknown_attribute_names_closest(shot, capsys):
    stage = edit(shot)
    prim = stage.GetPrimAtPath("/Shot/Proxies/Ground")
    prim.CreateAttribute("qc:proxy:reflectence", Sdf.ValueTypeNames.Float).Set(0.5)
    stage.GetRootLayer().Save()
    expect_problem(shot, capsys, "qc:proxy:reflectence", "did you mean qc:proxy:reflectance")


def test_schema_attribute_without_its_api(shot, capsys):
    stage = edit(shot)
    prim = stage.GetPrimAtPath("/Shot/Lights/Sky")
    prim.CreateAttribute("qc:proxy:layer", Sdf.ValueTypeNames.Int).Set(3)
    stage.GetRootLayer().Save()
    expect_problem(shot, capsys, "</Shot/Lights/Sky>.qc:proxy:layer", "QcProxyAPI")


def test_not_a_usd_file(tmp_path, capsys):
    bad = tmp_path / "bad.usda"
    bad.write_text("this is not usd\n")
    code, out, err = run(str(bad), capsys)
    assert code == 2
    assert err.startswith("qcusd: error: ") and "cannot open as a USD stage" in err
    assert len(err.strip().splitlines()) == 1


def test_missing_shot_file(tmp_path, capsys):
    code, out, err = run(str(tmp_path / "nope.usda"), capsys)
    assert code == 2 and "no such file" in err


def test_console_tool_as_subprocess(shot):
    clean = subprocess.run([sys.executable, "-m", "qcusd", "check", shot], capture_output=True, text=True)
    assert clean.returncode == 0, clean.stderr
    os.remove(os.path.join(os.path.dirname(shot), "plate.png"))
    bad = subprocess.run([sys.executable, "-m", "qcusd", "check", shot], capture_output=True, text=True)
    assert bad.returncode == 2
    assert bad.stderr.startswith("qcusd: error: </Shot/Plate>.qc:file")
    assert "Traceback" not in bad.stderr


def test_all_lit_colour_with_a_zero_channel(shot, capsys):
    stage = edit(shot)
    qc.ShadowModel(stage.GetPrimAtPath("/Shot/ShadowModels/Ground")).GetColorsAttr().Set(
        Vt.Vec3fArray([Gf.Vec3f(0.1, 0.1, 0.1), Gf.Vec3f(0.8, 0.0, 0.7)]))
    stage.GetRootLayer().Save()
    expect_problem(shot, capsys, "</Shot/ShadowModels/Ground>.qc:colors", "all-lit colour", "divides")


def test_too_many_shadow_samples(shot, capsys):
    stage = edit(shot)
    qc.RenderSettingsAPI(stage.GetPrimAtPath("/Render/Settings")).CreateShadowSamplesAttr(100000)
    stage.GetRootLayer().Save()
    expect_problem(shot, capsys, "</Render/Settings>.qc:render:shadowSamples", "100000", "[1, 65535]")


def test_negative_light_angle(shot, capsys):
    stage = edit(shot)
    UsdLux.DistantLight(stage.GetPrimAtPath("/Shot/Lights/Sun")).GetAngleAttr().Set(-2.0)
    stage.GetRootLayer().Save()
    expect_problem(shot, capsys, "</Shot/Lights/Sun>.inputs:angle", "-2 is outside its domain", "[0, 180)")


def test_light_index_of_the_wrong_type_is_one_line(shot, capsys):
    layer = Sdf.Layer.FindOrOpen(shot)
    prim_spec = layer.GetPrimAtPath("/Shot/Lights/Sun")
    del prim_spec.properties["qc:light:index"]
    Sdf.AttributeSpec(prim_spec, "qc:light:index", Sdf.ValueTypeNames.String).default = "zero"
    layer.Save()
    expect_problem(shot, capsys, "</Shot/Lights/Sun>.qc:light:index", "has type string", "expected int")


def test_mesh_index_out_of_range(shot, capsys):
    stage = edit(shot)
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/Shot/CG/Object/Cube"))
    idx = list(mesh.GetFaceVertexIndicesAttr().Get())
    idx[3] = 99
    mesh.GetFaceVertexIndicesAttr().Set(idx)
    stage.GetRootLayer().Save()
    expect_problem(shot, capsys, "</Shot/CG/Object/Cube>.faceVertexIndices", "99", "outside 0…7")


def test_nan_transform(shot, capsys):
    stage = edit(shot)
    UsdGeom.Xformable(stage.GetPrimAtPath("/Shot/Proxies/Ground")).AddTranslateOp().Set(
        Gf.Vec3d(float("nan"), 0, 0))
    stage.GetRootLayer().Save()
    expect_problem(shot, capsys, "</Shot/Proxies/Ground>", "NaN/inf")


def test_time_sampled_points_without_a_time_range_are_read(shot):
    """Attributes that exist only as time samples must be read even when the stage authors no
    start/end time (USD's default time code would ignore them)."""
    from qcusd.shot import open_shot

    stage = edit(shot)
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/Shot/CG/Object/Cube"))
    pts = mesh.GetPointsAttr()
    value = pts.Get()
    pts.Clear()
    pts.Set(value, 1.0)
    assert not stage.HasAuthoredTimeCodeRange() and pts.GetNumTimeSamples() == 1
    stage.GetRootLayer().Save()
    s = open_shot(shot)
    (m,) = s.cg_meshes(s.frames[0])
    assert len(m.points) == 8


def test_usd_syntax_error_names_the_line(tmp_path, capsys):
    bad = tmp_path / "bad.usda"
    bad.write_text('#usda 1.0\ndef Xform "A" {\n  float x = \n}\n')
    code, out, err = run(str(bad), capsys)
    assert code == 2 and "bad.usda:3" in err and "pxrInternal" not in err


def test_even_sampling_kernel_is_noted(shot, capsys):
    stage = edit(shot)
    qc.ShadowModel.Get(stage, "/Shot/ShadowModels/Ground").CreateKernelAttr(4)
    stage.GetRootLayer().Save()
    code, out, err = run(shot, capsys)
    assert code == 0, err  # sampling metadata: the shot still renders
    assert "note: </Shot/ShadowModels/Ground>.qc:kernel = 4: not an odd size" in out


def test_a_light_in_no_shadow_model_is_noted(shot, capsys):
    stage = edit(shot)
    lamp = UsdLux.DistantLight.Define(stage, "/Shot/Lights/Key")
    qc.LightAPI.Apply(lamp.GetPrim()).CreateIndexAttr(1)
    stage.GetRootLayer().Save()
    code, out, err = run(shot, capsys)
    assert code == 0, err
    assert "note: </Shot/Lights/Key>: in no QcShadowModel's qc:lights" in out
