"""Seconds per frame with a matchmoved (animated) camera vs the same shot with a static one.

    python benchmarks/animated_camera.py [--frames 6]

``shots/sunlit_box`` (640×360) over frames 1…N, once as it is and once with its camera
time-sampled (turning 0.5° and moving 1 cm per frame), rendered in-process. With the camera
animated every frame reads the shot at its time and rebuilds the G-buffer, proxy mesh and BVH
(``qcusd.pipeline.ShotContext``); the table shows what that costs per frame.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time

import qcusd  # noqa: F401  (registers the schemas before any stage exists)
from qcusd.pipeline import ShotContext
from qcusd.shot import open_shot

from pxr import Gf, Sdf, Usd

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BASE = os.path.join(REPO, "shots", "sunlit_box", "shot.usda")


def layer(path: str, frames: int, animated: bool) -> str:
    base = Usd.Stage.Open(BASE)
    m0 = base.GetPrimAtPath("/World/Camera").GetAttribute("xformOp:transform").Get()
    stage = Usd.Stage.CreateNew(path)
    stage.GetRootLayer().subLayerPaths.append(BASE)
    stage.SetStartTimeCode(1)
    stage.SetEndTimeCode(frames)
    if animated:
        attr = stage.OverridePrim("/World/Camera").CreateAttribute("xformOp:transform", Sdf.ValueTypeNames.Matrix4d)
        for f in range(1, frames + 1):
            k = f - 1
            turn = Gf.Matrix4d().SetRotate(Gf.Rotation(Gf.Vec3d(0, 1, 0), 0.5 * k))
            shift = Gf.Matrix4d().SetTranslate(Gf.Vec3d(0.01 * k, 0, 0))
            attr.Set(m0 * turn * shift, Usd.TimeCode(f))
    stage.GetRootLayer().Save()
    return path


def run(path: str, frames: int) -> dict:
    t0 = time.perf_counter()
    ctx = ShotContext(open_shot(path))
    setup = time.perf_counter() - t0
    per = []
    for f in range(1, frames + 1):
        t = time.perf_counter()
        ctx.render(float(f))
        per.append(time.perf_counter() - t)
    return {"setup": setup, "first": per[0], "later": per[1:], "builds": ctx.builds}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=6)
    args = ap.parse_args(argv)
    print("| camera | set-up s | first frame s | later frames s (median) | G-buffer/BVH builds |")
    print("|---|---:|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as tmp:
        for animated in (False, True):
            r = run(layer(os.path.join(tmp, f"shot_{int(animated)}.usda"), args.frames, animated), args.frames)
            print(f"| {'animated' if animated else 'static'} | {r['setup']:.2f} | {r['first']:.2f} | "
                  f"{statistics.median(r['later']):.2f} | {r['builds']} |")
            sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
