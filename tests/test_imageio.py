"""Multi-layer EXR round trips, atomic writes, 8-bit encoding."""

from __future__ import annotations

import os

import numpy as np
import pytest

from qcusd.imageio import atomic_path, encode_8bit, read_exr, read_image, write_exr, write_png

LAYERS = ["shadow.L0", "shadow.L1", "ao.A", "obj.R", "obj.G", "obj.B", "obj.A", "obj.Z",
          "objlight.L0", "objlight.a", "P.X", "P.Y", "P.Z", "N.X", "N.Y", "N.Z",
          "comp.R", "comp.G", "comp.B", "comp.A"]


def _layers(h=24, w=32):
    rng = np.random.default_rng(1)
    out = {name: rng.random((h, w), dtype=np.float32) for name in LAYERS}
    out["obj.Z"][0, 0] = np.inf  # no object there
    out["P.X"] *= 1000.0
    return out


def test_lossless_roundtrip_keeps_every_name_and_value(tmp_path):
    layers = _layers()
    path = str(tmp_path / "f.exr")
    write_exr(path, layers, compression="zip", full_float=("obj.Z", "P.X", "P.Y", "P.Z"))
    back, header = read_exr(path)
    assert set(back) == set(layers)
    for name, arr in layers.items():
        expected = arr if name in ("obj.Z", "P.X", "P.Y", "P.Z") else arr.astype(np.float16).astype(np.float32)
        np.testing.assert_array_equal(back[name], expected, err_msg=name)


def test_dwaa_default_keeps_names_and_values(tmp_path):
    """As ``qcusd render`` writes: DWAA is lossy only on half colour channels (R, G, B); the
    data layers are exact to half precision and the geometry layers exact."""
    from qcusd.output import FULL_FLOAT, LOSSY_LAYERS

    layers = _layers(64, 64)
    path = str(tmp_path / "f.exr")
    write_exr(path, layers, full_float=FULL_FLOAT, metadata={"qcusd:time": 3.0}, lossy_layers=LOSSY_LAYERS)
    back, header = read_exr(path)
    assert set(back) == set(layers)
    assert header["qcusd:time"] == 3.0
    for name, arr in layers.items():
        if name in FULL_FLOAT:
            np.testing.assert_array_equal(back[name], arr, err_msg=name)
        elif name.split(".")[0] in LOSSY_LAYERS and name.split(".")[-1] in ("R", "G", "B"):
            assert np.max(np.abs(back[name] - arr)) < 0.05, name
        else:
            np.testing.assert_array_equal(back[name], arr.astype(np.float16).astype(np.float32), err_msg=name)


def test_exr_is_readable_by_openimageio(tmp_path):
    import OpenImageIO as oiio

    path = str(tmp_path / "f.exr")
    write_exr(path, _layers())
    from qcusd.output import LOSSY_LAYERS

    write_exr(path, _layers(), lossy_layers=LOSSY_LAYERS)
    inp = oiio.ImageInput.open(path)
    assert inp is not None
    names = []
    sub = 0
    while inp.seek_subimage(sub, 0):  # the beauty and data parts
        names += list(inp.spec().channelnames)
        sub += 1
    inp.close()
    assert sub == 2 and sorted(names) == sorted(LAYERS)


def test_atomic_write_leaves_nothing_on_failure(tmp_path):
    target = tmp_path / "out.exr"
    with pytest.raises(RuntimeError):
        with atomic_path(str(target)) as tmp:
            with open(tmp, "wb") as f:
                f.write(b"half")
            raise RuntimeError("crash mid-write")
    assert os.listdir(tmp_path) == []


def test_bad_channel_shape_raises_before_writing(tmp_path):
    with pytest.raises(ValueError, match="comp.R"):
        write_exr(str(tmp_path / "x.exr"), {"comp.R": np.zeros((3, 3, 3))})
    assert os.listdir(tmp_path) == []


