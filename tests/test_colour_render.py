"""Colour management end to end: a plate's OCIO colour space (qc:colorSpace, USD colorSpace
metadata), the EXR's scene-linear working space (--working-space, qc:render:workingColorSpace)
and what the file says about it (chromaticities, oiio:ColorSpace, read back with OpenImageIO),
the preview in the plate's own space, and one-line errors for unknown names.

Truth: the same plate stored as 8-bit sRGB and as a float linear-Rec.709 EXR must composite
alike (to the 8-bit plate's quantisation and the EXR's half floats), and what the object does
not change must equal the plate.
"""

import os

import numpy as np
import OpenImageIO as oiio
import pytest
from pxr import Gf, Vt
from shotkit import H, W, edit, make_shot

from qcusd import colour
from qcusd.cli import main
from qcusd.colour import LINEAR_REC709, SRGB_ENCODED
from qcusd.exr_header import index_channels
from qcusd.imageio import read_exr, read_image

REC709_PRIMARIES = (0.64, 0.33, 0.30, 0.60, 0.15, 0.06, 0.3127, 0.3290)
AP1_PRIMARIES = (0.713, 0.293, 0.165, 0.830, 0.128, 0.044, 0.32168, 0.33767)


def render(path, out, *extra, compression="zip"):
    code = main(["render", str(path), "-o", str(out), "--spp", "2", "--compression", compression, "-q",
                 *map(str, extra)])
    assert code == 0
    (exr,) = [f for f in os.listdir(str(out)) if f.endswith(".exr")]
    ch, header = read_exr(os.path.join(str(out), exr))
    ch = index_channels(ch, header)  # per-light channels by index (shadow.<light> -> shadow.L0)
    ch.update({f"comp.{c}": ch[c] for c in "RGBA" if c in ch})  # the composite, unprefixed in the file
    return ch, header, read_image(os.path.join(str(out), exr[:-4] + ".png"))


def rgb(ch, layer):
    return np.stack([ch[f"{layer}.{c}"] for c in "RGB"], -1).astype(np.float64)


def header_attrs(folder):
    """Every part's (chromaticities, oiio:ColorSpace) of the EXR in ``folder``, as OpenImageIO reads them."""
    (exr,) = [f for f in os.listdir(str(folder)) if f.endswith(".exr")]
    inp = oiio.ImageInput.open(os.path.join(str(folder), exr))
    out = []
    try:
        part = 0
        while inp.seek_subimage(part, 0):
            spec = inp.spec()
            out.append((spec.getattribute("chromaticities"), spec.getattribute("oiio:ColorSpace")))
            part += 1
    finally:
        inp.close()
    return out


def unchanged(ch):
    """Pixels the object changes in no way: no coverage, no new shadow or occlusion, no bleed."""
    keep = (ch["obj.A"] == 0) & (ch["ao.A"] == 1) & (ch["shadow.L0"] == 1)
    if "bleed.R" in ch:
        keep &= np.all(rgb(ch, "bleed") == 0, axis=-1)
    return keep


def test_exr_colour_layers_are_scene_linear_and_say_so(tmp_path):
    shot = make_shot(tmp_path / "s")  # an 8-bit sRGB plate, qc:colorSpace unset ("encoded")
    ch, header, png = render(shot, tmp_path / "out")
    plate = read_image(str(tmp_path / "s" / "plate.png"))
    keep = unchanged(ch)
    assert 0 < keep.sum() < keep.size
    # the preview is in the plate's own space: untouched pixels equal the plate's exactly
    assert np.array_equal(png[keep], plate[keep])
    # the EXR's composite is linear Rec.709 light: the plate decoded (to half-float precision)
    np.testing.assert_allclose(rgb(ch, "comp")[keep], colour.srgb_to_linear(plate[keep]), rtol=1e-3, atol=1e-4)
    np.testing.assert_array_equal(ch["comp.A"], 1)
    # the file says which space: OIIO reads the chromaticities and its colour-space name in every part
    for chroma, name in header_attrs(tmp_path / "out"):
        assert chroma == pytest.approx(REC709_PRIMARIES, abs=1e-5) and name == LINEAR_REC709
    assert colour.exr_colour_space(header) == (LINEAR_REC709, SRGB_ENCODED)


