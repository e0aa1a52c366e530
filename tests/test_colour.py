"""qcusd.colour: every colour conversion through OpenColorIO, against the standards' numbers.

Truth: IEC 61966-2-1's sRGB curve, the Rec.709 → AP1 matrix (Bradford D65 → D60, as the ACES
documentation prints it) and the primaries of Rec.709 and AP1; each conversion on a scalar, an
n-d array and NaN.
"""

import numpy as np
import pytest

from qcusd import colour
from qcusd.colour import LINEAR_REC709, SRGB_ENCODED
from qcusd.exceptions import ColourSpaceError, QcusdError

# Rec.709 → ACES AP1 (ACEScg), linear, Bradford-adapted D65 → D60 (ACES TB-2014-004's matrix)
REC709_TO_AP1 = np.array([[0.6131, 0.3395, 0.0474],
                          [0.0702, 0.9164, 0.0134],
                          [0.0206, 0.1096, 0.8698]])
REC709_PRIMARIES = (0.64, 0.33, 0.30, 0.60, 0.15, 0.06, 0.3127, 0.3290)
AP1_PRIMARIES = (0.713, 0.293, 0.165, 0.830, 0.128, 0.044, 0.32168, 0.33767)


def iec_decode(x):
    x = np.asarray(x, np.float64)
    return np.where(x <= 0.04045, x / 12.92, ((x + 0.055) / 1.055) ** 2.4)


def test_srgb_curves_against_iec_61966_on_scalars_nd_arrays_and_nan():
    # OCIO's sRGB is the IEC curve (its float32 CPU path approximates the power: within 3e-5)
    assert colour.srgb_to_linear(0.5) == pytest.approx([0.21404114] * 3, abs=3e-5)  # a scalar is a grey
    x = np.random.default_rng(1).random((2, 3, 4, 3))
    y = colour.srgb_to_linear(x)
    assert y.shape == x.shape and y.dtype == np.float32
    np.testing.assert_allclose(y, iec_decode(x), rtol=0, atol=3e-5)
    np.testing.assert_allclose(colour.linear_to_srgb(y), x, rtol=0, atol=3e-5)
    assert np.all(np.isnan(colour.srgb_to_linear([np.nan, np.nan, np.nan])))
    v = colour.linear_to_srgb(np.array([[0.2, np.nan, 0.5]]))
    assert np.isnan(v[0, 1]) and not np.isnan(v[0, 0]) and not np.isnan(v[0, 2])  # per channel
    # nothing clamped: above 1 follows the curve
    assert colour.srgb_to_linear(2.0)[0] == pytest.approx(iec_decode(2.0), rel=1e-4)
    # every 8-bit code survives the round trip (unchanged pixels of a "linear" shot equal the plate)
    codes = np.arange(256, dtype=np.float32)[:, None].repeat(3, 1) / 255
    assert np.array_equal(np.round(colour.linear_to_srgb(colour.srgb_to_linear(codes)) * 255), codes * 255)


def test_linear_rec709_to_acescg_is_the_bradford_matrix():
    rgb = np.random.default_rng(2).random((5, 7, 3)) * 3 - 0.5  # negative and > 1: not clamped
    out = colour.convert(rgb, LINEAR_REC709, "ACEScg")
    np.testing.assert_allclose(out, rgb @ REC709_TO_AP1.T, rtol=0, atol=2e-4)
    np.testing.assert_allclose(colour.convert(out, "ACEScg", LINEAR_REC709), rgb, rtol=0, atol=1e-5)
    assert colour.convert(0.18, LINEAR_REC709, "ACEScg") == pytest.approx([0.18] * 3, abs=1e-4)  # grey stays grey
    assert np.all(np.isnan(colour.convert([[np.nan, 0.1, 0.2]], LINEAR_REC709, "ACEScg")))  # a matrix spreads NaN
    same = colour.convert(rgb, "lin_rec709", LINEAR_REC709)  # an alias: the same space, values unchanged
    np.testing.assert_array_equal(same, rgb.astype(np.float32))
    assert colour.convert(np.zeros((0, 3)), SRGB_ENCODED, "ACEScg").shape == (0, 3)
    with pytest.raises(ColourSpaceError, match="3 channels"):
        colour.convert(np.zeros((2, 4)), SRGB_ENCODED, "ACEScg")


