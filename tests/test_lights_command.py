"""``qcusd lights``: authoring DistantLights and the ground normal, in-process and as a subprocess."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from pxr import Usd, UsdLux
from shotkit import SHARED_DATA, make_shot

import qcusd  # noqa: F401
from qcusd import schema as qc
from qcusd.cli import main
from qcusd.shot import open_shot

PROBE = os.path.join(SHARED_DATA, "plates", "multilum", "probes", "dir_5_chrome32.jpg")


def _read(path):
    with open(path, "rb") as f:
        return f.read()


def test_pairs_author_a_new_distant_light(tmp_path, capsys):
    shot = make_shot(str(tmp_path))
    # ortho default camera: parallel lines; shadow → occluder points (−1, +2) in camera space (+Y up)
    rc = main(["lights", shot, "--light", "Key", "--pairs", "30,10:40,30", "10,12:20,32", "--json"])
    assert rc == 0
    report = json.loads(capsys.readouterr().out)
    assert report["fit"]["hypothesis"] == "parallel" and report["written"]
    expected = np.array([-1.0, 2.0, 0.0]) / np.sqrt(5)
    assert np.allclose(report["fit"]["direction_camera"], expected, atol=1e-9)
    s = open_shot(shot)  # still a valid shot
    key = next(l for l in s.lights if l.path.endswith("/Key"))
    assert key.kind == "distant" and key.index == 1  # the next free index after the Sun's 0
    assert np.allclose(key.direction, expected, atol=1e-6)  # default camera: world = camera axes
    stage = Usd.Stage.Open(shot)
    api = qc.LightAPI(stage.GetPrimAtPath("/Shot/Lights/Key"))
    corr = np.array(api.GetCorrespondencesAttr().Get())
    assert corr.tolist() == [[30, 10], [40, 30], [10, 12], [20, 32]]  # [o0, s0, o1, s1]


def test_pairs_replace_an_existing_light_keeping_its_index(tmp_path):
    shot = make_shot(str(tmp_path))
    assert main(["lights", shot, "--light", "Sun", "--pairs", "10,10:20,10", "10,30:20,30"]) == 0
    s = open_shot(shot)
    sun = next(l for l in s.lights if l.path == "/Shot/Lights/Sun")
    assert sun.index == 0 and sun.shadow_mask is not None
    assert np.allclose(sun.direction, [-1, 0, 0], atol=1e-6)


@pytest.mark.skipif(not os.path.isfile(PROBE), reason="shared multilum data not present")
def test_chrome_ball_and_ground(tmp_path, capsys):
    shot = make_shot(str(tmp_path))
    rc = main(["lights", shot, "--light", "Flash", "--chrome-ball", PROBE, "--ball-circle", "16,16,16",
               "--ground", "/Shot/Proxies/Ground", "--json"])
    assert rc == 0
    r = json.loads(capsys.readouterr().out)
    assert r["chrome_ball"]["direction_camera"][1] > 0.5
    assert np.allclose(r["ground"]["normal_world"], [0, 0, 1])  # the plane's axis z, toward the camera
    stage = Usd.Stage.Open(shot)
    dome = qc.LightAPI(stage.GetPrimAtPath("/Shot/Lights/Sky"))
    assert tuple(dome.GetGroundNormalAttr().Get()) == (0, 0, 1)
    assert stage.GetPrimAtPath("/Shot/Lights/Flash").IsA(UsdLux.DistantLight)


def test_chrome_ball_in_a_perspective_plate(tmp_path, capsys):
    """The ball photographed in the plate (same size): the plate camera's perspective is used,
    and the direction matches the path-traced light; a crop with --crop-origin gives the same."""
    from test_lights_chrome_ball import FX, PH, PW, _path_traced_ball

    from qcusd.imageio import write_exr
    from qcusd.lights import angle_between
    from qcusd.usdgeom import define_camera

    img, (cx, cy, r), truth = _path_traced_ball((1.1, -0.75, -3.0), (-0.3, 0.7, 0.65))
    shot = make_shot(str(tmp_path), plate_size=(PW, PH))
    stage = Usd.Stage.Open(shot)
    cam = define_camera(stage, "/Shot/Camera", PW, PH, FX, FX, PW / 2, PH / 2)
    qc.Plate(stage.GetPrimAtPath("/Shot/Plate")).CreateCameraRel().SetTargets([cam.GetPath()])
    stage.GetRootLayer().Save()
    ball = str(tmp_path / "ball.exr")
    write_exr(ball, {"R": img[..., 0], "G": img[..., 1], "B": img[..., 2]}, half=False, compression="zip")
    assert main(["lights", shot, "--light", "Flash", "--chrome-ball", ball, "--ball-circle", f"{cx},{cy},{r}",
                 "--json", "--dry-run"]) == 0
    whole = json.loads(capsys.readouterr().out)["chrome_ball"]
    assert whole["projection"] == "perspective" and whole["crop_origin"] == [0.0, 0.0]
    assert angle_between(whole["direction_camera"], truth) < 2.5
    x0, y0 = int(cx - r - 2), int(cy - r - 2)
    crop = img[y0:int(cy + r + 3), x0:int(cx + r + 3)]
    cropped = str(tmp_path / "crop.exr")
    write_exr(cropped, {"R": crop[..., 0], "G": crop[..., 1], "B": crop[..., 2]}, half=False,
              compression="zip")
    args = ["lights", shot, "--light", "Flash", "--chrome-ball", cropped, "--ball-circle",
            f"{cx - x0},{cy - y0},{r}", "--json", "--dry-run"]
    assert main(args) == 0
    head_on = json.loads(capsys.readouterr().out)["chrome_ball"]
    assert head_on["projection"] == "orthographic"  # a crop without its origin: assumed head-on
    assert main(args + ["--crop-origin", f"{x0},{y0}"]) == 0
    c = json.loads(capsys.readouterr().out)["chrome_ball"]
    assert c["projection"] == "perspective"
    assert angle_between(c["direction_camera"], whole["direction_camera"]) < 1e-6
    # the plate-sized image forced head-on
    assert main(["lights", shot, "--light", "Flash", "--chrome-ball", ball, "--ball-circle", f"{cx},{cy},{r}",
                 "--crop-origin", "none", "--json", "--dry-run"]) == 0
    assert json.loads(capsys.readouterr().out)["chrome_ball"]["projection"] == "orthographic"


@pytest.mark.parametrize("argv,msg", [
    (["--light", "K", "--pairs", "1,2:3,4"], "at least 2"),
    (["--light", "K", "--pairs", "1,2:3,4", "5,6;7,8"], "expected x0,y0:x1,y1"),
    (["--light", "K", "--pairs", "1,2:1,2", "5,6:7,8"], "same pixel"),
    (["--pairs", "1,2:3,4", "5,6:7,8"], "--light NAME"),
    (["--light", "Sky", "--pairs", "1,2:3,4", "5,6:7,8"], "DomeLight"),
    (["--light", "K", "--chrome-ball", "nope.png", "--ball-circle", "1,1,1"], "nope.png"),
    (["--ground", "/Shot/Materials/Object"], "expected a UsdGeom Plane or Mesh"),
    (["--ground", "/Shot/Proxies/Ground", "--crop-origin", "1,2"], "only with --chrome-ball"),
    (["--light", "K", "--chrome-ball", "b.png", "--ball-circle", "1,1,1", "--crop-origin", "1"], "2 comma"),
    (["--light", "K", "--chrome-ball", "b.png", "--ball-circle", "1,1,1", "--crop-origin", "nan,0"], "finite"),
    (["--light", "K", "--chrome-ball", "b.png", "--ball-circle", "inf,1,1"], "finite"),
    ([], "nothing to do"),
])
def test_bad_input_is_one_line_exit_2_and_nothing_written(tmp_path, capsys, argv, msg):
    shot = make_shot(str(tmp_path))
    before = _read(shot)
    files = sorted(os.listdir(tmp_path))
    assert main(["lights", shot] + argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("qcusd: error: ") and msg in err[-1]
    assert _read(shot) == before and sorted(os.listdir(tmp_path)) == files


def test_subprocess(tmp_path):
    shot = make_shot(str(tmp_path))
    run = subprocess.run([sys.executable, "-m", "qcusd", "lights", shot, "--light", "Key", "--pairs",
                          "30,10:40,30", "10,12:20,32"], capture_output=True, text=True, check=False)
    assert run.returncode == 0, run.stderr
    assert "hypothesis: parallel" in run.stdout and "written" in run.stdout
    before = _read(shot)
    bad = subprocess.run([sys.executable, "-m", "qcusd", "lights", shot, "--light", "Key", "--pairs", "x"],
                         capture_output=True, text=True, check=False)
    assert bad.returncode == 2 and bad.stderr.strip().splitlines()[-1].startswith("qcusd: error:")
    assert "Traceback" not in bad.stderr and _read(shot) == before


CAUSTICS = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "shots", "caustics",
                        "shot.usda")


@pytest.mark.skipif(not os.path.isfile(CAUSTICS), reason="example shot missing")
@pytest.mark.parametrize("light", [(0.866, 0.5, 0.0), (-0.3, 0.6, 0.74)])
def test_perspective_shot_end_to_end(light, capsys):
    """Occluder points and their shadows on the floor y = 0, projected through the caustics
    shot's perspective camera: the vanishing point and the camera's focal give the world
    direction back (--dry-run: nothing is written)."""
    from qcusd.lights import angle_between

    n = np.asarray(light) / np.linalg.norm(light)
    cam = open_shot(CAUSTICS).camera
    p = np.array([[0.37, 0.9, -0.5], [0.57, 0.9, 0.5], [0.0, 0.6, 0.0], [-0.5, 0.4, 0.3], [0.2, 0.7, -0.3]])
    s = p - (p[:, 1] / n[1])[:, None] * n
    po, ps = np.stack(cam.project(p)[:2], 1), np.stack(cam.project(s)[:2], 1)
    pairs = [f"{a[0]:.3f},{a[1]:.3f}:{b[0]:.3f},{b[1]:.3f}" for a, b in zip(po, ps)]
    before = _read(CAUSTICS)
    assert main(["lights", CAUSTICS, "--light", "Test", "--pairs", *pairs, "--dry-run", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["fit"]["hypothesis"] == "converging" and not r["written"]
    assert angle_between(r["direction_world"], n) < 0.5
    assert _read(CAUSTICS) == before
