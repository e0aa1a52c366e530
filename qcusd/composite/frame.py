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

Colour space.  ``color_space`` is the plate's declaration (QcPlate ``qc:colorSpace``, or USD's
``colorSpace`` metadata on ``qc:file``): an OCIO colour-space name, or the aliases "encoded" /
"linear" (:func:`qcusd.colour.plate_spaces`).  The algebra runs on the plate's values as sampled
(the book's practice; "encoded" is an sRGB plate taken so), except for "linear", which converts
the plate *and every control colour that was sampled from it* — shadow-model colours
``qc:colors``, ambient colours ``qc:ambientColor`` and the material controls ``qc:c00 … qc:c11``
— from sRGB to linear Rec.709 by OCIO, runs the same algebra there and converts the results
back (the composite, the shadowed plate and the object's colour — premultiplied points by
their straight colour).  ``qc:tint`` (M) is a per-channel scale, not a sampled colour, and is
used as given.  Light (the object's bounce light, its bleeding onto the plate) adds in the
plate's scene-linear space (``PlateSpaces.light``).  Nothing is clamped; where the algebra runs
on the plate's values, unchanged pixels equal the plate exactly, and for "linear" too (they
are not converted back).  Every result is in the plate's own colour space; the output
stage converts the EXR's colour layers to its scene-linear working space.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from qcusd.algebra import color_point, composite
from qcusd.colour import PlateSpaces, convert_premultiplied, plate_spaces
from qcusd.exceptions import ColourSpaceError
from qcusd.values import AOVs, GBuffer, LightSpec, MaterialSpec, ProxySpec, ReceiverPasses, ShadowModelSpec

from .bleed import bleed_light
from .bounce import add_light, bounce_color, filter_bounce
from .errors import CompositeInputError
from .object_shading import object_color
from .reflection import apply_reflections
from .shadows import shadow_plate

__all__ = [
    "COLOR_SPACES", "CompositeResult", "composite_frame", "relit_plate_linear", "object_linear", "over_plate",
    "decode_shadow_model", "decode_material", "spaces_of",
]

from ..vocabulary import COLOR_SPACES  # noqa: E402  (the values of qc:colorSpace)


@dataclass
class CompositeResult:
    """A frame's composite (module-local value; not part of :mod:`qcusd.values`).

    ``comp`` (H, W, 4) premultiplied colour points with α = 1 (the object over the plate),
    ``shadowed`` (H, W, 3) the re-lit plate, ``obj`` (H, W, 4) the object's premultiplied
    colour points; all float32, in the plate's own colour space (``color_space`` as declared);
    ``bleed`` and ``bounce`` are linear light, in the plate's scene-linear space
    (:attr:`qcusd.colour.PlateSpaces.light`).
    """

    comp: NDArray[np.float32]
    shadowed: NDArray[np.float32]
    obj: NDArray[np.float32]
    color_space: str = "encoded"
    refl: NDArray[np.float32] | None = None  # (H, W, 4) the object in real mirrors (premultiplied)
    refr: NDArray[np.float32] | None = None  # (H, W, 4) the object through real glass
    bleed: NDArray[np.float32] | None = None  # (H, W, 3) linear light the object added to the real scene
    bounce: NDArray[np.float32] | None = None  # (H, W, 3) the object's gathered light, filtered, linear


def spaces_of(color_space: str) -> PlateSpaces:
    """The colour spaces of a plate declared ``color_space`` (CompositeInputError when OCIO has
    no such space)."""
    try:
        return plate_spaces(color_space)
    except ColourSpaceError as exc:
        raise CompositeInputError(f"color_space: {exc}") from None


def _model_colours(spec: ShadowModelSpec, convert) -> ShadowModelSpec:
    ambient = None if spec.ambient_color is None else convert(np.asarray(spec.ambient_color, np.float64))
    return dataclasses.replace(spec, colors=convert(np.asarray(spec.colors, np.float64)), ambient_color=ambient)


def decode_shadow_model(spec: ShadowModelSpec, spaces: PlateSpaces) -> ShadowModelSpec:
    """A copy of ``spec`` with ``colors`` and ``ambient_color`` (plate values) in the algebra's space."""
    return _model_colours(spec, spaces.to_algebra)


def decode_material(material: MaterialSpec, spaces: PlateSpaces) -> MaterialSpec:
    """A copy of ``material`` with its control colours ``c00 … c11`` in the algebra's space (``tint`` as is)."""
    decoded = {name: spaces.to_algebra(np.asarray(getattr(material, name), np.float64))
               for name in ("c00", "c01", "c10", "c11")}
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


def _object_rgb(aovs: AOVs, materials: Sequence[MaterialSpec], shadow_models: Sequence[ShadowModelSpec],
                spaces: PlateSpaces) -> tuple[NDArray[np.float32], NDArray[np.float32], NDArray[np.float32] | None]:
    """The object's straight colour in the algebra's space (materials and models already there),
    its coverage and the filtered gathered light (None without): the Barycentric shading plus the
    light it gathers from the real scene (beyond the book, :mod:`qcusd.composite.bounce`)."""
    rgb, alpha = object_color(aovs, materials, shadow_models)
    filtered = None
    if aovs.bounce is not None:
        filtered = filter_bounce(aovs.bounce, aovs.obj_alpha, aovs.obj_depth, aovs.obj_material)
        added = bounce_color(dataclasses.replace(aovs, bounce=filtered), materials, shadow_models, spaces=spaces)
        rgb = add_light(rgb, added, spaces)
    return rgb, alpha, filtered


def _in_algebra(spaces: PlateSpaces, materials, shadow_models):
    if not spaces.decodes:
        return list(materials), list(shadow_models)
    return ([decode_material(m, spaces) for m in materials], [decode_shadow_model(s, spaces) for s in shadow_models])


def object_linear(aovs: AOVs, materials: Sequence[MaterialSpec], shadow_models: Sequence[ShadowModelSpec],
                  *, color_space: str = "encoded") -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """The object's straight colour in linear light (H, W, 3, the plate's scene-linear space) and
    its coverage (H, W), as :func:`composite_frame` shades it: what the bleed pass gathers
    (renderer/bleed_pass.py)."""
    spaces = spaces_of(color_space)
    materials, shadow_models = _in_algebra(spaces, materials, shadow_models)
    rgb, alpha, _ = _object_rgb(aovs, materials, shadow_models, spaces)
    if spaces.algebra_is_light:
        return rgb, alpha
    out = np.zeros(rgb.shape, np.float32)
    seen = alpha > 0  # elsewhere the colour is 0 (object_color), in either space
    out[seen] = spaces.to_light(rgb[seen])
    return out, alpha


def _checked_plate(plate: ArrayLike) -> NDArray[np.float32]:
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
    spaces = spaces_of(color_space)
    plate = _checked_plate(plate)
    _, shadow_models = _in_algebra(spaces, [], shadow_models)
    relit = shadow_plate(spaces.to_algebra(plate), gbuffer, receivers, lights, shadow_models, proxies)
    return np.asarray(spaces.to_light(relit), np.float32)


def _back_to_plate(converted: NDArray, computed: NDArray, plate_algebra: NDArray,
                   plate: NDArray) -> NDArray[np.float32]:
    """``converted`` (the algebra's ``computed`` values back in the plate's space) with the plate's
    own values where the algebra left the plate as it was: OCIO's float32 round trip (within
    3e-5) must not touch pixels the object does not change."""
    same = np.all(computed[..., :3] == plate_algebra, axis=-1)
    out = np.array(converted, np.float32)
    out[..., :3][same] = plate[same]
    return out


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
        CompositeInputError: (a ValueError) on a ``color_space`` OCIO does not know, a plate that is
            not (H, W, 3), or any error of :func:`shadow_plate` / :func:`object_color`.
    """
    spaces = spaces_of(color_space)
    plate = original = _checked_plate(plate)
    materials, shadow_models = _in_algebra(spaces, materials, shadow_models)
    if spaces.decodes:
        plate = spaces.to_algebra(plate)

    shadowed = shadow_plate(plate, gbuffer, aovs, lights, shadow_models, proxies)
    bled = None
    if bleed is not None:  # colour bleeding onto the real scene (beyond the book, qcusd.composite.bleed)
        models_light = shadow_models if spaces.algebra_is_light else \
            [_model_colours(m, spaces.to_light) for m in shadow_models]
        bled = bleed_light(plate, gbuffer, bleed, lights, models_light, proxies,
                           spaces=None if spaces.algebra_is_light else spaces)
        shadowed = add_light(shadowed, bled, spaces)
    mixed, refl, refr = apply_reflections(shadowed, gbuffer, aovs, materials, shadow_models, proxies, spaces=spaces)
    rgb, alpha, bounce = _object_rgb(aovs, materials, shadow_models, spaces)
    if alpha.shape != shadowed.shape[:2]:
        raise CompositeInputError(f"the object's AOVs have shape {alpha.shape}, the plate {shadowed.shape[:2]}")
    comp = over_plate(mixed, rgb, alpha)

    if spaces.decodes:  # back to the plate's own space ("linear")
        comp = _back_to_plate(convert_premultiplied(comp, spaces.algebra, spaces.plate), comp, plate, original)
        shadowed = _back_to_plate(spaces.to_plate(shadowed), shadowed, plate, original)
        rgb = spaces.to_plate(rgb)
        refl = None if refl is None else convert_premultiplied(refl, spaces.algebra, spaces.plate)
        refr = None if refr is None else convert_premultiplied(refr, spaces.algebra, spaces.plate)
    obj = color_point(rgb, alpha).astype(np.float32, copy=False)
    # the EXR's refl/refr layers (qcusd.output.frame_layers writes them when set): returned, the
    # renderer's AOVs are left as they came
    return CompositeResult(comp, shadowed, obj, color_space, refl, refr, bled, bounce)