def test_premultiplied_points_keep_alpha_and_empty_pixels():
    p = np.array([[0.25, 0.2, 0.15, 0.5], [0.0, 0.0, 0.0, 0.0], [0.1, 0.1, 0.1, 1.0], [np.nan, 0.1, 0.1, 1.0]])
    lin = colour.convert_premultiplied(p, SRGB_ENCODED, LINEAR_REC709)
    assert lin.shape == p.shape and np.array_equal(lin[:, 3], p[:, 3])
    np.testing.assert_allclose(lin[0, :3], iec_decode(p[0, :3] / 0.5) * 0.5, atol=3e-5)  # by the straight colour
    assert np.array_equal(lin[1], [0, 0, 0, 0])  # α = 0: no colour to convert
    assert np.isnan(lin[3, 0]) and not np.isnan(lin[2]).any()
    # between two linear spaces the premultiplied colour itself is converted (additive light at α = 0 kept)
    glow = np.array([[[0.3, 0.2, 0.1, 0.0]]])
    out = colour.convert_premultiplied(glow, LINEAR_REC709, "ACEScg")
    np.testing.assert_allclose(out[0, 0, :3], REC709_TO_AP1 @ glow[0, 0, :3], atol=2e-4)
    with pytest.raises(ColourSpaceError, match="4 channels"):
        colour.convert_premultiplied(np.zeros(3), SRGB_ENCODED, LINEAR_REC709)


def test_chromaticities_and_linearity_from_the_config():
    assert colour.chromaticities("ACEScg") == pytest.approx(AP1_PRIMARIES, abs=1e-5)
    assert colour.chromaticities(LINEAR_REC709) == pytest.approx(REC709_PRIMARIES, abs=1e-5)
    assert colour.is_scene_linear("ACEScg") and colour.is_scene_linear(LINEAR_REC709)
    assert not colour.is_scene_linear(SRGB_ENCODED) and not colour.is_scene_linear("Raw")


def test_display_view_on_scalars_nd_arrays_and_nan():
    cfg = colour.config()
    display, view = cfg.getDefaultDisplayName(), cfg.getDefaultViewName()
    grey = colour.display_view(0.18, LINEAR_REC709, display, view)
    assert grey.shape == (3,) and 0.2 < grey[0] < 0.6 and np.ptp(grey) < 1e-4
    img = np.random.default_rng(3).random((4, 5, 3))
    assert colour.display_view(img, "ACEScg", display, view).shape == img.shape
    raw = colour.display_view(img, LINEAR_REC709, display, "Raw")  # the Raw view: no conversion
    np.testing.assert_allclose(raw, img, atol=1e-6)
    assert np.isnan(colour.display_view([np.nan, 0.1, 0.1], LINEAR_REC709, display, "Raw")[0])
    assert colour.parse_display_view(f"{display}/{view}") == (display, view)
    with pytest.raises(ColourSpaceError, match="DISPLAY/VIEW"):
        colour.parse_display_view("no display")
    with pytest.raises(ColourSpaceError, match="has no view"):
        colour.parse_display_view(f"{display}/no view")


def test_unknown_names_say_where_names_come_from():
    with pytest.raises(ColourSpaceError) as exc:
        colour.resolve("ACEScgg")
    text = str(exc.value)
    assert "ocio://default" in text and "$OCIO" in text and "'ACEScg'" in text and '"encoded"' in text
    assert isinstance(exc.value, QcusdError) and isinstance(exc.value, ValueError)


