"""``qcusd material``: sample, derive and write a diffuse material (testable in-process)."""

from __future__ import annotations

import os

import numpy as np

from qcusd.colour import plate_spaces
from qcusd.exceptions import QcusdError
from qcusd.light_kinds import light as light_geometry

from .diffuse import (
    DiffuseModel,
    change_hue_saturation,
    multiply_material,
    rgb_to_hsv,
    swatch,
)
from .sampling import kernel_mean


def _material_model(stage, path: str) -> DiffuseModel:
    from qcusd import schema as qc

    prim = stage.GetPrimAtPath(path) if path.startswith("/") else None
    api = qc.BarycentricMaterialAPI(prim) if prim else None
    if not api:
        raise QcusdError(f"--mix {path}: no QcBarycentricMaterialAPI material there (expected one to mix with)")
    vals = []
    for name in ("C00", "C01", "C10", "C11"):
        attr = getattr(api, f"Get{name}Attr")()
        if not (attr and attr.HasAuthoredValue()):
            raise QcusdError(f"<{path}>.{attr.GetName() if attr else name}: not authored (expected a colour)")
        vals.append(np.asarray(attr.Get(), np.float64))
    return DiffuseModel(*vals)


def run_material(shot_path, *, material, lit, shadow, contact, kernel=5, multiply=None, hue=None,
                 saturation=None, mix=None, mix_t=0.5, swatch=None, dry_run=False) -> dict:
    from pxr import Gf, Sdf, UsdShade

    from qcusd import schema as qc
    from qcusd.imageio import write_png
    from qcusd.lights.authoring import open_stage, save_stage
    from qcusd.shot import read_shot

    if not material.startswith("/") or not Sdf.Path.IsValidPathString(material):
        raise QcusdError(f"--material {material!r}: expected an absolute prim path")
    if not 0.0 <= mix_t <= 1.0:
        raise QcusdError(f"--mix-t {mix_t:g}: expected a value in [0, 1]")
    if saturation is not None and saturation < 0:
        raise QcusdError(f"--saturation {saturation:g}: expected ≥ 0")
    if multiply is not None and not all(np.isfinite(multiply)) or (multiply is not None and min(multiply) < 0):
        raise QcusdError(f"--multiply {multiply}: expected finite, non-negative r,g,b")
    if swatch is not None and not str(swatch).lower().endswith(".png"):
        raise QcusdError(f"--swatch {swatch}: expected a .png file name")
    if swatch is not None and not os.path.isdir(os.path.dirname(os.path.abspath(swatch))):
        raise QcusdError(f"--swatch {swatch}: no folder {os.path.dirname(os.path.abspath(swatch))} "
                         "(expected an existing folder)")
    shot = read_shot(shot_path)
    if shot.plate is None:
        shot.problems.raise_first()
        raise QcusdError(f"{shot_path}: no readable plate (expected a QcPlate with qc:file)")
    plate = shot.plate.pixels(shot.frames[0] if shot.frames else 0.0)
    samples = {k: kernel_mean(plate, *xy, kernel) for k, xy in (("lit", lit), ("shadow", shadow),
                                                                  ("contact", contact))}
    # A "linear" shot composites decoded colours (qcusd.composite.frame): derive new materials
    # in the algebra's space too and store them in the plate's, like every colour sampled from it.
    spaces = plate_spaces(shot.plate.color_space)

    def dec(c):
        return np.asarray(spaces.to_algebra(np.asarray(c, np.float64)), np.float64)

    def enc(c):
        return np.asarray(spaces.to_plate(np.asarray(c, np.float64)), np.float64)
    sampled = DiffuseModel.from_samples(dec(samples["lit"]), dec(samples["shadow"]), dec(samples["contact"]))
    model = sampled
    steps = ["sampled (Ch. 9.1: C(1,1) lit, C(0,1) shadow, C(0,0) contact, dummy C(1,0))"]
    if multiply is not None:
        model = multiply_material(model, multiply)
        steps.append(f"multiplication by C_m = {tuple(multiply)} (C(0,0) keeps its HSV value)")
    if hue is not None or saturation is not None:
        model = change_hue_saturation(model, hue or 0.0, 1.0 if saturation is None else saturation)
        steps.append(f"hue {hue or 0:+g}°, saturation ×{1.0 if saturation is None else saturation:g}")
    stage = open_stage(shot_path)
    if mix is not None:
        other = _material_model(stage, mix)
        other = DiffuseModel(*(dec(c) for c in (other.c00, other.c01, other.c10, other.c11)))
        model = model.mix(other, mix_t)
        steps.append(f"uniform texture mix with <{mix}>: C0(1 − T) + C1·T, T = {mix_t:g}")
    prim = stage.GetPrimAtPath(material)
    if prim and prim.GetTypeName() and not prim.IsA(UsdShade.Material):
        raise QcusdError(f"<{material}> is a {prim.GetTypeName()} (expected a UsdShade Material)")
    created = not prim
    mat = UsdShade.Material.Define(stage, material)
    api = qc.BarycentricMaterialAPI.Apply(mat.GetPrim())
    api.CreateModelAttr(qc.MODEL_DIFFUSE)
    stored = DiffuseModel(*(enc(c) for c in (model.c00, model.c01, model.c10, model.c11)))
    for key, value in stored.corners().items():
        getattr(api, f"Create{key.capitalize()}Attr")(Gf.Vec3f(*[float(v) for v in value]))
    # Ch. 5 / 8.2: C(1,1) holds the light at the lit sample's cosine; the "ray" form lets faces
    # turned more directly at the light come out brighter than the sample
    cosine, why = lit_cosine(shot, lit)
    if cosine is not None:
        api.CreateIlluminationRangeAttr(Gf.Vec2f(0.0, float(cosine)))
        api.CreateIlluminationFormAttr(qc.ILLUMINATION_FORM_RAY)
        steps.append(f"illumination range (0, {cosine:.4f}): the lit sample's cosine to light 0, "
                     "\"ray\" form above it (Ch. 5, 8.2)")
    report = {
        "shot": shot_path, "material": material, "created": created, "kernel": kernel,
        "pixels": {"lit": list(lit), "shadow": list(shadow), "contact": list(contact)},
        "samples": {k: [float(x) for x in v] for k, v in samples.items()},
        "steps": steps,
        "color_space": shot.plate.color_space,
        "controls": {k: [float(x) for x in v] for k, v in stored.corners().items()},
        "controls_255": {k: [round(float(x) * 255.0, 1) for x in v] for k, v in stored.corners().items()},
        # in the space the method works in (decoded for linear shots)
        "value_c00": {"sampled": rgb_to_hsv(sampled.c00)[2], "new": rgb_to_hsv(model.c00)[2]},
        "warnings": _warnings(samples, stored) + ([] if cosine is not None else [why]),
        "lit_cosine": cosine,
    }
    if dry_run:
        report["written"] = []
        return report
    written = []
    if swatch is not None:
        img = swatch_image(stored)
        write_png(swatch, img)  # atomic (qcusd.imageio)
        written.append(swatch)
    save_stage(stage, shot_path)
    written.append(shot_path)
    report["written"] = written
    return report


