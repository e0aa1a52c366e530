"""``qcusd shadows SHOT --light NAME``: a candidate mask of where the light's shadows already fall
in the plate, and the brightness-ratio image behind it (qcusd.authoring.real_shadows), for the
light's ``qc:light:shadowMask`` (``--set``). Writes MASK.png and RATIO.exr (default: beside the
shot, named after the light); ``--dry-run`` writes nothing."""

from __future__ import annotations

import os

import numpy as np

from qcusd.exceptions import AuthoringError

from .edits import finish


def register(sub) -> None:
    p = sub.add_parser("shadows", help="find a light's real shadows in the plate (ratio to a local lit reference)")
    p.add_argument("shot", help="the shot's USD file (rewritten in place with --set)")
    p.add_argument("--light", required=True, help="the shadow-casting light (name or prim path)")
    p.add_argument("--receiver", nargs="+", default=None, metavar="PROXY",
                   help="receiver proxies (default: every proxy whose shadow model lists the light)")
    p.add_argument("--radius", type=int, default=32, help="block size of the local lit reference in px (default 32)")
    p.add_argument("--chroma-tolerance", type=float, default=0.02,
                   help="how much nearer the lit colour than the shadow colour a dark pixel must be to count as "
                        "dark material, in rg chromaticity (default 0.02)")
    p.add_argument("--mask", default=None, metavar="OUT.png", help="the mask (1 = lit; default <light>_shadow_mask.png)")
    p.add_argument("--ratio", default=None, metavar="OUT.exr", help="the ratio Y/Y_ref (default <light>_ratio.exr)")
    p.add_argument("--set", action="store_true", help="set the light's qc:light:shadowMask to the mask")
    p.add_argument("--dry-run", action="store_true", help="print, write nothing")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=run)


def _light(shot, name: str):
    for spec in shot.lights:
        if spec.path == name or spec.path.rsplit("/", 1)[-1] == name:
            if not spec.indexed:
                raise AuthoringError(f"--light {name}: <{spec.path}> casts no distinct shadow (expected a distant or "
                                     "sphere light with qc:light:index)")
            return spec
    raise AuthoringError(f"--light {name}: no such light (expected one of "
                         f"{', '.join(s.path for s in shot.lights if s.indexed) or 'none'})")


def run(args) -> int:
    from pxr import Sdf

    from qcusd import schema as qc
    from qcusd.authoring.real_shadows import find_real_shadows
    from qcusd.authoring.surfaces import shot_surfaces
    from qcusd.composite.encoding import srgb_to_linear
    from qcusd.imageio import write_exr, write_png
    from qcusd.lights.authoring import open_stage
    from qcusd.shot import read_shot

    shot = read_shot(args.shot)
    if shot.plate is None or shot.camera is None:
        raise AuthoringError(f"{args.shot}: no readable QcPlate (expected one, to look for shadows in)")
    light = _light(shot, args.light)
    receivers = {}
    for i, p in enumerate(shot.proxies):
        if args.receiver and p.path not in args.receiver:
            continue
        if p.shadow_model >= 0 and light.index in shot.shadow_models[p.shadow_model].light_indices:
            receivers[i] = p.shadow_model
    if args.receiver:
        for name in args.receiver:
            if name not in [shot.proxies[i].path for i in receivers]:
                raise AuthoringError(f"--receiver {name}: not a proxy whose shadow model lists <{light.path}>")
    if not receivers:
        raise AuthoringError(f"{args.shot}: no proxy's shadow model lists <{light.path}> (expected one, whose lit and "
                             "shadow colours tell what its shadow looks like)")
    g = shot_surfaces(shot).gbuffer
    encoded = shot.plate.color_space == "encoded"
    rgb = shot.plate.pixels(shot.time)[..., :3].astype(np.float64)
    rgb = srgb_to_linear(rgb) if encoded else rgb
    h, w = g.shape
    mask, ratio = np.ones((h, w), np.float32), np.full((h, w), np.nan, np.float32)
    rows, rejected = [], 0
    for m in sorted(set(receivers.values())):
        model = shot.shadow_models[m]
        n = len(model.light_indices)
        full = (1 << n) - 1
        colors = np.asarray(model.colors, np.float64)
        lit, dark = colors[full], colors[full - (1 << model.light_indices.index(light.index))]
        if encoded:
            lit, dark = srgb_to_linear(lit), srgb_to_linear(dark)
        labels = np.where(np.isin(g.proxy_id, [i for i, mm in receivers.items() if mm == m]), g.proxy_id, -1)
        found = find_real_shadows(rgb, labels, lit, dark, radius=args.radius, chroma_tolerance=args.chroma_tolerance)
        on = labels >= 0
        mask[on], ratio[on] = found.mask[on], found.ratio[on]
        rejected += found.rejected_by_colour
        rows.append({"model": model.path, "shadow_ratio": found.shadow_ratio,
                     "receivers": [shot.proxies[i].path for i, mm in receivers.items() if mm == m]})
    folder = os.path.dirname(os.path.abspath(args.shot))
    stem = light.path.rsplit("/", 1)[-1]
    mask_path = args.mask or os.path.join(folder, f"{stem}_shadow_mask.png")
    ratio_path = args.ratio or os.path.join(folder, f"{stem}_ratio.exr")
    report = {"shot": args.shot, "light": light.path, "models": rows, "mask": mask_path, "ratio": ratio_path,
              "shadow_fraction": float(np.mean(mask < 0.5)),
              "receiver_fraction": float(np.mean(np.isin(g.proxy_id, list(receivers)))),
              "rejected_by_colour": rejected, "set": bool(args.set)}
    stage = open_stage(args.shot)
    if args.set:
        rel = os.path.relpath(os.path.abspath(mask_path), folder)
        if rel.startswith(".."):
            raise AuthoringError(f"--mask {mask_path}: outside the shot's folder (expected it there, for --set)")
        prim = stage.GetPrimAtPath(light.path)
        qc.LightAPI(prim).CreateShadowMaskAttr(Sdf.AssetPath("./" + rel.replace(os.sep, "/")))
    if not args.dry_run:
        write_png(mask_path, np.repeat(mask[..., None], 3, -1))
        write_exr(ratio_path, {"Y": np.nan_to_num(ratio, nan=1.0)}, half=False, compression="zip")
    return finish(stage, args.shot, report, args, _lines)


def _lines(r: dict):
    yield (f"<{r['light']}>: {r['shadow_fraction']:.1%} of the frame in its real shadows (receivers cover "
           f"{r['receiver_fraction']:.1%})")
    for m in r["models"]:
        yield f"  {m['model']}: shadow ratio {m['shadow_ratio']:.3f} on {', '.join(m['receivers'])}"
    if r["rejected_by_colour"]:
        yield f"  {r['rejected_by_colour']} dark pixels kept lit: their colour is the material's, not the shadow's"
    yield f"  mask {r['mask']}  ratio {r['ratio']}" + ("  (set as qc:light:shadowMask)" if r["set"] else "")
