"""qcusd studio in a real browser: Debian's Chromium driven by Playwright.

The test takes shots/cleargrasp_table without its camera, its sheet plane's transform, its
light's direction, its shadow model's colours and its teapot's transform, and recreates them on
the page as a user would — zoomed in on each point: the camera from the script's intrinsics, the
ground plane dragged over the sheet, the light from the script's occluder → shadow lines, the
2^n shadow-model samples and the ambient pixel at the script's pixels, the teapot clicked where
the script stands it, then dragged and turned with the wheel. It asserts the USD written, undo,
and that the preview's composite matches the scripted shot's rendered with the same settings
within a stated tolerance.

Screenshots of each tool go to $QCUSD_STUDIO_SCREENSHOTS when set (docs/studio/ was made so).
"""

import os
import shutil
import socket
import threading
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("playwright")
pytest.importorskip("starlette")
CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
if not os.path.exists(CHROMIUM):
    pytest.skip("Debian's chromium is not installed (bash install.sh --test installs it)", allow_module_level=True)

from playwright.sync_api import sync_playwright  # noqa: E402

SHOTS = Path(__file__).resolve().parents[1] / "shots"
KEY = "/World/Lights/Key"
MODEL = "/World/ShadowModels/Sheet"
# how headless Chromium runs here (closed network: no background connections)
ARGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
        "--disable-component-update", "--disable-sync"]
PREVIEW = ((1, 16, 16),)  # one short pass: spp 1, 16 shadow and 16 ambient samples
# The 2-D fit of the page (qcusd lights --pairs on image lines) against the scripted shot's light,
# which make_shot.py found from the same pairs' 3-D points on the depth map: measured 6.35°.
DIRECTION_TOLERANCE_DEG = 8.0
# The composite against the scripted shot's at the same settings (8-bit, whole frame): the
# shadows differ where the light's 6.35° move their edges: measured 41.1 dB over the frame (0.3 % of
# pixels > 8/255), 27.7 dB over the 33 432 px the object and its shadow change.
PSNR_MIN_DB = 38.0
# The sheet plane fitted to the depth in the dragged rectangle against the script's (fitted to all
# the valid depth off the bottles), and the teapot placed on it against the script's.
PLANE_TOLERANCE_DEG, PLANE_TOLERANCE_MM = 1.0, 5.0  # measured 0.14°, 0.29 mm
TEAPOT_TOLERANCE_MM, TEAPOT_TOLERANCE_DEG = 5.0, 1.0  # measured 1.55 mm, 0.14°


CAMERA = {"fx": 921.0, "cx": 642.0, "cy": 359.0}  # samples.json's (the D435's intrinsics)
SHEET = "/World/Proxies/Sheet"
TEAPOT = "/World/CG/Teapot"
TEAPOT_PIXEL, TEAPOT_YAW, TEAPOT_SCALE = (545.0, 250.0), 100.0, 0.5  # make_shot.py's
SHEET_REGION = (150, 120, 1250, 715)  # the sheet around the bottles (x0, y0, x1, y1; RANSAC drops them)


def strip(shot: Path) -> None:
    """Remove what the page is to recreate: the camera, the sheet plane's transform, the light's
    direction and correspondences, the shadow model's colours, pixels and ambient colour, and
    the teapot's transform."""
    from pxr import Usd

    stage = Usd.Stage.Open(str(shot))
    stage.RemovePrim("/World/Camera")
    stage.GetPrimAtPath("/World/Plate").RemoveProperty("qc:camera")
    stage.GetPrimAtPath("/Render/Settings").RemoveProperty("camera")
    for path in (SHEET, TEAPOT):
        prim = stage.GetPrimAtPath(path)
        for name in ("xformOp:transform", "xformOpOrder"):
            prim.RemoveProperty(name)
    key = stage.GetPrimAtPath(KEY)
    for name in ("xformOp:transform", "xformOpOrder", "qc:light:correspondences"):
        key.RemoveProperty(name)
    model = stage.GetPrimAtPath(MODEL)
    for name in ("qc:colors", "qc:pixels", "qc:ambientColor", "qc:ambientPixel"):
        model.RemoveProperty(name)
    stage.GetRootLayer().Save()


