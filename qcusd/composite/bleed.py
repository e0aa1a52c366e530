"""Colour bleeding from the CG object onto the real scene (beyond the book; next to Ch. 10–13).

The ambient pass counts a hemisphere ray from a real surface that meets the object as lost sky
(``ao.A``, the ambient pyramid of Ch. 12.5). The object also sends light there: the bleed pass
(renderer/bleed_pass.py) gathers it as E/π in the plate's linear values — the mean, over the
cosine-weighted rays, of the object's shaded colour where they meet it. A Lambertian surface of
reflectance ρ adds ρ ⊙ E/π, so with the plate P, the re-lit plate P′ = P × new / old (Ch. 10–13)
and the gathered light G, all linear:

    out = P′ + ρ ⊙ G,    ρ = P / F′(o)

ρ is estimated from the plate: its colour over its irradiance as the shadow model gives it —
F′(o), the normalised model at the pixel's own lit state, is the irradiance relative to the
all-lit state, which is taken as 1 in linear plate values (a white surface lit like C_1…1 shows
as 1.0; the same exposure assumption as the bounce light's ``qc:bounceGain``,
:mod:`qcusd.composite.bounce`). So a white floor next to a red object turns pink, and the
object's new shadow takes a tint of its colour. Only ambient receivers get it.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from qcusd.values import GBuffer, LightSpec, ProxySpec, Receives, ShadowModelSpec

from qcusd.colour import PlateSpaces
from qcusd.imageops import dilate, surface_mean

from .errors import CompositeInputError
from .shadows import lit_irradiance

__all__ = ["FILTER_RADIUS", "DEPTH_TOLERANCE", "receiver_reflectance", "bleed_light", "hidden_colour"]

#: half-width (px) of the window the gathered light is averaged over (:func:`bleed_light`)
FILTER_RADIUS = 2
#: receivers count as one surface when their view depths are within this fraction
DEPTH_TOLERANCE = 0.02


def receiver_reflectance(plate_linear: NDArray, irradiance: NDArray) -> NDArray[np.float32]:
    """ρ = P / F′(o) per channel (any shape …, 3); 0 where the irradiance is not positive."""
    p = np.asarray(plate_linear, np.float32)
    e = np.asarray(irradiance, np.float32)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.divide(p, e, out=np.zeros(np.broadcast_shapes(p.shape, e.shape), np.float32), where=e > 0)


def bleed_light(plate_linear: NDArray, gbuffer: GBuffer, gathered: NDArray, lights: Sequence[LightSpec],
                shadow_models_linear: Sequence[ShadowModelSpec], proxies: Sequence[ProxySpec], *,
                spaces: PlateSpaces | None = None) -> NDArray[np.float32]:
    """ρ ⊙ G (H, W, 3), linear: the light the object adds to each ambient receiver.

    ``shadow_models_linear``: the shot's shadow models with their colours in linear light;
    ``spaces``: the plate is in ``spaces.algebra`` (converted to ``spaces.light`` here, at the
    receiving pixels only by OCIO), None: it is linear light already.
    """
    plate = np.asarray(plate_linear, np.float32)
    g = np.asarray(gathered, np.float32)
    if g.shape != plate.shape or plate.shape[:2] != tuple(gbuffer.shape):
        raise CompositeInputError(f"bleed: the gathered light {g.shape} must match the plate {plate.shape}")
    ambient = gbuffer.receives_mask(Receives.AMBIENT)
    gathered_here = np.any(g != 0, axis=-1)
    if not (ambient & gathered_here).any():
        return np.zeros(plate.shape, np.float32)
    # the gathered light is smooth across a surface, its 16-ray estimate is not: averaged over the
    # receivers of the same proxy at the same depth nearby (qcusd.imageops.surface_mean)
    where = ambient & dilate(gathered_here, FILTER_RADIUS)
    g = surface_mean(g, where, gbuffer.depth, gbuffer.proxy_id, FILTER_RADIUS, DEPTH_TOLERANCE)
    where &= np.any(g != 0, axis=-1)
    out = np.zeros(plate.shape, np.float32)
    irradiance = lit_irradiance(gbuffer, lights, shadow_models_linear, proxies, where)
    p = plate[where] if spaces is None else spaces.to_light(plate[where])
    out[where] = receiver_reflectance(p, irradiance[where]) * g[where]
    return out


#: a visible object pixel counts as unlit when the sum of its lights' illumination t_i is below
#: UNLIT, as lit when it is at least LIT
UNLIT = 0.05
LIT = 0.5


def hidden_colour(colour_linear: NDArray, alpha: NDArray, objlight: NDArray | None = None) -> NDArray[np.float64]:
    """The colours the bleed pass gives object points the camera does not see, (2, 3): unlit — the
    mean of the object's visible (α > 0.5, finite) straight linear colour where no light reaches
    it (Σ t_i < :data:`UNLIT`, ``objlight`` (n, H, W)), the side a real surface in the object's
    shadow faces — and lit, the mean where Σ t_i ≥ :data:`LIT` (for far sides turned to a light).
    Where the object has no such pixels, the mean of all its visible pixels; 0 without any."""
    c = np.asarray(colour_linear, np.float64)
    vis = (np.asarray(alpha) > 0.5) & np.all(np.isfinite(c), axis=-1)
    every = c[vis].mean(axis=0) if vis.any() else np.zeros(3)
    if objlight is None or not np.asarray(objlight).shape[0]:
        return np.stack([every, every])
    t = np.asarray(objlight, np.float64).sum(axis=0)
    dark, lit = vis & (t < UNLIT), vis & (t >= LIT)
    return np.stack([c[dark].mean(axis=0) if dark.any() else every, c[lit].mean(axis=0) if lit.any() else every])
