"""``qcusd report``: contact sheet and the qualitative-consistency numbers (Ch. 3)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from shotkit import REPO

from qcusd.cli import main
from qcusd.imageio import read_image
from qcusd.report import (
    predicted_change,
    object_monotonicity,
    outside_proportionality,
    plate_shadow_ratios,
    shadow_ratios,
)

CAUSTICS = os.path.join(REPO, "shots", "caustics", "shot.usda")


def test_outside_proportionality_detects_a_non_monotone_change():
    rng = np.random.default_rng(0)
    plate = rng.random((20, 20, 3)).astype(np.float32)
    changed = np.zeros((20, 20), bool)
    changed[5:10, 5:10] = True
    comp = plate.copy()
    comp[changed] = 0.0  # anything inside the changed region is fine
    assert outside_proportionality(comp, plate, changed)["min"] == 1.0
    comp2 = comp.copy()
    comp2[0, 0] = 1.0 - comp2[0, 0]  # one pixel outside, order broken
    assert outside_proportionality(comp2, plate, changed)["min"] < 1.0
    # a monotone regrade outside (gamma) is still qualitatively proportional
    assert outside_proportionality(np.where(changed[..., None], comp, plate ** 0.5), plate, changed)["min"] == 1.0


def test_predicted_change_and_monotonicity():
    shadow = np.ones((1, 6, 6), np.float32)
    shadow[0, 2, 2] = 0.0
    ao = np.ones((6, 6), np.float32)
    alpha = np.zeros((6, 6), np.float32)
    m = predicted_change(shadow, ao, alpha, radius=1)
    assert m.sum() == 9 and m[2, 2]
    t = np.linspace(0, 1, 36).reshape(6, 6)
    a = np.full((6, 6), 0.5)
    obj = np.ones((6, 6, 4))
    obj[..., :3] = (0.1 + 0.8 * t)[..., None]
    assert object_monotonicity(obj, t, a)["joint"] == 1.0
    obj[..., :3] = (0.9 - 0.8 * t)[..., None]
    assert object_monotonicity(obj, t, a)["joint"] < 0.01


@pytest.mark.skipif(not os.path.isfile(CAUSTICS), reason="example shot missing")
def test_report_on_the_caustics_shot(tmp_path, capsys):
    out = str(tmp_path / "sheet.png")
    assert main(["report", CAUSTICS, "1", "-o", out, "--json", "--spp", "1"]) == 0
    r = json.loads(capsys.readouterr().out)
    p = r["proportionality_outside"]
    assert p["R"] == p["G"] == p["B"] == 1.0 and p["max_abs_difference"] == 0.0
    # measured against the caustic-free plate's real shadow (the caustic brightens the plate's)
    assert r["shadow_ratios"] and all(row["reference"] == "plate shadows" for row in r["shadow_ratios"])
    assert r["shadow_ratio_difference"]["max"] < 0.05
    # the book's models are monotone in (t_i, a); the gathered bounce light, of varying colour, is a
    # further input (its luminance joins the order) that can reorder a few pairs: measured 0.998
    assert r["object_monotonicity"]["joint"] >= 0.99
    sheet = read_image(out, channels=3)
    assert sheet.shape[0] > 100 and sheet.shape[1] >= 4 * 160
    assert "|composite - plate| x4" in r["tiles"] and "shadow.L0" in r["tiles"]


@pytest.mark.skipif(not os.path.isfile(CAUSTICS), reason="example shot missing")
def test_report_from_an_exr_as_subprocess(tmp_path):
    render = subprocess.run([sys.executable, "-m", "qcusd", "render", CAUSTICS, "-o", str(tmp_path), "-q",
                             "--spp", "1", "--compression", "zip"], capture_output=True, text=True, check=False)
    assert render.returncode == 0, render.stderr
    exr = str(tmp_path / "caustics.0001.exr")
    out = str(tmp_path / "r.png")
    run = subprocess.run([sys.executable, "-m", "qcusd", "report", CAUSTICS, "1", "--exr", exr, "-o", out],
                         capture_output=True, text=True, check=False)
    assert run.returncode == 0, run.stderr
    assert "(a) qualitative proportionality" in run.stdout and os.path.isfile(out)
    j = json.loads(run.stdout[run.stdout.index("{"):])
    assert j["source"] == exr and j["object_monotonicity"]["pixels"] > 0


def test_report_on_a_lossy_exr_passes_a_and_crops_at_full_resolution(tmp_path, capsys):
    """A default (DWAA) render's EXR: its lossy noise far from the object must not fail (a); the
    sheet shows the --crop rectangle at full resolution."""
    assert main(["render", CAUSTICS, "-o", str(tmp_path), "-q", "--spp", "1", "--compression", "dwaa"]) == 0
    capsys.readouterr()
    out = str(tmp_path / "r.png")
    assert main(["report", CAUSTICS, "1", "--exr", str(tmp_path / "caustics.0001.exr"), "-o", out, "--json",
                 "--crop", "40,30,200,120"]) == 0
    r = json.loads(capsys.readouterr().out)
    p = r["proportionality_outside"]
    assert r["lossy_tolerance"] > 0 and min(p["R"], p["G"], p["B"]) == 1.0
    from qcusd.imageio import image_info
    from qcusd.report.sheet import LABEL_HEIGHT

    info = image_info(out)
    rows = -(-len(r["tiles"]) // 4)
    assert info.width == 4 * (200 + 4) + 4 and info.height == rows * (120 + LABEL_HEIGHT + 4) + 4
    assert main(["report", CAUSTICS, "1", "--exr", str(tmp_path / "caustics.0001.exr"), "-o", out,
                 "--crop", "600,30,200,120"]) == 2
    assert "--crop 600,30,200,120: expected a rectangle inside" in capsys.readouterr().err


@pytest.mark.parametrize("argv,msg", [
    (["x"], "expected a number"),
    (["7"], "not one of the shot's frames"),
    (["1", "-o", "sheet.jpg"], ".png"),
    (["1", "--exr", "missing.exr"], "missing.exr"),
    (["1", "-o", "nowhere/sheet.png"], "no folder"),
])
def test_bad_input(tmp_path, capsys, argv, msg):
    before = sorted(os.listdir(tmp_path))
    args = ["report", CAUSTICS] + [a if not a.endswith((".jpg", ".exr", "nowhere/sheet.png")) else str(tmp_path / a)
                                   for a in argv]
    if "-o" not in args:
        args += ["-o", str(tmp_path / "sheet.png")]
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err.startswith("qcusd: error:") and msg in err
    assert sorted(os.listdir(tmp_path)) == before


def _sunlit_ground(ratio_real, ratio_new, *, h=40, w=60, noise=0.0, seed=0):
    """A uniform ground (lit colour F(1)) under one light with a real shadow of it in the plate
    (ratio ``ratio_real``) and a new shadow of light 0 in the composite (ratio ``ratio_new``)."""
    from qcusd.values import LightSpec, ShadowModelSpec

    rng = np.random.default_rng(seed)
    lit = np.array([0.7, 0.6, 0.5])
    plate = np.broadcast_to(lit, (h, w, 3)).copy()
    mask = np.ones((h, w), np.float32)
    mask[5:20, 5:25] = 0.0  # the plate's own shadow of light 0
    plate[mask == 0] = lit * np.asarray(ratio_real)
    plate *= 1 + noise * rng.standard_normal(plate.shape)
    shadow = np.ones((1, h, w), np.float32)
    shadow[0, 25:38, 30:55] = 0.0  # the new shadow, on pixels the plate shows lit
    comp = plate.copy()
    comp[shadow[0] == 0] *= np.asarray(ratio_new)
    ao = np.ones((h, w), np.float32)
    alpha = np.zeros((h, w), np.float32)
    light = LightSpec("/L0", "distant", index=0, direction=np.array([0, 1.0, 0]), shadow_mask=mask)
    # the sampled colours are deliberately off (ratio 0.5) so that a test can tell them from the plate's
    sm = ShadowModelSpec("/Ground", [0], np.array([lit * 0.5, lit]))
    return comp, plate, shadow, ao, alpha, [light], [sm]


def test_shadow_ratios_are_measured_against_the_plates_real_shadows():
    real = (0.30, 0.35, 0.45)
    comp, plate, shadow, ao, alpha, lights, sms = _sunlit_ground(real, real, noise=0.01)
    rows = shadow_ratios(comp, plate, shadow, ao, alpha, lights, sms, lambda k: np.ones(ao.shape, bool))
    (row,) = rows
    assert row["reference"] == "plate shadows" and row["combination"] == "0"
    assert np.allclose(row["plate_ratio"], real, atol=0.01)
    assert np.allclose(row["ratio"], real, atol=1e-6) and row["max_difference"] < 0.01
    assert np.allclose(row["model_ratio"], 0.5) and abs(row["model_vs_plate"] - 0.2) < 0.01
    # a new shadow too blue by 0.1 in B is reported as 0.1 off
    comp2, *_ = _sunlit_ground(real, (0.30, 0.35, 0.55))
    (row2,) = shadow_ratios(comp2, plate, shadow, ao, alpha, lights, sms, lambda k: np.ones(ao.shape, bool))
    assert abs(row2["max_difference"] - 0.1) < 0.01 and abs(row2["mean_difference"] - 0.1 / 3) < 0.01


def test_shadow_ratios_without_a_real_shadow_claim_no_match():
    """Without a real shadow in the plate there is nothing to check the new shadow against: its
    ratio is the sampled colours' by construction, so (b) must not report a "match" of 0."""
    comp, plate, shadow, ao, alpha, lights, sms = _sunlit_ground((0.3, 0.3, 0.3), (0.5, 0.5, 0.5))
    lights[0].shadow_mask = None  # the plate shows no shadow of that light
    plate = np.broadcast_to(plate[0, 0], plate.shape).copy()
    comp = plate.copy()
    comp[shadow[0] == 0] *= 0.5
    (row,) = shadow_ratios(comp, plate, shadow, ao, alpha, lights, sms, lambda k: np.ones(ao.shape, bool))
    assert row["reference"] is None and row["plate_ratio"] is None
    assert row["mean_difference"] is None and row["max_difference"] is None
    assert np.allclose(row["ratio"], 0.5, atol=1e-6)


