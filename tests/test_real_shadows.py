"""``qcusd shadows``: real shadows found in a plate made here — a ground lit unevenly, a sun
shadow turned blue by the sky, and a dark grey-brown material patch that is no shadow."""

from __future__ import annotations

import json

import numpy as np
import pytest
from pxr import Gf, Usd, UsdGeom, Vt
from shotkit import make_shot

import qcusd  # noqa: F401
from qcusd import schema as qc
from qcusd.authoring.real_shadows import find_real_shadows
from qcusd.lit_reference import lit_reference
from qcusd.cli import main
from qcusd.composite.encoding import linear_to_srgb, srgb_to_linear
from qcusd.exceptions import AuthoringError, QcusdError
from qcusd.imageio import read_image, write_png

W, H = 96, 64
LIT = np.array([0.60, 0.55, 0.50])  # linear, at the left edge; the light falls off to the right
SHADOW_TINT = np.array([0.30, 0.34, 0.45])  # sky-lit umbra / sun-lit, per channel
SHADOW = (slice(20, 44), slice(30, 60))
MATERIAL = (slice(8, 20), slice(70, 88))  # dark and brownish: not the shadow's blue


def plate_linear():
    x = (np.arange(W) + 0.5) / W
    rgb = np.broadcast_to(LIT * (1.0 - 0.35 * x)[:, None], (H, W, 3)).copy()
    rgb *= 1.0 + 0.03 * np.random.default_rng(2).standard_normal((H, W, 1))  # texture
    rgb[SHADOW] *= SHADOW_TINT
    rgb[MATERIAL] *= np.array([0.40, 0.30, 0.22])
    return rgb


def truth():
    t = np.zeros((H, W), bool)
    t[SHADOW] = True
    return t


def test_finds_the_shadow_and_not_the_dark_material():
    labels = np.zeros((H, W), int)
    found = find_real_shadows(plate_linear(), labels, LIT, LIT * SHADOW_TINT, radius=16)
    shadow = found.mask < 0.5
    iou = (shadow & truth()).sum() / (shadow | truth()).sum()
    assert iou > 0.9, iou
    assert not shadow[MATERIAL].any() and found.rejected_by_colour >= 0.9 * shadow[MATERIAL].size
    assert found.shadow_ratio == pytest.approx((LIT * SHADOW_TINT) @ [0.2126, 0.7152, 0.0722] / (LIT @ [0.2126, 0.7152, 0.0722]))
    # the ratio is 1 where lit and the shadow ratio in the umbra, despite the light's falloff
    core = (slice(26, 38), slice(36, 54))
    # (measured: 6 % low, the 60-95th percentile reference sits above the mean lit level)
    assert np.nanmedian(found.ratio[core]) == pytest.approx(found.shadow_ratio, rel=0.08)
    assert np.nanmedian(found.ratio[50:, :]) == pytest.approx(1.0, abs=0.05)


def test_reference_follows_each_receiver_and_skips_unlabelled_pixels():
    rgb = np.ones((H, W, 3))
    rgb[:, W // 2:] = 0.25  # a second receiver, darker
    labels = np.zeros((H, W), int)
    labels[:, W // 2:] = 1
    labels[:4] = -1
    ref = lit_reference(rgb, labels, 16)
    assert np.allclose(ref[10:, : W // 2 - 1], 1.0) and np.allclose(ref[10:, W // 2 + 1:], 0.25)
    assert np.isnan(ref[:4]).all()
    with pytest.raises(QcusdError, match="--radius 2"):
        lit_reference(rgb, labels, 2)
    with pytest.raises(AuthoringError, match="darker shadow"):
        find_real_shadows(rgb, labels, LIT, LIT, radius=16)


def test_command_writes_mask_ratio_and_sets_the_light(tmp_path, capsys):
    shot = make_shot(str(tmp_path), plate_size=(W, H))
    write_png(str(tmp_path / "plate.png"), linear_to_srgb(plate_linear()))
    stage = Usd.Stage.Open(shot)
    ground = UsdGeom.Plane(stage.GetPrimAtPath("/Shot/Proxies/Ground"))
    ground.CreateWidthAttr(1000.0)  # the default orthographic camera: 1 unit = 1 pixel
    ground.CreateLengthAttr(1000.0)
    model = qc.ShadowModel(stage.GetPrimAtPath("/Shot/ShadowModels/Ground"))
    model.CreateColorsAttr(Vt.Vec3fArray([Gf.Vec3f(*map(float, linear_to_srgb(LIT * SHADOW_TINT))),
                                          Gf.Vec3f(*map(float, linear_to_srgb(LIT)))]))
    stage.GetRootLayer().Save()
    before = open(shot, "rb").read()
    assert main(["shadows", shot, "--light", "Nope"]) == 2
    assert "no such light" in capsys.readouterr().err
    assert main(["shadows", shot, "--light", "Sun", "--radius", "16", "--dry-run"]) == 0
    assert not (tmp_path / "Sun_shadow_mask.png").exists() and open(shot, "rb").read() == before
    capsys.readouterr()
    assert main(["shadows", shot, "--light", "Sun", "--radius", "16", "--set", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    mask = read_image(str(tmp_path / "Sun_shadow_mask.png"))[..., 0] < 0.5
    assert (mask & truth()).sum() / (mask | truth()).sum() > 0.85
    ratio = read_image(str(tmp_path / "Sun_ratio.exr"))
    assert ratio.shape[:2] == (H, W) and r["set"]
    stage = Usd.Stage.Open(shot)
    sun = qc.LightAPI(stage.GetPrimAtPath("/Shot/Lights/Sun"))
    assert sun.GetShadowMaskAttr().Get().path == "./Sun_shadow_mask.png"
