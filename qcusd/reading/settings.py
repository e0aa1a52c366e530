"""Render settings (QcRenderSettingsAPI on a UsdRender.Settings prim): sample counts, AO radius,
seed, spp, mirror lights and bounce light; the defaults when no prim has the API. And the
UsdRender.Product that names the outputs (:func:`read_product`), with the targets of
``products`` and ``orderedVars`` that are of the wrong kind (:func:`product_problems`)."""

from __future__ import annotations

from .. import schema as qc
from ..values import RenderProduct, RenderSettings
from .context import ReadContext

from pxr import Usd, UsdRender  # noqa: E402  (after qcusd registers schemas)


def read_settings(ctx: ReadContext, prims) -> RenderSettings:
    """The first prim with QcRenderSettingsAPI as RenderSettings (their domains are checked with
    every other value, by :mod:`qcusd.reading.validation`)."""
    for prim in prims:
        api = qc.RenderSettingsAPI(prim)
        if api:
            values = dict(
                shadow_samples=int(ctx.value(api.GetShadowSamplesAttr(), 256)),
                ao_samples=int(ctx.value(api.GetAoSamplesAttr(), 64)),
                ao_radius=float(ctx.value(api.GetAoRadiusAttr(), 0.0)),
                seed=int(ctx.value(api.GetSeedAttr(), 0)),
                spp=int(ctx.value(api.GetSppAttr(), 4)),
                mirror_lights=bool(ctx.value(api.GetMirrorLightsAttr(), False)),
                bounce=bool(ctx.value(api.GetBounceAttr(), True)),
                adaptive=bool(ctx.value(api.GetAdaptiveAttr(), True)),
            )
            # the sample counts' domains (qcusd.domains) were checked with every other value
            return RenderSettings(**values)
    return RenderSettings()


def read_product(stage: Usd.Stage) -> RenderProduct | None:
    """The first product of the QcRenderSettingsAPI settings, else of any UsdRender.Settings."""
    settings = [p for p in stage.Traverse() if p.IsA(UsdRender.Settings)]
    settings.sort(key=lambda p: not bool(qc.RenderSettingsAPI(p)))
    for prim in settings:
        for target in UsdRender.Settings(prim).GetProductsRel().GetForwardedTargets():
            product = UsdRender.Product(stage.GetPrimAtPath(target))
            if product:
                name = product.GetProductNameAttr().Get()
                sources = []
                for var_path in product.GetOrderedVarsRel().GetForwardedTargets():
                    var = UsdRender.Var(stage.GetPrimAtPath(var_path))
                    source = var.GetSourceNameAttr().Get() if var else None
                    if source:
                        sources.append(str(source))
                return RenderProduct(str(product.GetPath()), str(name) if name else None, tuple(sources))
    return None


def product_problems(stage: Usd.Stage) -> list[str]:
    """Every RenderSettings' ``products`` target that is no UsdRender.Product, and every
    Product's ``orderedVars`` target that is no UsdRender.Var (a missing prim, or another kind):
    the render would otherwise ignore what the shot asks for."""
    out = []
    for prim in stage.Traverse():
        if prim.IsA(UsdRender.Settings):
            rel, want, kind_name = UsdRender.Settings(prim).GetProductsRel(), UsdRender.Product, "UsdRender.Product"
        elif prim.IsA(UsdRender.Product):
            rel, want, kind_name = UsdRender.Product(prim).GetOrderedVarsRel(), UsdRender.Var, "UsdRender.Var"
        else:
            continue
        for target in rel.GetForwardedTargets():
            tp = stage.GetPrimAtPath(target)
            if not tp or not tp.IsA(want):
                kind = "does not exist" if not tp else f"is a {tp.GetTypeName() or 'typeless prim'}"
                out.append(f"<{prim.GetPath()}>.{rel.GetName()}: target <{target}> {kind} (expected a {kind_name})")
    return out
