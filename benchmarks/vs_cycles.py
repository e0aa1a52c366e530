"""The race: qcusd against Blender Cycles' shadow catcher on the same plate, scored against the
path-traced truth (issue 16).

    python benchmarks/vs_cycles.py [--shot sunlit_box] [--spp 1,2,4,8,16,32] [--denoise]
                                   [--levels 16:4:1,64:16:1,256:64:4,1024:256:16] [--out /tmp/vs_cycles]

The contestants, each timed as a whole process on this machine:
- **Cycles**, through the ``bpy`` wheel (Python 3.13; the script makes its own venv in
  ``benchmarks/.bpy-venv`` from a python3.13 it finds, and skips with a message without one),
  given the *true* scene — the generator's geometry, albedos, sun and sky — with the real ground
  and box as shadow catchers and the CG object ordinary, composited as Blender's manual says:
  plate × Shadow Catcher pass, then Combined over it (``benchmarks/cycles_scene.py``), at
  increasing samples per pixel.
- **qcusd**, ``qcusd render`` of the bundled shot — the plate, rough proxies and colours sampled
  from the plate, nothing else — at increasing shadow:ambient:pixel samples.

The measure is ``qcusd eval``'s changed-region PSNR against the shot's path-traced truth. The
table gives each run's time and dB; then, for each qcusd level, the time Cycles needs to reach
the same dB (log-linear between its spp levels) and the ratio. The comparison favours Cycles: it
is given the true materials, light intensities and geometry.
"""

from __future__ import annotations

import argparse
import glob
import importlib.util
import json
import math
import os
import shutil
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
SHOTS = os.path.join(REPO, "shots")
BPY_VENV = os.path.join(HERE, ".bpy-venv")


def bpy_python() -> str | None:
    """The bpy venv's python, created on first use from a Python 3.13; None when impossible."""
    exe = os.path.join(BPY_VENV, "bin", "python")
    if os.path.isfile(exe) and subprocess.run([exe, "-c", "import bpy"], capture_output=True).returncode == 0:
        return exe
    candidates = [shutil.which("python3.13")] + sorted(glob.glob(os.path.expanduser("~/.pyenv/versions/3.13*/bin/python")))
    base = next((c for c in candidates if c), None)
    if base is None:
        print("vs_cycles: skipped: no Python 3.13 for the bpy wheel (install one, e.g. with pyenv)")
        return None
    print(f"vs_cycles: making {BPY_VENV} with {base} and installing bpy (about 430 MB)", flush=True)
    if subprocess.run([base, "-m", "venv", BPY_VENV]).returncode != 0 or subprocess.run(
            [exe, "-m", "pip", "install", "-q", "bpy>=5,<6"]).returncode != 0:
        print("vs_cycles: skipped: could not install bpy into the venv")
        return None
    return exe


def load_generator(shot: str):
    spec = importlib.util.spec_from_file_location(f"{shot}_make_shot", os.path.join(SHOTS, shot, "make_shot.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def scene_description(g, threads: int) -> dict:
    """The generator's true scene in the terms cycles_scene.py builds (Y-up world kept)."""
    gx = g.GROUND_SIZE / 2.0
    corners = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], float) * gx
    ground = corners[:, [0, 2, 1]] * [1, 1, -1]  # Mitsuba's rectangle z -> +y, y -> -z
    cube = np.array([[x, y, z] for z in (-1, 1) for y in (-1, 1) for x in (-1, 1)], float)
    box = cube @ g.BOX_TO_WORLD[:3, :3].T + g.BOX_TO_WORLD[:3, 3]
    quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]]
    pts, _nrm, _uv, tris = g.torus_mesh()
    m = g.torus_to_world(pts)
    torus = pts @ m[:3, :3].T + m[:3, 3]
    sun_z = g.unit(g.SUN_DIR)
    sun_x = g.unit(np.cross([0.0, 1.0, 0.0], sun_z))
    sun_m = np.eye(4)
    sun_m[:3, 0], sun_m[:3, 1], sun_m[:3, 2] = sun_x, np.cross(sun_z, sun_x), sun_z
    return {
        "width": g.WIDTH, "height": g.HEIGHT, "threads": threads, "max_bounces": g.MAX_DEPTH,
        "focal_mm": g.FOCAL_LENGTH, "aperture_mm": g.H_APERTURE, "clip": [g.CLIP_NEAR, g.CLIP_FAR],
        "camera_to_world": g.usd_camera_matrix().tolist(),
        "sun_to_world": sun_m.tolist(), "sun_irradiance": g.SUN_IRRADIANCE, "sun_color": g.SUN_COLOR.tolist(),
        "sun_diameter_deg": g.SUN_DIAMETER, "sky_radiance": (g.SKY_RADIANCE * g.SKY_COLOR).tolist(),
        "ground": {"points": ground.tolist(), "uvs": [[0, 0], [1, 0], [1, 1], [0, 1]],
                   "texture": os.path.join(SHOTS, "sunlit_box", g.TEXTURE_FILE), "uv_scale": g.GROUND_SIZE / g.TILE_SIZE},
        "box": {"points": box.tolist(), "faces": quads, "albedo": g.BOX_ALBEDO.tolist()},
        "object": {"points": torus.tolist(), "faces": tris.tolist(), "albedo": g.TORUS_ALBEDO.tolist()},
    }


