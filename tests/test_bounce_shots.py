"""The bounce-light truth shots end to end (issue 13): shots/ground_bounce and shots/bleed_wall
(plate and truth path-traced by Mitsuba's ``path``, see their make_shot.py) rendered by
``qcusd render`` beat the paste baseline, with ``qcusd eval``'s error budget covering their
changed region; and their truths show the effect each shot is made for (yellow bounce under
the sphere and a sunward side brighter than the sampled C(1,1); the wall and floor tinted
orange near the box)."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
from shotkit import REPO

from qcusd.cli import main
from qcusd.evaluate import PARTS, evaluate, geometry_from_exr
from qcusd.imageio import read_image
from qcusd.imageops import box_mean, dilate, erode

LUM = np.array([0.2126, 0.7152, 0.0722])
# measured (README "Example shots", 4 spp): ground_bounce +7.8 dB, bleed_wall +10.8 dB over paste
# (+1.5 and +6.7 dB before bounce light and bleeding)
MIN_GAIN = {"ground_bounce": 5.0, "bleed_wall": 7.5}
# each shot against the same render with the light between the real scene and the object off
# (qc:render:bounce = false): measured ground_bounce 20.98 → 27.70, bleed_wall 28.88 → 33.34 dB
MIN_EFFECT_GAIN = {"ground_bounce": 4.0, "bleed_wall": 3.0}


def folder(name):
    return os.path.join(REPO, "shots", name)


def image(name, file):
    return read_image(os.path.join(folder(name), file), channels=3)


def mask(name, file, level=0.5):
    return read_image(os.path.join(folder(name), file))[..., 0] > level


@pytest.fixture(scope="module", params=sorted(MIN_GAIN))
def rendered(request, tmp_path_factory):
    name = request.param
    out = tmp_path_factory.mktemp(name)
    assert main(["render", os.path.join(folder(name), "shot.usda"), "-o", str(out), "-q"]) == 0
    comp = read_image(str(out / f"{name}.0001.png"), channels=3)
    truth = image(name, "truth.png")
    geometry = geometry_from_exr(str(out / f"{name}.0001.exr"), truth.shape[:2])
    return name, evaluate(comp, truth, image(name, "plate.png"), mask(name, "truth_object_mask.png"), geometry)


def test_beats_paste_and_the_budget_covers_the_changed_region(rendered):
    name, r = rendered
    gain = r.row("composite").psnr_changed - r.row("paste").psnr_changed
    assert gain >= MIN_GAIN[name], (r.rows, gain)
    assert r.row("composite").psnr_frame > r.row("paste").psnr_frame
    assert [p.name for p in r.parts] == list(PARTS) and r.unavailable == {}
    assert sum(p.pixels for p in r.parts) == r.changed_pixels
    assert r.part("reflection").pixels == 0                       # no mirrors or glass
    assert r.part("object").pixels > 1000 and r.part("shadow").pixels > 500
    assert sum(p.share["composite"] for p in r.parts) == pytest.approx(1.0)


def test_bounce_light_and_bleeding_bring_the_shot_closer_to_the_truth(tmp_path, rendered):
    import shutil

    from pxr import Usd, UsdRender

    from qcusd import schema as qc

    name, on = rendered
    copy = tmp_path / name
    shutil.copytree(folder(name), copy)
    stage = Usd.Stage.Open(str(copy / "shot.usda"))
    settings = [p for p in stage.Traverse() if p.IsA(UsdRender.Settings)]
    prim = settings[0] if settings else UsdRender.Settings.Define(stage, "/Render/Settings").GetPrim()
    qc.RenderSettingsAPI.Apply(prim).CreateBounceAttr(False)
    stage.Save()
    assert main(["render", str(copy / "shot.usda"), "-o", str(copy / "out"), "-q"]) == 0
    off = evaluate(read_image(str(copy / "out" / f"{name}.0001.png"), channels=3), image(name, "truth.png"),
                   image(name, "plate.png"), mask(name, "truth_object_mask.png")).row("composite").psnr_changed
    assert on.row("composite").psnr_changed >= off + MIN_EFFECT_GAIN[name], (off, on.rows)


def test_ground_bounce_truth_shows_the_floors_bounce_and_the_sunward_side():
    truth = image("ground_bounce", "truth.png")
    obj = erode(mask("ground_bounce", "truth_object_mask.png"), 3)
    ys, _ = np.nonzero(obj)
    under = obj & (np.arange(truth.shape[0])[:, None] > ys.max() - 0.15 * (ys.max() - ys.min()))
    r, g, b = truth[under].mean(axis=0)
    assert r - b > 0.2 and g - b > 0.15                             # yellow (measured 0.40, 0.30)
    with open(os.path.join(folder("ground_bounce"), "samples.json")) as f:
        c11 = np.asarray(json.load(f)["material"]["c11"])
    lum = box_mean(truth @ LUM, 5)
    brightest = np.nanmax(np.where(erode(obj, 2), lum, np.nan))
    assert brightest > c11 @ LUM + 0.05                              # measured 0.97 against 0.85


def test_bleed_wall_truth_tints_the_wall_and_floor_near_the_box():
    truth, plate = image("bleed_wall", "truth.png"), image("bleed_wall", "plate.png")
    obj = mask("bleed_wall", "truth_object_mask.png")
    ring = dilate(obj, 12) & ~dilate(obj, 3) & mask("bleed_wall", "sun_shadow_mask.png", 0.999)
    for region in ("wall_mask.png", "ground_mask.png"):
        sel = ring & mask("bleed_wall", region, 0.99)
        ratio = (truth[sel] / plate[sel]).mean(axis=0)
        assert sel.sum() > 500 and ratio[0] > ratio[2] + 0.04, (region, ratio)  # measured +0.065, +0.075
