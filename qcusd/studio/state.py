"""The shot as the page shows it: plate size, lights, shadow models (which of the 2^n
combinations still lack a colour), proxies and CG objects — plain JSON, read by qcusd's
reader (the same values ``qcusd check`` sees)."""

from __future__ import annotations

import os

import numpy as np

from ..sample import combo_label


def ratio_file(light_path: str) -> str:
    """The name ``qcusd shadows`` gives a light's ratio image (its default, beside the shot)."""
    return f"{light_path.rsplit('/', 1)[-1]}_ratio.exr"


def _vec(v) -> list | None:
    return None if v is None else [float(x) for x in np.asarray(v, float).ravel()]


def shot_state(session) -> dict:
    from .. import schema as qc
    from ..shot import read_shot

    shot = read_shot(session.shot_path)
    stage = shot.stage
    by_index = {lt.index: lt for lt in shot.lights if lt.indexed}
    models = []
    for m in shot.shadow_models:
        n = len(m.light_indices)
        prim = stage.GetPrimAtPath(m.path) if stage else None
        pixels = []
        if prim:
            attr = qc.ShadowModel(prim).GetPixelsAttr()
            pixels = [list(map(int, p)) for p in (attr.Get() or [])] if attr else []
            amb_attr = qc.ShadowModel(prim).GetAmbientPixelAttr()
            amb = list(map(int, amb_attr.Get())) if amb_attr and amb_attr.HasAuthoredValue() else None
            kern_attr = qc.ShadowModel(prim).GetKernelAttr()
            kernel = int(kern_attr.Get()) if kern_attr and kern_attr.Get() is not None else 5
        else:
            amb, kernel = None, 5
        have = len(m.colors) == 1 << n
        combos = []
        for k in range(1 << n):
            label = combo_label(k, n)
            combos.append({
                "label": label, "index": k,
                "color": _vec(m.colors[k]) if have else None,
                "pixel": pixels[k] if k < len(pixels) and pixels[k][0] >= 0 else None,
                "pending": session.pending.get(m.path, {}).get(label),
            })
        models.append({
            "path": m.path, "n": n, "kernel": kernel,
            "lights": [by_index[i].path if i in by_index else f"L{i}" for i in m.light_indices],
            "combinations": combos,
            "missing": [c["label"] for c in combos if c["color"] is None and c["pending"] is None],
            "ambient_pixel": amb, "ambient_color": _vec(m.ambient_color),
            "pending_ambient": session.pending_ambient.get(m.path),
        })
    lights = [{"path": lt.path, "kind": str(getattr(lt.kind, "value", lt.kind)), "index": lt.index,
               "direction": _vec(lt.direction), "angle": float(lt.angle),
               "has_shadow_mask": lt.shadow_mask is not None,
               # the brightness-ratio image qcusd shadows writes beside the shot, when there is one
               "has_ratio": os.path.isfile(os.path.join(session.folder, ratio_file(lt.path)))}
              for lt in shot.lights]
    proxies = [{"path": p.path, "kind": p.kind, "layer": p.layer, "has_mask": p.mask is not None}
               for p in shot.proxies]
    objects = [{"path": o.prim} for o in shot.objects]
    plate = shot.plate
    return {
        "shot": session.shot_path,
        "plate": None if plate is None else {"width": plate.width, "height": plate.height},
        "camera": None if shot.camera is None else {
            "projection": shot.camera.projection,
            **({k: float(getattr(shot.camera, k)) for k in ("fx", "fy", "cx", "cy")}
               if shot.camera.projection == "perspective" else {})},
        "lights": lights, "shadow_models": models, "proxies": proxies, "objects": objects,
        "problems": [str(p) for p in shot.problems.items[:20]],
        "history": [{"tool": e.tool, "command": e.command} for e in session.history],
        "time": float(shot.frames.start),
    }
