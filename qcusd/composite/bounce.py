"""Bounce light from the real scene onto the CG object (beyond the book; extends Ch. 8.3).

The object's hemisphere rays (the ones that measure its sky visibility ``a``) also gather the
real scene's light where they meet a proxy (renderer, AOV ``bounce.RGB``): the mean over the
cosine-weighted rays of the radiance they meet, i.e. E/π of the gathered irradiance, in the
plate's linear values. Two pure functions here, one on each side of that pass:

* :func:`real_radiance` — what the rays see: the plate re-lit by the frame's new shadows and
  ambient occlusion (so a floor in the object's own shadow bounces less), decoded to linear
  light, and for ground the camera does not see (a ray that leaves the proxy mesh below the
  horizon) the mean of that image over the ground-facing proxy pixels.
* :func:`bounce_color` — what the object reflects of it: for a Lambertian surface the outgoing
  radiance is ρ E/π, so the added colour is ``qc:bounceGain`` · ρ ⊙ bounce with the reflectance
  ρ taken as the material's lit colour (linear): C(1,1) for "diffuse", M ⊙ C_1…1 (the shadow
  model's all-lit colour) for "shadowModel". This is exact when the lit state's irradiance E/π
  is 1 in the plate's linear values — a white surface lit like the sample shows as 1.0, a
  photograph exposed for its lit parts; ``qc:bounceGain`` scales it for other exposures (the
  bundled sunlit_box: E/π ≈ 1.15, so gain 1 over-estimates its bounce by ~15 %).

The shaded colour is C(t, a) + gain · ρ ⊙ bounce, added in linear light: where the algebra runs
on encoded values (an "encoded" shot) the object colour is converted to the plate's scene-linear
space by OCIO (:class:`qcusd.colour.PlateSpaces`), the bounce added and converted back — light adds
in linear, not in sRGB.
The sky stays ``a``'s: the Barycentric corners already carry its colour as the plate shows it.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from qcusd.light_kinds import LightKind
from qcusd.values import AOVs, GBuffer, LightSpec, MaterialSpec, ProxySpec, RealRadiance, Receives, ShadowModelSpec

from qcusd.colour import PlateSpaces
from qcusd.imageops import surface_mean

from .errors import CompositeInputError

__all__ = ["GROUND_COSINE", "FILTER_RADIUS", "DEPTH_TOLERANCE", "real_radiance", "ground_normal", "lit_colors",
           "filter_bounce", "bounce_color", "add_light"]

#: a proxy pixel is ground-like (its radiance stands for the unseen ground) when its normal is
#: within acos(0.9) ≈ 26° of the ground normal n_G
GROUND_COSINE = 0.9


def ground_normal(lights: Sequence[LightSpec]) -> NDArray[np.float64]:
    """n_G: the first dome light's ground normal (unit), else +Y (as the renderer takes it)."""
    for light in lights:
        if light.kind is LightKind.DOME:
            n = np.asarray(light.ground_normal, np.float64).reshape(3)
            norm = float(np.linalg.norm(n))
            if np.isfinite(norm) and norm > 0:
                return n / norm
    return np.array([0.0, 1.0, 0.0])


def real_radiance(shadowed_linear: NDArray[np.float32], gbuffer: GBuffer,
                  lights: Sequence[LightSpec]) -> RealRadiance:
    """The bounce rays' view of the real scene from the re-lit plate in linear light (H, W, 3).

    Non-finite pixels (none in a checked plate) count as black. The unseen ground is the mean over
    the proxy pixels whose normal is within acos(:data:`GROUND_COSINE`) of n_G, else over every
    proxy pixel, else black.
    """
    img = np.asarray(shadowed_linear, dtype=np.float32)
    if img.ndim != 3 or img.shape[-1] != 3 or img.shape[:2] != tuple(gbuffer.shape):
        raise CompositeInputError(f"the re-lit plate must be (H, W, 3) at the G-buffer's size {tuple(gbuffer.shape)}; "
                                  f"got {img.shape}")
    img = np.where(np.isfinite(img), img, 0.0).astype(np.float32)
    pid = np.asarray(gbuffer.proxy_id)
    normal = np.asarray(gbuffer.normal, np.float64)
    with np.errstate(invalid="ignore"):
        facing = np.einsum("hwc,c->hw", normal, ground_normal(lights))
        length = np.linalg.norm(normal, axis=-1)
        ground = (pid >= 0) & (facing >= GROUND_COSINE * length)
    # mirrors and glass show what lies in the camera's reflected/refracted direction, not the light
    # they send a diffuse object elsewhere: their pixels take the mean of the other proxy pixels
    specular = gbuffer.receives_mask(Receives.REFLECTION) | gbuffer.receives_mask(Receives.REFRACTION)
    specular &= pid >= 0
    diffuse = (pid >= 0) & ~specular
    ground &= ~specular
    if specular.any() and diffuse.any():
        img[specular] = img[diffuse].mean(axis=0, dtype=np.float64).astype(np.float32)
    pick = ground if ground.any() else diffuse
    mean = img[pick].mean(axis=0, dtype=np.float64) if pick.any() else np.zeros(3)
    return RealRadiance(img, mean.astype(np.float64))


