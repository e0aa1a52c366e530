"""The qcusd USD schema against DESIGN.md's table, and the typed layer qcusd.schema."""

from __future__ import annotations

import re

import pytest
from hypothesis import given, settings, HealthCheck
from hypothesis import strategies as st

import qcusd  # noqa: F401  (registers the schemas before any stage exists)
from qcusd import schema as qc
from qcusd.exceptions import SchemaError
from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, UsdRender, UsdShade, Vt

# --- the contract, written out independently of schema.usda (DESIGN.md's table) --------
# name: (type, fallback or None, allowedTokens or None); "rel" for relationships.
REL = "rel"
EXPECTED = {
    "QcPlate": {
        "qc:file": ("asset", None, None),
        "qc:causticFreeFile": ("asset", None, None),
        "qc:camera": (REL, None, None),
        "qc:causticLight": (REL, None, None),
        "qc:colorSpace": ("token", "encoded", ["encoded", "linear"]),
    },
    "QcMock3D": {
        "qc:mapType": ("token", "depth", ["depth", "normal"]),
        "qc:map": ("asset", None, None),
        "qc:mask": ("asset", None, None),
        "qc:depthScale": ("float", 1.0, None),
        "qc:depthOffset": ("float", 0.0, None),
        "qc:perspectiveDepth": ("bool", False, None),
        "qc:thicknessInBlue": ("bool", False, None),
        "qc:normalPositions": ("token", "plane", ["plane", "poisson", "lightPath"]),
    },
    "QcProxyAPI": {
        "qc:proxy:mask": ("asset", None, None),
        "qc:proxy:maskPolygon": ("float2[]", None, None),
        "qc:proxy:layer": ("int", 0, None),
        "qc:proxy:receives": ("token[]", ["shadow", "ambient"],
                              ["shadow", "ambient", "reflection", "refraction"]),
        "qc:proxy:ior": ("float", 1.5, None),
        "qc:proxy:glass": ("token", None, ["solid", "shell"]),
        "qc:proxy:thickness": ("float", 1.0, None),
        "qc:proxy:reflectance": ("float", 1.0, None),
        "qc:proxy:roughness": ("float", 0.0, None),
        "qc:proxy:translucencyMask": ("asset", None, None),
        "qc:proxy:holdout": ("bool", True, None),
        "qc:proxy:shadowModel": (REL, None, None),
    },
    "QcLightAPI": {
        "qc:light:index": ("int", None, None),
        "qc:light:shadowMask": ("asset", None, None),
        "qc:light:correspondences": ("float2[]", None, None),
        "qc:light:focal": ("float", None, None),
        "qc:light:groundNormal": ("vector3f", Gf.Vec3f(0, 1, 0), None),
        "qc:light:dropoff": ("bool", False, None),
        "qc:light:dropoffReference": ("point3f", None, None),
        "qc:light:dropoffForm": ("token", "exact", ["exact", "ldr"]),
    },
    "QcShadowModel": {
        "qc:lights": (REL, None, None),
        "qc:colors": ("color3f[]", None, None),
        "qc:pixels": ("int2[]", None, None),
        "qc:kernel": ("int", 5, None),
        "qc:ambientColor": ("color3f", None, None),
        "qc:ambientPixel": ("int2", None, None),
        "qc:region": ("asset", None, None),
    },
    "QcBarycentricMaterialAPI": {
        "qc:model": ("token", "diffuse", ["diffuse", "shadowModel"]),
        "qc:c00": ("color3f", None, None),
        "qc:c01": ("color3f", None, None),
        "qc:c10": ("color3f", None, None),
        "qc:c11": ("color3f", None, None),
        "qc:shadowModel": (REL, None, None),
        "qc:tint": ("color3f", Gf.Vec3f(1, 1, 1), None),
        "qc:illuminationRange": ("float2", Gf.Vec2f(-1, 1), None),
        "qc:ambientRange": ("float2", Gf.Vec2f(-1, 1), None),
        "qc:illuminationForm": ("token", "segment", ["segment", "ray"]),
        "qc:bounceGain": ("float", 1.0, None),
    },
    "QcInsertAPI": {
        "qc:castsShadows": ("bool", True, None),
        "qc:reflected": ("bool", True, None),
        "qc:refracted": ("bool", True, None),
    },
    "QcRenderSettingsAPI": {
        "qc:render:shadowSamples": ("int", 256, None),
        "qc:render:aoSamples": ("int", 64, None),
        "qc:render:aoRadius": ("float", None, None),
        "qc:render:seed": ("int", 0, None),
        "qc:render:spp": ("int", 4, None),
        "qc:render:mirrorLights": ("bool", False, None),
        "qc:render:bounce": ("bool", True, None),
        "qc:render:adaptive": ("bool", True, None),
    },
}
CONCRETE = {"QcPlate": "Typed", "QcMock3D": "Imageable", "QcShadowModel": "Typed"}
API = ["QcProxyAPI", "QcLightAPI", "QcBarycentricMaterialAPI", "QcInsertAPI",
       "QcRenderSettingsAPI"]
