"""``qcusd material``: sampled controls into QcBarycentricMaterialAPI, swatch, bad input."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from pxr import Usd, UsdGeom
from shotkit import make_shot

import qcusd  # noqa: F401
from qcusd import schema as qc
from qcusd.cli import main
from qcusd.imageio import read_image, write_png
from qcusd.materials import rgb_to_hsv
from qcusd.shot import open_shot


def _shot_with_regions(folder):
    """A plate with three flat 8×8 regions: lit, shadow, contact (Table 9.1's cardboard)."""
    shot = make_shot(folder)
    plate = np.full((48, 64, 3), 0.5)
    plate[4:12, 4:12] = np.array([220, 200, 180]) / 255
    plate[20:28, 4:12] = np.array([100, 90, 90]) / 255
    plate[36:44, 4:12] = np.array([50, 30, 20]) / 255
    write_png(os.path.join(folder, "plate.png"), plate)
    stage = Usd.Stage.Open(shot)  # the ground proxy under the whole plate (the lit sample lies on it)
    ground = UsdGeom.Plane(stage.GetPrimAtPath("/Shot/Proxies/Ground"))
    ground.CreateWidthAttr(200.0)
    ground.CreateLengthAttr(200.0)
    stage.Save()
    return shot


ARGS = ["--lit", "8,8", "--shadow", "8,24", "--contact", "8,40"]


def test_material_from_regions_with_multiplication_and_swatch(tmp_path, capsys):
    shot = _shot_with_regions(str(tmp_path))
    sw = str(tmp_path / "swatch.png")
    rc = main(["material", shot, "--material", "/Shot/Materials/New", *ARGS, "--multiply", "0.5,1,1.5",
               "--swatch", sw, "--json"])
    assert rc == 0
    r = json.loads(capsys.readouterr().out)
    assert np.allclose(np.array(r["samples"]["lit"]) * 255, (220, 200, 180), atol=1e-3)
    c = {k: np.array(v) for k, v in r["controls"].items()}
    assert np.allclose(c["c11"] * 255, (110, 200, 270), atol=1e-3)
    assert np.allclose(c["c01"] * 255, (50, 90, 135), atol=1e-3)
    assert abs(rgb_to_hsv(c["c00"])[2] * 255 - 50) <= 1  # C(0,0) keeps its value
    # Ch. 9.3: the dummy C(1,0) = C(1,1) − C(0,1) + C(0,0) of the samples, multiplied by C_m
    c10_book = (np.array([220, 200, 180]) - np.array([100, 90, 90]) + np.array([50, 30, 20])) / 255
    assert np.allclose(c["c10"], c10_book * np.array([0.5, 1, 1.5]), atol=1e-6)
    s = open_shot(shot)
    new = next(m for m in s.materials if m.path == "/Shot/Materials/New") if any(
        m.path == "/Shot/Materials/New" for m in s.materials) else None
    stage = Usd.Stage.Open(shot)
    api = qc.BarycentricMaterialAPI(stage.GetPrimAtPath("/Shot/Materials/New"))
    assert api and np.allclose(api.GetC11Attr().Get(), c["c11"], atol=1e-6)
    assert new is None or np.allclose(new.c11, c["c11"], atol=1e-6)
    img = read_image(sw, channels=3)
    assert img.shape == (128, 128, 3)
    # the lit sample lies on the ground plane (normal +Z): its cosine to the sun is the sun's z, and
    # the material continues F above it (the "ray" form, Ch. 5)
    sun = next(l for l in s.indexed_lights if l.index == 0)
    cos = float(sun.direction[2] / np.linalg.norm(sun.direction))
    assert r["lit_cosine"] == pytest.approx(cos, abs=1e-5)
    assert tuple(api.GetIlluminationRangeAttr().Get()) == pytest.approx((0.0, cos), abs=1e-6)
    assert api.GetIlluminationFormAttr().Get() == "ray"


def test_hue_saturation_and_mix(tmp_path, capsys):
    shot = _shot_with_regions(str(tmp_path))
    assert main(["material", shot, "--material", "/Shot/Materials/Blue", *ARGS, "--hue", "180",
                 "--saturation", "1.2", "--mix", "/Shot/Materials/Object", "--mix-t", "0.25", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert any("hue +180" in s for s in r["steps"]) and any("T = 0.25" in s for s in r["steps"])


@pytest.mark.parametrize("extra,msg", [
    (["--lit", "0,0"], "outside"),
    (["--kernel", "4"], "odd"),
    (["--multiply", "1,2"], "expected r,g,b"),
    (["--mix", "/Shot/Nope"], "no QcBarycentricMaterialAPI"),
    (["--mix-t", "2"], "[0, 1]"),
    (["--swatch", "x.jpg"], ".png"),
    (["--swatch", "/nonexistent_qcusd_folder/s.png"], "no folder"),
])
def test_bad_input(tmp_path, capsys, extra, msg):
    shot = _shot_with_regions(str(tmp_path))
    with open(shot, "rb") as f:
        before = f.read()
    files = sorted(os.listdir(tmp_path))
    argv = ["material", shot, "--material", "/Shot/Materials/New", *ARGS, "--swatch", str(tmp_path / "s.png")]
    argv += extra
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err.startswith("qcusd: error:") and msg in err
    with open(shot, "rb") as f:
        assert f.read() == before
    assert sorted(os.listdir(tmp_path)) == files


def test_subprocess(tmp_path):
    shot = _shot_with_regions(str(tmp_path))
    run = subprocess.run([sys.executable, "-m", "qcusd", "material", shot, "--material", "/Shot/Materials/New",
                          *ARGS], capture_output=True, text=True, check=False)
    assert run.returncode == 0, run.stderr
    assert "C(1,1)" in run.stdout and "(×255: (220.0, 200.0, 180.0))" in run.stdout
    bad = subprocess.run([sys.executable, "-m", "qcusd", "material", shot, "--material", "rel/path", *ARGS],
                         capture_output=True, text=True, check=False)
    assert bad.returncode == 2 and "Traceback" not in bad.stderr


def test_suspicious_samples_are_warned_about():
    from qcusd.materials.authoring import _warnings
    from qcusd.materials.diffuse import DiffuseModel

    fine = {"lit": [0.8, 0.7, 0.6], "shadow": [0.3, 0.3, 0.35], "contact": [0.1, 0.1, 0.12]}
    model = DiffuseModel.from_samples(*(np.array(fine[k]) for k in ("lit", "shadow", "contact")))
    assert _warnings(fine, model) == []
    swapped = dict(fine, contact=[0.9, 0.1, 0.12])  # a contact pixel picked on something bright
    model = DiffuseModel.from_samples(*(np.array(swapped[k]) for k in ("lit", "shadow", "contact")))
    w = _warnings(swapped, model)
    assert any("contact sample is brighter than the shadow one in R" in x for x in w)
    assert any("leaves [0, 1]" in x for x in w)
