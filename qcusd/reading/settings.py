"""Render settings (QcRenderSettingsAPI on a UsdRender.Settings prim): sample counts, AO radius,
seed, spp, mirror lights and bounce light; the defaults when no prim has the API. And the
UsdRender.Products that name the outputs (:func:`read_products`: every product of the settings
qcusd renders with, their RenderVars, time-sampled productNames), with the targets of
``products`` and ``orderedVars`` that are of the wrong kind and what of those settings qcusd
cannot honour (:func:`product_problems`)."""

from __future__ import annotations

from .. import schema as qc
from ..colour import parse_display_view, working_space
from ..exceptions import ColourSpaceError
from ..values import RenderProduct, RenderSettings, RenderVarSpec
from .context import ReadContext

from pxr import Gf, Usd, UsdRender  # noqa: E402  (after qcusd registers schemas)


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
                working_space=_colour_setting(ctx, prim, api.GetWorkingColorSpaceAttr(), working_space),
                preview_view=_colour_setting(ctx, prim, api.GetPreviewViewAttr(), parse_display_view),
                adaptive=bool(ctx.value(api.GetAdaptiveAttr(), True)),
            )
            # the sample counts' domains (qcusd.domains) were checked with every other value
            return RenderSettings(**values)
    return RenderSettings()


def _colour_setting(ctx: ReadContext, prim, attr, check) -> str | None:
    """An OCIO name setting (unset or empty: None), checked against the config by ``check``; a
    problem naming the attribute when the config has no such space or view."""
    value = ctx.value(attr, None)
    if value is None or not str(value):
        return None
    try:
        check(str(value))
    except ColourSpaceError as exc:
        ctx.problems.add(prim.GetPath(), attr.GetName(), str(exc))
        return None
    return str(value)


#: what qcusd writes, for the UsdRender attributes it checks
SUPPORTED_PRODUCT_TYPES = ("raster",)
SUPPORTED_SOURCE_TYPES = ("raw",)  # a qcusd layer or channel name (qcusd.exr_channels)
#: floating-point dataTypes (the channel precision itself follows the AOV table)
FLOAT_DATA_TYPES = ("float", "half", "double", "float2", "float3", "float4", "half2", "half3", "half4",
                    "double2", "double3", "double4", "color3f", "color3h", "color3d", "color4f", "color4h",
                    "color4d", "point3f", "point3h", "point3d", "vector3f", "vector3h", "vector3d", "normal3f",
                    "normal3h", "normal3d", "texCoord2f", "texCoord3f")
AOV_NAME = "driver:parameters:aov:name"
#: the value types qcusd accepts for the UsdRender attributes it reads (their schema's, and
#: string/token where DCCs write either)
_TYPES = {"productName": ("token", "string"), "productType": ("token",), "resolution": ("int2",),
          "pixelAspectRatio": ("float",), "dataWindowNDC": ("float4",), "sourceName": ("string", "token"),
          "sourceType": ("token",), "dataType": ("token",), AOV_NAME: ("string", "token")}
_PYTHON = {"token": str, "string": str, "float": float, "int2": Gf.Vec2i, "float4": Gf.Vec4f}


def _get(attr, problems: list[str] | None = None, time=None):
    """``attr``'s value (at ``time``, default its default), or None when it is authored with
    another value type than :data:`_TYPES` allows (a message appended to ``problems``): a shot
    is untrusted, and a ``string resolution`` must not reach int(). (USD reports the schema's
    type for such an attribute, so the value's own type is what is checked.)"""
    if not attr:
        return None
    value = attr.Get() if time is None else attr.Get(time)
    allowed = _TYPES[attr.GetName()]
    if value is None or isinstance(value, tuple(_PYTHON[t] for t in allowed)):
        return value
    if problems is not None:
        stack = attr.GetPropertyStack()
        authored = str(stack[0].typeName) if stack else type(value).__name__
        at = "" if time is None else f" (at time {time:g})"
        problems.append(f"<{attr.GetPrim().GetPath()}>.{attr.GetName()}: authored as {authored}{at} "
                        f"(expected {' or '.join(allowed)})")
    return None


