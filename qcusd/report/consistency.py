"""The consistency numbers of ``qcusd report`` (Akleman, Ch. 3: qualitative reconstruction)."""

from __future__ import annotations

import itertools

import numpy as np

from qcusd.algebra import qualitative_proportionality
from qcusd.imageops import dilate
from qcusd.lit_reference import lit_reference
from qcusd.imageops import erode as erode_mask

#: Pairs drawn for the sampled proportionality estimates (exact counts above this are slow).
MAX_PAIRS = 200_000


def predicted_change(shadow: np.ndarray, ao: np.ndarray, obj_alpha: np.ndarray, *, radius: int = 1,
                     also: np.ndarray | None = None) -> np.ndarray:
    """Where the frame may differ from the plate: any light blocked, ambient occluded, the
    object present, or ``also`` (e.g. mirror/glass pixels, whose reflected or refracted scene
    may show the object or its shadow) — from the AOVs, dilated by ``radius`` px."""
    m = np.asarray(obj_alpha) > 0
    if also is not None:
        m |= np.asarray(also, bool)
    m |= np.asarray(ao) < 1.0
    if np.size(shadow):
        m |= np.any(np.asarray(shadow) < 1.0, axis=0)
    return dilate(m, radius) if radius > 0 else m


def outside_proportionality(comp: np.ndarray, plate: np.ndarray, changed: np.ndarray, *,
                            tolerance: float = 0.0) -> dict:
    """(a) Q_comp ∝+ Q_plate per channel over the pixels outside ``changed`` (exact count), and
    the largest absolute difference there. 1.0 = qualitatively proportional. ``tolerance``: a
    composite value within this of the plate's counts as the plate's (a lossy EXR's noise)."""
    keep = ~changed
    out = {"pixels": int(keep.sum())}
    fr = []
    for c, name in enumerate("RGB"):
        x = plate[..., c][keep].astype(np.float64)
        y = comp[..., c][keep].astype(np.float64)
        if tolerance > 0:
            y = np.where(np.abs(y - x) <= tolerance, x, y)
        fr.append(qualitative_proportionality(x, y))
        out[name] = fr[-1]
    out["min"] = float(min(fr)) if fr else 1.0
    out["max_abs_difference"] = float(np.max(np.abs(comp[..., :3][keep] - plate[..., :3][keep]))) if keep.any() else 0.0
    return out


#: block size (px) of the plate's local lit reference in (b), and the luminance band averaged in
#: each block (its lit pixels only: a trimmed mean, highlights and reflections out)
LIT_RADIUS = 32
LIT_TRIM = (5.0, 95.0)


def plate_shadow_ratios(plate: np.ndarray, region: np.ndarray, masks, *, decode=None, threshold: float = 0.02,
                        erode: int = 2, min_pixels: int = 20, radius: int | None = None) -> dict:
    """The plate's own shadow colour ratios in one shadow-model region (Ch. 3.1, 12): for each
    light combination c that the plate's shadow masks o_i show there (bits 1 = lit, light i at
    bit i), the median over its pixels of plate / (the local lit colour of the region), per
    channel. The local lit reference (:mod:`qcusd.lit_reference`, blocks of ``radius`` px, default
    LIT_RADIUS) comes from the fully lit pixels of the same region, the darkest and brightest 5 %
    of each block (highlights, reflections) left out, so a light's fall-off and slow shading
    changes stay out of the ratio.
    Pixels within ``erode`` px of a mask edge (penumbrae, JPEG ringing) and non-finite pixels
    are left out; a combination with fewer than ``min_pixels`` pixels, or whose ratio is not
    finite (a black lit reference), is absent. ``masks[i]`` None means light i lights the whole
    plate.

    Returns {combination index: (ratio (3,), pixel count)}. The region is assumed to be one
    material, as the book's shadow models are.
    """
    dec = decode or (lambda v: np.asarray(v, np.float64))
    n = len(masks)
    r = LIT_RADIUS if radius is None else radius
    states = []
    for m in masks:
        if m is None:
            states.append((np.ones(region.shape, bool), np.zeros(region.shape, bool)))
        else:
            m = np.asarray(m)
            states.append((erode_mask(m >= 1.0 - threshold, erode), erode_mask(m <= threshold, erode)))
    rgb = dec(plate[..., :3])
    finite = np.all(np.isfinite(rgb), axis=-1)
    rgb = np.where(finite[..., None], rgb, 0.0)
    full = (1 << n) - 1

    def select(idx):
        sel = region & finite
        for i in range(n):
            sel &= states[i][0] if idx >> i & 1 else states[i][1]
        return sel

    lit = select(full)
    if not lit.any():
        return {}
    # the reference from the lit pixels only: the shadowed ones are not in its labels, and the
    # blocks they fill take their lit neighbours' levels
    local_lit = lit_reference(rgb, np.where(lit, 0, -1), r, cover=region & finite, percentiles=LIT_TRIM)
    out = {}
    for idx in range(full):
        sel = select(idx) & np.all(np.isfinite(local_lit), axis=-1)
        count = int(sel.sum())
        if count >= min_pixels:
            with np.errstate(divide="ignore", invalid="ignore"):
                ratio = np.median(rgb[sel] / local_lit[sel], axis=0)
            if np.all(np.isfinite(ratio)):
                out[idx] = (ratio, count)
    return out