CLASS_OF = {
    "QcPlate": qc.Plate, "QcMock3D": qc.Mock3D, "QcShadowModel": qc.ShadowModel,
    "QcProxyAPI": qc.ProxyAPI, "QcLightAPI": qc.LightAPI,
    "QcBarycentricMaterialAPI": qc.BarycentricMaterialAPI, "QcInsertAPI": qc.InsertAPI,
    "QcRenderSettingsAPI": qc.RenderSettingsAPI,
}
# The public accessor names (usdGenSchema naming from apiName customData).
EXPECTED_METHODS = {
    "QcPlate": ["GetFileAttr", "GetCausticFreeFileAttr", "GetCameraRel", "GetCausticLightRel",
                "GetColorSpaceAttr"],
    "QcMock3D": ["GetMapTypeAttr", "GetMapAttr", "GetMaskAttr", "GetDepthScaleAttr",
                 "GetDepthOffsetAttr", "GetPerspectiveDepthAttr", "GetThicknessInBlueAttr",
                 "GetNormalPositionsAttr"],
    "QcProxyAPI": ["GetMaskAttr", "GetMaskPolygonAttr", "GetLayerAttr", "GetReceivesAttr",
                   "GetIorAttr", "GetThicknessAttr", "GetReflectanceAttr", "GetRoughnessAttr",
                   "GetTranslucencyMaskAttr", "GetHoldoutAttr", "GetShadowModelRel", "GetGlassAttr"],
    "QcLightAPI": ["GetIndexAttr", "GetShadowMaskAttr", "GetCorrespondencesAttr",
                   "GetFocalAttr", "GetGroundNormalAttr", "GetDropoffAttr", "GetDropoffReferenceAttr",
                   "GetDropoffFormAttr"],
    "QcShadowModel": ["GetLightsRel", "GetColorsAttr", "GetPixelsAttr", "GetKernelAttr",
                      "GetAmbientColorAttr", "GetAmbientPixelAttr", "GetRegionAttr"],
    "QcBarycentricMaterialAPI": ["GetModelAttr", "GetC00Attr", "GetC01Attr", "GetC10Attr",
                                 "GetC11Attr", "GetShadowModelRel", "GetTintAttr",
                                 "GetIlluminationRangeAttr", "GetAmbientRangeAttr",
                                 "GetIlluminationFormAttr", "GetBounceGainAttr"],
    "QcInsertAPI": ["GetCastsShadowsAttr", "GetReflectedAttr", "GetRefractedAttr"],
    "QcRenderSettingsAPI": ["GetShadowSamplesAttr", "GetAoSamplesAttr", "GetAoRadiusAttr",
                            "GetSeedAttr", "GetSppAttr", "GetMirrorLightsAttr", "GetBounceAttr",
                            "GetAdaptiveAttr"],
}
ALL_TYPES = list(EXPECTED)


def _definition(type_name: str) -> Usd.PrimDefinition:
    registry = Usd.SchemaRegistry()
    if type_name in CONCRETE:
        return registry.FindConcretePrimDefinition(type_name)
    return registry.FindAppliedAPIPrimDefinition(type_name)


def _same(a, b) -> bool:
    if isinstance(a, (Vt.TokenArray,)):
        a = list(a)
    if isinstance(b, (Vt.TokenArray,)):
        b = list(b)
    return a == b


# --- registry ---------------------------------------------------------------------------