def test_plate_shadow_ratios_leave_out_mask_edges():
    plate = np.full((30, 30, 3), 0.8)
    mask = np.ones((30, 30))
    mask[10:20, 10:20] = 0.0
    plate[10:20, 10:20] = 0.2
    plate[10, 10:20] = 0.8  # a mis-registered mask edge: the plate is lit on the mask's first row
    r = plate_shadow_ratios(plate, np.ones((30, 30), bool), [mask], min_pixels=4, radius=10)
    ratio, count = r[0]
    assert np.allclose(ratio, 0.25) and count == 36  # the inner 6x6 after a 2-px erosion


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_plate_shadow_ratios_leave_out_non_finite_pixels(bad):
    """A dead pixel (NaN/inf) in the lit part or in the shadow is left out — it does not spoil
    the windows around it (a cumulative sum would carry it across the plate)."""
    plate = np.full((40, 40, 3), 0.8)
    mask = np.ones((40, 40))
    mask[10:20, 10:20] = 0.0
    plate[10:20, 10:20] = 0.2
    plate[2, 2] = bad  # lit
    plate[14, 14] = bad  # in the shadow
    (ratio, count), = plate_shadow_ratios(plate, np.ones((40, 40), bool), [mask], min_pixels=4,
                                          radius=10).values()
    assert np.allclose(ratio, 0.25) and count == 35
    # a shadow made only of NaN has no ratio: the combination is absent (the sampled colours are used)
    plate[10:20, 10:20] = np.nan
    assert plate_shadow_ratios(plate, np.ones((40, 40), bool), [mask], min_pixels=4, radius=10) == {}