def shadow_ratios(comp: np.ndarray, plate: np.ndarray, shadow: np.ndarray, ao: np.ndarray, obj_alpha: np.ndarray,
                  lights, shadow_models, region_of, *, decode=None, threshold: float = 0.02,
                  min_pixels: int = 20, min_ao: float = 0.5, shadow_plate: np.ndarray | None = None,
                  lit_radius: int | None = None) -> list[dict]:
    """(b) For every shadow model and every light combination c that the new shadows produce on
    pixels the plate shows fully lit (o = 1, no object, ambient visibility A ≥ ``min_ao``): the
    per-channel ratio composite/plate there with the ambient pyramid factored out
    ((ratio − C_A/F(1…1)·(1 − A))/A; median over the pixels), against the plate's own ratio
    for c measured from its real shadows (``plate_shadow_ratios``: the lights' shadow masks in
    the model's region). Mean and max absolute difference over the channels are taken against
    that measurement; where the plate shows no real shadow of combination c (no shadow masks,
    or none of c) there is nothing to compare with — the new shadow's ratio is the sampled
    colours' by construction — and ``reference`` and the differences are None.
    Every row also gives ``model_ratio`` (the sampled colours') and, where measured,
    ``model_vs_plate`` — how well the sampled colours themselves fit the plate's shadows.

    ``region_of(k)`` gives model k's pixel region (bool (H, W)); ``decode`` maps encoded
    values to the compositing space (the sRGB EOTF for linear shots); ``shadow_plate`` is the
    image the real shadows are measured on (the caustic-free plate of Ch. 17, whose shadows are
    not brightened by the caustic light focused into them), the plate when None.
    """
    dec = decode or (lambda v: np.asarray(v, np.float64))
    by_index = {l.index: l for l in lights if l.indexed}
    rows = []
    free = (np.asarray(obj_alpha) <= 0) & (np.asarray(ao) >= min_ao)
    for k, sm in enumerate(shadow_models):
        n = len(sm.light_indices)
        if n == 0:
            continue
        whole = region_of(k)
        masks = [getattr(by_index.get(li), "shadow_mask", None) for li in sm.light_indices]
        measured_plate = plate_shadow_ratios(plate if shadow_plate is None else shadow_plate, whole, masks,
                                             decode=decode, threshold=threshold,
                                             min_pixels=min_pixels, radius=lit_radius)
        region = whole & free
        lit_old = np.ones_like(region)
        v = []
        for li, m in zip(sm.light_indices, masks):
            if m is not None:
                lit_old &= np.asarray(m) >= 1.0 - threshold
            v.append(shadow[li] if li < shadow.shape[0] else np.ones(region.shape, np.float32))
        region &= lit_old
        colors = dec(np.asarray(sm.colors, np.float64))
        full = colors[(1 << n) - 1]
        ambient = None if sm.ambient_color is None else dec(np.asarray(sm.ambient_color, np.float64))
        for combo in itertools.product((0, 1), repeat=n):
            idx = sum(b << i for i, b in enumerate(combo))
            if idx == (1 << n) - 1:
                continue
            sel = region.copy()
            for i, b in enumerate(combo):
                sel &= (v[i] >= 1.0 - threshold) if b else (v[i] <= threshold)
            count = int(sel.sum())
            if count < min_pixels:
                continue
            A = np.asarray(ao)[sel].astype(np.float64)[:, None]
            with np.errstate(divide="ignore", invalid="ignore"):
                r = dec(comp[..., :3][sel]) / dec(plate[..., :3][sel])
                # the ambient pyramid new = F'(o⊙v)·A + C'_A(1 − A) (Ch. 12.5): factor A out, so
                # that what is left is the new shadow's own colour ratio F(c)/F(1…1)
                if ambient is not None:
                    r = (r - (ambient / full) * (1.0 - A)) / A
            new = np.nanmedian(r, axis=0)
            model = colors[idx] / full
            row = {"shadow_model": sm.path, "lights": [int(i) for i in sm.light_indices],
                   "combination": "".join(str(b) for b in combo), "pixels": count,
                   "ratio": [float(x) for x in new], "model_ratio": [float(x) for x in model]}
            if idx in measured_plate:
                ref, plate_px = measured_plate[idx]
                row.update({"reference": "plate shadows", "plate_ratio": [float(x) for x in ref],
                            "plate_pixels": plate_px,
                            "model_vs_plate": float(np.max(np.abs(model - ref)))})
            else:
                # no real shadow of this combination to compare with: the new shadow's ratio is
                # the sampled colours' by construction, so a difference would measure nothing
                row.update({"reference": None, "plate_ratio": None, "mean_difference": None,
                            "max_difference": None})
                rows.append(row)
                continue
            diff = np.abs(new - ref)
            row.update({"mean_difference": float(diff.mean()), "max_difference": float(diff.max())})
            rows.append(row)
    return rows


