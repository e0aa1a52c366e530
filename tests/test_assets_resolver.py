"""Assets through USD's resolver (issue 14, part 4): images decoded from the bytes Ar reads, so a
.usdz-packaged shot renders like the unpacked one; the untrusted-input rules kept for packages
(a packaged layer's asset that resolves outside its package is refused; sizes bounded first)."""

from __future__ import annotations

import dataclasses
import glob
import os
import shutil
import struct
import subprocess
import sys
import zlib

import numpy as np
import OpenEXR
import OpenImageIO as oiio
import pytest
from shotkit import REPO, make_shot

from qcusd.batch import BatchOptions, run_batch
from qcusd.exceptions import ImageError
from qcusd.imageio import ImageBytes, image_info, read_channel, read_image, read_matte
from qcusd.imageio import read_exr
from qcusd.limits import IMAGE_PIXELS_ENV
from qcusd.reading.assets import asset_exists, read_asset
from qcusd.shot import open_shot, read_shot

from pxr import Sdf, UsdUtils

SUNLIT_BOX = os.path.join(REPO, "shots", "sunlit_box", "shot.usda")


def _png_bytes(path, pixels: np.ndarray) -> bytes:
    """An 8-bit PNG written by OpenImageIO (not by qcusd), returned as its bytes."""
    h, w, c = pixels.shape
    out = oiio.ImageOutput.create(path)
    assert out.open(path, oiio.ImageSpec(w, h, c, oiio.UINT8))
    assert out.write_image(np.ascontiguousarray(pixels))
    out.close()
    with open(path, "rb") as f:
        return f.read()


def test_png_bytes_decode_to_their_8bit_values(tmp_path):
    """Known values: v/255 for every 8-bit code, from memory exactly as from the file."""
    codes = np.arange(256, dtype=np.uint8).reshape(16, 16, 1).repeat(3, axis=2)
    codes[..., 1] = 255 - codes[..., 0]
    data = _png_bytes(str(tmp_path / "ramp.png"), codes)
    img = read_image(ImageBytes("ramp.png", data))
    assert img.dtype == np.float32 and img.shape == (16, 16, 3)
    # OpenImageIO multiplies by 1/255 in float: within one float32 ulp of v/255
    np.testing.assert_allclose(img, codes.astype(np.float64) / 255, rtol=2e-7, atol=0)
    np.testing.assert_array_equal(img, read_image(str(tmp_path / "ramp.png")))
    info = image_info(ImageBytes("ramp.png", data))
    assert (info.width, info.height, info.channels, info.format) == (16, 16, ("R", "G", "B"), "uint8")


