"""qcusd studio's server: the token on every request, files confined to the shot's folder, and
edits written through the CLI's library functions (the printed command line reproduces them)."""

import os
import re
import shlex
import shutil
import subprocess
import sys
import time
import urllib.error
import urllib.request
import warnings
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("starlette")
pytest.importorskip("httpx")

with warnings.catch_warnings():  # Starlette 1.x suggests httpx2; httpx is what it runs on here
    warnings.simplefilter("ignore", DeprecationWarning)
    from starlette.testclient import TestClient  # noqa: E402

from qcusd.cli import main  # noqa: E402
from qcusd.exceptions import StudioError  # noqa: E402
from qcusd.studio import security  # noqa: E402
from qcusd.studio.server import create_app, new_shot  # noqa: E402

SHOTS = Path(__file__).resolve().parents[1] / "shots"
TOKEN = "t0k3n-for-tests"
H = {security.TOKEN_HEADER: TOKEN}
# the correspondences the scripted shot was made from (shots/cleargrasp_table/shot.usda)
PAIRS = [[[866, 260], [928, 292]], [[770, 382.5], [830, 410]], [[751.7, 378], [813, 400]], [[742, 362], [809, 382.5]]]


@pytest.fixture
def shot(tmp_path):
    """A copy of shots/cleargrasp_table (and the assets it references) in its own folder."""
    shutil.copytree(SHOTS / "cleargrasp_table", tmp_path / "cleargrasp_table")
    shutil.copytree(SHOTS / "_assets", tmp_path / "_assets")
    return tmp_path / "cleargrasp_table" / "shot.usda"


@pytest.fixture
def client(shot):
    with TestClient(create_app(str(shot), TOKEN, auto_preview=False)) as c:
        yield c


def tree(root: Path) -> dict:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


# ---------------------------------------------------------------------------- token


@pytest.mark.parametrize("method,path", [("GET", "/"), ("GET", "/api/state"), ("GET", "/img/plate"),
                                         ("GET", "/files/shot.usda"), ("GET", "/static/studio.js"),
                                         ("GET", "/no/such/route"), ("POST", "/api/undo"),
                                         ("POST", "/api/tool/sample")])
def test_every_request_needs_the_token(client, method, path):
    assert client.request(method, path).status_code == 403
    assert client.request(method, path, params={"token": "wrong"}).status_code == 403
    assert client.request(method, path, headers={security.TOKEN_HEADER: TOKEN[:-1]}).status_code == 403
    assert client.request(method, path, headers={security.TOKEN_HEADER: ""}).status_code == 403


def test_the_token_opens_the_page(client):
    r = client.get("/", params={"token": TOKEN})
    assert r.status_code == 200 and "qcusd studio" in r.text
    assert client.get("/static/studio.js", headers=H).status_code == 200
    state = client.get("/api/state", headers=H).json()
    assert state["plate"] == {"width": 1280, "height": 720}
    assert [m["path"] for m in state["shadow_models"]] == ["/World/ShadowModels/Sheet"]
    png = client.get("/img/plate", headers=H)
    assert png.status_code == 200 and png.content[:8] == b"\x89PNG\r\n\x1a\n"


def test_tokens_are_random_and_long():
    a, b = security.new_token(), security.new_token()
    assert a != b and len(a) >= 40


# ---------------------------------------------------------------------------- confinement


@pytest.mark.parametrize("raw", [
    "/files/../_assets/usdwg/LICENSE",
    "/files/..%2F_assets%2Fusdwg%2FLICENSE",
    "/files/%2e%2e/_assets/usdwg/LICENSE",
    "/files/%252e%252e%252f_assets/usdwg/LICENSE",
    "/files//etc/passwd",
    "/files/%2Fetc%2Fpasswd",
    "/files/sub/../../_assets/usdwg/LICENSE",
    "/files/..\\_assets\\usdwg\\LICENSE",
])
def test_no_file_outside_the_shot_folder(client, raw):
    # raw_path: the client sends the path as written (no normalisation of '..')
    r = client.get(raw.replace("\\", "%5C"), headers=H)
    assert r.status_code in (403, 404), raw
    assert b"CC0" not in r.content and b"root:" not in r.content