def test_plate_shadow_ratios_two_lights_in_bit_order():
    """Light i is bit i (1 = lit): the plate shows 01 (L0 lit, L1 blocked), 10 and 00."""
    h, w = 60, 90
    lit = np.array([0.8, 0.7, 0.6])
    f = {0b11: 1.0, 0b01: np.array([0.6, 0.65, 0.7]), 0b10: np.array([0.5, 0.4, 0.3]),
         0b00: np.array([0.1, 0.12, 0.15])}
    m0 = np.ones((h, w))
    m1 = np.ones((h, w))
    m1[10:50, 10:40] = 0.0  # L1 blocked (combination 01 where L0 is lit)
    m0[10:50, 30:70] = 0.0  # L0 blocked (10 where L1 is lit, 00 where both are)
    plate = np.broadcast_to(lit, (h, w, 3)).copy()
    for idx, ratio in f.items():
        sel = ((m0 > 0.5) == bool(idx & 1)) & ((m1 > 0.5) == bool(idx & 2))
        plate[sel] = lit * ratio
    got = plate_shadow_ratios(plate, np.ones((h, w), bool), [m0, m1], min_pixels=10, radius=30)
    assert sorted(got) == [0b00, 0b01, 0b10]
    for idx in (0b00, 0b01, 0b10):
        assert np.allclose(got[idx][0], f[idx], atol=1e-9), idx