@pytest.mark.parametrize("type_name", ALL_TYPES)
def test_registry_finds_schema(type_name):
    assert _definition(type_name) is not None
    kind = Usd.SchemaRegistry.GetSchemaKind(type_name)
    if type_name in CONCRETE:
        assert kind == Usd.SchemaKind.ConcreteTyped
        assert Usd.SchemaRegistry.IsConcrete(type_name)
        assert Usd.SchemaRegistry().FindAppliedAPIPrimDefinition(type_name) is None
    else:
        assert kind == Usd.SchemaKind.SingleApplyAPI
        assert Usd.SchemaRegistry.IsAppliedAPISchema(type_name)
        assert not Usd.SchemaRegistry.IsMultipleApplyAPISchema(type_name)


@pytest.mark.parametrize("type_name, base", sorted(CONCRETE.items()))
def test_concrete_inheritance(type_name, base):
    stage = Usd.Stage.CreateInMemory()
    prim = stage.DefinePrim("/p", type_name)
    assert prim.IsA(type_name) and prim.IsA(base)
    if base == "Imageable":
        assert UsdGeom.Imageable(prim)
        assert prim.GetAttribute("visibility").Get() == UsdGeom.Tokens.inherited


@pytest.mark.parametrize("type_name", ALL_TYPES)
def test_properties_types_fallbacks_tokens(type_name):
    definition = _definition(type_name)
    qc_names = {n for n in definition.GetPropertyNames() if n.startswith("qc:")}
    assert qc_names == set(EXPECTED[type_name]), "schema drifted from DESIGN.md's table"
    for name, (type_str, fallback, tokens) in EXPECTED[type_name].items():
        if type_str == REL:
            assert definition.GetRelationshipDefinition(name), name
            continue
        attr = definition.GetAttributeDefinition(name)
        assert attr, name
        assert str(attr.GetTypeName()) == type_str, name
        assert attr.GetVariability() == Sdf.VariabilityVarying, name
        assert _same(attr.GetFallbackValue(), fallback), (name, attr.GetFallbackValue())
        allowed = attr.GetMetadata("allowedTokens")
        assert (list(allowed) if allowed else None) == tokens, name


def test_property_names_unique_and_known():
    every = [n for t in ALL_TYPES for n in EXPECTED[t]]
    assert len(every) == len(set(every))
    assert qc.known_qc_attribute_names() == set(every)


@pytest.mark.parametrize("type_name", ALL_TYPES)
def test_registry_docs_non_empty(type_name):
    definition = _definition(type_name)
    assert definition.GetDocumentation().strip(), type_name
    for name in EXPECTED[type_name]:
        doc = definition.GetPropertyDocumentation(name)
        assert doc.strip() and len(doc) > 20, name


def test_source_docs_name_chapters_and_api_names():
    from qcusd.plugin import schemas_dir

    layer = Sdf.Layer.FindOrOpen(f"{schemas_dir()}/schema.usda")
    assert layer is not None
    chapter = re.compile(r"\bCh\. \d+")
    for type_name in ALL_TYPES:
        spec = layer.GetPrimAtPath(f"/{type_name}")
        assert spec, type_name
        assert chapter.search(spec.documentation), type_name
        assert spec.customData["className"] == type_name[2:]
        for name in EXPECTED[type_name]:
            prop = spec.properties[name]
            assert chapter.search(prop.documentation), name
            assert prop.customData.get("apiName"), name


# --- applying the API schemas -----------------------------------------------------------

def _stage_with(type_names):
    stage = Usd.Stage.CreateInMemory()
    return stage, [stage.DefinePrim(f"/p{i}", t) for i, t in enumerate(type_names)]


PROXY_OK = ["QcMock3D", "Plane", "Cube", "Sphere", "Cylinder", "Cylinder_1", "Cone", "Mesh"]
LIGHT_OK = ["DistantLight", "SphereLight", "DomeLight", "DomeLight_1"]
ALLOWED = {
    "QcProxyAPI": PROXY_OK,
    "QcLightAPI": LIGHT_OK,
    "QcBarycentricMaterialAPI": ["Material"],
    "QcRenderSettingsAPI": ["RenderSettings"],
    "QcInsertAPI": ["Xform", "Mesh", "Scope", "", "Material"],
}
REFUSED = {
    # a Capsule has no proxy geometry (qcusd.proxy): the schema refuses what the reader would
    "QcProxyAPI": ["Capsule", "DistantLight", "SphereLight", "DomeLight", "Xform", "Scope", "Points",
                   "QcPlate", "Material"],
    "QcLightAPI": ["Mesh", "Plane", "RectLight", "DiskLight", "CylinderLight", "QcMock3D"],
    "QcBarycentricMaterialAPI": ["Shader", "Mesh", "NodeGraph"],
    "QcRenderSettingsAPI": ["RenderProduct", "RenderVar", "Scope"],
}