def test_a_symlink_out_of_the_folder_is_refused(client, shot):
    os.symlink(shot.parent.parent / "_assets", shot.parent / "assets_link")
    os.symlink("/etc/passwd", shot.parent / "passwd")
    for path in ("/files/assets_link/usdwg/LICENSE", "/files/passwd"):
        r = client.get(path, headers=H)
        assert r.status_code == 403 and b"root:" not in r.content


def test_files_inside_are_served(client, shot):
    r = client.get("/files/light_shadow_mask.png", headers=H)
    assert r.status_code == 200 and r.content == (shot.parent / "light_shadow_mask.png").read_bytes()
    assert client.get("/files/nothing_here.png", headers=H).status_code == 404


def test_inside_refuses_every_way_out(tmp_path):
    root = tmp_path / "shot"
    root.mkdir()
    (root / "a.txt").write_text("x")
    assert security.inside(str(root), "a.txt") == str((root / "a.txt").resolve())
    for bad in ("../x", "/etc/passwd", "%2e%2e/x", "%252e%252e/x", "a/../../x", "", "a\x00b", "C:\\x", "..\\x"):
        with pytest.raises(StudioError):
            security.inside(str(root), bad)


def test_static_files_come_from_a_fixed_listing(client):
    for name in ("..%2F__init__.py", "%2e%2e", "server.py"):
        assert client.get(f"/static/{name}", headers=H).status_code == 404


# ---------------------------------------------------------------------------- edits


def test_an_edit_writes_only_the_shot_file_and_undo_restores_it(client, shot):
    root = shot.parent.parent
    before = tree(root)
    r = client.post("/api/tool/polygon_mask", headers=H,
                    json={"proxy": "/World/Proxies/Sheet", "points": [[10, 10], [300, 20], [200, 300]]})
    assert r.status_code == 200, r.text
    after = tree(root)
    assert set(after) == set(before)
    assert [k for k in after if after[k] != before[k]] == ["cleargrasp_table/shot.usda"]
    from qcusd.shot import read_shot

    sheet = next(p for p in read_shot(str(shot)).proxies if p.path == "/World/Proxies/Sheet")
    assert sheet is not None
    text = shot.read_text()
    assert "qc:proxy:maskPolygon = [(10, 10), (300, 20), (200, 300)]" in text
    assert client.post("/api/undo", headers=H).status_code == 200
    assert tree(root) == before
    assert client.post("/api/undo", headers=H).status_code == 400  # nothing left to undo


def test_bad_parameters_are_one_line_and_write_nothing(client, shot):
    before = shot.read_bytes()
    for tool, params in [("sample", {"model": "/World/ShadowModels/Sheet", "combo": "2", "xy": [1, 1]}),
                         ("sample", {"model": "/Nope", "combo": "1", "xy": [1, 1]}),
                         ("light_lines", {"pairs": [[[1, 2], [3, 4]]]}),
                         ("polygon_mask", {"proxy": "/World/Lights/Key", "points": [[0, 0], [1, 0], [0, 1]]}),
                         ("nope", {})]:
        r = client.post(f"/api/tool/{tool}", headers=H, json=params)
        assert r.status_code == 400 and "\n" not in r.json()["error"], (tool, r.text)
    assert shot.read_bytes() == before


def test_a_sample_is_the_plate_kernel_mean(client, shot):
    """The sampled colour is the 5×5 mean of the plate around the clicked pixel, computed here
    from the plate's pixels (not by qcusd)."""
    from qcusd.imageio import read_image

    plate = read_image(str(shot.parent.parent / "_assets/cleargrasp/000000153-opaque-rgb-img.jpg"), channels=3)
    model = "/World/ShadowModels/Sheet"
    r = client.post("/api/tool/sample", headers=H, json={"model": model, "combo": "1", "xy": [940, 360]})
    assert r.status_code == 200, r.text
    done = r.json()
    # the other combination is sampled again where it was (its qc:pixels), not chosen anew
    assert done["command"] == ("qcusd sample shot.usda --model /World/ShadowModels/Sheet --combo 0:896,295 "
                               "--combo 1:940,360")
    assert done["result"]["written"]  # the model already had both colours: written at once
    expect = plate[358:363, 938:943].reshape(-1, 3).mean(0)
    state = client.get("/api/state", headers=H).json()
    lit = state["shadow_models"][0]["combinations"][1]
    assert lit["pixel"] == [940, 360]
    assert np.allclose(lit["color"], expect, atol=1e-6)


