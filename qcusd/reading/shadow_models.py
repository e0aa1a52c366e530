"""Shadow models (QcShadowModel, Ch. 12): the lights they combine, their 2^n colours (finite,
the all-lit one > 0), the ambient (contact) colour and the region they hold in."""

from __future__ import annotations

import numpy as np

from .. import schema as qc
from ..values import LightSpec, ShadowModelSpec
from .animation import note_animated
from .context import ReadContext


def read_shadow_model(ctx: ReadContext, prim, lights: list[LightSpec]) -> ShadowModelSpec:
    """One QcShadowModel prim as a ShadowModelSpec; its light indices from ``lights``."""
    note_animated(ctx, prim, "shadow model")
    sch = qc.ShadowModel(prim)
    by_path = {l.path: l for l in lights}
    indices = []
    rel = sch.GetLightsRel()
    for target in ctx.targets(rel, prim, expect="a light with QcLightAPI"):
        light = by_path.get(str(target.GetPath()))
        if light is None or not light.kind.casts_shadows:
            ctx.problems.add(prim.GetPath(), rel.GetName(),
                             f"target <{target.GetPath()}> is not a DistantLight/SphereLight with "
                             "QcLightAPI (expected the lights L0…Ln−1; the DomeLight never belongs here)")
            continue
        indices.append(light.index)
    colors_attr = sch.GetColorsAttr()
    colors = np.asarray(ctx.value(colors_attr, []), dtype=np.float32).reshape(-1, 3)
    n = len(indices)
    if len(colors) != 2 ** n:
        ctx.problems.add(prim.GetPath(), colors_attr.GetName(),
                         f"has {len(colors)} colours for {n} light{'s' if n != 1 else ''} "
                         f"(expected 2^{n} = {2 ** n}, index Σ L_i·2^i)")
    elif not np.all(np.isfinite(colors)):
        ctx.problems.add(prim.GetPath(), colors_attr.GetName(), "has NaN/inf (expected finite colours)")
    elif np.any(colors[-1] <= 0):
        ctx.problems.add(prim.GetPath(), colors_attr.GetName(),
                         f"the all-lit colour {tuple(np.round(colors[-1], 4))} has a channel ≤ 0 "
                         "(expected > 0: F′ = S(C_1…1)⁻¹F divides by it, Ch. 12)")
    ambient_attr = sch.GetAmbientColorAttr()
    ambient_value = ctx.authored(ambient_attr)
    ambient = np.asarray(ambient_value, dtype=np.float32) if ambient_value is not None else None
    region = ctx.image(sch.GetRegionAttr(), prim, what="region mask")
    kernel_attr = sch.GetKernelAttr()
    if kernel_attr and kernel_attr.HasAuthoredValue() and kernel_attr.GetPath() not in ctx.bad_attrs:
        k = kernel_attr.Get(ctx.tc)
        if (k is None or int(k) < 1 or int(k) % 2 == 0) and ctx.time == ctx.frames[0]:
            # sampling metadata only (rendering does not use it): qcusd sample refuses it
            ctx.problems.note(f"<{prim.GetPath()}>.{kernel_attr.GetName()} = {k}: not an odd size ≥ 1 "
                              "(qcusd sample needs --kernel to resample this model)")
    if ambient is None:
        ctx.problems.note(f"<{prim.GetPath()}>: no {qc.Tokens.qcAmbientColor}; the ambient pyramid uses the fully "
                          "shadowed colour F(0…0) instead of a contact colour (Ch. 12.5)")
    return ShadowModelSpec(str(prim.GetPath()), indices, colors, ambient, region)


def note_unused_lights(ctx: ReadContext, lights: list[LightSpec], shadow_models: list[ShadowModelSpec]) -> None:
    """A note for each shadow-casting light no model lists: its new shadows would change nothing."""
    used = {i for m in shadow_models for i in m.light_indices}
    for light in lights:
        if light.indexed and light.index not in used and ctx.time == ctx.frames[0]:
            ctx.problems.note(f"<{light.path}>: in no QcShadowModel's qc:lights, so its new shadows change "
                              "nothing (add it to a model's qc:lights and sample its 2^n colours: qcusd sample)")