def _settings_prims(stage: Usd.Stage) -> list[Usd.Prim]:
    """Every UsdRender.Settings, those with QcRenderSettingsAPI first."""
    settings = [p for p in stage.Traverse() if p.IsA(UsdRender.Settings)]
    settings.sort(key=lambda p: not bool(qc.RenderSettingsAPI(p)))
    return settings


def _used_settings(stage: Usd.Stage) -> tuple[Usd.Prim | None, list[UsdRender.Product]]:
    """The settings qcusd renders with (the first with a product, QcRenderSettingsAPI first;
    else the first settings at all) and its products, in ``products`` order."""
    prims = _settings_prims(stage)
    for prim in prims:
        products = [UsdRender.Product(stage.GetPrimAtPath(t))
                    for t in UsdRender.Settings(prim).GetProductsRel().GetForwardedTargets()]
        products = [p for p in products if p]
        if products:
            return prim, products
    return (prims[0] if prims else None), []


def _vars(stage: Usd.Stage, product: UsdRender.Product) -> list[UsdRender.Var]:
    out = []
    for var_path in product.GetOrderedVarsRel().GetForwardedTargets():
        var = UsdRender.Var(stage.GetPrimAtPath(var_path))
        if var:
            out.append(var)
    return out


def _var_spec(var: UsdRender.Var) -> RenderVarSpec | None:
    source = _get(var.GetSourceNameAttr())
    if not source:
        return None
    aov = var.GetPrim().GetAttribute(AOV_NAME)
    value = _get(aov) if aov and aov.HasAuthoredValue() else None
    explicit = isinstance(value, str) and bool(value)
    return RenderVarSpec(str(var.GetPath()), str(source), str(value) if explicit else var.GetPrim().GetName(),
                         explicit)


def _product(stage: Usd.Stage, settings: Usd.Prim, product: UsdRender.Product) -> RenderProduct:
    attr = product.GetProductNameAttr()
    name = _get(attr)
    samples = tuple((float(t), str(_get(attr, time=t) or "")) for t in attr.GetTimeSamples())
    specs = tuple(v for v in (_var_spec(var) for var in _vars(stage, product)) if v is not None)
    resolution = None
    for res in (product.GetResolutionAttr(), UsdRender.Settings(settings).GetResolutionAttr()):
        if res.HasAuthoredValue():
            value = _get(res)
            resolution = (int(value[0]), int(value[1])) if value is not None else None
            break
    return RenderProduct(str(product.GetPath()), str(name) if name else None, tuple(v.source for v in specs),
                         samples, specs, resolution)


def read_products(stage: Usd.Stage) -> list[RenderProduct]:
    """Every product of the settings qcusd renders with (QcRenderSettingsAPI first), in order."""
    settings, products = _used_settings(stage)
    return [_product(stage, settings, p) for p in products]


def read_product(stage: Usd.Stage) -> RenderProduct | None:
    """The first product of the QcRenderSettingsAPI settings, else of any UsdRender.Settings."""
    products = read_products(stage)
    return products[0] if products else None


def settings_camera_rel(stage: Usd.Stage):
    """The ``camera`` relationship of the settings qcusd renders with (None without settings):
    the plate camera when ``QcPlate.qc:camera`` is unset (qcusd.reading.camera)."""
    settings, _ = _used_settings(stage)
    return UsdRender.Settings(settings).GetCameraRel() if settings is not None else None


