"""``qcusd sample``: control colours from a synthetic plate with known region colours (Ch. 9.1, 12)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

import qcusd  # noqa: F401
from qcusd import schema as qc
from qcusd.cli import main
from qcusd.imageio import write_png
from qcusd.sample import (auto_pixels, check_colors, combination_masks, combo_label, edge_distance,
                          kernel_means, parse_combo)
from qcusd.shot import read_shot

from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux

W, H = 128, 96
# Table 12.3 (8-bit), index k = L0 + 2 L1 + 4 L2
TABLE_12_3 = np.array([(46, 37, 67), (99, 129, 222), (195, 71, 97), (204, 123, 214),
                       (87, 85, 90), (112, 142, 212), (178, 86, 95), (196, 152, 224)], float)
MODEL = "/Shot/ShadowModels/Ground"


def lit_masks():
    yy, xx = np.mgrid[0:H, 0:W]
    l0 = (xx >= 64).astype(np.float32)
    l1 = (yy >= 48).astype(np.float32)
    l2 = (((xx // 32) + (yy // 24)) % 2 == 0).astype(np.float32)
    return [l0, l1, l2]


def region_mask():
    r = np.ones((H, W), np.float32)
    r[:, :8] = 0.0  # the left strip belongs to another surface
    return r


def make_plate_shot(folder, *, colors=TABLE_12_3, noise=True, with_masks=True, name="shot.usda"):
    os.makedirs(folder, exist_ok=True)
    masks = lit_masks()
    k = (masks[0] + 2 * masks[1] + 4 * masks[2]).astype(int)
    plate = colors[k].copy()
    if noise:  # ±1 code value of texture: a 5×5 mean stays within 1/255 of the region colour
        plate += np.random.default_rng(3).integers(-1, 2, size=plate.shape)
    plate[:, :8] = (10, 200, 10)  # outside the region: a different surface
    write_png(os.path.join(folder, "plate.png"), plate / 255.0)
    for i, m in enumerate(masks):
        write_png(os.path.join(folder, f"L{i}_mask.png"), np.repeat(m[..., None], 3, -1))
    write_png(os.path.join(folder, "region.png"), np.repeat(region_mask()[..., None], 3, -1))
    path = os.path.join(folder, name)
    stage = Usd.Stage.CreateNew(path)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    stage.SetDefaultPrim(UsdGeom.Xform.Define(stage, "/Shot").GetPrim())
    qc.Plate.Define(stage, "/Shot/Plate").CreateFileAttr(Sdf.AssetPath("./plate.png"))
    lights = []
    for i, pos in enumerate([(-40, 0, 60), (0, 40, 60), (40, -20, 60)]):
        l = UsdLux.SphereLight.Define(stage, f"/Shot/Lights/L{i}")
        UsdGeom.XformCommonAPI(l.GetPrim()).SetTranslate(Gf.Vec3d(*pos))
        l.CreateTreatAsPointAttr(True)
        api = qc.LightAPI.Apply(l.GetPrim())
        api.CreateIndexAttr(i)
        if with_masks:
            api.CreateShadowMaskAttr(Sdf.AssetPath(f"./L{i}_mask.png"))
        lights.append(l.GetPath())
    qc.LightAPI.Apply(UsdLux.DomeLight.Define(stage, "/Shot/Lights/Sky").GetPrim())
    model = qc.ShadowModel.Define(stage, MODEL)
    model.CreateLightsRel().SetTargets(lights)
    model.CreateKernelAttr(5)
    model.CreateRegionAttr(Sdf.AssetPath("./region.png"))
    stage.GetRootLayer().Save()
    return path


def model_colors(path):
    shot = read_shot(path)
    spec = next(s for s in shot.shadow_models if s.path == MODEL)
    stage = Usd.Stage.Open(path)
    pix = np.asarray(qc.ShadowModel(stage.GetPrimAtPath(MODEL)).GetPixelsAttr().Get()).reshape(-1, 2)
    return np.asarray(spec.colors, float), pix, spec


# --------------------------------------------------------------------------------- units


def test_combo_labels_are_L0_first():
    assert parse_combo("011", 3) == 6 and combo_label(6, 3) == "011"
    assert [parse_combo(combo_label(k, 4), 4) for k in range(16)] == list(range(16))


def test_kernel_means_are_box_means():
    img = np.random.default_rng(0).random((9, 11, 3))
    m = kernel_means(img, 3)
    assert np.allclose(m[4, 5], img[3:6, 4:7].reshape(-1, 3).mean(0))
    assert np.isnan(m[0, 0]).all()


def test_edge_distance_of_a_square():
    m = np.zeros((21, 21), bool)
    m[3:18, 3:18] = True  # 15 × 15 → the centre is 8 erosions deep
    d = edge_distance(m, 20)
    assert d[10, 10] == 8 and d[3, 3] == 1 and d[0, 0] == 0


def test_auto_pixels_inside_their_regions_away_from_edges():
    masks = lit_masks()
    sets = combination_masks(masks, region_mask())
    picks = auto_pixels(sets, 5)
    for k, (x, y) in enumerate(picks):
        assert sets[k][y, x], k
        win = sets[k][y - 5:y + 6, x - 5:x + 6]  # margin = kernel = 5 px to every edge
        assert win.shape == (11, 11) and win.all(), (k, x, y)
        assert x >= 8 + 5  # inside the region, not on the other surface


def test_inconsistency_check_fires_on_a_bad_sample():
    colors = {k: TABLE_12_3[k] / 255 for k in range(8)}
    assert check_colors(colors, 3) == []
    colors[1] = TABLE_12_3[0] / 255 - 0.02  # "L0 lit" darker than "all dark" in every channel
    lines = check_colors(colors, 3)
    assert len(lines) == 1 and "inconsistent" in lines[0] and "100" in lines[0] and "000" in lines[0]
    del colors[5]
    assert any(l.startswith("missing: combination 101") for l in check_colors(colors, 3))


# --------------------------------------------------------------------------------- the command


def test_auto_sample_recovers_region_colours_in_place(tmp_path, capsys):
    path = make_plate_shot(str(tmp_path))
    assert main(["sample", path]) == 0, capsys.readouterr()
    colors, pix, spec = model_colors(path)
    assert colors.shape == (8, 3)
    assert np.abs(colors * 255 - TABLE_12_3).max() <= 1.0
    masks = lit_masks()
    for k, (x, y) in enumerate(pix):
        assert all(((k >> i) & 1) == int(masks[i][y, x]) for i in range(3)), (k, x, y)
        assert x >= 13


def test_cli_pixels_rectangles_and_new_layer(tmp_path, capsys):
    path = make_plate_shot(str(tmp_path), noise=False)
    before = open(path).read()
    # one sample per combination: pixel centres of the checker blocks (L0 by x, L1 by y, L2 by block)
    spots = {}
    for k in range(8):
        for bx in range(4):
            for by in range(4):
                x, y = 32 * bx + 16, 24 * by + 12
                l = (x >= 64, y >= 48, (bx + by) % 2 == 0)
                if sum(int(b) << i for i, b in enumerate(l)) == k and k not in spots:
                    spots[k] = (x, y)
    args = ["sample", path, "--model", MODEL, "--layer", str(tmp_path / "colors.usda"),
            "--ambient", "20,20"]
    for k, (x, y) in spots.items():
        if k == 7:
            args += ["--combo", f"{combo_label(k, 3)}:{x - 3},{y - 3},{x + 3},{y + 3}"]
        else:
            args += ["--combo", f"{combo_label(k, 3)}:{x},{y}"]
    assert main(args) == 0, capsys.readouterr()
    assert open(path).read() == before  # the shot is untouched
    colors, pix, spec = model_colors(str(tmp_path / "colors.usda"))
    assert np.allclose(colors * 255, TABLE_12_3, atol=0.01)
    assert tuple(pix[7]) == spots[7]
    assert np.allclose(np.asarray(spec.ambient_color) * 255, TABLE_12_3[4], atol=0.01)  # (20, 20): L2 lit only
    layer = Sdf.Layer.FindOrOpen(str(tmp_path / "colors.usda"))
    assert list(layer.subLayerPaths) == ["shot.usda"]
    assert layer.defaultPrim == "Shot"  # the stage metadata comes along


def test_json_input_and_reports(tmp_path, capsys):
    path = make_plate_shot(str(tmp_path), noise=False, with_masks=False)
    spec = {"model": MODEL, "combos": {"000": [16, 12], "100": [80, 12]}}
    (tmp_path / "s.json").write_text(json.dumps(spec))
    before = open(path).read()
    assert main(["sample", path, "--json", str(tmp_path / "s.json")]) == 1
    out = capsys.readouterr().out
    assert out.count("missing: combination") == 6 and "not written" in out
    assert open(path).read() == before
    # a "lit" sample darker than its shadow sample: reported, still written (complete)
    combos = []
    for k in range(8):
        combos += ["--combo", f"{combo_label(k, 3)}:{16 + 32 * (k % 4)},{12 + 24 * (k // 4)}"]
    assert main(["sample", path] + combos) in (0, 1)
    capsys.readouterr()
    # a deliberately wrong pick: the fully lit combination sampled in the all-dark block
    bad = [a if not a.startswith("111:") else "111:16,12" for a in combos]
    assert main(["sample", path] + bad) == 1
    assert "inconsistent" in capsys.readouterr().out


@pytest.mark.parametrize("args, what", [
    (["--combo", "01:10,10"], "expected 3 characters"),
    (["--combo", "011:1,1"], "not inside"),
    (["--combo", "011:a,b"], "is not 'x,y'"),
    (["--model", "/Nope"], "not a QcShadowModel"),
    (["--kernel", "4"], "odd"),
    (["--margin", "-3"], "--margin -3"),
    (["--layer", "colors.txt"], "expected a .usda"),
    (["--layer", "/nonexistent/dir/colors.usda"], "does not exist"),
    (["--layer", "{shot}"], "exists"),
    (["--auto", "--near", "99999,5"], "outside the"),
])
def test_bad_input_one_line_exit_2_nothing_written(tmp_path, capsys, args, what):
    path = make_plate_shot(str(tmp_path), noise=False)
    before = open(path).read()
    args = [a.replace("{shot}", path) for a in args]
    assert main(["sample", path] + args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("qcusd: error:") and what in err[0], err
    assert open(path).read() == before
    assert sorted(os.listdir(tmp_path)) == sorted(["shot.usda", "plate.png", "region.png", "L0_mask.png",
                                                   "L1_mask.png", "L2_mask.png"])


def test_auto_without_masks_is_bad_input(tmp_path, capsys):
    path = make_plate_shot(str(tmp_path), with_masks=False)
    assert main(["sample", path]) == 2
    assert "shadowMask" in capsys.readouterr().err


def test_subprocess(tmp_path):
    path = make_plate_shot(str(tmp_path))
    out = tmp_path / "auto.usda"
    r = subprocess.run([sys.executable, "-m", "qcusd", "sample", path, "--layer", str(out)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "111" in r.stdout
    colors, _, _ = model_colors(str(out))
    assert np.abs(colors * 255 - TABLE_12_3).max() <= 1.0
    r = subprocess.run([sys.executable, "-m", "qcusd", "sample", path, "--combo", "2:3,3"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and r.stderr.startswith("qcusd: error:") and len(r.stderr.strip().splitlines()) == 1


def test_a_missing_shadow_mask_file_is_bad_input(tmp_path, capsys):
    path = make_plate_shot(str(tmp_path))
    os.remove(tmp_path / "L1_mask.png")
    before = open(path).read()
    assert main(["sample", path]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "L1" in err[0] and "shadowMask" in err[0], err
    assert open(path).read() == before


def test_repeated_in_place_runs_see_the_new_file(tmp_path, capsys):
    path = make_plate_shot(str(tmp_path), noise=False)
    assert main(["sample", path, "--combo", "000:16,36", "--auto"]) == 0
    # a second run in the same process reads the file the first one wrote (no stale layer)
    assert main(["sample", path, "--combo", "000:16,12", "--auto"]) == 0  # (16, 12) has the 001 colour
    capsys.readouterr()
    colors, pix, _ = model_colors(path)
    assert tuple(pix[0]) == (16, 12) and np.allclose(colors[0] * 255, TABLE_12_3[4], atol=0.01)


REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.mark.parametrize("shot, model", [("three_lights", "/World/ShadowModels/Ground"),
                                         ("mls_boxes", "/Shot/ShadowModels/Table")])
def test_bundled_shot_colours_are_what_qcusd_sample_gives(shot, model):
    path = os.path.join(REPO, "shots", shot, "shot.usda")
    if not os.path.exists(path):
        pytest.skip(f"{shot} not present")
    stage = Usd.Stage.Open(path)
    sm = qc.ShadowModel(stage.GetPrimAtPath(model))
    colors = np.asarray(sm.GetColorsAttr().Get())
    pixels = np.asarray(sm.GetPixelsAttr().Get())
    from qcusd.sample import ModelRequest, sample_shot

    # every stored pixel given back as a sample: the stored colours are its 5 × 5 plate means
    n = int(np.log2(len(colors)))
    req = ModelRequest(model=model, combo_text={combo_label(k, n): [f"{x},{y}"] for k, (x, y) in enumerate(pixels)})
    res = sample_shot(path, [req], dry_run=True)
    got = np.array([res[0].colors[k] for k in range(1 << n)])
    assert np.allclose(got, colors, atol=1e-6)
    assert res[0].report == []


def test_a_lit_sample_brighter_in_no_channel_is_reported():
    colors = {k: TABLE_12_3[k] / 255 for k in range(8)}
    colors[2] = colors[0].copy()
    colors[2][0] -= 0.01  # L1 lit: darker in red, equal in green and blue
    lines = check_colors(colors, 3)
    assert len(lines) == 1 and "010 (L1 lit)" in lines[0] and "in no channel brighter" in lines[0]