def _channels(path: str) -> dict:
    import OpenImageIO as oiio

    out = {}
    inp = oiio.ImageInput.open(path)
    n = 0
    while inp.seek_subimage(n, 0):  # Blender writes one part per pass
        n += 1
    inp.close()
    for part in range(n):
        buf = oiio.ImageBuf(path, part, 0)
        px = buf.get_pixels(oiio.FLOAT)
        out.update({name: px[..., i] for i, name in enumerate(buf.spec().channelnames)})
    return out


def cycles_composite(exr: str, plate_encoded: np.ndarray) -> np.ndarray:
    """plate × Shadow Catcher, then Combined (premultiplied) over it; returns encoded RGB."""
    from qcusd.composite.encoding import linear_to_srgb, srgb_to_linear

    ch = _channels(exr)

    def pass_rgb(name):
        keys = [k for k in ch if k.split(".")[-2:-1] == [name]]
        return np.stack([ch[next(k for k in keys if k.endswith("." + c))] for c in "RGB"], -1)

    comb = pass_rgb("Combined")
    alpha = ch[next(k for k in ch if k.endswith("Combined.A"))]
    catcher = pass_rgb("Shadow Catcher")
    lin = comb + (1.0 - alpha[..., None]) * srgb_to_linear(plate_encoded) * catcher
    return np.clip(linear_to_srgb(np.clip(lin, 0, None)), 0, 1)


def score(comp, shot_dir) -> float:
    from qcusd.evaluate import evaluate
    from qcusd.imageio import read_image

    truth = read_image(os.path.join(shot_dir, "truth.png"), channels=3)
    plate = read_image(os.path.join(shot_dir, "plate.png"), channels=3)
    obj = read_image(os.path.join(shot_dir, "truth_object_mask.png"))[..., 0] > 0.5
    comp = np.round(np.asarray(comp) * 255.0) / 255.0  # as an 8-bit PNG, like qcusd's preview
    return evaluate(comp, truth, plate, obj).row("composite").psnr_changed


def run_cycles(py, desc_path, out_dir, spp, denoise, shot_dir) -> tuple[float, float]:
    from qcusd.imageio import read_image

    exr = os.path.join(out_dir, f"cycles_{spp}{'_dn' if denoise else ''}.exr")
    cmd = [py, os.path.join(HERE, "cycles_scene.py"), desc_path, exr, str(spp)] + (["--denoise"] if denoise else [])
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True)
    seconds = time.perf_counter() - t0
    if r.returncode != 0 or not os.path.isfile(exr):
        raise SystemExit(f"vs_cycles: Cycles failed at {spp} spp:\n{r.stderr[-2000:]}")
    plate = read_image(os.path.join(shot_dir, "plate.png"), channels=3)
    return seconds, score(cycles_composite(exr, plate), shot_dir)


