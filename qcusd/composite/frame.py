"""One frame's composite: the CG object over the shadowed plate (Akleman, Ch. 4, 10–13).

``composite_frame`` runs the compositor's stages on plain arrays:

1. the plate is re-lit by the new shadows and ambient occlusion
   (:func:`qcusd.composite.shadows.shadow_plate`);
2. the CG object is shaded by its Barycentric material
   (:func:`qcusd.composite.object_shading.object_color`), plus the light it gathers from the
   real scene (:func:`qcusd.composite.bounce.bounce_color`, beyond the book); the light the object
   sends to the real scene (``bleed``, :func:`qcusd.composite.bleed.bleed_light`, beyond the book)
   is added to the re-lit plate first;
3. the object's new reflections and refractions in real mirrors and glass are mixed into the
   plate by the four Fresnel cases of Ch. 7.4 (:func:`qcusd.composite.reflection.apply_reflections`;
   the shaded secondary hits are returned as ``CompositeResult.refl`` / ``refr`` for the EXR);
4. the object is composited *over* the result (α = 1) with the Ch. 4 operator
   (:func:`qcusd.algebra.composite`, see :func:`over_plate`).

Colour space.  ``"encoded"`` (the default, the book's practice) works on the plate's encoded
values directly.  ``"linear"`` decodes the plate *and every control colour that was sampled
from it* — shadow-model colours ``qc:colors``, ambient colours ``qc:ambientColor`` and the
material controls ``qc:c00 … qc:c11`` — with the sRGB EOTF, runs the same algebra on linear
values and re-encodes the results (the composite, the shadowed plate and the object's colour
— the object un-premultiplied, encoded and premultiplied again).  ``qc:tint`` (M) is a
per-channel scale, not a sampled colour, and is used as given.  Nothing is clamped in
either space; in linear mode unchanged pixels equal the plate to the precision of the float32
decode/encode round trip, in encoded mode exactly.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from qcusd.algebra import canonical, color_point, composite
from qcusd.values import AOVs, GBuffer, LightSpec, MaterialSpec, ProxySpec, ReceiverPasses, ShadowModelSpec

from .bleed import bleed_light
from .bounce import add_light, bounce_color, filter_bounce
from .encoding import linear_to_srgb, srgb_to_linear
from .errors import CompositeInputError
from .object_shading import object_color
from .reflection import apply_reflections
from .shadows import shadow_plate

__all__ = [
    "COLOR_SPACES", "CompositeResult", "composite_frame", "relit_plate_linear", "object_linear", "over_plate", "decode_shadow_model", "decode_material",
]

from ..vocabulary import COLOR_SPACES  # noqa: E402  (the values of qc:colorSpace)


@dataclass
class CompositeResult:
    """A frame's composite (module-local value; not part of :mod:`qcusd.values`).

    ``comp`` (H, W, 4) premultiplied colour points with α = 1 (the object over the plate),
    ``shadowed`` (H, W, 3) the re-lit plate, ``obj`` (H, W, 4) the object's premultiplied
    colour points; all float32, in the plate's encoding.
    """

    comp: NDArray[np.float32]
    shadowed: NDArray[np.float32]
    obj: NDArray[np.float32]
    color_space: str = "encoded"
    refl: NDArray[np.float32] | None = None  # (H, W, 4) the object in real mirrors (premultiplied)
    refr: NDArray[np.float32] | None = None  # (H, W, 4) the object through real glass
    bleed: NDArray[np.float32] | None = None  # (H, W, 3) linear light the object added to the real scene
    bounce: NDArray[np.float32] | None = None  # (H, W, 3) the object's gathered light, filtered, linear


def decode_shadow_model(spec: ShadowModelSpec) -> ShadowModelSpec:
    """A copy of ``spec`` with ``colors`` and ``ambient_color`` decoded by the sRGB EOTF."""
    ambient = None if spec.ambient_color is None else srgb_to_linear(np.asarray(spec.ambient_color, np.float64))
    return dataclasses.replace(
        spec, colors=srgb_to_linear(np.asarray(spec.colors, np.float64)), ambient_color=ambient
    )


def decode_material(material: MaterialSpec) -> MaterialSpec:
    """A copy of ``material`` with its control colours ``c00 … c11`` decoded (``tint`` as is)."""
    decoded = {
        name: srgb_to_linear(np.asarray(getattr(material, name), np.float64))
        for name in ("c00", "c01", "c10", "c11")
    }
    return dataclasses.replace(material, **decoded)


def over_plate(plate_rgb: ArrayLike, rgb: ArrayLike, alpha: ArrayLike) -> NDArray[np.float32]:
    """The object (straight colour ``rgb`` (H, W, 3), coverage ``alpha`` (H, W)) over the opaque
    plate, (H, W, 4) premultiplied with α = 1: ``C α + plate (1 − α)`` (Ch. 4 "over").

    Through :func:`qcusd.algebra.composite` with the premultiplied object point (αC, α): the
    algebra's over is F = C1 (the book's text), the Barycentric line from the plate to the
    object colour with parameter α — exactly the plate at α = 0 and the object at α = 1.
    """
    rgb = np.asarray(rgb, dtype=np.float32)
    alpha = np.asarray(alpha, dtype=np.float32)
    background = color_point(np.asarray(plate_rgb, dtype=np.float32), 1.0)
    foreground = color_point(rgb, alpha)
    return composite(background, foreground, "over").astype(np.float32, copy=False)


def _encode_point(c: NDArray[np.float32]) -> NDArray[np.float32]:
    """sRGB-encode the colour of premultiplied points ``c`` (…, 4), keeping α (α = 0 stays 0)."""
    alpha = c[..., 3]
    # canonical() is NaN where α = 0 (no colour); such a point has nothing to encode.
    straight = np.where(alpha[..., np.newaxis] == 0, 0.0, canonical(c)[..., :3]).astype(c.dtype)
    return color_point(linear_to_srgb(straight), alpha).astype(np.float32, copy=False)


def _object_rgb(aovs: AOVs, materials: Sequence[MaterialSpec], shadow_models: Sequence[ShadowModelSpec],
                color_space: str) -> tuple[NDArray[np.float32], NDArray[np.float32], NDArray[np.float32] | None]:
    """The object's straight colour in the working space (materials and models already decoded for
    "linear"), its coverage and the filtered gathered light (None without): the Barycentric
    shading plus the light it gathers from the real scene (beyond the book,
    :mod:`qcusd.composite.bounce`)."""
    rgb, alpha = object_color(aovs, materials, shadow_models)
    filtered = None
    if aovs.bounce is not None:
        filtered = filter_bounce(aovs.bounce, aovs.obj_alpha, aovs.obj_depth, aovs.obj_material)
        added = bounce_color(dataclasses.replace(aovs, bounce=filtered), materials, shadow_models,
                             decode=color_space != "linear")
        rgb = add_light(rgb, added, color_space == "linear")
    return rgb, alpha, filtered


def object_linear(aovs: AOVs, materials: Sequence[MaterialSpec], shadow_models: Sequence[ShadowModelSpec],
                  *, color_space: str = "encoded") -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """The object's straight colour in linear light (H, W, 3) and its coverage (H, W), as
    :func:`composite_frame` shades it: what the bleed pass gathers (renderer/bleed_pass.py)."""
    if color_space not in COLOR_SPACES:
        raise CompositeInputError(f"color_space must be one of {COLOR_SPACES}; got {color_space!r}")
    if color_space == "linear":
        shadow_models = [decode_shadow_model(s) for s in shadow_models]
        materials = [decode_material(m) for m in materials]
        return _object_rgb(aovs, materials, shadow_models, color_space)[:2]
    rgb, alpha, _ = _object_rgb(aovs, materials, shadow_models, color_space)
    out = np.zeros(rgb.shape, np.float32)
    seen = alpha > 0  # elsewhere the colour is 0 (object_color), in either space
    out[seen] = srgb_to_linear(rgb[seen])
    return out, alpha


def _checked_plate(plate: ArrayLike, color_space: str) -> NDArray[np.float32]:
    if color_space not in COLOR_SPACES:
        raise CompositeInputError(f"color_space must be one of {COLOR_SPACES}; got {color_space!r}")
    plate = np.asarray(plate, dtype=np.float32)
    if plate.ndim != 3 or plate.shape[-1] != 3:
        raise CompositeInputError(f"plate must have shape (H, W, 3); got {plate.shape}")
    return plate


def relit_plate_linear(
    plate: ArrayLike,
    gbuffer: GBuffer,
    receivers: AOVs | ReceiverPasses,
    lights: Sequence[LightSpec],
    shadow_models: Sequence[ShadowModelSpec],
    proxies: Sequence[ProxySpec],
    *,
    color_space: str = "encoded",
) -> NDArray[np.float32]:
    """The plate re-lit by the frame's new shadows and ambient occlusion (step 1 of
    :func:`composite_frame`, the same algebra in the same space), in linear light (H, W, 3):
    what the object's bounce rays see (:func:`qcusd.composite.bounce.real_radiance`)."""
    plate = _checked_plate(plate, color_space)
    if color_space == "linear":
        return shadow_plate(srgb_to_linear(plate), gbuffer, receivers, lights,
                            [decode_shadow_model(s) for s in shadow_models], proxies)
    return srgb_to_linear(shadow_plate(plate, gbuffer, receivers, lights, shadow_models, proxies))


