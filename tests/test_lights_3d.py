"""``qcusd lights --pairs`` with the shot's 3-D: pairs on proxies, the hypothesis chosen by residual,
elevation and azimuth over the ground, the softness from a penumbra, and ``--add-to``; against a
box proxy and light directions chosen here, projected through the test's own pinhole."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux
from test_authoring import CAM, EYE, H, W, perspective_shot, project

import qcusd  # noqa: F401
from qcusd import schema as qc
from qcusd.cli import main
from qcusd.imageio import write_png
from qcusd.lights import angle_between
from qcusd.lights.correspondences import fit_directional_light
from qcusd.lights.orientation import elevation_azimuth
from qcusd.lights.penumbra import DISC_10_90, angular_diameter, edge_profile

LIGHT = np.array([0.8, 0.1, 0.6]) / np.linalg.norm([0.8, 0.1, 0.6])  # toward the light, world (Z up)
BOX = (-4.0, 3.0, 2.0, 4.0)  # centre x, y, z and size of a cube proxy standing on the ground


def box_shot(tmp_path) -> str:
    shot = perspective_shot(tmp_path)
    stage = Usd.Stage.Open(shot)
    cube = UsdGeom.Cube.Define(stage, "/Shot/Proxies/Box")
    cube.CreateSizeAttr(BOX[3])
    cube.AddTranslateOp().Set(Gf.Vec3d(*BOX[:3]))
    qc.ProxyAPI.Apply(cube.GetPrim()).CreateLayerAttr(1)
    stage.GetRootLayer().Save()
    return shot


def pairs_for(points, light=LIGHT):
    occ = np.asarray(points, float)
    shadows = occ - (occ[:, 2] / light[2])[:, None] * light
    return [f"{a[0]:.4f},{a[1]:.4f}:{b[0]:.4f},{b[1]:.4f}" for a, b in
            zip((project(p) for p in occ), (project(p) for p in shadows))]


TOP = [(-5.2, 3.0, 4.0), (-2.8, 3.0, 4.0), (-4.0, 4.0, 4.0)]  # on the box's top face


def test_pairs_on_proxies_give_the_light_in_3d(tmp_path, capsys):
    shot = box_shot(tmp_path)
    assert main(["lights", shot, "--light", "Key", "--pairs", *pairs_for(TOP), "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["hypothesis"] == "3d" and r["written"]
    assert angle_between(r["direction_world"], LIGHT) < 0.5 and r["fit_3d"]["rms_deg"] < 0.5
    e, a = r["orientation"]["3d"]["elevation_deg"], r["orientation"]["3d"]["azimuth_deg"]
    assert e == pytest.approx(math.degrees(math.asin(LIGHT[2])), abs=0.5)
    assert r["orientation"]["from"] == "qc:light:groundNormal of </Shot/Lights/Sky>"
    # the camera looks along +Y (projected): the light at +x, +y is ahead and to the right
    assert a == pytest.approx(math.degrees(math.atan2(LIGHT[0], LIGHT[1])), abs=0.5)
    stage = Usd.Stage.Open(shot)
    key = UsdLux.DistantLight(stage.GetPrimAtPath("/Shot/Lights/Key"))
    m = np.array(key.ComputeLocalToWorldTransform(Usd.TimeCode.Default())).T
    assert angle_between(m[:3, 2], LIGHT) < 0.5  # UsdLux: +Z toward the light


def test_occluder_without_proxy_falls_back_to_the_image_lines(tmp_path, capsys):
    shot = perspective_shot(tmp_path)  # no box proxy: the occluder pixels see the ground behind
    pts = [(-5.6, 1.4, 4.0), (-2.4, 1.4, 4.0), (3.0, -2.0, 6.0), (6.0, 4.0, 3.0)]
    assert main(["lights", shot, "--light", "Key", "--pairs", *pairs_for(pts), "--dry-run", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["hypothesis"] in ("parallel", "converging") and "on no proxy above its shadow" in r["why_not_3d"]
    assert main(["lights", shot, "--light", "Key", "--pairs", *pairs_for(pts), "--hypothesis", "converging",
                 "--dry-run", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert angle_between(r["direction_world"], LIGHT) < 1.0  # exact clicks: the vanishing point is exact
    assert r["orientation"]["converging"]["elevation_deg"] == pytest.approx(math.degrees(math.asin(LIGHT[2])), abs=1)
    assert main(["lights", shot, "--light", "Key", "--pairs", *pairs_for(pts), "--hypothesis", "3d"]) == 2
    assert "--hypothesis 3d: pair 0's occluder pixel" in capsys.readouterr().err


def test_hypothesis_is_chosen_by_residual_not_by_spread():
    # parallel lines whose clicks jitter by ±1 px (spread > 2°), against a focal that makes the
    # vanishing point fit the noise: the parallel fit is better by residual and wins
    rng = np.random.default_rng(2)
    o = np.array([[100.0, 100], [300, 120], [500, 90], [200, 300], [420, 280]])
    s = o + [24.0, 12.0] + rng.normal(0, 1.0, (5, 2))
    fit = fit_directional_light(o, s, principal_point=(320, 240), focal=500.0)
    assert fit.spread_deg > 2.0 and fit.residual_parallel <= fit.residual_converging + 1.0
    assert fit.hypothesis == "parallel"
    # truly converging lines (a light in front of a perspective camera): the vanishing point wins
    v = np.array([320.0, -200.0])
    s2 = o + 0.3 * (v - o)
    fit2 = fit_directional_light(o, s2 + rng.normal(0, 0.3, (5, 2)), principal_point=(320, 240), focal=500.0)
    assert fit2.hypothesis == "converging" and fit2.residual_parallel > fit2.residual_converging + 1.0


@pytest.mark.parametrize("direction, expected", [((0, 1, 1), (45.0, 0.0)), ((1, 0, 1), (45.0, 90.0)),
                                                 ((0, -1, 0.2), (math.degrees(math.atan(0.2)), 180.0)),
                                                 ((-1, 0, 0), (0.0, -90.0)), ((0, 0, 1), (90.0, 0.0))])
def test_elevation_and_azimuth(direction, expected):
    e, a = elevation_azimuth(direction, (0, 0, 1), camera_forward=(0, 1, -0.5), camera_right=(1, 0, 0))
    assert e == pytest.approx(expected[0], abs=1e-9)
    assert abs(((a - expected[1]) + 180) % 360 - 180) < 1e-9


def _disc_fraction(t):
    """Visible fraction of a unit disc whose centre is t radii past the occluding edge."""
    t = np.clip(t, -1, 1)
    return 1.0 - (np.arccos(t) - t * np.sqrt(1 - t * t)) / np.pi


def test_penumbra_of_a_disc_source_gives_its_angle_back():
    # receiver perpendicular to the light, 1 world unit = 100 px, occluder 0.5 units away, a 20°
    # disc: a penumbra 0.5·20° = 0.1745 units = 17.45 px wide
    theta, dist, px_per_unit = math.radians(20.0), 0.5, 100.0
    width_px = dist * theta * px_per_unit  # full penumbra, 17.45 px
    x = np.arange(200) + 0.5
    frac = _disc_fraction((x - 100.0) / (width_px / 2))
    lum = np.tile(0.05 + 0.6 * frac, (40, 1))
    prof = edge_profile(lum, (60.0, 20.0), (140.0, 20.0))
    assert prof.width_px == pytest.approx(DISC_10_90 * width_px, rel=0.02)
    p10 = np.array([prof.p10[0] / px_per_unit, 0.0, 0.0])
    p90 = np.array([prof.p90[0] / px_per_unit, 0.0, 0.0])
    got = angular_diameter(p10, p90, (0.0, 0.0, 1.0), dist)
    assert got == pytest.approx(20.0, rel=0.03)
    # the same edge walked from the lit side, and a receiver tilted 60° to the light: the width on it
    # grows by 1/cos 60°, the projection across the ray removes that again
    back = edge_profile(lum, (140.0, 20.0), (60.0, 20.0))
    assert back.width_px == pytest.approx(prof.width_px, rel=1e-6)
    tilt = np.array([math.cos(math.radians(60)), 0.0, math.sin(math.radians(60))])  # 60° out of the x axis
    d = np.array([0.0, 0.0, 1.0])
    w = (prof.p90[0] - prof.p10[0]) / px_per_unit / math.cos(math.radians(60))
    assert angular_diameter(np.zeros(3), tilt * w, d, dist) == pytest.approx(got, rel=1e-6)


def test_penumbra_rejects_a_segment_without_an_edge():
    from qcusd.exceptions import QcusdError

    with pytest.raises(QcusdError, match="no shadow edge"):
        edge_profile(np.full((20, 40), 0.5), (5.0, 10.0), (35.0, 10.0))
    with pytest.raises(QcusdError, match="at least 8 px"):
        edge_profile(np.full((20, 40), 0.5), (5.0, 10.0), (8.0, 10.0))


def test_add_to_samples_the_new_combinations_from_the_masks(tmp_path, capsys):
    shot = box_shot(tmp_path)
    # a plate with real shadows of both lights: the Sun's in the top half, the new light's in the left
    sun = np.ones((H, W, 3))
    sun[: H // 2] = 0.0
    key = np.ones((H, W, 3))
    key[:, : W // 2] = 0.0
    write_png(str(tmp_path / "plate.png"), 0.15 + 0.25 * sun + 0.35 * key)
    write_png(str(tmp_path / "sunmask.png"), sun)
    write_png(str(tmp_path / "key_mask.png"), key)
    before = open(shot, "rb").read()
    assert main(["lights", shot, "--light", "Key", "--pairs", *pairs_for(TOP), "--add-to", "/Shot/ShadowModels/Ground"]) == 2
    assert "has no qc:light:shadowMask" in capsys.readouterr().err and open(shot, "rb").read() == before
    assert main(["lights", shot, "--light", "Key", "--pairs", *pairs_for(TOP), "--add-to", "/Shot/ShadowModels/Ground",
                 "--shadow-mask", "./key_mask.png", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["added_to"]["lights"] == ["/Shot/Lights/Sun", "/Shot/Lights/Key"] and r["resampled"]["combinations"] == 4
    stage = Usd.Stage.Open(shot)
    model = qc.ShadowModel(stage.GetPrimAtPath("/Shot/ShadowModels/Ground"))
    colors = np.array(model.GetColorsAttr().Get())
    assert len(colors) == 4
    # k = L0 + 2·L1: the Key (L1) lit half is brighter than its shadow half
    assert np.all(colors[2] > colors[0] + 0.2) and np.all(colors[3] > colors[1] + 0.2)
