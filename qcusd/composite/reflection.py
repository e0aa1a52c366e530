"""New reflections and refractions of the CG object in real mirrors and glass (Akleman Ch. 7.4,
14, 15, 16.1).

The plate already holds, at a transparent pixel, C = C_Bo(1 − f_o) + C_Fo f_o (original
refracted background and reflected foreground mixed by the original Fresnel parameter f_o).
With C_R / C_T the object seen by the reflected / refracted rays and f_e the estimated Fresnel
weight, the book's four cases (Ch. 7.4) are:

1. no new contribution:      C′ = C
2. new reflection:           C′ = C(1 − f_e) + C_R f_e
3. new refraction:           C′ = C_T(1 − f_e) + C f_e
4. both are new:             C′ = C_T(1 − f_e) + C_R f_e

(each with the book's stated approximation: C_Fo resp. C_Bo are unknown and the plate colour C
stands in for them; the "correct answers" C_Bo(1 − f) + C_R f and C_T(1 − f) + C_Fo f — the
book's case-3 text prints "C_R(1−)+C_Fo f", meaning the latter — need the separated plate and
are given by :func:`case_reflection_exact` / :func:`case_refraction_exact` for when it exists).

Coverage. The object covers a fraction α_R (α_T) of a pixel's reflected (refracted) rays. The
new reflected (refracted) colour of the pixel is then the object over what was there, X_R =
α_R C_R + (1 − α_R) C (premultiplied C_R over the plate), and likewise X_T; case 4 on X_T, X_R
is case 1 for α_R = α_T = 0, case 2 for α_T = 0, case 3 for α_R = 0 and the book's case 4 for
α_R = α_T = 1 — so partial hits blend continuously between the cases. The proxy's mask
coverage κ finally blends the new pixel with the old one: C + κ(C′ − C).

The real scene seen by the secondary rays also gets the object's new shadows: a fraction b of a
pixel's rays met a proxy (not the object) and the renderer traced the lights' visibility v there;
that part of C is multiplied by the shadow ratio new/old of the pixel's shadow model at v (with
o = 1, the plate's lit state there being unknown): X_R = α_R C_R + C((1 − α_R − b) + b·ratio).
Without shadows there (v = 1) this is exactly the book's cases above.

The weight f per pixel (``AOVs.fresnel``, computed by the renderer from the G-buffer): f_e of
Ch. 7.4 from the proxy normal and η = ``qc:proxy:ior`` on refraction receivers; the mirror's
``qc:proxy:reflectance`` on receivers with reflection only (Ch. 14, a mirror's reflection is
not governed by the Fresnel of a dielectric).

Glossy and translucent regions (Ch. 16.1). Per proxy, a documented rule picks how:
``qc:proxy:roughness`` > 0 → the renderer's jittered lobe (distributed ray tracing, Ch. 7.5; see
``renderer/secondary_pass.py``); ``qc:proxy:translucencyMask`` → the exact reflected and
refracted images are low-pass filtered (normalised Gaussian of σ = :data:`TRANSLUCENCY_SIGMA`
pixels over the proxy's pixels) and used inside the mask, blended by its value. A proxy may use
both.
"""

from __future__ import annotations

from collections.abc import Sequence

import dataclasses
import numpy as np
from numpy.typing import NDArray

from qcusd.colour import PlateSpaces
from qcusd.algebra import color_point
from qcusd.algebra.optics import mixing_weight
from qcusd.values import AOVs, GBuffer, MaterialSpec, ProxySpec, Receives, SecondaryHits, ShadowModelSpec

from .errors import CompositeInputError
from .bounce import add_light, bounce_color
from .object_shading import object_color

__all__ = [
    "TRANSLUCENCY_SIGMA", "case_no_new", "case_new_reflection", "case_new_refraction", "case_both",
    "case_reflection_exact", "case_refraction_exact", "fresnel_mix", "shade_hits", "low_pass_inside",
    "apply_reflections",
]