def composite_frame(
    plate: ArrayLike,
    gbuffer: GBuffer,
    aovs: AOVs,
    lights: Sequence[LightSpec],
    shadow_models: Sequence[ShadowModelSpec],
    materials: Sequence[MaterialSpec],
    proxies: Sequence[ProxySpec],
    *,
    color_space: str = "encoded",
    bleed: ArrayLike | None = None,
) -> CompositeResult:
    """The object over the shadowed plate; see the module docstring.

    Raises:
        CompositeInputError: (a ValueError) on an unknown ``color_space``, a plate that is
            not (H, W, 3), or any error of :func:`shadow_plate` / :func:`object_color`.
    """
    plate = _checked_plate(plate, color_space)
    if color_space == "linear":
        plate = srgb_to_linear(plate)
        shadow_models = [decode_shadow_model(s) for s in shadow_models]
        materials = [decode_material(m) for m in materials]

    shadowed = shadow_plate(plate, gbuffer, aovs, lights, shadow_models, proxies)
    bled = None
    if bleed is not None:  # colour bleeding onto the real scene (beyond the book, qcusd.composite.bleed)
        linear = color_space == "linear"
        bled = bleed_light(plate, gbuffer, bleed, lights,
                           shadow_models if linear else [decode_shadow_model(m) for m in shadow_models], proxies,
                           decode=not linear)
        shadowed = add_light(shadowed, bled, linear)
    mixed, refl, refr = apply_reflections(shadowed, gbuffer, aovs, materials, shadow_models, proxies,
                                          linear=color_space == "linear")
    rgb, alpha, bounce = _object_rgb(aovs, materials, shadow_models, color_space)
    if alpha.shape != shadowed.shape[:2]:
        raise CompositeInputError(f"the object's AOVs have shape {alpha.shape}, the plate {shadowed.shape[:2]}")
    comp = over_plate(mixed, rgb, alpha)

    if color_space == "linear":
        comp = _encode_point(comp)
        shadowed = linear_to_srgb(shadowed)
        rgb = linear_to_srgb(rgb)
        refl = None if refl is None else _encode_point(refl)
        refr = None if refr is None else _encode_point(refr)
    obj = color_point(rgb, alpha).astype(np.float32, copy=False)
    # the EXR's refl/refr layers (qcusd.output.frame_layers writes them when set): returned, the
    # renderer's AOVs are left as they came
    return CompositeResult(comp, shadowed, obj, color_space, refl, refr, bled, bounce)
