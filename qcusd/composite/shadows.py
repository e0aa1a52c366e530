"""New shadows multiply the plate (Akleman, Ch. 10.2, 11.2, 12.3–12.5, 13.2).

Per pixel, with the pixel's shadow model F′ (:mod:`qcusd.composite.shadow_model`),

* ``o_i`` the plate's own lit state of light i (``qc:light:shadowMask``; 1 = lit),
* ``v_i`` the new visibility of light i past the CG object (AOV ``shadow.L{i}``),
* ``A`` the new ambient visibility (AOV ``ao.A``),

the plate is re-lit by the ratio of the new to the old illumination, per channel:

    new = F′(o ⊙ v) A + C′_A (1 − A),     old = F′(o),     out = plate × (new / old).

A new shadow of light i where the plate is already in light i's shadow (o_i = 0) leaves
o_i v_i = 0 = o_i, so it changes nothing (the "already in shadow" regions of Ch. 11.2 and
the intersecting shadows of Ch. 13.2); and since only a ratio multiplies the plate, its
texture survives inside the new shadow (the multiplicative inverse method of Ch. 11).

Exactness: ``old`` is evaluated by the very same function as ``new`` — the ambient pyramid at
``o ⊙ 1`` and ``A = 1`` — so where ``v = 1`` and ``A = 1`` the two are the same floating-point
numbers, ``new / old`` is exactly 1 and the output equals the plate bit for bit (the product is
formed as ``plate × (new / old)``, not ``(plate × new) / old``, which would round).
Where a channel of ``old`` is 0 the ratio is undefined and the plate's channel is kept.

Which pixels change: only pixels whose winning proxy receives SHADOW use ``v`` (elsewhere
``v = 1``) and only pixels whose proxy receives AMBIENT use ``A`` (elsewhere ``A = 1``).
Pixels where, so, ``v = 1`` for every light of their model and ``A = 1`` (including pixels
that receive nothing and pixels with no proxy) are copied from the plate without evaluating
the model: evaluating it there would give ``new = old`` and the ratio 1 (only a NaN or inf in
the model or in ``o`` could differ, and without a new shadow it has nothing to act on).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from qcusd.values import AOVs, GBuffer, LightSpec, ProxySpec, Receives, ShadowModelSpec

from .errors import CompositeInputError
from .shadow_model import ShadowModel, ambient_pyramid, normalise_shadow_model

__all__ = ["shadow_model_map", "lit_state", "shadow_ratio", "shadow_plate", "pixel_visibility", "lit_irradiance"]


def shadow_model_map(
    gbuffer: GBuffer, shadow_models: Sequence[ShadowModelSpec], proxies: Sequence[ProxySpec]
) -> NDArray[np.int32]:
    """The index of each pixel's shadow model, (H, W) int32.

    The winning proxy's ``ProxySpec.shadow_model`` when it is ≥ 0 (``qc:proxy:shadowModel``);
    else the first model whose ``region`` covers the pixel (``region > 0.5``; a model with no
    region covers no pixel by region — it is used through a proxy link or as the default);
    else model 0.  −1 everywhere when there are no shadow models and no proxy names one.

    Raises:
        CompositeInputError: (a ValueError) if a proxy names a model that does not exist, a
            G-buffer proxy id has no proxy, or a region has the wrong shape.
    """
    shape = gbuffer.shape
    proxy_id = np.asarray(gbuffer.proxy_id)
    count = len(shadow_models)
    linked_of_proxy = np.array([int(p.shadow_model) for p in proxies] + [-1], dtype=np.int32)
    for p, m in zip(proxies, linked_of_proxy[:-1]):
        if m >= count:
            raise CompositeInputError(
                f"proxy {p.path!r} names shadow model {m}, but the shot has {count} shadow models"
            )
    if proxy_id.size and (proxy_id.max(initial=-1) >= len(proxies) or proxy_id.min(initial=-1) < -1):
        raise CompositeInputError(
            f"G-buffer proxy ids must be in [-1, {len(proxies)}); the shot has {len(proxies)} proxies"
        )
    # proxy_id −1 (no proxy) picks the trailing −1 entry.
    linked = linked_of_proxy[np.where(proxy_id >= 0, proxy_id, len(proxies))]
    index = np.where(linked >= 0, linked, -1).astype(np.int32)
    for m, spec in enumerate(shadow_models):
        if spec.region is None:
            continue
        region = np.asarray(spec.region)
        if region.shape != shape:
            raise CompositeInputError(
                f"shadow model {spec.path!r}: region has shape {region.shape}, expected {shape}"
            )
        index = np.where((index < 0) & (region > 0.5), m, index).astype(np.int32)
    if count:
        index = np.where(index < 0, 0, index).astype(np.int32)
    return index


def lit_state(lights: Sequence[LightSpec], index: int, shape: tuple[int, int]) -> NDArray[np.float32]:
    """``o_i``: the plate's own lit state (H, W) of the light whose ``LightSpec.index`` is ``index``.

    ``LightSpec.shadow_mask``, or 1 everywhere when it is None.

    Raises:
        CompositeInputError: (a ValueError) if no light, or more than one, has that index, or
            the mask's shape is wrong.
    """
    found = [light for light in lights if light.index == index]
    if len(found) != 1:
        raise CompositeInputError(f"expected exactly one light with index {index}; found {len(found)}")
    light = found[0]
    if light.shadow_mask is None:
        return np.ones(shape, dtype=np.float32)
    mask = np.asarray(light.shadow_mask, dtype=np.float32)
    if mask.shape != shape:
        raise CompositeInputError(
            f"light {light.path!r}: shadow_mask has shape {mask.shape}, expected {shape}"
        )
    return mask


def shadow_ratio(model: ShadowModel, o: ArrayLike, v: ArrayLike, A: ArrayLike) -> NDArray[np.float32]:
    """``new / old`` (…, 3) for lit states ``o`` (…, n), visibilities ``v`` (…, n), ambient ``A`` (…).

    ``new = F′(o ⊙ v) A + C′_A (1 − A)`` and ``old = F′(o ⊙ 1) · 1 + C′_A · 0``, both through
    :func:`~qcusd.composite.shadow_model.ambient_pyramid`; exactly 1 where ``v = 1`` and
    ``A = 1``, and 1 in every channel where ``old`` is 0 (the plate's channel is kept).
    """
    o = np.asarray(o, dtype=np.float32)
    v = np.asarray(v, dtype=np.float32)
    A = np.asarray(A, dtype=np.float32)
    ones_v = np.ones_like(v)
    new = ambient_pyramid(model, o * v, A)
    old = ambient_pyramid(model, o * ones_v, np.ones_like(A))
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.divide(new, old, out=np.ones_like(new), where=old != 0)
    return ratio.astype(np.float32, copy=False)


def _columns(planes: list[NDArray], count: int) -> NDArray[np.float32]:
    """Per-light pixel values stacked as (count, n) float32 (n may be 0)."""
    if not planes:
        return np.ones((count, 0), dtype=np.float32)
    return np.stack(planes, axis=-1).astype(np.float32, copy=False)


def shadow_plate(
    plate: ArrayLike,
    gbuffer: GBuffer,
    aovs: AOVs,
    lights: Sequence[LightSpec],
    shadow_models: Sequence[ShadowModelSpec],
    proxies: Sequence[ProxySpec],
) -> NDArray[np.float32]:
    """The plate with the CG object's shadows and ambient occlusion: ``plate × new / old`` (H, W, 3).

    ``plate`` (H, W, 3) in the working encoding (the caller decodes it for linear work);
    ``AOVs.shadow[k]`` is the visibility of the light with ``LightSpec.index == k`` and
    ``AOVs.ao`` the ambient visibility.  Each pixel uses the model of :func:`shadow_model_map`.
    See the module docstring for the exact cases.

    Anti-aliased mask edges (``gbuffer.under`` with ``AOVs.shadow_under``/``ao_under``; its
    ``coverage > 0`` marks them): the pixel P shows the winner over α = coverage and the proxy
    under it over 1 − α. Each part has its own lit state — the winner's o_t that of its fully
    covered pixels next to the edge, the under part's o_u = (o − α o_t)/(1 − α) from the
    pixel's mixed mask value o — and its own ratio r_t, r_u. The under part's share of P is
    w_u = min((1 − α)·F_u(o_u), P), its shadow-model colour; the winner has the rest. So
    r = r_t + (w_u/P)·(r_u − r_t): each part re-lit on its own — exactly 1 (the plate, bit for
    bit) where neither part changes, and r_t where the under part's ratio equals the winner's.

    Raises:
        CompositeInputError: (a ValueError) on shape mismatches, a model naming a light that
            is not in ``lights`` or has no ``shadow`` AOV plane, or receiving pixels that would
            change while the shot has no shadow model.
    """
    plate = np.asarray(plate, dtype=np.float32)
    if plate.ndim != 3 or plate.shape[-1] != 3:
        raise CompositeInputError(f"plate must have shape (H, W, 3); got {plate.shape}")
    shape = plate.shape[:2]
    if tuple(gbuffer.shape) != shape:
        raise CompositeInputError(f"G-buffer has shape {gbuffer.shape}, plate {shape}")
    shadow = np.asarray(aovs.shadow, dtype=np.float32)
    ao = np.asarray(aovs.ao, dtype=np.float32)
    if shadow.ndim != 3 or shadow.shape[1:] != shape or ao.shape != shape:
        raise CompositeInputError(f"AOVs shadow {shadow.shape} / ao {ao.shape} do not match the plate {shape}")

    under = gbuffer.under if aovs.shadow_under is not None and aovs.ao_under is not None else None
    band = np.zeros(shape, bool)
    if under is not None:
        band = (np.asarray(under.proxy_id) >= 0) & (np.asarray(under.coverage) > 0)
    indices = sorted({int(k) for m in shadow_models for k in m.light_indices})
    masks = {k: lit_state(lights, k, shape) for k in indices}
    if band.any():
        alpha = np.clip(np.asarray(gbuffer.coverage, np.float32), 0.0, 1.0)
        top_masks, under_masks = {}, {}
        for k, o in masks.items():
            top_masks[k], under_masks[k] = _split_lit_state(o, alpha, gbuffer.proxy_id, band)
    else:
        top_masks = under_masks = masks

    ratio, old, changed = _layer_ratio(gbuffer, shadow, ao, top_masks, shadow_models, proxies, band)
    out = plate.copy()
    if band.any():
        su = np.asarray(aovs.shadow_under, dtype=np.float32)
        au = np.asarray(aovs.ao_under, dtype=np.float32)
        if su.shape != shadow.shape or au.shape != shape:
            raise CompositeInputError(f"AOVs shadow_under {su.shape} / ao_under {au.shape} do not match "
                                      f"shadow {shadow.shape}")
        r_u, old_u, changed_u = _layer_ratio(under, su, au, under_masks, shadow_models, proxies, band)
        blend = band & (changed | changed_u)
        if blend.any():
            a = alpha[blend][:, None]
            p = plate[blend].astype(np.float64)
            w_u = np.clip((1.0 - a) * old_u[blend], 0.0, p)
            with np.errstate(divide="ignore", invalid="ignore"):
                share = np.divide(w_u, p, out=np.zeros_like(w_u), where=p > 0)
            ratio[blend] = ratio[blend] + share * (r_u[blend] - ratio[blend])
            changed |= blend
    out[changed] = plate[changed] * ratio[changed]
    return out


def lit_irradiance(
    gbuffer: GBuffer,
    lights: Sequence[LightSpec],
    shadow_models: Sequence[ShadowModelSpec],
    proxies: Sequence[ProxySpec],
    where: NDArray[np.bool_],
) -> NDArray[np.float32]:
    """F′(o) (H, W, 3): the normalised shadow model at each pixel's own lit state (A = 1), i.e. its
    irradiance relative to the model's all-lit state C_1…1 (Ch. 12.3–12.5), at the pixels
    ``where``; 1 elsewhere and everywhere when the shot has no shadow model. The winner's layer
    only (at anti-aliased mask edges the under layer is not mixed in)."""
    shape = tuple(gbuffer.shape)
    out = np.ones(shape + (3,), np.float32)
    if not shadow_models:
        return out
    model_map = shadow_model_map(gbuffer, shadow_models, proxies)
    masks: dict[int, NDArray] = {}
    for m, spec in enumerate(shadow_models):
        sel = np.asarray(where, bool) & (model_map == m)
        if not np.any(sel):
            continue
        model = normalise_shadow_model(spec)
        for k in model.light_indices:
            if k not in masks:
                masks[k] = lit_state(lights, k, shape)
        o = _columns([masks[k][sel] for k in model.light_indices], int(sel.sum()))
        out[sel] = ambient_pyramid(model, o, np.ones(int(sel.sum()), np.float32))
    return out


def pixel_visibility(gbuffer: GBuffer, aovs: AOVs, index: int) -> NDArray[np.float32]:
    """Light ``index``'s new visibility of each pixel as a whole (H, W): at anti-aliased mask
    edges the coverage-weighted mean of the winner's and the under layer's (the caustic blend
    of Ch. 17 takes this), elsewhere ``AOVs.shadow[index]``."""
    v = np.asarray(aovs.shadow[index], np.float32)
    under = gbuffer.under
    if under is None or aovs.shadow_under is None:
        return v
    band = (np.asarray(under.proxy_id) >= 0) & (np.asarray(under.coverage) > 0)
    a = np.clip(np.asarray(gbuffer.coverage, np.float32), 0.0, 1.0)
    return np.where(band, a * v + (1.0 - a) * np.asarray(aovs.shadow_under[index], np.float32), v)


def _split_lit_state(o: NDArray, alpha: NDArray, proxy_id: NDArray, band: NDArray, radius: int = 2):
    """At the edge pixels of ``band``, the winner's own lit state o_t — the mean of ``o`` over
    its fully covered pixels (α ≥ 0.98) within ``radius`` px, else ``o`` — and the under part's
    o_u = clip((o − α o_t)/(1 − α), 0, 1). Elsewhere both are ``o``."""
    h, w = o.shape
    ys, xs = np.nonzero(band)
    total = np.zeros(ys.size)
    count = np.zeros(ys.size)
    pid = np.asarray(proxy_id)
    full = alpha >= 0.98
    for dy in range(-radius, radius + 1):
        for dx in range(-radius, radius + 1):
            y, x = ys + dy, xs + dx
            ok = (y >= 0) & (y < h) & (x >= 0) & (x < w)
            yy, xx = np.where(ok, y, 0), np.where(ok, x, 0)
            ok &= full[yy, xx] & (pid[yy, xx] == pid[ys, xs])
            total += np.where(ok, o[yy, xx], 0.0)
            count += ok
    o_b = o[ys, xs].astype(np.float64)
    o_t = np.where(count > 0, total / np.maximum(count, 1), o_b)
    a = alpha[ys, xs].astype(np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        o_u = np.where(a < 1.0, np.clip((o_b - a * o_t) / (1.0 - a), 0.0, 1.0), o_b)
    top, low = o.copy(), o.copy()
    top[ys, xs] = o_t
    low[ys, xs] = o_u
    return top, low


def _layer_ratio(gbuffer: GBuffer, shadow: NDArray, ao: NDArray, masks: dict,
                 shadow_models: Sequence[ShadowModelSpec], proxies: Sequence[ProxySpec], also: NDArray):
    """One G-buffer layer's ``new / old`` (H, W, 3; 1 where nothing changes), ``old`` = F(o) =
    S(C_1…1) F′(o), the layer's old colour (H, W, 3; evaluated where it changes and at ``also``,
    0 elsewhere) and the changed pixels (H, W). ``masks[k]`` is the lit state o of light k."""
    shape = shadow.shape[1:]
    ratio = np.ones(shape + (3,), np.float32)
    old = np.zeros(shape + (3,), np.float32)
    changed = np.zeros(shape, bool)
    gets_shadow = gbuffer.receives_mask(Receives.SHADOW)
    gets_ambient = gbuffer.receives_mask(Receives.AMBIENT)
    if not shadow_models:
        changes = np.any(gets_shadow[np.newaxis] & (shadow != 1)) or np.any(gets_ambient & (ao != 1))
        if changes:
            raise CompositeInputError(
                "pixels receive new shadows or ambient occlusion, but the shot has no QcShadowModel"
            )
        return ratio, old, changed
    if not (np.any(gets_shadow | gets_ambient) or np.any(also)):
        return ratio, old, changed

    model_map = shadow_model_map(gbuffer, shadow_models, proxies)
    ambient_changes = gets_ambient & (ao != 1)  # != 1 is also True for NaN: NaN propagates
    for m, spec in enumerate(shadow_models):
        model = normalise_shadow_model(spec)
        for k in model.light_indices:
            if not 0 <= k < shadow.shape[0]:
                raise CompositeInputError(
                    f"shadow model {spec.path!r} names light {k}, but the AOVs hold "
                    f"{shadow.shape[0]} shadow planes"
                )
        # Only pixels where v ≠ 1 or A ≠ 1 can change; everywhere else new and old are the same
        # numbers (see shadow_ratio), so the plate is kept as it is without evaluating them.
        changes = ambient_changes.copy()
        for k in model.light_indices:
            changes |= gets_shadow & (shadow[k] != 1)
        mine = model_map == m
        sel = (changes | also) & mine
        if not np.any(sel):
            continue
        recv_s = gets_shadow[sel]
        o = _columns([masks[k][sel] for k in model.light_indices], recv_s.size)
        v = _columns([np.where(recv_s, shadow[k][sel], 1.0) for k in model.light_indices], recv_s.size)
        A = np.where(gets_ambient[sel], ao[sel], 1.0).astype(np.float32)
        new_c, old_c = _new_old(model, o, v, A)
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.divide(new_c, old_c, out=np.ones_like(new_c), where=old_c != 0).astype(np.float32)
        ch = (changes & mine)[sel]
        ratio[sel] = np.where(ch[:, None], r, 1.0)
        old[sel] = old_c * model.scale  # F(o) in plate colours (F′ is normalised by C_1…1)
        changed |= changes & mine
    return ratio, old, changed


def _new_old(model: ShadowModel, o, v, A):
    """``new`` and ``old`` of :func:`shadow_ratio` (the same floating-point evaluation)."""
    new = ambient_pyramid(model, o * v, A)
    old = ambient_pyramid(model, o * np.ones_like(v), np.ones_like(A))
    return new, old