#: σ in pixels of the low-pass filter inside translucency masks (Ch. 16.1)
TRANSLUCENCY_SIGMA = 4.0


# -------------------------------------------------------------------------------- Ch. 7.4 cases


def _w(f):
    return np.asarray(f, np.float32)[..., None]


def case_no_new(c):
    """Case 1: C′ = C."""
    return np.asarray(c, np.float32)


def case_new_reflection(c, c_r, f_e):
    """Case 2: C′ = C(1 − f_e) + C_R f_e."""
    f = _w(f_e)
    return np.asarray(c, np.float32) * (1 - f) + np.asarray(c_r, np.float32) * f


def case_new_refraction(c, c_t, f_e):
    """Case 3: C′ = C_T(1 − f_e) + C f_e."""
    f = _w(f_e)
    return np.asarray(c_t, np.float32) * (1 - f) + np.asarray(c, np.float32) * f


def case_both(c_t, c_r, f_e):
    """Case 4: C′ = C_T(1 − f_e) + C_R f_e."""
    f = _w(f_e)
    return np.asarray(c_t, np.float32) * (1 - f) + np.asarray(c_r, np.float32) * f


def case_reflection_exact(c_bo, c_r, f):
    """The book's correct case 2 when the plate is separated: C_Bo(1 − f) + C_R f."""
    return case_both(c_bo, c_r, f)


def case_refraction_exact(c_t, c_fo, f):
    """The book's correct case 3 (printed "C_R(1−)+C_Fo f"): C_T(1 − f) + C_Fo f."""
    return case_both(c_t, c_fo, f)


def fresnel_mix(c, refl=None, refr=None, f=None):
    """The four cases with coverage (module docstring). ``c`` (…, 3) the plate colour, ``refl`` /
    ``refr`` (…, 4) premultiplied object colour points seen by the reflected / refracted rays
    (None = no new contribution), ``f`` (…) the weight. Returns C′ (…, 3) float32."""
    c = np.asarray(c, np.float32)
    if refl is None and refr is None:
        return case_no_new(c)
    f = np.zeros(c.shape[:-1], np.float32) if f is None else np.asarray(f, np.float32)

    def over(p):
        p = np.asarray(p, np.float32)
        return p[..., :3] + (1.0 - p[..., 3:4]) * c

    if refr is None:
        return case_new_reflection(c, over(refl), f)
    if refl is None:
        return case_new_refraction(c, over(refr), f)
    return case_both(over(refr), over(refl), f)


# -------------------------------------------------------------------------------- shading


def shade_hits(aovs: AOVs, hits: SecondaryHits, materials: Sequence[MaterialSpec],
               shadow_models: Sequence[ShadowModelSpec], *, spaces: PlateSpaces | None = None) -> NDArray[np.float32]:
    """The object at the secondary hits shaded by its Barycentric material (the functions of
    :mod:`.object_shading`) plus the light it gathers there from the real scene (when the hits
    carry it, :mod:`.bounce`; ``spaces``: the algebra's colour spaces, None: linear light):
    premultiplied (H, W, 4)."""
    view = dataclasses.replace(aovs, obj_alpha=hits.alpha, obj_material=hits.material,
                               objlight=hits.objlight, objlight_a=hits.objlight_a,
                               bounce=getattr(hits, "bounce", None))
    rgb, alpha = object_color(view, materials, shadow_models)
    added = bounce_color(view, materials, shadow_models, spaces=spaces)
    if added is not None:
        rgb = add_light(rgb, added, spaces)
    return color_point(rgb, alpha).astype(np.float32, copy=False)