class Server:
    """The studio's app on a free loopback port, in this process (uvicorn in a thread)."""

    def __init__(self, shot: Path):
        import uvicorn

        from qcusd.studio.preview import Preview
        from qcusd.studio.security import new_token
        from qcusd.studio.server import create_app

        self.token = new_token()
        self.sock = socket.create_server(("127.0.0.1", 0))
        self.url = f"http://127.0.0.1:{self.sock.getsockname()[1]}/?token={self.token}"
        app = create_app(str(shot), self.token, preview=Preview(str(shot), steps=PREVIEW))
        self.server = uvicorn.Server(uvicorn.Config(app, log_level="warning", lifespan="on"))
        self.thread = threading.Thread(target=self.server.run, kwargs={"sockets": [self.sock]}, daemon=True)

    def __enter__(self):
        self.thread.start()
        deadline = time.time() + 30
        while not self.server.started:
            assert time.time() < deadline, "the studio server did not start"
            time.sleep(0.05)
        return self

    def __exit__(self, *exc):
        self.server.should_exit = True
        self.thread.join(timeout=30)
        self.sock.close()


def psnr(a: np.ndarray, b: np.ndarray) -> float:
    mse = np.mean((a.astype(np.float64) - b.astype(np.float64)) ** 2)
    return float("inf") if mse == 0 else 10 * np.log10(255.0 ** 2 / mse)