def test_acescg_working_space_converts_colour_layers_only(tmp_path):
    shot = make_shot(tmp_path / "s")
    rec, _, png_rec = render(shot, tmp_path / "rec")
    cg, header, png_cg = render(shot, tmp_path / "cg", "--working-space", "ACEScg")
    assert colour.exr_colour_space(header)[0] == "ACEScg"
    for chroma, _ in header_attrs(tmp_path / "cg"):
        assert chroma == pytest.approx(AP1_PRIMARIES, abs=1e-5)
    for layer in ("comp", "obj", "bounce"):
        if f"{layer}.R" in rec:
            np.testing.assert_allclose(rgb(cg, layer), colour.convert(rgb(rec, layer), LINEAR_REC709, "ACEScg"),
                                       rtol=2e-3, atol=2e-4)
    assert not np.allclose(rgb(cg, "comp"), rgb(rec, "comp"), atol=1e-3)
    # the non-colour layers of the table are written as computed
    for name in rec:
        if name.split(".")[0] in ("shadow", "ao", "objlight", "P", "N", "thickness", "depth") or name == "obj.A":
            np.testing.assert_array_equal(cg[name], rec[name], err_msg=name)
    assert np.array_equal(png_cg, png_rec)  # the preview does not depend on the working space


def _linear_twin(folder, src_shot, *, space, declare):
    """``src_shot`` (an 8-bit sRGB plate composited "linear") with its plate as a float EXR in
    ``space`` and every colour sampled from it converted alike; the space is declared by
    ``declare(stage, plate_prim)``."""
    os.makedirs(folder, exist_ok=True)
    plate = colour.srgb_to_linear(read_image(os.path.join(os.path.dirname(src_shot), "plate.png")))
    plate = colour.convert(plate, LINEAR_REC709, space)
    buf = oiio.ImageBuf(np.ascontiguousarray(plate, np.float32))
    assert buf.write(os.path.join(folder, "plate.exr"), "float")
    stage = edit(src_shot)
    stage.GetRootLayer().Export(os.path.join(folder, "shot.usda"))
    stage = edit(os.path.join(folder, "shot.usda"))
    import shutil

    shutil.copy(os.path.join(os.path.dirname(src_shot), "sunmask.png"), folder)
    from pxr import Sdf

    from qcusd import schema as qc

    p = qc.Plate(stage.GetPrimAtPath("/Shot/Plate"))
    p.GetFileAttr().Set(Sdf.AssetPath("./plate.exr"))
    p.GetColorSpaceAttr().Clear()
    declare(stage, p)

    def conv(c):
        return colour.convert(colour.srgb_to_linear(np.asarray(c, np.float64)), LINEAR_REC709, space)

    model = qc.ShadowModel(stage.GetPrimAtPath("/Shot/ShadowModels/Ground"))
    model.GetColorsAttr().Set(Vt.Vec3fArray([Gf.Vec3f(*map(float, c)) for c in conv(model.GetColorsAttr().Get())]))
    model.GetAmbientColorAttr().Set(Gf.Vec3f(*map(float, conv(model.GetAmbientColorAttr().Get()))))
    mat = qc.BarycentricMaterialAPI(stage.GetPrimAtPath("/Shot/Materials/Object"))
    for get in (mat.GetC00Attr, mat.GetC01Attr, mat.GetC10Attr, mat.GetC11Attr):
        get().Set(Gf.Vec3f(*map(float, conv(get().Get()))))
    stage.GetRootLayer().Save()
    return os.path.join(folder, "shot.usda")


def test_linear_rec709_plate_and_the_same_plate_as_srgb_composite_alike(tmp_path):
    srgb = make_shot(tmp_path / "srgb")
    stage = edit(srgb)
    from qcusd import schema as qc

    qc.Plate(stage.GetPrimAtPath("/Shot/Plate")).GetColorSpaceAttr().Set("linear")  # decoded for the algebra
    stage.GetRootLayer().Save()

    def by_metadata(stage, plate):  # USD's own colour-space metadata on the asset attribute
        plate.GetFileAttr().SetColorSpace(LINEAR_REC709)

    lin = _linear_twin(str(tmp_path / "lin"), srgb, space=LINEAR_REC709, declare=by_metadata)
    a, _, png_a = render(srgb, tmp_path / "out_srgb")
    b, header, png_b = render(lin, tmp_path / "out_lin")
    assert colour.exr_colour_space(header) == (LINEAR_REC709, LINEAR_REC709)
    assert (a["obj.A"] > 0).sum() > 50 and (a["shadow.L0"] < 1).any() and (a["ao.A"] < 1).any()
    for layer in ("comp", "obj", "bounce", "bleed"):
        if f"{layer}.R" in a:
            np.testing.assert_allclose(rgb(b, layer), rgb(a, layer), rtol=2e-3, atol=2e-4, err_msg=layer)
    # the linear plate's preview goes through the config's default display/view (not the plate)
    assert png_b.shape == png_a.shape and not np.array_equal(png_a, png_b)


