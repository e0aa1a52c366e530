"""The compositor (Akleman, Ch. 4, 9–13): book equations on the plate and the AOVs.

Pure numpy on plain values (:mod:`qcusd.values`); it knows nothing of Mitsuba or USD.
Colours are homogeneous float32 and nothing is clamped (only the final 8-bit encoding,
elsewhere, clamps). Colour conversions are OpenColorIO's (:mod:`qcusd.colour`).

* :mod:`.shadow_model` — the normalised n-linear model F′ = S(C_1…1)⁻¹F and its ambient pyramid.
* :mod:`.shadows` — new shadows multiply the plate: ``plate × new / old``.
* :mod:`.object_shading` — the CG object's Barycentric colour (diffuse bilinear, M·F′).
* :mod:`.bounce` — light the object gathers from the real scene (beyond the book).
* :mod:`.bleed` — light the object sends to the real scene: colour bleeding (beyond the book).
* :mod:`.frame` — the object over the shadowed plate.
* :mod:`.errors` — :class:`CompositeInputError` for inconsistent inputs.
"""

from .bleed import bleed_light, hidden_colour
from .bounce import bounce_color, real_radiance
from .caustics import apply_caustics, remove_caustics
from .errors import CompositeInputError
from .frame import (COLOR_SPACES, CompositeResult, composite_frame, decode_material, decode_shadow_model,
                    object_linear, over_plate, relit_plate_linear, spaces_of)
from .object_shading import diffuse_color, object_color, shade_object, shadow_model_color
from .shadow_model import ShadowModel, ambient_pyramid, evaluate, normalise_shadow_model
from .shadows import lit_state, shadow_model_map, shadow_plate, shadow_ratio

__all__ = [
    "COLOR_SPACES",
    "CompositeInputError",
    "CompositeResult",
    "ShadowModel",
    "ambient_pyramid",
    "apply_caustics",
    "bleed_light",
    "bounce_color",
    "composite_frame",
    "decode_material",
    "decode_shadow_model",
    "diffuse_color",
    "evaluate",
    "lit_state",
    "hidden_colour",
    "normalise_shadow_model",
    "object_linear",
    "object_color",
    "over_plate",
    "real_radiance",
    "relit_plate_linear",
    "remove_caustics",
    "shade_object",
    "shadow_model_color",
    "shadow_model_map",
    "shadow_plate",
    "shadow_ratio",
    "spaces_of",
]