def lit_cosine(shot, lit) -> tuple[float | None, str]:
    """n_S·n_L of the lit sample: the proxy normal at pixel ``lit`` and the direction to light 0
    (index 0); (None, why) when the pixel has no proxy or the shot no such light."""
    from qcusd.proxy import build_gbuffer

    light = next((l for l in shot.indexed_lights if l.index == 0), None)
    if light is None or shot.camera is None:
        return None, "no light with qc:light:index 0: the illumination range is left as it was"
    gb = build_gbuffer(shot.camera, shot.proxies, lights=shot.indexed_lights)
    x, y = int(lit[0]), int(lit[1])
    h, w = gb.shape
    if not (0 <= x < w and 0 <= y < h) or int(gb.proxy_id[y, x]) < 0:
        return None, f"--lit {x},{y} has no proxy: the illumination range is left as it was"
    n = np.asarray(gb.normal[y, x], np.float64)
    to_light = light_geometry(light).directions(np.asarray(gb.position[y, x], np.float64))
    c = float(np.dot(n, to_light) / np.linalg.norm(n))
    if not (np.isfinite(c) and c > 0.05):
        return None, (f"--lit {x},{y}: the proxy there faces away from light 0 (cosine {c:.3f}): "
                      "the illumination range is left as it was")
    return min(c, 1.0), ""


def swatch_image(model: DiffuseModel, size: int = 128) -> np.ndarray:
    """The C(t, a) square (t → right, a ↑) with the four control colours as corner squares."""
    img = swatch(model, size)
    k = max(4, size // 8)
    for key, (r, c) in {"c00": (size - k, 0), "c10": (size - k, size - k), "c01": (0, 0),
                        "c11": (0, size - k)}.items():
        img[r:r + k, c:c + k] = getattr(model, key)
    return np.clip(img, 0.0, 1.0).astype(np.float32)


def format_report(r: dict) -> list[str]:
    lines = [f"<{r['material']}> ({'new' if r['created'] else 'updated'}), {r['kernel']}×{r['kernel']} means:"]
    for k in ("lit", "shadow", "contact"):
        lines.append(f"  {k:<8} at {tuple(r['pixels'][k])}: " + _c(r["samples"][k]))
    lines += ["  " + s for s in r["steps"]]
    names = {"c11": "C(1,1)", "c01": "C(0,1)", "c00": "C(0,0)", "c10": "C(1,0) dummy"}
    for k in ("c11", "c01", "c00", "c10"):
        lines.append(f"  {names[k]:<13} = {_c(r['controls'][k])}  (×255: {tuple(r['controls_255'][k])})")
    space = "decoded (linear), where the method works" if r.get("color_space") == "linear" else "plate encoding"
    lines.append(f"  HSV value of C(0,0), {space}: sampled {r['value_c00']['sampled']:.4f}, "
                 f"new {r['value_c00']['new']:.4f}")
    lines += [f"  warning: {w}" for w in r.get("warnings", [])]
    lines.append("written: " + (", ".join(r["written"]) if r["written"] else "nothing (--dry-run)"))
    return lines


def _warnings(samples: dict, stored: DiffuseModel) -> list[str]:
    """Samples that the Ch. 9.2 model can take but that are probably picked wrong."""
    out = []
    lit, shadow, contact = (np.asarray(samples[k], np.float64) for k in ("lit", "shadow", "contact"))
    for a, b, what in ((shadow, lit, "the shadow sample is brighter than the lit one"),
                       (contact, shadow, "the contact sample is brighter than the shadow one")):
        ch = [c for c, x, y in zip("RGB", a, b) if x > y]
        if ch:
            out.append(f"{what} in {', '.join(ch)} (expected C(0,0) ≤ C(0,1) ≤ C(1,1): check --lit/--shadow/--contact)")
    c10 = np.asarray(stored.c10, np.float64)
    if np.any(c10 < 0) or np.any(c10 > 1):
        out.append(f"the dummy C(1,0) = C(1,1) − C(0,1) + C(0,0) = {_c(c10)} leaves [0, 1] (the shading will clip)")
    return out


def _c(v) -> str:
    return "(" + ", ".join(f"{x:.4f}" for x in v) + ")"
