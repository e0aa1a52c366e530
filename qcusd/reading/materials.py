"""Barycentric materials (QcBarycentricMaterialAPI, Ch. 9): the model and its control colours,
tint, illumination and ambient ranges (cos θ0 ≤ cos θ1), illumination form, bounce gain and
shadow model."""

from __future__ import annotations

import math

import numpy as np

from .. import schema as qc
from ..values import MaterialSpec
from .animation import note_animated
from .context import ReadContext


def read_material(ctx: ReadContext, prim, sm_index) -> MaterialSpec:
    """A material prim with QcBarycentricMaterialAPI as a MaterialSpec (``sm_index``: shadow-model
    prim → index)."""
    note_animated(ctx, prim, "material")
    api = qc.BarycentricMaterialAPI(prim)
    spec = MaterialSpec(str(prim.GetPath()))
    spec.model = str(ctx.value(api.GetModelAttr(), qc.MODEL_DIFFUSE))
    if spec.model not in qc.MODELS:
        ctx.problems.add(prim.GetPath(), api.GetModelAttr().GetName(),
                         f"{spec.model!r} (expected one of {', '.join(qc.MODELS)})")
    for key in ("c00", "c01", "c10", "c11"):
        attr = getattr(api, f"Get{key.capitalize()}Attr")()
        value = ctx.authored(attr)
        if value is None and attr and attr.GetPath() in ctx.bad_attrs:
            continue  # reported: of the wrong type or outside its domain
        if value is None:
            if spec.model == qc.MODEL_DIFFUSE:
                ctx.problems.add(prim.GetPath(), attr.GetName(),
                                 "not authored (expected a control colour for the diffuse model)")
            continue
        setattr(spec, key, np.asarray(value, dtype=np.float32))
    spec.tint = np.asarray(ctx.value(api.GetTintAttr(), (1, 1, 1)), dtype=np.float32)
    lo, hi = ctx.value(api.GetIlluminationRangeAttr(), (-1.0, 1.0))
    if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
        ctx.problems.add(prim.GetPath(), api.GetIlluminationRangeAttr().GetName(),
                         f"({lo}, {hi}) (expected cos θ0 ≤ cos θ1)")
    spec.illumination_range = (float(lo), float(hi))
    lo, hi = ctx.value(api.GetAmbientRangeAttr(), (-1.0, 1.0))
    if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
        ctx.problems.add(prim.GetPath(), api.GetAmbientRangeAttr().GetName(),
                         f"({lo}, {hi}) (expected cos θ0 ≤ cos θ1)")
    spec.ambient_range = (float(lo), float(hi))
    spec.illumination_form = str(ctx.value(api.GetIlluminationFormAttr(), qc.ILLUMINATION_FORM_SEGMENT))
    if spec.illumination_form not in qc.ILLUMINATION_FORMS:
        ctx.problems.add(prim.GetPath(), api.GetIlluminationFormAttr().GetName(),
                         f"{spec.illumination_form!r} (expected one of {', '.join(qc.ILLUMINATION_FORMS)})")
    spec.bounce_gain = float(ctx.value(api.GetBounceGainAttr(), 1.0))
    rel = api.GetShadowModelRel()
    targets = ctx.targets(rel, prim, expect="a QcShadowModel")
    for t in targets:
        if str(t.GetPath()) in sm_index:
            spec.shadow_model = sm_index[str(t.GetPath())]
        else:
            ctx.problems.add(prim.GetPath(), rel.GetName(),
                             f"target <{t.GetPath()}> is not a QcShadowModel (expected one)")
    if spec.model == qc.MODEL_SHADOW_MODEL and spec.shadow_model < 0:
        ctx.problems.add(prim.GetPath(), rel.GetName(),
                         "no target (expected a QcShadowModel for qc:model = shadowModel)")
    return spec
