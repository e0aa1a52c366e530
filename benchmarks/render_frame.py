"""Seconds per frame of the whole pipeline, broken down by stage.

    python benchmarks/render_frame.py [--sizes 1280x720 1920x1080] [--lights 1 3] [--frames 4]

For each plate size and light count it authors a synthetic shot (a perspective camera over a
ground plane and a masked box proxy, a CG icosphere, a sun, optional point lights, a sky), then
times: G-buffer (proxies → plate-aligned images), BVH (proxy mesh + Mitsuba scenes + kernels'
first compile = the renderer's construction), kernels (the render passes of a frame after the
first), composite, write (EXR + preview). The first frame pays JIT compilation; the table
reports the median of the later frames and the first frame separately.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import tempfile
import time

import numpy as np

import qcusd  # noqa: F401  (registers the schemas before any stage exists)
from qcusd import schema as qc
from qcusd.imageio import write_png
from qcusd.renderer.synthetic import uv_sphere

from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, UsdRender, UsdShade, Vt


def make_shot(folder: str, width: int, height: int, n_lights: int) -> str:
    rng = np.random.default_rng(0)
    tile = 0.55 + 0.15 * rng.random((height // 8 + 1, width // 8 + 1, 3))
    write_png(os.path.join(folder, "plate.png"), np.kron(tile, np.ones((8, 8, 1)))[:height, :width])
    path = os.path.join(folder, "shot.usda")
    stage = Usd.Stage.CreateNew(path)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    plate = qc.Plate.Define(stage, "/Shot/Plate")
    plate.CreateFileAttr(Sdf.AssetPath("./plate.png"))
    cam = UsdGeom.Camera.Define(stage, "/Shot/Camera")
    cam.CreateFocalLengthAttr(35.0)
    cam.CreateHorizontalApertureAttr(36.0)
    cam.CreateVerticalApertureAttr(36.0 * height / width)
    eye, target = Gf.Vec3d(0, 3.0, 6.0), Gf.Vec3d(0, 0.3, 0)
    look = Gf.Matrix4d().SetLookAt(eye, target, Gf.Vec3d(0, 1, 0)).GetInverse()
    cam.AddTransformOp().Set(look)
    plate.CreateCameraRel().SetTargets([cam.GetPath()])

    ground = UsdGeom.Plane.Define(stage, "/Shot/Proxies/Ground")
    ground.CreateAxisAttr(UsdGeom.Tokens.y)
    ground.CreateWidthAttr(100.0)
    ground.CreateLengthAttr(100.0)
    gp = qc.ProxyAPI.Apply(ground.GetPrim())
    box = UsdGeom.Cube.Define(stage, "/Shot/Proxies/Box")
    box.AddTranslateOp().Set(Gf.Vec3d(1.4, 0.5, -0.5))
    bp = qc.ProxyAPI.Apply(box.GetPrim())
    bp.CreateLayerAttr(1)
    lights = []
    sun = UsdLux.DistantLight.Define(stage, "/Shot/Lights/Sun")
    sun.AddRotateXYZOp().Set(Gf.Vec3f(-50, 30, 0))
    lights.append(sun)
    for i in range(1, n_lights):
        lamp = UsdLux.SphereLight.Define(stage, f"/Shot/Lights/Lamp{i}")
        lamp.AddTranslateOp().Set(Gf.Vec3d(-2.0 + 4.0 * (i - 1), 3.0, 1.5))
        lamp.CreateRadiusAttr(0.15)
        lights.append(lamp)
    for i, light in enumerate(lights):
        qc.LightAPI.Apply(light.GetPrim()).CreateIndexAttr(i)
    sky = UsdLux.DomeLight.Define(stage, "/Shot/Lights/Sky")
    qc.LightAPI.Apply(sky.GetPrim())
    model = qc.ShadowModel.Define(stage, "/Shot/ShadowModels/Ground")
    model.CreateLightsRel().SetTargets([l.GetPath() for l in lights])
    colors = [Gf.Vec3f(*(0.25 + 0.5 * np.array([bin(k).count("1") / n_lights] * 3)))
              for k in range(2 ** n_lights)]
    model.CreateColorsAttr(Vt.Vec3fArray(colors))
    for p in (gp, bp):
        p.CreateShadowModelRel().SetTargets([model.GetPath()])
    material = UsdShade.Material.Define(stage, "/Shot/Materials/Object")
    bary = qc.BarycentricMaterialAPI.Apply(material.GetPrim())
    for create, c in ((bary.CreateC00Attr, 0.05), (bary.CreateC01Attr, 0.3), (bary.CreateC10Attr, 0.55),
                      (bary.CreateC11Attr, 0.8)):
        create(Gf.Vec3f(c, c, c))
    obj = UsdGeom.Xform.Define(stage, "/Shot/CG/Ball")
    qc.InsertAPI.Apply(obj.GetPrim())
    ball = uv_sphere((0.0, 0.6, 0.0), 0.6, segments=192, rings=96)
    pts, faces = ball.points, ball.faces
    mesh = UsdGeom.Mesh.Define(stage, "/Shot/CG/Ball/Mesh")
    mesh.CreatePointsAttr(Vt.Vec3fArray([Gf.Vec3f(*map(float, p)) for p in pts]))
    mesh.CreateFaceVertexCountsAttr([3] * len(faces))
    mesh.CreateFaceVertexIndicesAttr(faces.reshape(-1).tolist())
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)  # already a fine triangle mesh
    UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(material)
    obj.AddTranslateOp().Set(Gf.Vec3d(0, 0, 0), 1.0)
    for f in range(1, 11):
        obj.GetPrim().GetAttribute("xformOp:translate").Set(Gf.Vec3d(0.05 * f, 0, 0), float(f))
    stage.SetStartTimeCode(1)
    stage.SetEndTimeCode(10)
    settings = UsdRender.Settings.Define(stage, "/Render/Settings")
    qc.RenderSettingsAPI.Apply(settings.GetPrim())
    stage.GetRootLayer().Save()
    _mask_the_box(path)
    return path


def _hull(points: np.ndarray) -> np.ndarray:
    """Convex hull (monotone chain) of 2-D points, counter-clockwise."""
    pts = sorted(map(tuple, points))

    def half(seq):
        out = []
        for p in seq:
            while len(out) >= 2 and ((out[-1][0] - out[-2][0]) * (p[1] - out[-2][1])
                                     - (out[-1][1] - out[-2][1]) * (p[0] - out[-2][0])) <= 0:
                out.pop()
            out.append(p)
        return out[:-1]

    return np.array(half(pts) + half(pts[::-1]))


def _mask_the_box(path: str) -> None:
    """The box proxy's mask: the polygon of its projected silhouette (anti-aliased coverage at its
    edges, as a roto would be), so the frame has the under layer at mask edges."""
    from qcusd.shot import open_shot

    shot = open_shot(path)
    # the Cube (size 2, the fallback) translated to (1.4, 0.5, −0.5)
    corners = np.array([[x, y, z] for x in (0.4, 2.4) for y in (-0.5, 1.5) for z in (-1.5, 0.5)])
    px, py, _ = shot.camera.project(corners)
    stage = Usd.Stage.Open(path)
    api = qc.ProxyAPI(stage.GetPrimAtPath("/Shot/Proxies/Box"))
    api.CreateMaskPolygonAttr(Vt.Vec2fArray([Gf.Vec2f(float(x), float(y)) for x, y in _hull(np.stack([px, py], 1))]))
    stage.GetRootLayer().Save()


def bench(width: int, height: int, n_lights: int, frames: int) -> dict:
    from qcusd.pipeline import ShotContext, write_frame
    from qcusd.shot import open_shot

    with tempfile.TemporaryDirectory() as tmp:
        shot = open_shot(make_shot(tmp, width, height, n_lights))
        t0 = time.perf_counter()
        ctx = ShotContext(shot)
        setup = time.perf_counter() - t0
        rows = []
        for f in range(1, frames + 1):
            t = time.perf_counter()
            result = ctx.render(float(f))
            write_frame(result, ctx.gbuffer, os.path.join(tmp, "out"), shot.frame_name(float(f)))
            sec = dict(result.seconds)
            sec["total"] = time.perf_counter() - t
            sec["rays"] = result.aovs.stats.get("rays", 0)
            rows.append(sec)
    later = rows[1:] or rows
    med = {k: statistics.median(r[k] for r in later) for k in later[0]}
    return {"size": f"{width}x{height}", "lights": n_lights, "gbuffer": ctx.static_seconds["gbuffer"],
            "bvh": ctx.static_seconds["bvh"], "setup": setup, "first": rows[0]["total"], **med}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", nargs="+", default=["1280x720", "1920x1080"])
    ap.add_argument("--lights", nargs="+", type=int, default=[1, 3])
    ap.add_argument("--frames", type=int, default=4)
    args = ap.parse_args(argv)
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"python {sys.version.split()[0]}")
    print("| plate | lights | G-buffer s | BVH + compile s | first frame s | kernels s | composite s "
          "| write s | s/frame | Mrays/s |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for size in args.sizes:
        w, h = (int(v) for v in size.split("x"))
        for n in args.lights:
            r = bench(w, h, n, args.frames)
            print(f"| {r['size']} | {r['lights']} | {r['gbuffer']:.2f} | {r['bvh']:.2f} | {r['first']:.2f} | "
                  f"{r['render']:.2f} | {r['composite']:.2f} | {r['write']:.2f} | {r['total']:.2f} | "
                  f"{r['rays'] / r['render'] / 1e6:.1f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
