"""``qcusd report SHOT FRAME``: render (or read) one frame, check it, write the contact sheet."""

from __future__ import annotations

import os

import numpy as np

from qcusd import aovs
from qcusd.exceptions import QcusdError

from .consistency import (
    predicted_change,
    object_monotonicity,
    outside_proportionality,
    shadow_ratios,
)
from .sheet import contact_sheet

#: |composite − plate| is shown ×4 on the sheet.
DIFF_GAIN = 4.0


def _frame_time(shot, frame: str) -> float:
    try:
        t = float(frame)
    except ValueError:
        raise QcusdError(f"frame {frame!r}: expected a number (a time code of the shot)") from None
    if shot.frames and t not in shot.frames:
        raise QcusdError(f"frame {frame}: not one of the shot's frames "
                         f"({shot.frames[0]:g}…{shot.frames[-1]:g})")
    return t


def _from_exr(path: str, shape):
    """The layers the report needs from an EXR qcusd wrote (channel names from the AOV table)."""
    from qcusd.imageio import read_exr

    ch, _ = read_exr(path)
    c = aovs.channel
    need = [c("comp", x) for x in "RGB"] + [c("ao", "A")] + [c("obj", x) for x in "RGBA"]
    missing = [n for n in need if n not in ch]
    if missing:
        raise QcusdError(f"{path}: no {', '.join(missing)} (expected an EXR written by qcusd render with every "
                         "layer: a RenderProduct's orderedVars may have left them out)")
    comp_r = ch[c("comp", "R")]
    if comp_r.shape != shape:
        raise QcusdError(f"{path}: {comp_r.shape[1]}x{comp_r.shape[0]} (expected the plate's "
                         f"{shape[1]}x{shape[0]})")

    def per_light(layer: str) -> np.ndarray:
        n = aovs.light_count(ch, layer)
        return np.stack([ch[c(layer, f"L{i}")] for i in range(n)]) if n else np.zeros((0,) + shape, np.float32)

    comp = np.stack([ch[c("comp", x)] for x in "RGB"], -1)
    obj = np.stack([ch[c("obj", x)] for x in "RGBA"], -1)
    extra = _extra_tiles({k: (np.stack([ch[c(k, x)] for x in "RGB"], -1) if c(k, "R") in ch else None)
                          for k in ("refl", "refr")} | {"fresnel": ch.get(c("fresnel", "F")),
                                                         "thickness": ch.get(c("thickness", "C"))})
    return (comp, per_light("shadow"), ch[c("ao", "A")], obj, per_light("objlight"),
            ch.get(c("objlight", "a"), np.zeros(shape, np.float32)), extra)


def _extra_tiles(layers: dict) -> list:
    """The optional AOVs (reflection, refraction, Fresnel, thickness) that the frame has."""
    names = {"refl": "refl.RGB", "refr": "refr.RGB", "fresnel": "fresnel.F", "thickness": "thickness.C"}
    if layers.get("fresnel") is not None and not np.any(np.nan_to_num(layers["fresnel"])):
        layers = dict(layers, fresnel=None)  # no mirror or glass in the shot: an all-black tile says nothing
    return [(names[k], v[..., :3] if v.ndim == 3 else v) for k, v in layers.items() if v is not None]


#: the widest tile of the contact sheet by default (full resolution up to this)
TILE_LIMIT = 960
#: (a) on a lossy EXR: composite values this close to the plate's count as the plate's (DWA moves
#: pixels far from the object by up to 6/255, measured on a default render)
LOSSY_TOLERANCE = 8.0 / 255.0


def _lossy(path: str) -> bool:
    """Whether any part of the EXR is written with a lossy compression."""
    import OpenImageIO as oiio

    from qcusd.imageio import LOSSY_COMPRESSIONS

    inp = oiio.ImageInput.open(path)
    if inp is None:
        oiio.geterror()
        return False
    try:
        n, lossy = 0, False
        while inp.seek_subimage(n, 0):
            kind = str(inp.spec().getattribute("compression") or "").split(":")[0].lower()
            lossy |= kind in LOSSY_COMPRESSIONS
            n += 1
        return lossy
    finally:
        inp.close()


def _crop(text: str | None, shape) -> tuple[slice, slice] | None:
    if text is None:
        return None
    try:
        x, y, w, h = (int(v) for v in text.split(","))
    except ValueError:
        raise QcusdError(f"--crop {text!r}: expected x,y,w,h (integer plate pixels)") from None
    H, W = shape
    if not (w > 0 and h > 0 and 0 <= x and 0 <= y and x + w <= W and y + h <= H):
        raise QcusdError(f"--crop {text}: expected a rectangle inside the {W}x{H} plate")
    return slice(y, y + h), slice(x, x + w)


