"""Lights with QcLightAPI (UsdLux DistantLight, SphereLight, DomeLight) as LightSpecs: the
shadow-casting lights' indices L0…Ln−1 (unique, without gaps), their direction or position,
size and cone, the drop-off (Ch. 12.1), and the dome's ground normal (the hemispherical light)."""

from __future__ import annotations

import math

import numpy as np

from .. import schema as qc
from ..light_kinds import LightKind
from ..limits import MAX_INDEXED_LIGHTS
from ..usdgeom import world_matrix
from ..values import LightSpec
from .animation import note_animated
from .context import ReadContext

from pxr import UsdLux  # noqa: E402  (after qcusd registers schemas)

def indexed_lights(lights: list[LightSpec]) -> list[LightSpec]:
    """The lights that cast distinct shadows (L0…Ln−1), in index order."""
    return sorted((l for l in lights if l.indexed), key=lambda l: l.index)


def dome_light(lights: list[LightSpec]) -> LightSpec | None:
    """The hemispherical light (the first DomeLight with QcLightAPI), or None."""
    return next((l for l in lights if l.kind is LightKind.DOME), None)


class LightViews:
    """``indexed_lights`` and ``dome`` of a value with a ``lights`` list (Shot, Frame)."""

    lights: list[LightSpec]

    @property
    def indexed_lights(self) -> list[LightSpec]:
        """Lights that cast distinct shadows (L0…Ln−1), in index order."""
        return indexed_lights(self.lights)

    @property
    def dome(self) -> LightSpec | None:
        """The hemispherical light, or None."""
        return dome_light(self.lights)


# --------------------------------------------------------------------------------------------
# One reader per kind: the kind's own attributes onto the LightSpec
# --------------------------------------------------------------------------------------------


def _read_dome(ctx: ReadContext, prim, api, spec: LightSpec, m: np.ndarray) -> None:
    n = np.asarray(ctx.value(api.GetGroundNormalAttr(), (0, 1, 0)), dtype=np.float64)
    if not np.all(np.isfinite(n)) or np.linalg.norm(n) == 0:
        ctx.problems.add(prim.GetPath(), api.GetGroundNormalAttr().GetName(),
                         f"{tuple(n)} (expected a non-zero vector)")
        n = np.array([0.0, 1.0, 0.0])
    spec.ground_normal = n / np.linalg.norm(n)


def _read_distant(ctx: ReadContext, prim, api, spec: LightSpec, m: np.ndarray) -> None:
    spec.direction = _z_axis(m)  # UsdLux: the light emits along −Z, so +Z points to it
    angle_attr = UsdLux.DistantLight(prim).GetAngleAttr()
    spec.angle = float(ctx.value(angle_attr, 0.53))
    if not (math.isfinite(spec.angle) and 0.0 <= spec.angle < 180.0):
        ctx.problems.add(prim.GetPath(), angle_attr.GetName(),
                         f"{spec.angle} (expected an angular diameter in [0, 180) degrees)")


def _read_sphere(ctx: ReadContext, prim, api, spec: LightSpec, m: np.ndarray) -> None:
    light = UsdLux.SphereLight(prim)
    spec.position = m[:3, 3].copy()
    scale = float(np.cbrt(abs(np.linalg.det(m[:3, :3]))))
    spec.radius = float(ctx.value(light.GetRadiusAttr(), 0.5)) * scale
    if not (math.isfinite(spec.radius) and spec.radius >= 0.0):
        ctx.problems.add(prim.GetPath(), light.GetRadiusAttr().GetName(),
                         f"{spec.radius} (expected a radius ≥ 0)")
    spec.treat_as_point = bool(ctx.value(light.GetTreatAsPointAttr(), False))
    spec.axis = -_z_axis(m)
    if prim.HasAPI(UsdLux.ShapingAPI):
        shaping = UsdLux.ShapingAPI(prim)
        spec.cone_angle = float(ctx.value(shaping.GetShapingConeAngleAttr(), 90.0))
        spec.cone_softness = float(ctx.value(shaping.GetShapingConeSoftnessAttr(), 0.0))


def _z_axis(m: np.ndarray) -> np.ndarray:
    return m[:3, 2] / np.linalg.norm(m[:3, 2])


#: USD prim type → (kind, the kind's reader)
READERS = {
    "DistantLight": (LightKind.DISTANT, _read_distant),
    "SphereLight": (LightKind.SPHERE, _read_sphere),
    "DomeLight": (LightKind.DOME, _read_dome),
    "DomeLight_1": (LightKind.DOME, _read_dome),
}