def test_can_only_apply_to_lists():
    registry = Usd.SchemaRegistry()
    for api, allowed in ALLOWED.items():
        expected = [] if api == "QcInsertAPI" else allowed
        assert list(registry.GetAPISchemaCanOnlyApplyToTypeNames(api)) == expected, api


@pytest.mark.parametrize("api", sorted(ALLOWED))
def test_apply_api_on_allowed_types(api):
    stage, prims = _stage_with(ALLOWED[api])
    for prim in prims:
        result = prim.CanApplyAPI(api)
        assert result, (api, prim.GetTypeName(), result.whyNot)
        assert prim.ApplyAPI(api)
        assert prim.HasAPI(api)
        assert api in prim.GetAppliedSchemas()
        cls = CLASS_OF[api]
        assert cls(prim) and cls.CanApply(prim)


def test_apply_with_schema_modules():
    stage = Usd.Stage.CreateInMemory()
    plane = UsdGeom.Plane.Define(stage, "/plane").GetPrim()
    mock = qc.Mock3D.Define(stage, "/mock").GetPrim()
    lights = [UsdLux.DistantLight.Define(stage, "/sun").GetPrim(),
              UsdLux.SphereLight.Define(stage, "/bulb").GetPrim(),
              UsdLux.DomeLight.Define(stage, "/sky").GetPrim()]
    material = UsdShade.Material.Define(stage, "/mat").GetPrim()
    settings_prim = UsdRender.Settings.Define(stage, "/Render/settings").GetPrim()
    assert plane.ApplyAPI("QcProxyAPI") and mock.ApplyAPI("QcProxyAPI")
    assert all(light.ApplyAPI("QcLightAPI") for light in lights)
    assert material.ApplyAPI("QcBarycentricMaterialAPI")
    assert settings_prim.ApplyAPI("QcRenderSettingsAPI")
    assert plane.GetAttribute("qc:proxy:ior").Get() == pytest.approx(1.5)
    assert lights[2].GetAttribute("qc:light:groundNormal").Get() == Gf.Vec3f(0, 1, 0)
    assert material.GetAttribute("qc:model").Get() == "diffuse"
    assert settings_prim.GetAttribute("qc:render:shadowSamples").Get() == 256


@pytest.mark.parametrize("api", sorted(REFUSED))
def test_can_apply_refuses_other_types_with_reason(api):
    stage, prims = _stage_with(REFUSED[api])
    for prim in prims:
        result = prim.CanApplyAPI(api)
        assert not result, (api, prim.GetTypeName())
        assert api in result.whyNot and "can only be applied" in result.whyNot
        ok, reason = CLASS_OF[api].CanApply(prim)
        assert not ok and reason == result.whyNot
        assert not CLASS_OF[api].CanApply(prim)  # the result is falsy, not a truthy tuple
        with pytest.raises(SchemaError, match=api):
            CLASS_OF[api].Apply(prim)
        assert not prim.HasAPI(api), "a refused Apply must not author apiSchemas"


def test_can_apply_invalid_prim():
    ok, reason = qc.InsertAPI.CanApply(Usd.Prim())
    assert not ok and reason


# --- fallbacks with nothing authored ----------------------------------------------------

def _prim_with_schema(stage, type_name, path="/p"):
    if type_name in CONCRETE:
        return stage.DefinePrim(path, type_name)
    host = {"QcProxyAPI": "Plane", "QcLightAPI": "DistantLight",
            "QcBarycentricMaterialAPI": "Material", "QcRenderSettingsAPI": "RenderSettings",
            "QcInsertAPI": "Xform"}[type_name]
    prim = stage.DefinePrim(path, host)
    assert prim.ApplyAPI(type_name)
    return prim