def _gauss(img: np.ndarray, sigma: float) -> np.ndarray:
    r = max(1, int(np.ceil(3 * sigma)))
    x = np.arange(-r, r + 1, dtype=np.float64)
    k = np.exp(-0.5 * (x / sigma) ** 2)
    k /= k.sum()
    out = img.astype(np.float64)
    for axis in (0, 1):
        pad = [(0, 0)] * out.ndim
        pad[axis] = (r, r)
        p = np.pad(out, pad, mode="constant")
        acc = np.zeros_like(out)
        n = out.shape[axis]
        for i, kv in enumerate(k):
            sl = [slice(None)] * out.ndim
            sl[axis] = slice(i, i + n)
            acc += kv * p[tuple(sl)]
        out = acc
    return out


def low_pass_inside(img: np.ndarray, region: np.ndarray, mask: np.ndarray, sigma: float = TRANSLUCENCY_SIGMA):
    """Ch. 16.1: ``img`` (H, W, C) low-pass filtered over ``region`` (bool; a normalised Gaussian,
    so nothing outside the region bleeds in) and used inside ``mask`` (H, W, in [0, 1]):
    img (1 − m) + blur m."""
    img = np.asarray(img, np.float32)
    reg = np.asarray(region, bool).astype(np.float64)
    num = _gauss(img * reg[..., None], sigma)
    den = _gauss(reg, sigma)[..., None]
    with np.errstate(invalid="ignore", divide="ignore"):
        blur = np.where(den > 1e-8, num / np.where(den > 1e-8, den, 1.0), img)
    m = np.clip(np.nan_to_num(np.asarray(mask, np.float64)), 0.0, 1.0)[..., None] * reg[..., None]
    return (img * (1 - m) + blur * m).astype(np.float32)


# -------------------------------------------------------------------------------- the stage


def _background_factor(c: np.ndarray, hits: SecondaryHits | None, gbuffer: GBuffer, aovs: AOVs,
                       shadow_models, proxies, lights=None) -> np.ndarray | None:
    """Per pixel and channel, how the object's new shadows darken the real scene seen by the
    secondary rays: the fraction b of rays that met a proxy get the shadow ratio new/old of the
    pixel's shadow model at the traced visibility v (the plate's lit state there is unknown:
    o = 1; no ambient term), the rest (sky, nothing) keep 1. Returned as the change of the weight
    on C, b·(ratio − 1) (…, 3), or None when nothing was traced."""
    if hits is None or hits.background_fraction is None or hits.background_visibility is None:
        return None
    vis = np.asarray(hits.background_visibility, np.float32)
    b = np.asarray(hits.background_fraction, np.float32)
    out = np.zeros(c.shape, np.float32)
    if vis.shape[0] == 0 or not np.any((b > 0) & np.any(vis < 1, axis=0)):
        return out
    from .shadow_model import normalise_shadow_model
    from .shadows import shadow_model_map, shadow_ratio

    mmap = shadow_model_map(gbuffer, shadow_models, proxies)
    todo = (b > 0) & np.any(vis < 1, axis=0)
    for m in np.unique(mmap[todo]):
        if m < 0:
            continue
        model = normalise_shadow_model(shadow_models[m])
        sel = todo & (mmap == m)
        v = np.stack([vis[k][sel] if 0 <= k < vis.shape[0] else np.ones(int(sel.sum()), np.float32)
                      for k in model.light_indices], -1) if model.light_indices else np.ones((int(sel.sum()), 0), np.float32)
        r = shadow_ratio(model, np.ones_like(v), v, np.ones(int(sel.sum()), np.float32))
        out[sel] = b[sel][..., None] * (r - 1.0)
    return out