# --------------------------------------------------------------------------------------------
# Every light: QcLightAPI, transform, shadow mask, drop-off and index, then the kind's reader
# --------------------------------------------------------------------------------------------


def read_lights(ctx: ReadContext, prims) -> list[LightSpec]:
    """Every UsdLux light of a kind qcusd reads; one without QcLightAPI is noted and ignored."""
    lights: list[LightSpec] = []
    for prim in prims:
        type_name = prim.GetTypeName()
        if type_name not in READERS:
            continue
        kind, read_kind = READERS[type_name]
        api = qc.LightAPI(prim)
        if not api:
            ctx.problems.note(f"<{prim.GetPath()}>: {type_name} without QcLightAPI is ignored "
                              "(colours come from the plate)")
            continue
        m = world_matrix(prim, ctx.tc)
        if not np.all(np.isfinite(m)):
            ctx.problems.add(prim.GetPath(), None, "world transform has NaN/inf (expected a finite xform)")
            continue
        note_animated(ctx, prim, "light")
        spec = LightSpec(str(prim.GetPath()), kind)
        spec.shadow_mask = ctx.image(api.GetShadowMaskAttr(), prim, what="shadow mask")
        spec.dropoff = bool(ctx.value(api.GetDropoffAttr(), False))
        form = str(ctx.value(api.GetDropoffFormAttr(), qc.DROPOFF_FORM_EXACT))
        if form not in qc.DROPOFF_FORMS:
            ctx.problems.add(prim.GetPath(), api.GetDropoffFormAttr().GetName(),
                             f"{form!r} (expected one of {', '.join(qc.DROPOFF_FORMS)})")
            form = qc.DROPOFF_FORM_EXACT
        spec.dropoff_form = form
        ref_attr = api.GetDropoffReferenceAttr()
        if ref_attr and ref_attr.HasAuthoredValue():
            ref = np.asarray(ctx.value(ref_attr, (np.nan,) * 3), np.float64)
            if not np.all(np.isfinite(ref)):
                ctx.problems.add(prim.GetPath(), ref_attr.GetName(),
                                 f"{ref.tolist()} (expected a finite world point)")
            else:
                spec.dropoff_reference = ref
        if kind.casts_shadows:
            _read_index(ctx, prim, api, spec)
        read_kind(ctx, prim, api, spec, m)
        lights.append(spec)
    indexed = indexed_lights(lights)
    seen: dict[int, str] = {}
    for l in indexed:
        if l.index in seen:
            ctx.problems.add(l.path, qc.Tokens.qcLightIndex,
                             f"{l.index} is also <{seen[l.index]}>'s (expected unique indices)")
        seen.setdefault(l.index, l.path)
    expected = list(range(len(seen)))
    if sorted(seen) != expected and indexed:
        missing = sorted(set(range(max(seen) + 1)) - set(seen))
        first = next(l for l in indexed if l.index > len(seen) - 1 or l.index < 0) if missing else indexed[0]
        ctx.problems.add(first.path, qc.Tokens.qcLightIndex,
                         f"indices {sorted(seen)} have a gap at {missing} (expected 0…{len(seen) - 1})")
    domes = [l for l in lights if l.kind is LightKind.DOME]
    for extra in domes[1:]:
        ctx.problems.add(extra.path, None, f"a second DomeLight with QcLightAPI (expected one; "
                                           f"<{domes[0].path}> is the hemispherical light)")
    return lights


def _read_index(ctx: ReadContext, prim, api, spec: LightSpec) -> None:
    index_attr = api.GetIndexAttr()
    if not index_attr or not index_attr.HasAuthoredValue():
        ctx.problems.add(prim.GetPath(), qc.Tokens.qcLightIndex,
                         "not authored (expected the light's index L_i, 0…n−1)")
        return
    value = ctx.value(index_attr, None)
    spec.index = int(value) if value is not None else -1
    if value is not None and not 0 <= spec.index < MAX_INDEXED_LIGHTS:
        ctx.problems.add(prim.GetPath(), qc.Tokens.qcLightIndex,
                         f"{value} (expected 0…{MAX_INDEXED_LIGHTS - 1}: at most {MAX_INDEXED_LIGHTS} "
                         "lights cast distinct shadows, a shadow model holds 2^n colours)")
        spec.index = -1