def test_samples_wait_until_the_model_is_complete(client, shot):
    """A model without colours is written once all 2^n combinations are clicked (as
    ``qcusd sample`` writes nothing incomplete); the page lists the missing ones meanwhile."""
    from pxr import Usd

    stage = Usd.Stage.Open(str(shot))
    prim = stage.GetPrimAtPath("/World/ShadowModels/Sheet")
    prim.RemoveProperty("qc:colors")
    prim.RemoveProperty("qc:pixels")
    stage.GetRootLayer().Save()
    model = "/World/ShadowModels/Sheet"
    s0 = client.get("/api/state", headers=H).json()["shadow_models"][0]
    assert s0["missing"] == ["0", "1"]
    r = client.post("/api/tool/sample", headers=H, json={"model": model, "combo": "0", "xy": [896, 295]}).json()
    assert not r["result"]["written"] and "qc:colors" not in shot.read_text()
    assert client.get("/api/state", headers=H).json()["shadow_models"][0]["missing"] == ["1"]
    r = client.post("/api/tool/sample", headers=H, json={"model": model, "combo": "1", "xy": [930, 350]}).json()
    assert r["result"]["written"]
    assert r["command"] == "qcusd sample shot.usda --model /World/ShadowModels/Sheet --combo 0:896,295 --combo 1:930,350"
    assert client.get("/api/state", headers=H).json()["shadow_models"][0]["missing"] == []


def test_the_printed_command_line_makes_the_same_file(client, shot, tmp_path):
    """The light from lines, written by the page, and the same edit made by running the command
    line the page shows, give byte-identical shot files."""
    twin = tmp_path / "twin"
    shutil.copytree(shot.parent, twin / "cleargrasp_table")
    live = client.post("/api/tool/light_fit", headers=H, json={"light": "Key", "pairs": PAIRS}).json()
    assert live["fit"]["residual_parallel_px"] > 0 and live["elevation_deg"] is not None
    done = client.post("/api/tool/light_lines", headers=H,
                       json={"light": "Key", "pairs": PAIRS, "hypothesis": "converging"}).json()
    assert done["command"].startswith("qcusd lights shot.usda --light Key --pairs 866,260:928,292 ")
    assert done["command"].endswith(" --hypothesis converging")
    # elevation over the ground: asin(n_L · n_G), from the written light and the shot's ground normal
    from qcusd.shot import read_shot

    s = read_shot(str(shot))
    key = next(lt for lt in s.lights if lt.indexed)
    dome = next(lt for lt in s.lights if not lt.indexed)
    expect = np.degrees(np.arcsin(np.dot(key.direction, dome.ground_normal) / np.linalg.norm(dome.ground_normal)))
    assert done["result"]["elevation_deg"] == pytest.approx(expect, abs=1e-3)
    os.symlink(shot.parent.parent / "_assets", twin / "_assets")
    argv = shlex.split(done["command"])[1:]
    argv[1] = str(twin / "cleargrasp_table" / "shot.usda")
    assert main(argv) == 0
    assert (twin / "cleargrasp_table" / "shot.usda").read_bytes() == shot.read_bytes()


# ---------------------------------------------------------------------------- --new and the command