@pytest.mark.parametrize("type_name", ALL_TYPES)
def test_fallbacks_read_back_unauthored(type_name):
    stage = Usd.Stage.CreateInMemory()
    prim = _prim_with_schema(stage, type_name)
    schema_obj = CLASS_OF[type_name](prim)
    for name, (type_str, fallback, _) in EXPECTED[type_name].items():
        if type_str == REL:
            rel = prim.GetRelationship(name)
            assert rel and rel.GetTargets() == []
            continue
        attr = prim.GetAttribute(name)
        assert attr, name
        assert not attr.HasAuthoredValue()
        assert attr.HasValue() == (fallback is not None), name
        assert _same(attr.Get(), fallback), (name, attr.Get())
        info = qc.property_info(name)
        assert _same(getattr(schema_obj, info.getter)().Get(), fallback)
    # nothing was authored on the layer except the prim (and its apiSchemas)
    assert "qc:" not in stage.GetRootLayer().ExportToString()


def test_named_fallbacks():
    stage = Usd.Stage.CreateInMemory()
    get = lambda t, n: _prim_with_schema(stage, t, f"/{t}").GetAttribute(n).Get()  # noqa: E731
    assert get("QcProxyAPI", "qc:proxy:ior") == pytest.approx(1.5)
    assert list(get("QcProxyAPI", "qc:proxy:receives")) == ["shadow", "ambient"]
    assert get("QcRenderSettingsAPI", "qc:render:shadowSamples") == 256
    assert get("QcPlate", "qc:colorSpace") == "encoded"


def test_token_constants_match_allowed_tokens():
    def allowed(type_name, name):
        return tuple(_definition(type_name).GetAttributeDefinition(name)
                     .GetMetadata("allowedTokens"))

    assert qc.MAP_TYPES == allowed("QcMock3D", "qc:mapType")
    assert qc.NORMAL_POSITIONS == allowed("QcMock3D", "qc:normalPositions")
    assert (qc.MAP_TYPE_DEPTH, qc.MAP_TYPE_NORMAL) == ("depth", "normal")
    assert qc.COLOR_SPACES == allowed("QcPlate", "qc:colorSpace")
    assert (qc.COLOR_SPACE_ENCODED, qc.COLOR_SPACE_LINEAR) == ("encoded", "linear")
    assert qc.RECEIVES == allowed("QcProxyAPI", "qc:proxy:receives")
    assert qc.GLASS_MODELS == allowed("QcProxyAPI", "qc:proxy:glass")
    assert qc.MODELS == allowed("QcBarycentricMaterialAPI", "qc:model")
    assert qc.MODEL_SHADOW_MODEL == "shadowModel"


# --- the Python layer -------------------------------------------------------------------

@pytest.mark.parametrize("type_name", ALL_TYPES)
def test_accessor_names(type_name):
    cls = CLASS_OF[type_name]
    assert cls.GetSchemaTypeName() == type_name
    for getter in EXPECTED_METHODS[type_name]:
        creator = "Create" + getter[3:]
        assert callable(getattr(cls, getter)), getter
        assert callable(getattr(cls, creator)), creator
        assert getattr(cls, getter).__doc__
    generated = {m for m in vars(cls) if re.fullmatch(r"(Get|Create)\w+(Attr|Rel)", m)}
    assert generated == ({m for m in EXPECTED_METHODS[type_name]}
                         | {"Create" + m[3:] for m in EXPECTED_METHODS[type_name]})
    attrs = {n for n, spec in EXPECTED[type_name].items() if spec[0] != REL}
    assert set(cls.GetSchemaAttributeNames(False)) == attrs
    assert attrs <= set(cls.GetSchemaAttributeNames())
    if type_name == "QcMock3D":
        assert {"visibility", "purpose"} <= set(cls.GetSchemaAttributeNames())
    assert {p.name for p in cls.GetPropertyInfos()} == set(EXPECTED[type_name])
    assert cls.GetDocumentation() and cls.__doc__


