"""Render settings (QcRenderSettingsAPI on a UsdRender.Settings prim): sample counts, AO radius,
seed, spp, mirror lights and bounce light; the defaults when no prim has the API."""

from __future__ import annotations

from .. import schema as qc
from ..values import RenderSettings
from .context import ReadContext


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
            )
            # the sample counts' domains (qcusd.domains) were checked with every other value
            return RenderSettings(**values)
    return RenderSettings()