def test_plate_spaces_of_the_aliases_and_of_ocio_names():
    enc = colour.plate_spaces("encoded")
    assert (enc.plate, enc.algebra, enc.light) == (SRGB_ENCODED, SRGB_ENCODED, LINEAR_REC709) and not enc.decodes
    lin = colour.plate_spaces("linear")  # the old meaning: an sRGB file, the algebra on its decoded values
    assert (lin.plate, lin.algebra, lin.light) == (SRGB_ENCODED, LINEAR_REC709, LINEAR_REC709) and lin.decodes
    ap1 = colour.plate_spaces("sRGB Encoded AP1")  # light adds in the linear space of its primaries
    assert (ap1.plate, ap1.algebra, ap1.light) == ("sRGB Encoded AP1", "sRGB Encoded AP1", "ACEScg")
    cg = colour.plate_spaces("lin_ap1")  # an alias resolves to the config's name
    assert (cg.plate, cg.algebra, cg.light) == ("ACEScg", "ACEScg", "ACEScg")
    np.testing.assert_array_equal(enc.to_algebra([0.5, 0.25, 0.125]), [0.5, 0.25, 0.125])  # as sampled
    with pytest.raises(ColourSpaceError, match="data space"):
        colour.plate_spaces("Raw")


def test_working_space_must_be_scene_linear_with_primaries():
    assert colour.working_space(None) == LINEAR_REC709
    assert colour.working_space("lin_ap1") == "ACEScg"
    with pytest.raises(ColourSpaceError, match="not a scene-linear space"):
        colour.working_space(SRGB_ENCODED)
    with pytest.raises(ColourSpaceError, match="--working-space"):
        colour.OutputColour.from_options("sRGB")
    with pytest.raises(ColourSpaceError, match="--preview-view"):
        colour.OutputColour.from_options(None, "sRGB - Display/nope")


def test_exr_metadata_names_the_working_space_and_the_plate():
    meta = colour.exr_metadata("ACEScg", colour.plate_spaces("encoded"))
    assert meta["oiio:ColorSpace"] == "ACEScg" and meta["chromaticities"] == pytest.approx(AP1_PRIMARIES, abs=1e-5)
    assert colour.exr_colour_space(meta) == ("ACEScg", SRGB_ENCODED)
    lin = colour.convert(np.full((2, 2, 3), 0.5), SRGB_ENCODED, "ACEScg")
    np.testing.assert_allclose(colour.from_exr(lin, meta, SRGB_ENCODED), 0.5, atol=1e-4)
    old = np.full((2, 2, 3), 0.5, np.float32)  # an EXR that names no space holds plate values
    np.testing.assert_array_equal(colour.from_exr(old, {}, SRGB_ENCODED), old)


_CONFIG = """ocio_profile_version: 2
roles:
  default: lin
  scene_linear: lin
file_rules:
  - !<Rule> {name: Default, colorspace: default}
displays:
  Screen:
    - !<View> {name: Gamma, colorspace: gamma22}
colorspaces:
  - !<ColorSpace>
    name: lin
    encoding: scene-linear
    isdata: false
  - !<ColorSpace>
    name: gamma22
    isdata: false
    from_scene_reference: !<ExponentTransform> {value: 2.2, direction: inverse}
"""


def test_the_config_comes_from_OCIO(tmp_path, monkeypatch):
    path = tmp_path / "studio.ocio"
    path.write_text(_CONFIG)
    monkeypatch.setenv("OCIO", str(path))
    assert colour.config_path() == str(path)
    assert colour.resolve("gamma22") == "gamma22"
    np.testing.assert_allclose(colour.convert(0.5, "gamma22", "lin"), 0.5 ** 2.2, rtol=1e-4)
    with pytest.raises(ColourSpaceError, match=r"studio\.ocio.*'gamma22'"):
        colour.resolve("ACEScg")  # not in this config; the message names the config and its spaces
    monkeypatch.setenv("OCIO", str(tmp_path / "missing.ocio"))
    with pytest.raises(ColourSpaceError, match=r"\$OCIO="):
        colour.config()
    monkeypatch.delenv("OCIO")
    assert colour.config_path() == "ocio://default" and colour.resolve("ACEScg") == "ACEScg"