def object_monotonicity(obj: np.ndarray, t: np.ndarray | None, a: np.ndarray, *, alpha_min: float = 0.999,
                        rng: int = 0, bounce: np.ndarray | None = None) -> dict:
    """(c) The object's shading against its illumination parameters, over its fully covered
    pixels. ``t`` is one light's (H, W) or every light's (L, H, W) diffuse parameter t_i, ``a``
    the ambient one. Gives the fraction of pixel pairs ordered the same way in luminance as in
    Σt_i and as in a, and — the partial order the book's models obey (monotone in each
    parameter, Ch. 9) — among pairs with every t_i and a not smaller, luminance not smaller
    (``joint``; 1.0 = monotone). ``bounce`` (H, W, 3): the light the object gathered from the real
    scene, a further parameter of the joint order (its luminance) when the frame has it."""
    alpha = obj[..., 3]
    sel = alpha >= alpha_min
    out = {"pixels": int(sel.sum())}
    if out["pixels"] < 2:
        out.update({"vs_t": 1.0, "vs_a": 1.0, "joint": 1.0, "joint_pairs": 0})
        return out
    rgb = obj[..., :3][sel] / alpha[sel][:, None]
    lum = rgb @ np.array([0.2126, 0.7152, 0.0722])
    a_s = a[sel].astype(np.float64)
    if t is None:
        t_s = np.zeros((1, a_s.size))
    else:
        t = np.asarray(t)
        t_s = (t[None] if t.ndim == 2 else t)[:, sel].astype(np.float64)
    out["vs_t"] = qualitative_proportionality(t_s.sum(0), lum, max_pairs=MAX_PAIRS, rng=rng)
    out["vs_a"] = qualitative_proportionality(a_s, lum, max_pairs=MAX_PAIRS, rng=rng)
    g = np.random.default_rng(rng)
    i = g.integers(0, lum.size, MAX_PAIRS)
    j = g.integers(0, lum.size, MAX_PAIRS)
    params = np.vstack([t_s, a_s[None]])
    if bounce is not None:
        b = np.asarray(bounce, np.float64)[sel] @ np.array([0.2126, 0.7152, 0.0722])
        params = np.vstack([params, b[None]])
    dom = np.all(params[:, j] >= params[:, i], axis=0) & np.any(params[:, j] > params[:, i], axis=0)
    eps = 1e-6
    out["joint"] = float(np.mean(lum[j][dom] >= lum[i][dom] - eps)) if dom.any() else 1.0
    out["joint_pairs"] = int(dom.sum())
    return out