def test_object_monotonicity_takes_every_light():
    rng = np.random.default_rng(1)
    t = rng.random((2, 20, 20))
    a = rng.random((20, 20))
    obj = np.ones((20, 20, 4))
    obj[..., :3] = (0.05 + 0.2 * t[0] + 0.6 * t[1] + 0.1 * a)[..., None]  # monotone in t0, t1, a
    m = object_monotonicity(obj, t, a)
    assert m["joint"] == 1.0 and m["joint_pairs"] > 1000
    assert object_monotonicity(obj, t[0], a)["joint"] < 0.95  # light 1 alone would look non-monotone
    obj[..., :3] = (0.9 - 0.6 * t[1] + 0.2 * t[0])[..., None]  # darker where light 1 is brighter
    assert object_monotonicity(obj, t, a)["joint"] < 0.9


def test_plate_shadow_ratios_follow_a_lights_fall_off():
    """A point light's fall-off across the ground: the shadow at the dim end still measures its
    own ratio (a global lit median would read it 40 % too dark)."""
    h, w = 40, 120
    falloff = np.linspace(1.0, 0.4, w)[None, :, None]
    plate = np.broadcast_to(np.array([0.8, 0.7, 0.6]) * falloff, (h, w, 3)).copy()
    mask = np.ones((h, w))
    mask[10:30, 95:110] = 0.0
    plate[mask == 0] *= 0.3
    ratio, _ = plate_shadow_ratios(plate, np.ones((h, w), bool), [mask], radius=12)[0]
    assert np.allclose(ratio, 0.3, atol=0.01)


def test_contact_sheet_labels_every_tile():
    from qcusd.report.sheet import LABEL_HEIGHT, contact_sheet

    tiles = [("plate", np.zeros((40, 60, 3))), ("shadow.L0", np.ones((40, 60)))]
    sheet = contact_sheet(tiles, columns=2, width=60, gap=4)
    assert sheet.shape == (4 + 40 + LABEL_HEIGHT + 4, 4 + 2 * (60 + 4), 3)
    for c in range(2):
        strip = sheet[44:44 + LABEL_HEIGHT, 4 + c * 64:4 + c * 64 + 60]
        assert (strip.max(-1) > 0.5).sum() > 20  # the name's light strokes on the grey strip
    bare = contact_sheet(tiles, columns=2, width=60, gap=4, labels=False)
    assert bare.shape[0] == 4 + 40 + 4