def run_report(shot_path: str, frame: str, *, output: str | None = None, exr: str | None = None,
               spp: int | None = None, crop: str | None = None, tile_width: int | None = None,
               lit_radius: int | None = None) -> dict:
    from qcusd.composite import srgb_to_linear
    from qcusd.imageio import write_png
    from qcusd.shot import open_shot

    shot = open_shot(shot_path)
    t = _frame_time(shot, frame)
    shot = shot.at(t)  # an animated camera, proxy or light: the frame's own
    if output is not None and not output.lower().endswith(".png"):
        raise QcusdError(f"-o {output}: expected a .png file name")
    if output is not None and not os.path.isdir(os.path.dirname(os.path.abspath(output))):
        raise QcusdError(f"-o {output}: no folder {os.path.dirname(os.path.abspath(output))} "
                         "(expected an existing folder)")
    plate = shot.plate.pixels(t)
    shape = plate.shape[:2]
    result = None
    if exr is not None:
        comp, shadow, ao, obj, objlight, objlight_a, extra = _from_exr(exr, shape)
        source = exr
    else:
        from qcusd.pipeline import ShotContext

        result = ShotContext(shot, spp=spp).render(t)
        a = result.aovs
        comp, shadow, ao, obj = result.comp[..., :3], a.shadow, a.ao, result.obj
        objlight, objlight_a = a.objlight, a.objlight_a
        extra = _extra_tiles({"refl": result.refl, "refr": result.refr, "fresnel": a.fresnel,
                              "thickness": a.thickness})
        source = "rendered in-process (qcusd.pipeline.ShotContext)"
    linear = shot.plate.color_space == "linear"
    decode = (lambda v: np.asarray(srgb_to_linear(np.asarray(v, np.float64)), np.float64)) if linear else None

    also = _secondary_receivers(shot, exr, result if exr is None else None, shape)
    also |= _under_changes(exr, result, shape)
    also |= _bleed_changes(exr, result, shape)
    changed = predicted_change(shadow, ao, obj[..., 3], also=also)
    tolerance = LOSSY_TOLERANCE if exr is not None and _lossy(exr) else 0.0
    prop = outside_proportionality(comp, plate, changed, tolerance=tolerance)

    regions = []
    for sm in shot.shadow_models:
        regions.append(sm.region > 0.5 if sm.region is not None else np.ones(shape, bool))
    # (b) divides by the plate the composite was made on: with caustics (Ch. 17), the plate
    # with the caustics the new shadow removes taken out; the real shadows are measured on the
    # caustic-free plate (the caustic brightens them)
    caustic_free, base = None, plate
    if shot.plate.caustic_free_path:
        from qcusd.composite.caustics import apply_caustics

        caustic_free = shot.plate.caustic_free_pixels()  # through USD's resolver
        i = shot.plate.caustic_light_index
        vis = shadow[i] if 0 <= i < shadow.shape[0] else np.ones(shape, np.float32)
        base = result.plate if result is not None else apply_caustics(plate, caustic_free, vis)
    ratios = shadow_ratios(comp, base, shadow, ao, obj[..., 3], shot.lights, shot.shadow_models,
                           lambda k: regions[k], decode=decode, shadow_plate=caustic_free, lit_radius=lit_radius)
    mono = object_monotonicity(obj, objlight if objlight.shape[0] else None, objlight_a,
                               bounce=_bounce(exr, result))

    tiles = [("plate", plate), ("composite", comp)]
    for i in range(shadow.shape[0]):
        tiles.append((f"shadow.L{i}", shadow[i]))
    tiles.append(("ao.A", ao))
    tiles.append(("obj.RGB over black", obj[..., :3]))
    tiles.append(("obj.A", obj[..., 3]))
    for i in range(objlight.shape[0]):
        tiles.append((f"objlight.L{i}", objlight[i]))
    tiles.append(("objlight.a", objlight_a))
    tiles += extra
    tiles.append((f"|composite - plate| x{DIFF_GAIN:g}", np.abs(comp - plate) * DIFF_GAIN))
    tiles.append(("changed region", changed.astype(np.float32)))
    if output is None:
        output = os.path.join("out", shot.name, f"{shot.frame_name(t)}.report.png")
    window = _crop(crop, shape)
    if window is not None:
        tiles = [(name, np.asarray(img)[window]) for name, img in tiles]
    if tile_width is not None and tile_width < 16:
        raise QcusdError(f"--tile-width {tile_width}: expected at least 16 px")
    full = shape[1] if window is None else window[1].stop - window[1].start
    write_png(output, contact_sheet(tiles, width=min(tile_width or TILE_LIMIT, full)))

    mean_diff = [r["mean_difference"] for r in ratios if r["mean_difference"] is not None]
    max_diff = [r["max_difference"] for r in ratios if r["max_difference"] is not None]
    return {
        "shot": shot_path, "frame": t, "source": source, "contact_sheet": output,
        "tiles": [name for name, _ in tiles],
        "color_space": shot.plate.color_space,
        "changed_pixels": int(changed.sum()), "total_pixels": int(changed.size),
        "proportionality_outside": prop, "lossy_tolerance": tolerance, "crop": crop,
        "shadow_ratios": ratios,
        "shadow_ratio_difference": {"mean": float(np.mean(mean_diff)) if mean_diff else None,
                                    "max": float(np.max(max_diff)) if max_diff else None},
        "object_monotonicity": mono,
    }