def test_typed_define_get_bool():
    stage = Usd.Stage.CreateInMemory()
    plate = qc.Plate.Define(stage, "/Plate")
    assert plate and plate.GetPrim().GetTypeName() == "QcPlate"
    assert plate.GetPath() == Sdf.Path("/Plate")
    assert qc.Plate.Get(stage, "/Plate") == plate
    assert qc.Plate(plate) == plate  # from another schema object
    assert not qc.Plate.Get(stage, "/missing")
    assert not qc.Plate()
    assert not qc.Mock3D(plate.GetPrim())  # wrong type
    mock = qc.Mock3D.Define(stage, "/Mock")
    assert mock and UsdGeom.Imageable(mock.GetPrim())
    assert not qc.ProxyAPI(mock.GetPrim())  # not applied yet
    proxy = qc.ProxyAPI.Apply(mock.GetPrim())
    assert proxy and qc.ProxyAPI.Get(stage, "/Mock")
    assert repr(proxy).startswith("qcusd.schema.ProxyAPI(")
    with pytest.raises(SchemaError):
        qc.Plate.Define(None, "/x")


def test_create_attr_and_rel():
    stage = Usd.Stage.CreateInMemory()
    plane = UsdGeom.Plane.Define(stage, "/plane").GetPrim()
    proxy = qc.ProxyAPI.Apply(plane)
    attr = proxy.CreateIorAttr(1.33)
    assert attr.GetName() == "qc:proxy:ior" and attr.Get() == pytest.approx(1.33)
    assert attr.GetTypeName() == Sdf.ValueTypeNames.Float and not attr.IsCustom()
    assert proxy.CreateLayerAttr(default=3).Get() == 3
    # writeSparsely: a value equal to the unauthored fallback is not written
    proxy.CreateThicknessAttr(1.0, True)
    assert not proxy.GetThicknessAttr().HasAuthoredValue()
    proxy.CreateThicknessAttr(2.0, True)
    assert proxy.GetThicknessAttr().Get() == 2.0
    # no default: the spec is created, the fallback still reads
    assert proxy.CreateRoughnessAttr().Get() == 0.0
    rel = proxy.CreateShadowModelRel()
    model = qc.ShadowModel.Define(stage, "/shadows")
    rel.SetTargets([model.GetPath()])
    assert proxy.GetShadowModelRel().GetTargets() == [Sdf.Path("/shadows")]
    assert not proxy.GetShadowModelRel().IsCustom()
    with pytest.raises(SchemaError):
        proxy.CreateLayerAttr("not an int")


def test_tokens_like_usd():
    assert qc.Tokens.qcLightIndex == "qc:light:index"
    assert qc.Tokens.qcFile == "qc:file"
    assert qc.Tokens.qcProxyIor == "qc:proxy:ior"
    assert qc.Tokens.qcRenderShadowSamples == "qc:render:shadowSamples"
    assert qc.Tokens.depth == qc.MAP_TYPE_DEPTH and qc.Tokens.shadowModel == qc.MODEL_SHADOW_MODEL
    assert qc.Tokens.QcPlate == "QcPlate" and qc.Tokens.QcProxyAPI == "QcProxyAPI"
    values = {v for k, v in vars(qc.Tokens).items() if not k.startswith("_")}
    assert qc.known_qc_attribute_names() <= values
    assert set(qc.RECEIVES + qc.MAP_TYPES + qc.COLOR_SPACES + qc.MODELS) <= values
    assert set(ALL_TYPES) <= values


def test_closest_known_name():
    assert qc.closest_known_name("qc:proxy:ior") == "qc:proxy:ior"
    assert qc.closest_known_name("qc:proxy:iro") == "qc:proxy:ior"
    assert qc.closest_known_name("qc:proxy:IOR") == "qc:proxy:ior"
    assert qc.closest_known_name("qc:ior") == "qc:proxy:ior"
    assert qc.closest_known_name("qc:colourSpace") == "qc:colorSpace"
    assert qc.closest_known_name("qc:render:shadowSample") == "qc:render:shadowSamples"
    assert qc.closest_known_name("qc:lightz") == "qc:lights"
    assert qc.closest_known_name("xyzzy") is None


# --- round trips ------------------------------------------------------------------------