def apply_reflections(plate: NDArray[np.float32], gbuffer: GBuffer, aovs: AOVs,
                      materials: Sequence[MaterialSpec], shadow_models: Sequence[ShadowModelSpec],
                      proxies: Sequence[ProxySpec], *, spaces: PlateSpaces | None = None
                      ) -> tuple[NDArray[np.float32], np.ndarray | None, np.ndarray | None]:
    """The plate (H, W, 3) with the object's new reflections and refractions mixed in, and the
    shaded refl / refr images (H, W, 4, premultiplied; None where the renderer traced nothing);
    ``spaces``: the algebra's colour spaces (None: linear light)."""
    plate = np.asarray(plate, np.float32)
    refl = refr = None
    if aovs.refl_hits is not None:
        refl = shade_hits(aovs, aovs.refl_hits, materials, shadow_models, spaces=spaces)
    if aovs.refr_hits is not None:
        refr = shade_hits(aovs, aovs.refr_hits, materials, shadow_models, spaces=spaces)
    if refl is None and refr is None:
        return plate, None, None
    for img in (refl, refr):
        if img is not None and img.shape[:2] != plate.shape[:2]:
            raise CompositeInputError(f"refl/refr hits have shape {img.shape[:2]}, the plate {plate.shape[:2]}")
    pid = np.asarray(gbuffer.proxy_id)
    for i, spec in enumerate(proxies):
        if spec.translucency_mask is None:
            continue
        region = pid == i
        if not region.any():
            continue
        tmask = np.asarray(spec.translucency_mask, np.float32)
        if tmask.shape != plate.shape[:2]:
            raise CompositeInputError(f"proxy {spec.path}: translucency mask is {tmask.shape}, the plate {plate.shape[:2]}")
        if refl is not None:
            refl = low_pass_inside(refl, region, tmask)
        if refr is not None:
            refr = low_pass_inside(refr, region, tmask)
    # Ch. 7.4's mixing weight: the renderer's fresnel.F, else the proxy stage's (computed once)
    f = aovs.fresnel if aovs.fresnel is not None else gbuffer.fresnel
    if f is None:
        valid = np.asarray(gbuffer.proxy_id) >= 0
        f = mixing_weight(gbuffer.normal, gbuffer.view, gbuffer.ior, gbuffer.reflectance,
                          gbuffer.receives_mask(Receives.REFRACTION), gbuffer.receives_mask(Receives.REFLECTION), valid)
    f = np.asarray(f, np.float32)
    rl = refl if refl is not None else None
    rr = refr if refr is not None else None
    if rl is not None:
        rl = np.where(gbuffer.receives_mask(Receives.REFLECTION)[..., None], rl, 0.0)
    if rr is not None:
        rr = np.where(gbuffer.receives_mask(Receives.REFRACTION)[..., None], rr, 0.0)
    gl = _background_factor(plate, aovs.refl_hits, gbuffer, aovs, shadow_models, proxies)
    gr = _background_factor(plate, aovs.refr_hits, gbuffer, aovs, shadow_models, proxies)
    if gl is None and gr is None:
        mixed = fresnel_mix(plate, rl, rr, f)
    else:
        # X = α C_obj + C·((1 − α − b) + b·ratio): the object over the real scene seen by the
        # rays, that scene darkened by the new shadows (then the four cases as in fresnel_mix)
        def seen(img, g):
            if img is None:
                return None
            base = img[..., :3] + (1.0 - img[..., 3:4]) * plate
            return base if g is None else base + g * plate

        x_r, x_t = seen(rl, gl), seen(rr, gr)
        if rl is not None and gl is not None:
            x_r = np.where(gbuffer.receives_mask(Receives.REFLECTION)[..., None], x_r, plate)
        if rr is not None and gr is not None:
            x_t = np.where(gbuffer.receives_mask(Receives.REFRACTION)[..., None], x_t, plate)
        if x_t is None:
            mixed = case_new_reflection(plate, x_r, f)
        elif x_r is None:
            mixed = case_new_refraction(plate, x_t, f)
        else:
            mixed = case_both(x_t, x_r, f)
    kappa = np.clip(np.nan_to_num(np.asarray(gbuffer.coverage, np.float32)), 0.0, 1.0)[..., None]
    out = plate + kappa * (mixed - plate)
    return out.astype(np.float32), refl, refr