#: half-width (px) of the window :func:`filter_bounce` averages over
FILTER_RADIUS = 3
#: neighbours count when their view depth is within this fraction of the pixel's
DEPTH_TOLERANCE = 0.02


def filter_bounce(bounce: NDArray, alpha: NDArray, depth: NDArray, material: NDArray,
                  radius: int = FILTER_RADIUS) -> NDArray[np.float32]:
    """``bounce`` (H, W, 3) averaged over each object pixel's (2r+1)² window, over the neighbours
    of the same material whose view depth is within :data:`DEPTH_TOLERANCE` of its own
    (:func:`qcusd.imageops.surface_mean`): gathered light is smooth across a surface, its
    estimate from a few dozen rays a pixel is not ("sandpaper"), and the depth test keeps it from
    leaking across the object's own silhouettes. Pixels with no object keep their value."""
    m = np.asarray(material)
    return surface_mean(bounce, (np.asarray(alpha) > 0) & (m >= 0), depth, m, radius, DEPTH_TOLERANCE)


def lit_colors(materials: Sequence[MaterialSpec], shadow_models: Sequence[ShadowModelSpec],
               *, spaces: PlateSpaces | None = None) -> NDArray[np.float64]:
    """(M, 3) each material's lit colour ρ in linear light: C(1,1), or M ⊙ C_1…1 of its shadow
    model; ``spaces``: the colours are in ``spaces.algebra`` (converted to ``spaces.light``),
    None: they are linear already."""
    def dec(c):
        c = np.asarray(c, np.float64)
        return c if spaces is None else np.asarray(spaces.to_light(c), np.float64)
    out = np.zeros((len(materials), 3))
    for m, material in enumerate(materials):
        if material.model == "shadowModel":
            index = material.shadow_model if material.shadow_model >= 0 else 0
            if index >= len(shadow_models):
                raise CompositeInputError(f"material {material.path!r} uses shadow model {index}, but the shot has "
                                          f"{len(shadow_models)} shadow models")
            colors = np.asarray(shadow_models[index].colors, np.float64).reshape(-1, 3)
            out[m] = np.asarray(material.tint, np.float64) * dec(colors[-1])
        else:
            out[m] = dec(material.c11)
    return out


def bounce_color(aovs: AOVs, materials: Sequence[MaterialSpec], shadow_models: Sequence[ShadowModelSpec],
                 *, spaces: PlateSpaces | None = None) -> NDArray[np.float32] | None:
    """(H, W, 3) the linear colour the object adds from its gathered light: gain · ρ ⊙ bounce per
    pixel's material (0 where no material), or None when the frame gathered none. ``aovs.bounce``
    is used as it is (:func:`filter_bounce` it first); ``spaces`` as for :func:`lit_colors`."""
    if aovs.bounce is None:
        return None
    bounce = np.asarray(aovs.bounce, np.float32)
    mat = np.asarray(aovs.obj_material)
    if bounce.shape != mat.shape + (3,):
        raise CompositeInputError(f"bounce must be (H, W, 3) at obj_material's shape {mat.shape}; got {bounce.shape}")
    rho = lit_colors(materials, shadow_models, spaces=spaces)
    gain = np.array([float(m.bounce_gain) for m in materials], np.float64)
    scale = np.concatenate([rho * gain[:, None], np.zeros((1, 3))]).astype(np.float32)  # −1 → the zero row
    index = np.where((mat >= 0) & (mat < len(materials)), mat, len(materials))
    return (scale[index] * bounce).astype(np.float32)


def add_light(rgb: NDArray, added: NDArray, spaces: PlateSpaces | None = None) -> NDArray[np.float32]:
    """``rgb`` (…, 3, in ``spaces.algebra``; None: linear light) plus linear light ``added``, only
    where something is added: light adds in linear light, so an encoded colour is converted to
    ``spaces.light``, added to and converted back."""
    lit = np.any(np.asarray(added) != 0, axis=-1)
    out = np.array(rgb, dtype=np.float32)
    if spaces is None or spaces.algebra_is_light:
        out[lit] = out[lit] + added[lit]
    else:
        out[lit] = spaces.from_light(spaces.to_light(out[lit]) + added[lit])
    return out