def format_report(r: dict) -> list[str]:
    p = r["proportionality_outside"]
    tol = r.get("lossy_tolerance") or 0.0
    lines = [f"{r['shot']} frame {r['frame']:g} ({r['source']}): contact sheet {r['contact_sheet']}",
             f"  tiles: {', '.join(r['tiles'])}",
             (f"(a) qualitative proportionality composite ∝+ plate outside the changed region "
              f"({p['pixels']} px): R {p['R']:.6f} G {p['G']:.6f} B {p['B']:.6f} (must be 1.0"
              + (f"; differences within {tol * 255:.0f}/255 of a lossy EXR count as none" if tol else "")
              + f"); max |difference| {p['max_abs_difference']:.3g}")]
    if r["shadow_ratios"]:
        lines.append("(b) new-shadow colour ratios (composite/plate where the plate was lit) vs the plate's own "
                     "shadows (its shadow masks):")
        for row in r["shadow_ratios"]:
            head = f"    {row['shadow_model']} L{row['lights']} = {row['combination']} ({row['pixels']} px): "
            if row["plate_ratio"] is None:
                lines.append(head + f"ratio {_c(row['ratio'])}; no real shadow of this combination in the plate's "
                             "shadow masks, so nothing to check it against (qcusd shadows finds the plate's shadows "
                             "for qc:light:shadowMask)")
                continue
            ref = (f"plate {_c(row['plate_ratio'])} ({row['plate_pixels']} px; sampled colours "
                   f"{_c(row['model_ratio'])}, max off {row['model_vs_plate']:.4f})")
            lines.append(head + f"ratio {_c(row['ratio'])} vs {ref}: mean diff "
                         f"{row['mean_difference']:.4f}, max {row['max_difference']:.4f}")
        d = r["shadow_ratio_difference"]
        lines.append(f"    overall: mean {d['mean']:.4f}, max {d['max']:.4f}" if d["mean"] is not None
                     else "    overall: no combination has a real shadow in the plate to compare with")
    else:
        lines.append("(b) no new shadow falls on a lit region of a shadow model")
    m = r["object_monotonicity"]
    lines.append(f"(c) object shading monotone in (t, a) over {m['pixels']} px: joint {m['joint']:.4f} "
                 f"(vs Σt alone {m['vs_t']:.4f}, vs a alone {m['vs_a']:.4f})")
    return lines


def _c(v) -> str:
    return "(" + ", ".join(f"{x:.3f}" for x in v) + ")"


def _under_changes(exr, result, shape):
    """Anti-aliased mask edges whose under layer gets a new shadow or ambient loss."""
    m = np.zeros(shape, bool)
    if result is not None:
        a = result.aovs
        if a.shadow_under is not None:
            m |= np.any(a.shadow_under < 1.0, axis=0) | (a.ao_under < 1.0)
    elif exr is not None:
        from qcusd.imageio import read_exr

        chans, _ = read_exr(exr)
        under = tuple(f"{layer.name}." for layer in aovs.LAYERS if layer.when == aovs.WITH_UNDER)
        for name, img in chans.items():
            if name.startswith(under):
                m |= np.asarray(img) < 1.0
    return m


def _bounce(exr, result):
    """The object's gathered light (H, W, 3), or None when the frame has none."""
    if result is not None:
        return result.bounce
    from qcusd.imageio import read_exr

    chans, _ = read_exr(exr)
    names = [aovs.channel("bounce", c) for c in aovs.LAYER["bounce"].channels]
    return np.stack([chans[n] for n in names], -1) if all(n in chans for n in names) else None


def _bleed_changes(exr, result, shape):
    """Real surfaces the object's own light reaches (colour bleeding, ``bleed.RGB`` ≠ 0)."""
    if result is not None:
        bleed = result.bleed
        return np.zeros(shape, bool) if bleed is None else np.any(np.asarray(bleed) != 0, axis=-1)
    from qcusd.imageio import read_exr

    chans, _ = read_exr(exr)
    m = np.zeros(shape, bool)
    for c in aovs.LAYER["bleed"].channels:
        name = aovs.channel("bleed", c)
        if name in chans:
            m |= np.asarray(chans[name]) != 0
    return m


def _secondary_receivers(shot, exr, result, shape):
    """Pixels of mirrors and glass (a Fresnel/reflectance weight > 0, or a reflected/refracted
    hit): what they show may change anywhere in them (the object, or its shadow seen through)."""
    layers = {}
    if result is not None:
        a = result.aovs
        layers = {"fresnel.F": a.fresnel, "refl.A": None if result.refl is None else result.refl[..., 3],
                  "refr.A": None if result.refr is None else result.refr[..., 3]}
    elif exr is not None:
        from qcusd.imageio import read_exr

        chans, _ = read_exr(exr)
        layers = {k: chans.get(k) for k in ("fresnel.F", "refl.A", "refr.A")}
    m = np.zeros(shape, bool)
    for img in layers.values():
        if img is not None:
            m |= np.nan_to_num(np.asarray(img, np.float64)) > 0
    return m