def test_new_shot_from_a_photo(tmp_path):
    photo = tmp_path / "photo.jpg"
    shutil.copy(SHOTS / "_assets/cleargrasp/000000153-opaque-rgb-img.jpg", photo)
    path = new_shot(str(photo))
    assert path == str(tmp_path / "shot.usda")
    from qcusd.shot import read_shot

    s = read_shot(path)
    assert (s.plate.width, s.plate.height) == (1280, 720) and s.plate.path == str(photo)
    with pytest.raises(StudioError, match="exists"):
        new_shot(str(photo))
    with pytest.raises(StudioError, match="no such file"):
        new_shot(str(tmp_path / "none.jpg"))


def test_studio_command_serves_loopback_with_a_token(shot):
    proc = subprocess.Popen([sys.executable, "-m", "qcusd", "studio", str(shot), "--port", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline().strip()
        m = re.fullmatch(r"http://127\.0\.0\.1:(\d+)/\?token=([A-Za-z0-9_-]{40,})", line)
        assert m, line
        port, token = m.groups()
        deadline = time.time() + 30
        while True:
            try:
                with urllib.request.urlopen(line, timeout=10) as r:
                    assert r.status == 200 and b"qcusd studio" in r.read()
                break
            except urllib.error.URLError:
                if time.time() > deadline:
                    raise
                time.sleep(0.2)
        with pytest.raises(urllib.error.HTTPError) as err:
            urllib.request.urlopen(f"http://127.0.0.1:{port}/api/state", timeout=10)
        assert err.value.code == 403
    finally:
        proc.terminate()
        proc.wait(timeout=20)


def test_studio_command_bad_input_is_one_line(tmp_path, capsys):
    assert main(["studio", str(tmp_path / "missing.usda"), "--port", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("qcusd: error: ") and "no such shot file" in err[0]
    assert main(["studio"]) == 2
    assert not list(tmp_path.iterdir())


def test_the_ambient_pixel_alone_keeps_the_sampled_colours(client, shot):
    """``qcusd sample --ambient`` alone would choose the combinations' pixels automatically; the
    page names their recorded pixels instead, so the colours stay the ones sampled there."""
    from qcusd.shot import read_shot

    before = read_shot(str(shot)).shadow_models[0].colors.copy()
    done = client.post("/api/tool/sample", headers=H,
                       json={"model": "/World/ShadowModels/Sheet", "combo": "ambient", "xy": [700, 450]}).json()
    assert done["command"].endswith("--combo 0:896,295 --combo 1:930,350 --ambient 700,450")
    after = read_shot(str(shot)).shadow_models[0]
    assert np.array_equal(after.colors, before)
    assert "qc:ambientPixel = (700, 450)" in shot.read_text()


@pytest.mark.parametrize("tool,params,expect", [
    ("camera", {"fx": 921, "cx": 642, "cy": 359}, "qcusd camera shot.usda --fx 921 --cx 642 --cy 359"),
    ("plane", {"name": "Sheet", "region": [150, 120, 1250, 715], "shadow_model": "/World/ShadowModels/Sheet"},
     "qcusd proxy plane shot.usda --name Sheet --region 150,120,1250,715 --shadow-model /World/ShadowModels/Sheet"),
    ("plane", {"name": "Three", "points": [[600, 600], [900, 650], [400, 700]]},
     "qcusd proxy plane shot.usda --name Three --points 600,600 900,650 400,700"),
    ("place", {"object": "/World/CG/Teapot", "xy": [545, 250], "yaw": -100, "scale": 0.5, "anchor": "origin"},
     "qcusd place shot.usda /World/CG/Teapot --at 545,250 --yaw=-100 --scale 0.5 --anchor origin"),
    ("place", {"object": "/World/CG/Pot2", "xy": [900, 600], "scale": 0.3,
               "reference": "../_assets/usdwg/Teapot/Teapot.usd"},
     "qcusd place shot.usda /World/CG/Pot2 --at 900,600 --scale 0.3 --reference ../_assets/usdwg/Teapot/Teapot.usd"),
    ("light_lines", {"light": "Key", "pairs": PAIRS, "hypothesis": "converging", "add_to": "/World/ShadowModels/Sheet"},
     "qcusd lights shot.usda --light Key --pairs 866,260:928,292 770,382.5:830,410 751.7,378:813,400 "
     "742,362:809,382.5 --hypothesis converging --add-to /World/ShadowModels/Sheet"),
])
def test_authoring_tools_are_their_command_lines(client, shot, tmp_path, monkeypatch, tool, params, expect):
    """Camera, ground plane and placement: the page's edit and the printed command line, run on a
    copy, give byte-identical shot files."""
    twin = tmp_path / "twin"
    shutil.copytree(shot.parent, twin / "cleargrasp_table")
    os.symlink(shot.parent.parent / "_assets", twin / "_assets")
    done = client.post(f"/api/tool/{tool}", headers=H, json=params)
    assert done.status_code == 200, done.text
    assert done.json()["command"] == expect
    argv = shlex.split(expect)[1:]
    argv[argv.index("shot.usda")] = str(twin / "cleargrasp_table" / "shot.usda")
    monkeypatch.chdir(twin / "cleargrasp_table")  # the lines name paths relative to the shot's folder
    assert main(argv) == 0
    assert (twin / "cleargrasp_table" / "shot.usda").read_bytes() == shot.read_bytes()


def test_authoring_tools_bad_input_is_one_line(client, shot):
    before = shot.read_bytes()
    for tool, params in [("place", {"object": "/World/CG/Teapot", "xy": [-5, 10]}),
                         ("place", {"object": "/World/CG/Teapot", "xy": [5, 10], "anchor": "top"}),
                         ("plane", {"name": "P", "points": [[600, 600], [900, 650]]}),
                         ("plane", {"name": "P", "region": [5, 5, 6, 6]}),
                         ("camera", {"fx": 0, "cx": 1, "cy": 1})]:
        r = client.post(f"/api/tool/{tool}", headers=H, json=params)
        assert r.status_code == 400 and "\n" not in r.json()["error"], (tool, r.text)
    assert shot.read_bytes() == before


def test_find_real_shadows_and_its_ratio_overlay(client, shot):
    """``qcusd shadows --set`` from the page: the mask and ratio image land in the shot's folder,
    the ratio image becomes an overlay, and the printed line is the command."""
    done = client.post("/api/tool/shadows", headers=H, json={"light": "Key"})
    assert done.status_code == 200, done.text
    assert done.json()["command"] == "qcusd shadows shot.usda --light Key --set"
    assert (shot.parent / "Key_ratio.exr").is_file() and (shot.parent / "Key_shadow_mask.png").is_file()
    key = next(lt for lt in client.get("/api/state", headers=H).json()["lights"] if lt["path"] == "/World/Lights/Key")
    assert key["has_ratio"] and key["has_shadow_mask"]
    png = client.get("/img/overlay/ratio", params={"prim": "/World/Lights/Key"}, headers=H)
    assert png.status_code == 200 and png.content[:4] == b"\x89PNG"
    assert client.get("/img/overlay/ratio", params={"prim": "/etc/passwd"}, headers=H).status_code == 400


def test_chrome_ball_is_its_command_line(client, shot, tmp_path, monkeypatch):
    """The chrome-ball tool (centre and rim clicked on the plate) and its printed command line,
    run from a copy's folder (the lines name paths relative to the shot's), write the same file."""
    twin = tmp_path / "twin"
    shutil.copytree(shot.parent, twin / "cleargrasp_table")
    os.symlink(shot.parent.parent / "_assets", twin / "_assets")
    done = client.post("/api/tool/chrome_ball", headers=H,
                       json={"light": "Ball", "centre": [700.123, 300.456], "rim": [730.5, 310.25]})
    assert done.status_code == 200, done.text
    command = done.json()["command"]
    assert command == ("qcusd lights shot.usda --light Ball --chrome-ball "
                       "../_assets/cleargrasp/000000153-opaque-rgb-img.jpg --ball-circle 700.12,300.46,31.92")
    monkeypatch.chdir(twin / "cleargrasp_table")
    assert main(shlex.split(command)[1:]) == 0
    assert (twin / "cleargrasp_table" / "shot.usda").read_bytes() == shot.read_bytes()