def test_encode_8bit_clamps_only_here_and_maps_nan_to_zero():
    v = np.array([-0.5, 0.0, 0.5, 1.0, 2.0, np.nan], dtype=np.float32)
    np.testing.assert_array_equal(encode_8bit(v), [0, 0, 128, 255, 255, 0])


def test_png_roundtrip_exact_for_8bit_values(tmp_path):
    img = (np.arange(4 * 5 * 3).reshape(4, 5, 3) % 256) / 255.0
    path = str(tmp_path / "p.png")
    write_png(path, img)
    np.testing.assert_allclose(read_image(path), img, atol=1e-6)


def _write_rgba(path, rgba):
    import OpenImageIO as oiio

    h, w, c = rgba.shape
    out = oiio.ImageOutput.create(path)
    spec = oiio.ImageSpec(w, h, c, oiio.UINT8)
    spec.attribute("oiio:UnassociatedAlpha", 1)
    out.open(path, spec)
    out.write_image(np.ascontiguousarray(np.rint(rgba * 255).astype(np.uint8)))
    out.close()


def test_straight_colour_with_alpha_is_not_premultiplied(tmp_path):
    img = np.ones((4, 6, 4), np.float32)
    img[:, :3, 3] = 0.0  # left half transparent, colour still white
    path = str(tmp_path / "rgba.png")
    _write_rgba(path, img)
    back = read_image(path)
    np.testing.assert_array_equal(back[..., :3], 1.0)
    np.testing.assert_array_equal(back[..., 3], img[..., 3])


def test_matte_uses_alpha_only_when_it_varies(tmp_path):
    from qcusd.imageio import read_matte

    rgb_matte = np.zeros((4, 6, 4), np.float32)
    rgb_matte[:, :3, :3] = 1.0
    rgb_matte[..., 3] = 1.0  # opaque alpha, the matte is in RGB
    _write_rgba(str(tmp_path / "a.png"), rgb_matte)
    np.testing.assert_array_equal(read_matte(str(tmp_path / "a.png")), rgb_matte[..., 0])
    alpha_matte = np.ones((4, 6, 4), np.float32)
    alpha_matte[:, 3:, 3] = 0.0
    _write_rgba(str(tmp_path / "b.png"), alpha_matte)
    np.testing.assert_array_equal(read_matte(str(tmp_path / "b.png")), alpha_matte[..., 3])


def test_depth_channel_found_by_layered_name(tmp_path):
    from qcusd.imageio import DEPTH_CHANNELS, read_channel

    h, w = 3, 4
    path = str(tmp_path / "d.exr")
    write_exr(path, {"R": np.full((h, w), 0.25), "G": np.zeros((h, w)), "B": np.zeros((h, w)),
                     "depth.Z": np.full((h, w), 5.0)}, half=False, compression="zip")
    np.testing.assert_array_equal(read_channel(path, DEPTH_CHANNELS), 5.0)
    path2 = str(tmp_path / "e.exr")
    write_exr(path2, {"R": np.full((h, w), 2.0), "G": np.zeros((h, w)), "B": np.zeros((h, w))},
              half=False, compression="zip")
    np.testing.assert_array_equal(read_channel(path2, DEPTH_CHANNELS), 2.0)  # ClearGrasp: depth in R


@pytest.mark.parametrize("compression", ["none", "zip", "zips", "piz", "rle", "dwaa", "dwab", "pxr24", "b44"])
def test_every_offered_compression_writes(tmp_path, compression):
    """Every --compression value qcusd offers writes a readable EXR ("none" is OpenEXR's
    NO_COMPRESSION, which once crashed the writer)."""
    from qcusd.imageio import EXR_COMPRESSIONS

    assert compression in EXR_COMPRESSIONS
    path = str(tmp_path / f"{compression}.exr")
    write_exr(path, {"ao.A": np.full((8, 8), 0.5, np.float32)}, compression=compression)
    back, _ = read_exr(path)
    np.testing.assert_allclose(back["ao.A"], 0.5, atol=1e-2)