def _plate_camera(stage: Usd.Stage) -> tuple[str, str | None] | None:
    """(where, target) of the camera qcusd renders through: the first QcPlate's ``qc:camera``,
    else the settings' ``camera`` (target None when neither is set); None without a plate."""
    for prim in stage.Traverse():
        plate = qc.Plate(prim)
        if plate:
            rel = plate.GetCameraRel()
            targets = rel.GetForwardedTargets()
            if targets:
                return f"<{prim.GetPath()}>.{rel.GetName()}", str(targets[0])
            settings = settings_camera_rel(stage)
            cams = settings.GetForwardedTargets() if settings is not None else []
            if cams:
                return f"<{settings.GetPrim().GetPath()}>.camera (QcPlate.qc:camera is unset)", str(cams[0])
            return f"<{prim.GetPath()}>.{rel.GetName()}", None
    return None


def settings_problems(stage: Usd.Stage) -> list[str]:
    """What of the settings qcusd renders with it cannot honour, one message each: a productType
    other than raster, a RenderVar's sourceType other than raw or a non-float dataType, a
    pixelAspectRatio other than 1 or a dataWindowNDC other than the whole frame, and a camera
    (of the settings or a product) other than the one qcusd renders through (the plate's
    ``qc:camera``, else the settings' ``camera``, which is then honoured). (A resolution other
    than the plate's needs the plate's size: qcusd.batch.naming checks it.)"""
    settings, products = _used_settings(stage)
    if settings is None:
        return []
    out = []
    plate_cam = _plate_camera(stage)
    for base in [UsdRender.Settings(settings)] + products:
        where = f"<{base.GetPath()}>"
        _get(base.GetResolutionAttr(), out)  # its value: qcusd.batch.naming, against the plate's size
        par = _get(base.GetPixelAspectRatioAttr(), out)
        if par is not None and par != 1.0:
            out.append(f"{where}.pixelAspectRatio: {par:g} (expected 1: qcusd renders the plate's square pixels)")
        ndc = _get(base.GetDataWindowNDCAttr(), out)
        if ndc is not None and tuple(ndc) != (0.0, 0.0, 1.0, 1.0):
            out.append(f"{where}.dataWindowNDC: {tuple(ndc)} (expected (0, 0, 1, 1): qcusd renders the whole "
                       "plate; crop the EXR afterwards)")
        cams = base.GetCameraRel().GetForwardedTargets()
        if cams and plate_cam is not None and str(cams[0]) != plate_cam[1]:
            plate_where, target = plate_cam
            has = f"<{target}>" if target else "unset (the book's orthographic camera)"
            out.append(f"{where}.camera: <{cams[0]}> is not the plate camera ({plate_where} is {has}; expected "
                       "the same camera: qcusd renders through the plate's, or leave one of them unset)")
    for product in products:
        name = product.GetProductNameAttr()
        for t in [None] + list(name.GetTimeSamples()):
            _get(name, out, t)
        ptype = _get(product.GetProductTypeAttr(), out)
        if ptype is not None and ptype not in SUPPORTED_PRODUCT_TYPES:
            out.append(f"<{product.GetPath()}>.productType: {str(ptype)!r} (expected one of "
                       f"{', '.join(SUPPORTED_PRODUCT_TYPES)}: qcusd writes scanline EXRs)")
        for var in _vars(stage, product):
            _get(var.GetSourceNameAttr(), out)
            aov = var.GetPrim().GetAttribute(AOV_NAME)
            if aov:
                _get(aov, out)
            stype = _get(var.GetSourceTypeAttr(), out)
            if stype is not None and stype not in SUPPORTED_SOURCE_TYPES:
                out.append(f"<{var.GetPath()}>.sourceType: {str(stype)!r} (expected one of "
                           f"{', '.join(SUPPORTED_SOURCE_TYPES)}: the sourceName is a qcusd layer or channel)")
            dtype = _get(var.GetDataTypeAttr(), out)
            if dtype is not None and str(dtype) not in FLOAT_DATA_TYPES:
                out.append(f"<{var.GetPath()}>.dataType: {str(dtype)!r} (expected a floating-point type such as "
                           "float, half, color3f, color4f: qcusd writes half and float channels)")
    return out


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
    return out + settings_problems(stage)