def run_qcusd(shot, out_dir, level) -> tuple[float, float]:
    from pxr import Usd, UsdRender

    import qcusd  # noqa: F401
    from qcusd import schema as qc
    from qcusd.imageio import read_image

    shadow, ao, spp = level
    src = os.path.join(SHOTS, shot)
    dst = os.path.join(out_dir, f"qcusd_{shadow}_{ao}_{spp}", shot)
    if os.path.isdir(os.path.dirname(dst)):
        shutil.rmtree(os.path.dirname(dst))
    shutil.copytree(src, dst)
    os.symlink(os.path.join(SHOTS, "_assets"), os.path.join(os.path.dirname(dst), "_assets"))
    path = os.path.join(dst, "shot.usda")
    stage = Usd.Stage.Open(path)
    prims = [p for p in stage.Traverse() if p.IsA(UsdRender.Settings)]
    prim = prims[0] if prims else UsdRender.Settings.Define(stage, "/Render/Settings").GetPrim()
    api = qc.RenderSettingsAPI.Apply(prim)
    api.CreateShadowSamplesAttr(shadow)
    api.CreateAoSamplesAttr(ao)
    api.CreateSppAttr(spp)
    stage.Save()
    out = os.path.join(dst, "out")
    exe = os.path.join(os.path.dirname(sys.executable), "qcusd")
    t0 = time.perf_counter()
    r = subprocess.run([exe, "render", path, "-o", out, "-q"], capture_output=True, text=True)
    seconds = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"vs_cycles: qcusd failed at {level}:\n{r.stderr[-2000:]}")
    png = sorted(glob.glob(os.path.join(out, "*.png")))[0]
    return seconds, score(read_image(png, channels=3), os.path.join(SHOTS, shot))


def time_to_reach(target_db, runs) -> float | None:
    """Cycles' time to reach ``target_db``: log-time interpolated between its spp levels."""
    runs = sorted(runs)
    for (t0, q0), (t1, q1) in zip(runs, runs[1:]):
        if q0 <= target_db <= q1 and q1 > q0:
            f = (target_db - q0) / (q1 - q0)
            return math.exp(math.log(t0) + f * (math.log(t1) - math.log(t0)))
    if runs and runs[0][1] >= target_db:
        return runs[0][0]
    return None


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shot", default="sunlit_box")
    ap.add_argument("--spp", default="1,2,4,8,16,32")
    ap.add_argument("--levels", default="16:4:1,64:16:1,256:64:4,1024:256:16", help="qcusd shadow:ao:spp levels")
    ap.add_argument("--denoise", action="store_true", help="also Cycles with OpenImageDenoise")
    ap.add_argument("--threads", type=int, default=os.cpu_count() or 2)
    ap.add_argument("--out", default="/tmp/vs_cycles")
    args = ap.parse_args(argv)
    if args.shot != "sunlit_box":
        raise SystemExit("vs_cycles: only sunlit_box's generator is mapped to Blender so far")
    py = bpy_python()
    if py is None:
        return 0
    os.makedirs(args.out, exist_ok=True)
    g = load_generator(args.shot)
    desc = os.path.join(args.out, "scene.json")
    with open(desc, "w") as f:
        json.dump(scene_description(g, args.threads), f)
    shot_dir = os.path.join(SHOTS, args.shot)
    cycles = {}
    print("| contestant | setting | whole process (s) | changed-region dB |")
    print("|---|---|---|---|")
    for dn in ([False, True] if args.denoise else [False]):
        for spp in (int(v) for v in args.spp.split(",")):
            t, q = run_cycles(py, desc, args.out, spp, dn, shot_dir)
            cycles.setdefault(dn, []).append((t, q))
            print(f"| Cycles{' + denoise' if dn else ''} | {spp} spp | {t:.2f} | {q:.2f} |", flush=True)
    ours = []
    for text in args.levels.split(","):
        level = tuple(int(v) for v in text.split(":"))
        t, q = run_qcusd(args.shot, args.out, level)
        ours.append((level, t, q))
        print(f"| qcusd | {level[0]} shadow / {level[1]} ambient / {level[2]} spp | {t:.2f} | {q:.2f} |", flush=True)
    print()
    print("| qcusd level | qcusd s | dB | Cycles s to that dB | Cycles / qcusd |")
    print("|---|---|---|---|---|")
    for level, t, q in ours:
        for dn, runs in cycles.items():
            tc = time_to_reach(q, runs)
            name = "Cycles + denoise" if dn else "Cycles"
            ratio = f"{tc / t:.2f}×" if tc else f"> {max(r[0] for r in runs) / t:.1f}× ({name} never reached it)"
            print(f"| {level[0]}:{level[1]}:{level[2]} | {t:.2f} | {q:.2f} | "
                  f"{'—' if tc is None else f'{tc:.2f}'} ({name}) | {ratio} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