def test_an_acescg_exr_plate_renders(tmp_path):
    srgb = make_shot(tmp_path / "srgb")

    def by_token(stage, plate):
        plate.GetColorSpaceAttr().Set("ACEScg")

    cg = _linear_twin(str(tmp_path / "cg"), srgb, space="ACEScg", declare=by_token)
    ch, header, png = render(cg, tmp_path / "out")
    assert colour.exr_colour_space(header) == (LINEAR_REC709, "ACEScg")
    plate = read_image(str(tmp_path / "cg" / "plate.exr"))
    keep = unchanged(ch)
    # untouched pixels: the ACEScg plate in linear Rec.709, to half precision
    np.testing.assert_allclose(rgb(ch, "comp")[keep], colour.convert(plate[keep], "ACEScg", LINEAR_REC709),
                               rtol=2e-3, atol=2e-4)
    assert np.all(np.isfinite(rgb(ch, "comp"))) and (ch["obj.A"] > 0).any()
    assert (rgb(ch, "comp")[ch["obj.A"] == 1] > 0).all()
    assert png.shape == (H, W, 3)


def test_preview_through_an_ocio_view_and_the_render_setting(tmp_path, capsys):
    shot = make_shot(tmp_path / "s")
    stage = edit(shot)
    from qcusd import schema as qc

    api = qc.RenderSettingsAPI(stage.GetPrimAtPath("/Render/Settings"))
    api.CreateWorkingColorSpaceAttr("ACEScg")
    api.CreatePreviewViewAttr("sRGB - Display/ACES 2.0 - SDR 100 nits (Rec.709)")
    stage.GetRootLayer().Save()
    assert main(["check", shot]) == 0  # the summary says what render will do
    summary = capsys.readouterr().out
    assert ("colour: plate 'sRGB Encoded Rec.709 (sRGB)' (algebra as sampled, light in 'Linear Rec.709 (sRGB)'); "
            "EXR colour layers in 'ACEScg'; preview: sRGB - Display/ACES 2.0 - SDR 100 nits (Rec.709)") in summary
    ch, header, png = render(shot, tmp_path / "a", compression="dwaa")
    assert colour.exr_colour_space(header)[0] == "ACEScg"  # the setting
    parts = header_attrs(tmp_path / "a")  # the lossy beauty part and the lossless data part both say so
    assert len(parts) == 2 and all(c == pytest.approx(AP1_PRIMARIES, abs=1e-5) and n == "ACEScg" for c, n in parts)
    plate = read_image(str(tmp_path / "s" / "plate.png"))
    keep = unchanged(ch)
    assert not np.array_equal(png[keep], plate[keep])  # the ACES view tone-maps the plate too
    # the command line's flags win over the settings
    ch, header, png = render(shot, tmp_path / "b", "--working-space", LINEAR_REC709, "--preview-view",
                             "sRGB - Display/Raw")
    assert colour.exr_colour_space(header)[0] == LINEAR_REC709
    np.testing.assert_allclose(png[keep], plate[keep], atol=1 / 255 + 1e-6)  # Raw: the plate's values


@pytest.mark.parametrize("where", ["token", "metadata", "setting", "flag"])
def test_unknown_colour_space_is_a_one_line_error_naming_the_attribute(tmp_path, capsys, where):
    shot = make_shot(tmp_path / "s")
    stage = edit(shot)
    from qcusd import schema as qc

    plate = qc.Plate(stage.GetPrimAtPath("/Shot/Plate"))
    extra = []
    if where == "token":
        plate.GetColorSpaceAttr().Set("ACEScgg")
        expect = "</Shot/Plate>.qc:colorSpace: 'ACEScgg' is not a colour space of the OCIO config"
    elif where == "metadata":
        plate.GetColorSpaceAttr().Set("ACEScg")  # the metadata wins over the token
        plate.GetFileAttr().SetColorSpace("Rec.709 please")
        expect = "</Shot/Plate>.qc:file (colorSpace metadata): 'Rec.709 please' is not a colour space"
    elif where == "setting":
        qc.RenderSettingsAPI(stage.GetPrimAtPath("/Render/Settings")).CreateWorkingColorSpaceAttr(SRGB_ENCODED)
        expect = "</Render/Settings>.qc:render:workingColorSpace: 'sRGB Encoded Rec.709 (sRGB)' is not a scene-linear"
    else:
        extra = ["--working-space", "ACEScgg"]
        expect = "qcusd: error: --working-space: 'ACEScgg' is not a colour space"
    stage.GetRootLayer().Save()
    out = tmp_path / "out"
    code = main(["render", shot, "-o", str(out), "-q", *extra])
    err = capsys.readouterr().err
    assert code == 2 and expect in err, err
    assert len(err.strip().splitlines()) == 1 and err.startswith("qcusd: error: ")
    assert "$OCIO" in err or "scene-linear" in err
    assert not out.exists() or not os.listdir(out)
    if where != "flag":
        assert main(["check", shot]) == 2
        report = capsys.readouterr()
        assert expect in report.out + report.err