def test_recreate_cleargrasp_table_by_clicking(tmp_path):
    from qcusd.shot import read_shot

    shutil.copytree(SHOTS / "cleargrasp_table", tmp_path / "cleargrasp_table")
    shutil.copytree(SHOTS / "_assets", tmp_path / "_assets")
    scripted = tmp_path / "cleargrasp_table" / "scripted.usda"
    shot = tmp_path / "cleargrasp_table" / "shot.usda"
    shutil.copy(shot, scripted)
    strip(shot)
    truth = read_shot(str(scripted))
    truth_key = next(lt for lt in truth.lights if lt.path == KEY)
    from pxr import Usd

    from qcusd import schema as qc

    truth_stage = Usd.Stage.Open(str(scripted))
    # the occluder → shadow pairs the script used, as the user clicks them
    pairs = np.asarray(qc.LightAPI(truth_stage.GetPrimAtPath(KEY)).GetCorrespondencesAttr().Get(), float).reshape(-1, 2, 2)
    sm = qc.ShadowModel(truth_stage.GetPrimAtPath(MODEL))
    sample_pixels = [tuple(p) for p in sm.GetPixelsAttr().Get()]
    ambient_pixel = tuple(sm.GetAmbientPixelAttr().Get())
    shots_dir = os.environ.get("QCUSD_STUDIO_SCREENSHOTS")

    def snap(page, name):
        if shots_dir:
            os.makedirs(shots_dir, exist_ok=True)
            page.screenshot(path=os.path.join(shots_dir, name))

    with Server(shot) as server, sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS, headless=True)
        page = browser.new_page(viewport={"width": 1500, "height": 860})
        errors = []
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto(server.url)
        page.wait_for_function("window.studio && window.studio.S.state !== null && window.studio.S.W > 0")
        page.wait_for_function("document.querySelector('#plate').naturalWidth === 1280")

        # zoom: the wheel zooms about the cursor (the plate point under it stays put)
        box = page.locator("#viewport").bounding_box()
        cx, cy = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
        before = page.evaluate(f"window.studio.clientToPlate({cx}, {cy})")
        page.mouse.move(cx, cy)
        page.mouse.wheel(0, -400)
        page.wait_for_timeout(100)
        assert page.evaluate("window.studio.S.view.s") > 1.3 * page.evaluate(
            "Math.min(document.querySelector('#viewport').clientWidth / 1280,"
            " document.querySelector('#viewport').clientHeight / 720)")
        after = page.evaluate(f"window.studio.clientToPlate({cx}, {cy})")
        assert np.allclose(before, after, atol=0.5)
        page.click("#fit")

        def zoom_on(x, y, zoom):
            """The view as a user who zooms in on plate point (x, y): an integer scale and offset,
            so a click lands on the point exactly."""
            page.evaluate("""([x, y, s]) => {
                const vp = document.querySelector('#viewport');
                const S = window.studio.S;
                S.view = {s, x: Math.round(vp.clientWidth / 2 - x * s), y: Math.round(vp.clientHeight / 2 - y * s)};
                document.querySelector('#stage').style.transform =
                    `translate(${S.view.x}px, ${S.view.y}px) scale(${s})`;
            }""", [x, y, zoom])
            return page.evaluate(f"window.studio.plateToClient({x}, {y})")

        def click_at(x, y, zoom=10):
            """Click plate position (x, y) (continuous: pixel i spans [i, i + 1))."""
            page.mouse.click(*zoom_on(x, y, zoom))

        def click_pixel(x, y, zoom=4):
            click_at(x + 0.5, y + 0.5, zoom)

        def history(n):
            try:
                page.wait_for_function(f"window.studio.S.state.history.length === {n} && window.studio.S.busy === 0")
            except Exception:
                raise AssertionError(f"expected {n} edits; the page: " + page.evaluate(
                    "JSON.stringify([window.studio.S.state.history, document.querySelector('#status').textContent])"))

        # 0. the camera from intrinsics, the ground plane dragged over open sheet
        page.click("button[data-tool=camera]")
        page.fill("#cam-fx", str(CAMERA["fx"]))
        page.fill("#cam-cx", str(CAMERA["cx"]))
        page.fill("#cam-cy", str(CAMERA["cy"]))
        snap(page, "camera.png")
        page.click("#apply-camera")
        history(1)
        page.click("button[data-tool=plane]")
        page.fill("#plane-name", "Sheet")
        page.dispatch_event("#plane-name", "change")
        page.select_option("#plane-model", MODEL)
        page.click("#fit")
        x0, y0, x1, y1 = SHEET_REGION
        a = page.evaluate(f"window.studio.plateToClient({x0}, {y0})")
        b = page.evaluate(f"window.studio.plateToClient({x1}, {y1})")
        page.mouse.move(*a)
        page.mouse.down()
        page.mouse.move((a[0] + b[0]) / 2, (a[1] + b[1]) / 2, steps=4)
        page.mouse.move(*b, steps=4)
        page.mouse.up()
        history(2)
        page.wait_for_function("document.querySelector('#plane-info').textContent.includes('inliers')")
        snap(page, "ground-plane.png")

        # overlays: proxy and shadow masks
        page.check("input[data-key='proxy:/World/Proxies/Sheet']")
        page.check(f"input[data-key='shadow:{KEY}']")
        page.wait_for_function("[...document.querySelectorAll('#overlays img')].every(i => i.complete && i.naturalWidth)")
        snap(page, "overlays.png")
        page.uncheck("input[data-key='proxy:/World/Proxies/Sheet']")
        page.uncheck(f"input[data-key='shadow:{KEY}']")

        # 1. the light from occluder → shadow lines, with the live fit
        page.click("button[data-tool=lines]")
        for o, s in pairs:
            click_at(*o)
            click_at(*s)
        page.wait_for_function("document.querySelector('#fit-info').textContent.includes('elevation')")
        fit_text = page.inner_text("#fit-info")
        assert "parallel residual" in fit_text and "elevation over the ground" in fit_text
        # the occluders are off the depth proxy (no 3-D fit) and the two 2-D fits explain the
        # clicks equally well, 48° apart: the page says so, and the user picks the converging one
        # (the lines meet in a vanishing point above the frame, as a near lamp's do)
        assert "equally well" in fit_text
        page.select_option("#hypothesis", "converging")
        page.wait_for_function("document.querySelector('#fit-info').textContent.includes('hypothesis: converging')")
        page.click("#fit")  # the whole plate, to show the lines
        snap(page, "light-from-lines.png")
        page.click("#apply-lines")
        history(3)

        # 2. the shadow model's 2^n colours: the page lists the missing combinations
        page.click("button[data-tool=sample]")
        assert "still missing: 0, 1" in page.inner_text("#missing")
        for k, (x, y) in enumerate(sample_pixels):
            page.click(f".combo[data-combo='{k}']")
            click_pixel(x, y)
            page.wait_for_function(f"window.studio.S.state.shadow_models[0].combinations[{k}]"
                                   ".color !== null || window.studio.S.state.shadow_models[0].missing.length < 2")
        page.wait_for_function("window.studio.S.state.shadow_models[0].missing.length === 0")
        page.wait_for_function("window.studio.S.state.history.some(h => h.tool === 'sample')")
        page.click("#fit")
        snap(page, "sample-colours.png")

        # 3. the ambient pixel, then undo and again
        page.click("button[data-tool=ambient]")
        click_pixel(*ambient_pixel)
        page.wait_for_function("window.studio.S.state.shadow_models[0].ambient_pixel !== null")
        assert "qc:ambientPixel" in shot.read_text()
        page.click("#undo")
        page.wait_for_function("window.studio.S.state.shadow_models[0].ambient_pixel === null")
        assert "qc:ambientPixel" not in shot.read_text()
        click_pixel(*ambient_pixel)
        page.wait_for_function("window.studio.S.state.shadow_models[0].ambient_pixel !== null")
        page.click("#fit")
        snap(page, "ambient-pixel.png")
        n = page.evaluate("window.studio.S.state.history.length")

        # a polygon mask for a masked-3D proxy (written, shown, then undone: the shot keeps its masks)
        page.click("button[data-tool=polygon]")
        page.select_option("#proxy-select", SHEET)
        for x, y in [(240, 700), (260, 470), (560, 330), (1240, 330), (1250, 705)]:
            click_at(x, y, zoom=1)
        page.click("#apply-polygon")
        history(n + 1)
        assert "qc:proxy:maskPolygon" in shot.read_text()
        page.click("#fit")
        page.click("button[data-tool=pan]")
        page.check(f"input[data-key='proxy:{SHEET}']")
        page.wait_for_function("[...document.querySelectorAll('#overlays img')].every(i => i.complete && i.naturalWidth)")
        snap(page, "polygon-mask.png")
        page.uncheck(f"input[data-key='proxy:{SHEET}']")
        page.click("#undo")
        history(n)
        assert "qc:proxy:maskPolygon" not in shot.read_text()

        # 4. the teapot: a click places it, a drag moves it, the wheel turns it (15° a step)
        page.click("button[data-tool=place]")
        page.fill("#place-scale", str(TEAPOT_SCALE))
        page.dispatch_event("#place-scale", "change")
        page.select_option("#place-anchor", "origin")  # as the script stands it: its origin on the sheet
        click_at(700, 420, zoom=1)
        history(n + 1)
        end = zoom_on(*TEAPOT_PIXEL, 1)  # the drag's end centred, then its start where it is now
        start = page.evaluate("window.studio.plateToClient(700, 420)")
        page.mouse.move(*start)
        page.mouse.down()
        page.mouse.move((start[0] + end[0]) / 2, (start[1] + end[1]) / 2, steps=5)
        page.mouse.move(*end, steps=5)
        page.mouse.up()
        history(n + 2)
        for _ in range(6):  # six wheel steps up: 90° (one edit once the wheel rests)
            page.mouse.wheel(0, -100)
        history(n + 3)
        assert " --yaw 90 " in page.evaluate("window.studio.S.state.history.at(-1).command")
        page.fill("#place-yaw", str(TEAPOT_YAW))  # and the script's 100°, typed
        page.press("#place-yaw", "Enter")
        history(n + 4)
        page.click("#fit")
        snap(page, "place-object.png")

        # 4. the preview (started by the last edit), the before/after slider, an AOV
        page.wait_for_function("document.querySelector('#preview-status').dataset.status === 'done'",
                               timeout=240_000)
        page.wait_for_function("document.querySelector('#preview').complete && "
                               "document.querySelector('#preview').naturalWidth === 1280")
        assert "changed region" in page.inner_text("#numbers")
        page.fill("#slider", "50")
        page.dispatch_event("#slider", "input")
        snap(page, "preview-before-after.png")
        page.select_option("#aov", "shadow.L0")
        page.wait_for_timeout(300)
        snap(page, "preview-aov-shadow.png")
        page.select_option("#aov", "comp")
        comp_png = page.evaluate("""async () => {
            const r = await fetch(document.querySelector('#preview').src);
            return Array.from(new Uint8Array(await r.arrayBuffer()));
        }""")
        commands = page.inner_text("#commands")
        assert not errors, errors
        browser.close()

    # ---- the USD the clicks wrote
    made = read_shot(str(shot))
    for k in ("fx", "fy", "cx", "cy"):
        assert getattr(made.camera, k) == pytest.approx(getattr(truth.camera, k), abs=1e-3), k
    sheet = next(p for p in made.proxies if p.path == SHEET)
    sheet_truth = next(p for p in truth.proxies if p.path == SHEET)
    n_made, n_truth = sheet.to_world[:3, 1], sheet_truth.to_world[:3, 1]
    plane_deg = np.degrees(np.arccos(np.clip(abs(np.dot(n_made, n_truth)), -1, 1)))
    plane_mm = 1000 * abs(np.dot(n_truth, sheet.to_world[:3, 3] - sheet_truth.to_world[:3, 3]))
    assert plane_deg < PLANE_TOLERANCE_DEG and plane_mm < PLANE_TOLERANCE_MM, (plane_deg, plane_mm)
    from pxr import UsdGeom

    def world(path, stage_path):
        stage = Usd.Stage.Open(str(stage_path))
        prim = stage.GetPrimAtPath(path)
        return np.array(UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(Usd.TimeCode.Default())).T

    tm, tt = world(TEAPOT, shot), world(TEAPOT, scripted)
    teapot_mm = 1000 * np.linalg.norm(tm[:3, 3] - tt[:3, 3])
    r = (tm[:3, :3] / TEAPOT_SCALE) @ (tt[:3, :3] / TEAPOT_SCALE).T
    teapot_deg = np.degrees(np.arccos(np.clip((np.trace(r) - 1) / 2, -1, 1)))
    assert np.allclose(np.linalg.norm(tm[:3, :3], axis=0), TEAPOT_SCALE, atol=1e-6)
    assert teapot_mm < TEAPOT_TOLERANCE_MM and teapot_deg < TEAPOT_TOLERANCE_DEG, (teapot_mm, teapot_deg)
    print(f"plane {plane_deg:.2f} deg, {plane_mm:.2f} mm; teapot {teapot_mm:.2f} mm, {teapot_deg:.2f} deg "
          "from the script's")
    key = next(lt for lt in made.lights if lt.path == KEY)
    angle = np.degrees(np.arccos(np.clip(np.dot(key.direction, truth_key.direction), -1, 1)))
    assert angle < DIRECTION_TOLERANCE_DEG, angle
    m, t = made.shadow_models[0], truth.shadow_models[0]
    assert np.allclose(m.colors, t.colors, atol=1e-6)  # the same pixels and kernel as the script's
    assert np.allclose(m.ambient_color, t.ambient_color, atol=1e-6)
    assert "qcusd lights shot.usda --light Key --pairs" in commands and "qcusd sample shot.usda" in commands

    # ---- the preview against the scripted shot rendered with the same settings
    from qcusd.api import render_frame
    from qcusd.imageio import encode_8bit, read_image
    from qcusd.studio.preview import preview_stage

    got_path = tmp_path / "preview.png"
    got_path.write_bytes(bytes(comp_png))
    got = (read_image(str(got_path), channels=3) * 255 + 0.5).astype(np.uint8)
    spp, ns, na = PREVIEW[0]
    want = encode_8bit(render_frame(preview_stage(str(scripted), ns, na), spp=spp).result.comp[..., :3])  # plate colour
    plate = encode_8bit(made.plate.pixels(1.0))
    score = psnr(got, want)
    changed_px = np.abs(want.astype(int) - plate.astype(int)).max(-1) > 3
    print(f"light {angle:.2f} deg from the scripted one; preview vs scripted composite {score:.2f} dB, "
          f"{np.mean(np.abs(got.astype(int) - want.astype(int)).max(-1) > 8) * 100:.3f} % px > 8/255, "
          f"changed region {changed_px.sum()} px: {psnr(got[changed_px], want[changed_px]):.2f} dB")
    assert score >= PSNR_MIN_DB, score
    assert psnr(got, plate) < score - 5  # the object and its shadow are there (not the bare plate)