def _sample_values():
    """A non-fallback value for every attribute type of the schema."""
    return {
        "asset": Sdf.AssetPath("images/a.exr"),
        "token": None,  # first allowed token that is not the fallback
        "token[]": None,
        "float": 0.25,
        "int": 7,
        "bool": None,  # negation of the fallback
        "float2": Gf.Vec2f(-0.5, 0.75),
        "float2[]": Vt.Vec2fArray([Gf.Vec2f(1, 2), Gf.Vec2f(3.5, 4)]),
        "int2": Gf.Vec2i(10, 20),
        "int2[]": Vt.Vec2iArray([Gf.Vec2i(1, 2), Gf.Vec2i(3, 4)]),
        "color3f": Gf.Vec3f(0.1, 0.2, 0.3),
        "color3f[]": Vt.Vec3fArray([Gf.Vec3f(0.5, 0.25, 0.125)] * 4),
        "vector3f": Gf.Vec3f(0, 0, 1),
        "point3f": Gf.Vec3f(1.5, -2, 3),
    }


def _value_for(name, type_str, fallback, tokens):
    value = _sample_values()[type_str]
    if type_str == "token":
        value = next(t for t in tokens if t != fallback)
    elif type_str == "token[]":
        value = Vt.TokenArray(["reflection", "refraction"])
    elif type_str == "bool":
        value = not bool(fallback)
    return value


def _build_full_stage():
    """A stage with every qcusd schema and every property authored through qcusd.schema."""
    stage = Usd.Stage.CreateInMemory()
    stage.SetStartTimeCode(1)
    stage.SetEndTimeCode(3)
    cam = UsdGeom.Camera.Define(stage, "/Camera")
    objects = {
        "QcPlate": qc.Plate.Define(stage, "/Plate"),
        "QcMock3D": qc.Mock3D.Define(stage, "/Table"),
        "QcShadowModel": qc.ShadowModel.Define(stage, "/Shadows"),
        "QcProxyAPI": None,
        "QcLightAPI": qc.LightAPI.Apply(UsdLux.DistantLight.Define(stage, "/Sun").GetPrim()),
        "QcBarycentricMaterialAPI": qc.BarycentricMaterialAPI.Apply(
            UsdShade.Material.Define(stage, "/Looks/Clay").GetPrim()),
        "QcInsertAPI": qc.InsertAPI.Apply(UsdGeom.Xform.Define(stage, "/Teapot").GetPrim()),
        "QcRenderSettingsAPI": qc.RenderSettingsAPI.Apply(
            UsdRender.Settings.Define(stage, "/Render/Settings").GetPrim()),
    }
    objects["QcProxyAPI"] = qc.ProxyAPI.Apply(objects["QcMock3D"].GetPrim())
    targets = {"qc:camera": [cam.GetPath()], "qc:causticLight": [Sdf.Path("/Sun")],
               "qc:proxy:shadowModel": [Sdf.Path("/Shadows")],
               "qc:lights": [Sdf.Path("/Sun")], "qc:shadowModel": [Sdf.Path("/Shadows")]}
    for type_name, obj in objects.items():
        for name, (type_str, fallback, tokens) in EXPECTED[type_name].items():
            info = qc.property_info(name)
            if type_str == REL:
                getattr(obj, info.creator)().SetTargets(targets[name])
            else:
                getattr(obj, info.creator)(_value_for(name, type_str, fallback, tokens))
    plate_file = objects["QcPlate"].GetFileAttr()
    for frame in (1, 2, 3):
        plate_file.Set(Sdf.AssetPath(f"plate.{frame:04d}.png"), frame)
    return stage


def _snapshot(stage):
    """Every qc: property value (default + time samples) and relationship target, and the
    applied schemas, of every prim."""
    snap = {}
    for prim in stage.Traverse():
        snap[(str(prim.GetPath()), "__type__")] = (prim.GetTypeName(),
                                                   tuple(prim.GetAppliedSchemas()))
        for prop in prim.GetAuthoredProperties():
            if not prop.GetName().startswith("qc:"):
                continue
            key = (str(prim.GetPath()), prop.GetName())
            if isinstance(prop, Usd.Relationship):
                snap[key] = tuple(prop.GetTargets())
            else:
                samples = tuple((t, _plain(prop.Get(t))) for t in prop.GetTimeSamples())
                snap[key] = (str(prop.GetTypeName()), _plain(prop.Get()), samples)
    return snap


def _plain(value):
    if isinstance(value, Sdf.AssetPath):
        return ("asset", value.path)
    if hasattr(value, "__len__") and not isinstance(value, str):
        return tuple(_plain(v) for v in value)
    return value