def test_exr_bytes_keep_float_values_nan_and_named_channels(tmp_path):
    """A float EXR written by OpenEXR: values (NaN included) and a depth.Z channel come back as
    stored; a single channel is repeated when three are asked for."""
    z = np.array([[0.25, np.nan, 1e6], [-3.0, 0.0, 7.5]], dtype=np.float32)
    path = str(tmp_path / "depth.exr")
    with OpenEXR.File({"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage},
                      {"depth.Z": z}) as f:
        f.write(path)
    src = ImageBytes(path, open(path, "rb").read())
    got = read_channel(src, ("Z",))
    np.testing.assert_array_equal(got, z)  # NaN in the same place, every other value exact
    rgb = read_image(src, channels=3)
    assert rgb.shape == (2, 3, 3) and np.array_equal(rgb[..., 2], z, equal_nan=True)
    np.testing.assert_array_equal(read_matte(src), z)


def _huge_png(tmp_path, width: int, height: int) -> bytes:
    """A real 4×4 PNG (written by OpenImageIO) whose IHDR is patched to claim width × height."""
    data = bytearray(_png_bytes(str(tmp_path / "small.png"), np.zeros((4, 4, 3), np.uint8)))
    at = data.index(b"IHDR")
    data[at + 4:at + 12] = struct.pack(">II", width, height)
    data[at + 17:at + 21] = struct.pack(">I", zlib.crc32(bytes(data[at:at + 17])))
    return bytes(data)


def test_gigapixel_header_in_memory_is_refused_before_decoding(tmp_path):
    data = _huge_png(tmp_path, 100_000, 100_000)
    # OpenImageIO's PNG reader (chosen by the suffix, as by a file's extension) refuses it first
    with pytest.raises(ImageError, match=r"^huge\.png: not a readable image \(Uncompressed image size"):
        read_image(ImageBytes("huge.png", data, ".png"))


def test_unreadable_bytes_are_named_by_the_asset_not_the_memory_file():
    with pytest.raises(ImageError) as err:
        read_image(ImageBytes("pkg.usdz[garbage.png]", b"not an image at all"))
    assert str(err.value).startswith("pkg.usdz[garbage.png]: not a readable image (")
    assert "/proc/self/fd" not in str(err.value) and "\n" not in str(err.value)


def test_asset_larger_than_any_image_within_limits_is_refused_before_reading(tmp_path, monkeypatch):
    """With a 16-pixel limit an asset may hold 16·16 bytes + 1 MiB; a 2 MiB file is refused by
    its size, before its bytes are read."""
    big = tmp_path / "big.png"
    big.write_bytes(b"\0" * (2 << 20))
    monkeypatch.setenv(IMAGE_PIXELS_ENV, "16")
    with pytest.raises(ImageError, match=r"big\.png: 2097152 bytes, over the limit of 1048832"):
        read_asset(str(big))


def test_read_asset_keeps_the_file_rules(tmp_path):
    """A FIFO (would block), a folder and /proc are refused before USD's resolver opens them."""
    fifo = tmp_path / "p.png"
    os.mkfifo(fifo)
    assert not asset_exists(str(fifo))
    with pytest.raises(ImageError, match="no such file"):
        read_asset(str(fifo))
    with pytest.raises(ImageError, match="is a folder"):
        read_asset(str(tmp_path))
    with pytest.raises(ImageError, match="under /proc"):
        read_asset("/proc/self/status")


def _package(shot: str, usdz: str) -> str:
    assert UsdUtils.CreateNewUsdzPackage(Sdf.AssetPath(shot), usdz)
    return usdz


def _render(shot: str, out: str) -> dict[str, np.ndarray]:
    assert run_batch(shot, BatchOptions(out_dir=out, in_process=True, progress=False)) == 0
    exrs = [f for f in os.listdir(out) if f.endswith(".exr")]
    assert len(exrs) == 1, exrs
    return read_exr(os.path.join(out, exrs[0]))[0]


def test_usdz_packaged_shot_renders_bit_identical_to_the_unpacked_one(tmp_path):
    """sunlit_box packed by USD's own packager: its plate, shadow mask and masks are read from
    inside the package (`sunlit_box.usdz[plate.png]`), in-process and as the console tool, and
    every EXR channel equals the unpacked shot's bit for bit (same bytes decoded, same scene)."""
    usdz = _package(SUNLIT_BOX, str(tmp_path / "sunlit_box.usdz"))
    shot = open_shot(usdz)
    assert shot.plate.path == f"{usdz}[plate.png]"
    sun = next(light for light in shot.lights if light.shadow_mask is not None)
    assert 0 < float(sun.shadow_mask.mean()) < 1  # sun_shadow_mask.png, read from the package
    assert shot.files()[1] == [usdz]  # the package is the file the assets' bytes come from
    ref = _render(SUNLIT_BOX, str(tmp_path / "ref"))
    packed = _render(usdz, str(tmp_path / "packed"))
    assert sorted(packed) == sorted(ref)
    for name in ref:
        assert np.array_equal(packed[name], ref[name], equal_nan=True), name
    out = tmp_path / "sub"
    run = subprocess.run([sys.executable, "-m", "qcusd", "render", usdz, "-o", str(out), "-q"],
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    sub = read_exr(str(out / "sunlit_box.0001.exr"))[0]
    for name in ref:
        assert np.array_equal(sub[name], ref[name], equal_nan=True), name


def _leaves(value, where="frame"):
    """Every array and number inside a frame's plain values (dataclasses, lists, dicts), by where
    it sits; strings are left out (a packaged asset's path names the package)."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        for f in dataclasses.fields(value):
            yield from _leaves(getattr(value, f.name), f"{where}.{f.name}")
    elif isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            yield from _leaves(v, f"{where}[{i}]")
    elif isinstance(value, dict):
        for k, v in value.items():
            yield from _leaves(v, f"{where}[{k!r}]")
    elif isinstance(value, (np.ndarray, int, float, bool)) or value is None:
        yield where, value


@pytest.mark.parametrize("shot", sorted(glob.glob(os.path.join(REPO, "shots", "*", "shot.usda"))),
                         ids=lambda p: os.path.basename(os.path.dirname(p)))
def test_every_bundled_shot_packaged_reads_the_same_frame(tmp_path, shot):
    """Each bundled shot packed by UsdUtils.CreateNewUsdzPackage (plates, caustic-free plate,
    masks, depth EXRs, normal maps, shadow masks, regions and referenced assets inside it) reads
    without a problem, and its first frame holds the same arrays and numbers, bit for bit, as the
    unpacked shot's."""
    usdz = _package(shot, str(tmp_path / "shot.usdz"))
    packed = read_shot(usdz)
    assert not [str(p) for p in packed.problems]
    ref = dict(_leaves(read_shot(shot).frame(1.0)))
    got = dict(_leaves(packed.frame(1.0)))
    assert got.keys() == ref.keys()
    arrays = 0
    for where, value in ref.items():
        if isinstance(value, np.ndarray):
            assert got[where].dtype == value.dtype and np.array_equal(got[where], value, equal_nan=True), where
            arrays += 1
        else:
            assert got[where] == value, where
    assert arrays >= 5  # the plate, meshes, masks... were compared


def test_usdz_time_sampled_plate_reads_each_frame_from_the_package(tmp_path):
    """A plate whose qc:file is time-sampled, packaged: each frame's pixels are its own file's."""
    folder = tmp_path / "seq"
    shot = make_shot(str(folder))
    rng = np.random.default_rng(3)
    frames = {}
    for t in (1, 2):
        codes = (rng.random((48, 64, 3)) * 255).astype(np.uint8)
        _png_bytes(str(folder / f"plate_{t}.png"), codes)
        frames[t] = codes.astype(np.float32) / np.float32(255)
    layer = Sdf.Layer.FindOrOpen(shot)
    layer.startTimeCode, layer.endTimeCode = 1, 2
    attr = layer.GetAttributeAtPath("/Shot/Plate.qc:file")
    for t in (1, 2):
        layer.SetTimeSample(attr.path, t, Sdf.AssetPath(f"./plate_{t}.png"))
    layer.Save()
    usdz = _package(shot, str(tmp_path / "seq.usdz"))
    packed = open_shot(usdz)
    assert packed.plate.files_by_time == {1.0: f"{usdz}[plate_1.png]", 2.0: f"{usdz}[plate_2.png]"}
    unpacked = open_shot(shot)
    for t in (1, 2):
        np.testing.assert_allclose(packed.plate.pixels(t), frames[t], rtol=2e-7, atol=0)
        np.testing.assert_array_equal(packed.plate.pixels(t), unpacked.plate.pixels(t))


def _zip_shot(usdz: str, layer_text: str, files: dict[str, str]) -> None:
    """A .usdz written with USD's zip writer: the layer and the named files, as they are."""
    writer = Sdf.ZipFileWriter.CreateNew(usdz)
    folder = os.path.dirname(usdz)
    root = os.path.join(folder, "root.usda")
    with open(root, "w") as f:
        f.write(layer_text)
    writer.AddFile(root, "shot.usda")
    for src, name in files.items():
        writer.AddFile(src, name)
    writer.Save()


def test_packaged_asset_that_escapes_its_package_is_refused(tmp_path):
    """A packaged layer's absolute asset path resolves, for USD, to that file outside the
    package; qcusd refuses it (a packaged shot is self-contained) and names the attribute, the
    asset and the package. (USD keeps `@../x.png@` inside the package: it does not resolve.)"""
    src = tmp_path / "src"
    shot = make_shot(str(src))
    pack = tmp_path / "pack"
    pack.mkdir()
    outside = tmp_path / "outside.png"
    shutil.copy(src / "sunmask.png", outside)
    text = open(shot).read().replace("@./sunmask.png@", f"@{outside}@")
    assert f"@{outside}@" in text
    usdz = str(pack / "shot.usdz")
    _zip_shot(usdz, text, {str(src / "plate.png"): "plate.png"})
    problems = [str(p) for p in read_shot(usdz).problems]
    escaped = [p for p in problems if "outside the package" in p]
    assert len(escaped) == 1 and len(problems) == 1, problems
    assert "qc:light:shadowMask" in escaped[0] and f"@{outside}@" in escaped[0] and usdz in escaped[0]
    run = subprocess.run([sys.executable, "-m", "qcusd", "render", usdz, "-o", str(tmp_path / "out"), "-q"],
                         capture_output=True, text=True, timeout=600)
    lines = run.stderr.strip().splitlines()
    assert run.returncode == 2 and len(lines) == 1 and lines[0].startswith("qcusd: error: "), run.stderr
    assert "outside the package" in lines[0] and not (tmp_path / "out").exists()
    # the same layer unpacked reads the absolute path, as USD does (README: it reads what it names)
    loose = tmp_path / "loose.usda"
    loose.write_text(text)
    shutil.copy(src / "plate.png", tmp_path / "plate.png")
    assert not read_shot(str(loose)).problems


def test_header_is_read_from_the_first_bytes_and_falls_back_to_the_whole_asset(tmp_path, monkeypatch):
    """A plate sequence's every frame is checked before rendering: the header comes from the
    asset's first HEADER_BYTES (the same header as OpenImageIO reads from the file), and from the
    whole asset when those bytes are too few to decode."""
    from qcusd.reading import assets

    path = str(tmp_path / "noise.exr")
    rng = np.random.default_rng(5)
    with OpenEXR.File({"compression": OpenEXR.NO_COMPRESSION, "type": OpenEXR.scanlineimage},
                      {"RGB": rng.random((300, 400, 3), dtype=np.float32)}) as f:
        f.write(path)
    size = os.path.getsize(path)
    assert size > assets.HEADER_BYTES
    head = read_asset(path, header_only=True)
    assert head.data == open(path, "rb").read()[:assets.HEADER_BYTES]
    truth = image_info(path)  # OpenImageIO on the file itself
    assert assets.asset_header(path) == truth
    monkeypatch.setattr(assets, "HEADER_BYTES", 16)  # not even the EXR magic and version
    with pytest.raises(ImageError):
        image_info(read_asset(path, header_only=True))
    assert assets.asset_header(path) == truth