def _reopen_from_text(stage):
    text = stage.GetRootLayer().ExportToString()
    layer = Sdf.Layer.CreateAnonymous(".usda")
    assert layer.ImportFromString(text)
    return Usd.Stage.Open(layer)


def test_round_trip_usda_text():
    stage = _build_full_stage()
    before = _snapshot(stage)
    assert sum(1 for key in before if key[1] != "__type__") == sum(map(len, EXPECTED.values()))
    after = _snapshot(_reopen_from_text(stage))
    assert after == before
    assert _snapshot(_reopen_from_text(_reopen_from_text(stage))) == before


def test_round_trip_usdc(tmp_path):
    stage = _build_full_stage()
    before = _snapshot(stage)
    path = tmp_path / "shot.usdc"
    assert stage.GetRootLayer().Export(str(path))
    reopened = Usd.Stage.Open(str(path))
    assert Sdf.FileFormat.FindByExtension("usdc") == reopened.GetRootLayer().GetFileFormat()
    assert _snapshot(reopened) == before
    usda = tmp_path / "shot.usda"
    assert reopened.GetRootLayer().Export(str(usda))
    assert _snapshot(Usd.Stage.Open(str(usda))) == before


def test_schema_objects_read_back_after_round_trip():
    reopened = _reopen_from_text(_build_full_stage())
    plate = qc.Plate.Get(reopened, "/Plate")
    assert plate and plate.GetColorSpaceAttr().Get() == qc.COLOR_SPACE_LINEAR
    assert plate.GetFileAttr().Get(2).path == "plate.0002.png"
    assert plate.GetCameraRel().GetTargets() == [Sdf.Path("/Camera")]
    proxy = qc.ProxyAPI.Get(reopened, "/Table")
    assert proxy and list(proxy.GetReceivesAttr().Get()) == [qc.RECEIVES_REFLECTION,
                                                            qc.RECEIVES_REFRACTION]
    assert qc.Mock3D.Get(reopened, "/Table").GetMapTypeAttr().Get() == qc.MAP_TYPE_NORMAL


_FLOAT32 = st.floats(width=32, allow_nan=False, allow_infinity=False)
_INT32 = st.integers(min_value=-2**31, max_value=2**31 - 1)


def _strategy(type_str, tokens):
    vec2f = st.tuples(_FLOAT32, _FLOAT32).map(lambda v: Gf.Vec2f(*v))
    vec2i = st.tuples(_INT32, _INT32).map(lambda v: Gf.Vec2i(*v))
    vec3f = st.tuples(_FLOAT32, _FLOAT32, _FLOAT32).map(lambda v: Gf.Vec3f(*v))
    path_text = st.text(alphabet="abcxyz0123_/.", min_size=1, max_size=20)
    return {
        "asset": path_text.map(Sdf.AssetPath),
        "token": st.sampled_from(tokens or ["x"]),
        "token[]": st.lists(st.sampled_from(tokens or ["x"]), max_size=6).map(Vt.TokenArray),
        "float": _FLOAT32,
        "int": _INT32,
        "bool": st.booleans(),
        "float2": vec2f,
        "float2[]": st.lists(vec2f, max_size=5).map(Vt.Vec2fArray),
        "int2": vec2i,
        "int2[]": st.lists(vec2i, max_size=5).map(Vt.Vec2iArray),
        "color3f": vec3f,
        "color3f[]": st.lists(vec3f, max_size=5).map(Vt.Vec3fArray),
        "vector3f": vec3f,
        "point3f": vec3f,
    }[type_str]


_ATTRS = [(t, n, spec) for t in ALL_TYPES for n, spec in EXPECTED[t].items() if spec[0] != REL]


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_round_trip_any_values(data):
    stage = Usd.Stage.CreateInMemory()
    prims = {t: _prim_with_schema(stage, t, f"/{t}") for t in ALL_TYPES}
    for type_name, name, (type_str, _, tokens) in _ATTRS:
        value = data.draw(_strategy(type_str, tokens), label=name)
        obj = CLASS_OF[type_name](prims[type_name])
        getattr(obj, qc.property_info(name).creator)(value)
    before = _snapshot(stage)
    assert _snapshot(_reopen_from_text(stage)) == before
