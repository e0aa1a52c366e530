"""Typed Python access to the qcusd USD schemas (schemas/schema.usda).

The classes mirror the shape of the Python classes that usdGenSchema generates for
code-full schemas (``UsdGeom.Mesh``, ``UsdLux.ShapingAPI``)::

    from qcusd import schema as qc

    plate = qc.Plate.Define(stage, "/Plate")
    plate.CreateFileAttr("plate.png")
    plate.CreateCameraRel().SetTargets(["/Camera"])
    if qc.ProxyAPI.CanApply(plane_prim):
        proxy = qc.ProxyAPI.Apply(plane_prim)
        ior = proxy.GetIorAttr().Get()          # 1.5, the schema fallback

Nothing about the properties is written down here: names, types, variability,
fallbacks and docs come from the registered prim definitions
(``Usd.SchemaRegistry``), and method names from the ``apiName`` customData of
schema.usda (which usdGenSchema does not copy into generatedSchema.usda), exactly as
usdGenSchema would name the C++/Python accessors: ``Get<ApiName>Attr`` /
``Create<ApiName>Attr`` for attributes, ``Get<ApiName>Rel`` / ``Create<ApiName>Rel``
for relationships. Other modules of qcusd use these accessors and never spell a
``qc:`` property name themselves.

USD quirk: ``Usd.SchemaRegistry`` is built once, on first use, and ignores plugins
registered later. ``import qcusd`` registers the schemas, so it must come before the
first stage is created or opened in the process (or set ``PXR_PLUGINPATH_NAME`` to
the schemas folder). Importing this module raises :class:`~qcusd.exceptions.QcusdError`
with that explanation when the definitions are missing.
"""

from __future__ import annotations

import difflib
import os
import re
from dataclasses import dataclass
from typing import Any, NamedTuple

from pxr import Plug, Sdf, Tf, Usd

from .exceptions import QcusdError, SchemaError
from .plugin import register_schemas, schemas_dir

__all__ = [
    "Plate", "Mock3D", "ShadowModel",
    "ProxyAPI", "LightAPI", "BarycentricMaterialAPI", "InsertAPI", "RenderSettingsAPI",
    "SCHEMA_CLASSES", "Tokens", "PropertyInfo", "CanApplyResult", "NAMESPACE",
    "NAMESPACE_PREFIX",
    "known_qc_attribute_names", "closest_known_name", "property_info",
    "MAP_TYPE_DEPTH", "MAP_TYPE_NORMAL", "MAP_TYPES",
    "NORMAL_POSITIONS_PLANE", "NORMAL_POSITIONS_POISSON", "NORMAL_POSITIONS",
    "COLOR_SPACE_ENCODED", "COLOR_SPACE_LINEAR", "COLOR_SPACES",
    "RECEIVES_SHADOW", "RECEIVES_AMBIENT", "RECEIVES_REFLECTION", "RECEIVES_REFRACTION",
    "RECEIVES", "GLASS_SOLID", "GLASS_SHELL", "GLASS_MODELS",
    "MODEL_DIFFUSE", "MODEL_SHADOW_MODEL", "MODELS",
    "ILLUMINATION_FORM_SEGMENT", "ILLUMINATION_FORM_RAY", "ILLUMINATION_FORMS",
]

PLUGIN_NAME = "qcusd"
NAMESPACE = "qc"
#: prefix of every qcusd property name (for "is this one of ours?" checks)
NAMESPACE_PREFIX = NAMESPACE + ":"

# --- token values (allowedTokens of schema.usda; tests check they agree) ---------------

from .vocabulary import (  # noqa: E402,F401  (re-exported: qc.MAP_TYPES, qc.COLOR_SPACE_LINEAR, …)
    COLOR_SPACE_ENCODED, COLOR_SPACE_LINEAR, COLOR_SPACES, DROPOFF_FORM_EXACT, DROPOFF_FORM_LDR, DROPOFF_FORMS,
    GLASS_MODELS, GLASS_SHELL, GLASS_SOLID, ILLUMINATION_FORM_RAY, ILLUMINATION_FORM_SEGMENT, ILLUMINATION_FORMS,
    MAP_TYPE_DEPTH, MAP_TYPE_NORMAL, MAP_TYPES, MODEL_DIFFUSE, MODEL_SHADOW_MODEL, MODELS, NORMAL_POSITIONS,
    NORMAL_POSITIONS_LIGHT_PATH, NORMAL_POSITIONS_PLANE, NORMAL_POSITIONS_POISSON, RECEIVES, RECEIVES_AMBIENT,
    RECEIVES_REFLECTION, RECEIVES_REFRACTION, RECEIVES_SHADOW)

_CONCRETE = "concrete"
_API = "api"


# --- registry access --------------------------------------------------------------------

def _schema_source_layer() -> Sdf.Layer:
    """schema.usda of the registered qcusd plugin (it carries the apiName customData)."""
    plugin = Plug.Registry().GetPluginWithName(PLUGIN_NAME)
    folder = plugin.resourcePath if plugin else schemas_dir()
    path = os.path.join(folder, "schema.usda")
    layer = Sdf.Layer.FindOrOpen(path)
    if layer is None:
        raise QcusdError(f"{path}: qcusd schema source not found or unreadable "
                         "(it ships next to plugInfo.json)")
    return layer


def _prim_definition(type_name: str, kind: str) -> Usd.PrimDefinition:
    registry = Usd.SchemaRegistry()
    if kind == _CONCRETE:
        definition = registry.FindConcretePrimDefinition(type_name)
    else:
        definition = registry.FindAppliedAPIPrimDefinition(type_name)
    if definition is None:
        folder = schemas_dir()
        if Plug.Registry().GetPluginWithName(PLUGIN_NAME) is None:
            why = (f"the qcusd USD plugin is not registered (no plugInfo.json in {folder}; "
                   "run python tools/gen_schema.py)")
        else:
            why = ("the USD schema registry was built before qcusd registered its plugin: "
                   "import qcusd before creating or opening any Usd.Stage, or set "
                   f"PXR_PLUGINPATH_NAME={folder}")
        raise QcusdError(f"USD schema {type_name} is not in Usd.SchemaRegistry: {why}")
    return definition


def _proper_case(name: str) -> str:
    """usdGenSchema's _ProperCase: 'ior' -> 'Ior', 'causticFreeFile' -> 'CausticFreeFile'."""
    if len(name) > 1:
        return "".join(s[0].upper() + s[1:] for s in re.split(r"\W+", name) if s)
    return name.upper()


def _default_api_name(prop_name: str) -> str:
    """usdGenSchema's default apiName (_CamelCase of the property name)."""
    proper = _proper_case(prop_name)
    return proper[0].lower() + proper[1:] if len(prop_name) > 1 else prop_name.lower()


@dataclass(frozen=True)
class PropertyInfo:
    """One qcusd schema property as registered (read from Usd.SchemaRegistry)."""

    name: str                       #: full property name, e.g. "qc:proxy:ior"
    schema: str                     #: schema type name, e.g. "QcProxyAPI"
    api_name: str                   #: e.g. "ior" -> GetIorAttr / CreateIorAttr
    is_relationship: bool
    type_name: Sdf.ValueTypeName | None   #: None for relationships
    variability: Any                #: Sdf.Variability
    fallback: Any                   #: schema fallback, None when the table gives none
    allowed_tokens: tuple[str, ...]
    doc: str                        #: registry doc (the first sentence of schema.usda's doc)

    @property
    def getter(self) -> str:
        return f"Get{_proper_case(self.api_name)}{'Rel' if self.is_relationship else 'Attr'}"

    @property
    def creator(self) -> str:
        return f"Create{_proper_case(self.api_name)}{'Rel' if self.is_relationship else 'Attr'}"


def _property_infos(type_name: str, kind: str, source: Sdf.Layer) -> list[PropertyInfo]:
    definition = _prim_definition(type_name, kind)
    class_spec = source.GetPrimAtPath(Sdf.Path.absoluteRootPath.AppendChild(type_name))
    infos = []
    for name in definition.GetPropertyNames():
        if not name.startswith(NAMESPACE_PREFIX):
            continue  # inherited from USD (e.g. Imageable's visibility/purpose)
        spec = class_spec.properties.get(name) if class_spec else None
        api_name = (spec.customData.get("apiName") if spec else None) or _default_api_name(name)
        attr = definition.GetAttributeDefinition(name)
        if attr:
            allowed = attr.GetMetadata("allowedTokens")
            infos.append(PropertyInfo(
                name=name, schema=type_name, api_name=api_name, is_relationship=False,
                type_name=attr.GetTypeName(), variability=attr.GetVariability(),
                fallback=attr.GetFallbackValue(),
                allowed_tokens=tuple(allowed) if allowed else (),
                doc=definition.GetPropertyDocumentation(name)))
        else:
            rel = definition.GetRelationshipDefinition(name)
            infos.append(PropertyInfo(
                name=name, schema=type_name, api_name=api_name, is_relationship=True,
                type_name=None, variability=rel.GetVariability(), fallback=None,
                allowed_tokens=(), doc=definition.GetPropertyDocumentation(name)))
    return infos


# --- schema base classes ----------------------------------------------------------------

class CanApplyResult(NamedTuple):
    """``(ok, reason)`` from :meth:`APISchemaBase.CanApply`; truthy only when ``ok``."""

    ok: bool
    reason: str

    def __bool__(self) -> bool:
        return bool(self.ok)


class SchemaBase:
    """A prim seen through one qcusd schema (like ``Usd.SchemaBase``)."""

    _schemaTypeName = ""
    _kind = ""
    _properties: tuple[PropertyInfo, ...] = ()

    def __init__(self, prim: Usd.Prim | "SchemaBase" | None = None) -> None:
        if isinstance(prim, SchemaBase):
            prim = prim.GetPrim()
        self._prim = prim if prim is not None else Usd.Prim()

    def GetPrim(self) -> Usd.Prim:
        return self._prim

    def GetPath(self) -> Sdf.Path:
        return self._prim.GetPath()

    @classmethod
    def Get(cls, stage: Usd.Stage, path: Sdf.Path | str):
        """The schema object for the prim at ``path`` (falsy if there is none of this schema)."""
        if not stage:
            raise SchemaError(f"{cls.__name__}.Get: invalid stage")
        return cls(stage.GetPrimAtPath(Sdf.Path(str(path))))

    @classmethod
    def GetSchemaTypeName(cls) -> str:
        return cls._schemaTypeName

    @classmethod
    def GetSchemaAttributeNames(cls, includeInherited: bool = True) -> list[str]:
        """Attribute names of this schema, like USD's (relationships are not included);
        without the inherited USD ones (Imageable's visibility, purpose) if told so."""
        if includeInherited:
            definition = _prim_definition(cls._schemaTypeName, cls._kind)
            return [name for name in definition.GetPropertyNames()
                    if definition.GetAttributeDefinition(name)]
        return [p.name for p in cls._properties if not p.is_relationship]

    @classmethod
    def GetPropertyInfos(cls) -> tuple[PropertyInfo, ...]:
        """The registered ``qc:`` properties of this schema."""
        return cls._properties

    @classmethod
    def GetDocumentation(cls) -> str:
        return _prim_definition(cls._schemaTypeName, cls._kind).GetDocumentation()

    def _is_schema_prim(self) -> bool:
        raise NotImplementedError

    def __bool__(self) -> bool:
        return bool(self._prim) and self._is_schema_prim()

    def __repr__(self) -> str:
        return f"qcusd.schema.{type(self).__name__}({self._prim!r})"

    def __eq__(self, other: object) -> bool:
        return type(self) is type(other) and self._prim == other._prim  # type: ignore[attr-defined]

    def __hash__(self) -> int:
        return hash((type(self).__name__, self._prim))


class TypedSchemaBase(SchemaBase):
    """Concrete typed qcusd schema (``Define`` makes a prim of the type)."""

    _kind = _CONCRETE

    @classmethod
    def Define(cls, stage: Usd.Stage, path: Sdf.Path | str):
        """Define (or retype) the prim at ``path`` as this schema's type; like ``UsdGeom.Mesh.Define``."""
        if not stage:
            raise SchemaError(f"{cls.__name__}.Define: invalid stage")
        prim = stage.DefinePrim(Sdf.Path(str(path)), cls._schemaTypeName)
        if not prim:
            raise SchemaError(f"{cls.__name__}.Define: cannot define <{path}>")
        return cls(prim)

    def _is_schema_prim(self) -> bool:
        return self._prim.IsA(self._schemaTypeName)


class APISchemaBase(SchemaBase):
    """Single-apply qcusd API schema (``CanApply`` / ``Apply``)."""

    _kind = _API

    @classmethod
    def CanApply(cls, prim: Usd.Prim) -> CanApplyResult:
        """Whether this API may be applied to ``prim``, and why not (apiSchemaCanOnlyApplyTo)."""
        if not prim:
            return CanApplyResult(False, "invalid prim")
        result = prim.CanApplyAPI(cls._schemaTypeName)
        return CanApplyResult(bool(result), "" if result else result.whyNot)

    @classmethod
    def Apply(cls, prim: Usd.Prim):
        """Apply this API to ``prim`` (adds it to the prim's apiSchemas) and return the schema object.

        Unlike ``Usd.Prim.ApplyAPI``, which applies anything, this refuses prim types the
        schema excludes: raises :class:`SchemaError` with ``CanApply``'s reason.
        """
        ok, reason = cls.CanApply(prim)
        if not ok:
            where = f"<{prim.GetPath()}> ({prim.GetTypeName() or 'untyped'})" if prim else "prim"
            raise SchemaError(f"cannot apply {cls._schemaTypeName} to {where}: {reason}")
        if not prim.ApplyAPI(cls._schemaTypeName):
            raise SchemaError(f"cannot apply {cls._schemaTypeName} to <{prim.GetPath()}>")
        return cls(prim)

    def _is_schema_prim(self) -> bool:
        return self._prim.HasAPI(self._schemaTypeName)


# --- generated accessors ----------------------------------------------------------------

def _fallback_text(info: PropertyInfo) -> str:
    return "no fallback" if info.fallback is None else f"fallback {info.fallback!r}"


def _attr_getter(info: PropertyInfo):
    def getter(self) -> Usd.Attribute:
        return self._prim.GetAttribute(info.name)

    getter.__doc__ = (f"``{info.type_name} {info.name}`` ({_fallback_text(info)}): {info.doc}")
    return getter


def _attr_creator(info: PropertyInfo):
    def creator(self, defaultValue: Any = None, writeSparsely: bool = False, *,
                default: Any = None) -> Usd.Attribute:
        if defaultValue is None:
            defaultValue = default
        if writeSparsely:
            attr = self._prim.GetAttribute(info.name)
            if defaultValue is None:
                return attr
            if attr and not attr.HasAuthoredValue():
                try:
                    same = attr.Get() == defaultValue
                except Exception:  # incomparable Python value: author it
                    same = False
                if same:
                    return attr
        attr = self._prim.CreateAttribute(info.name, info.type_name, False, info.variability)
        if defaultValue is not None:
            try:
                ok = attr.Set(defaultValue)
            except Tf.ErrorException as exc:
                # keep USD's one-line reason, not its source location
                reason = str(exc).strip().rsplit(" : ", 1)[-1]
                if len(reason) > 1 and reason[0] == reason[-1] == "'":
                    reason = reason[1:-1]
                ok, why = False, ": " + reason
            else:
                why = ""
            if not ok:
                raise SchemaError(f"<{self._prim.GetPath()}>.{info.name}: cannot set "
                                  f"{defaultValue!r} as {info.type_name}{why}")
        return attr

    creator.__doc__ = (
        f"Create ``{info.type_name} {info.name}`` on the prim, optionally authoring its "
        f"default (``defaultValue`` or ``default``); ``writeSparsely`` skips authoring a value "
        f"equal to the fallback ({_fallback_text(info)}). {info.doc}")
    return creator


def _rel_getter(info: PropertyInfo):
    def getter(self) -> Usd.Relationship:
        return self._prim.GetRelationship(info.name)

    getter.__doc__ = f"``rel {info.name}``: {info.doc}"
    return getter


def _rel_creator(info: PropertyInfo):
    def creator(self) -> Usd.Relationship:
        return self._prim.CreateRelationship(info.name, False)

    creator.__doc__ = f"Create ``rel {info.name}`` on the prim. {info.doc}"
    return creator


def _schema_class(class_name: str, type_name: str, kind: str, source: Sdf.Layer) -> type:
    """Build the Python class for one schema from its registered prim definition."""
    base = TypedSchemaBase if kind == _CONCRETE else APISchemaBase
    infos = tuple(_property_infos(type_name, kind, source))
    namespace: dict[str, Any] = {
        "__module__": __name__,
        "__qualname__": class_name,
        "__doc__": f"{type_name}: {_prim_definition(type_name, kind).GetDocumentation()}",
        "_schemaTypeName": type_name,
        "_properties": infos,
    }
    for info in infos:
        if info.getter in namespace or info.creator in namespace:
            raise QcusdError(f"{type_name}: duplicate apiName {info.api_name!r}")
        if info.is_relationship:
            namespace[info.getter] = _rel_getter(info)
            namespace[info.creator] = _rel_creator(info)
        else:
            namespace[info.getter] = _attr_getter(info)
            namespace[info.creator] = _attr_creator(info)
        for method_name in (info.getter, info.creator):
            namespace[method_name].__name__ = method_name
            namespace[method_name].__qualname__ = f"{class_name}.{method_name}"
    return type(class_name, (base,), namespace)


register_schemas()
_SOURCE = _schema_source_layer()

# The table: (Python class name, schema type name, kind). Everything else is read from
# the registry.
Plate = _schema_class("Plate", "QcPlate", _CONCRETE, _SOURCE)
Mock3D = _schema_class("Mock3D", "QcMock3D", _CONCRETE, _SOURCE)
ShadowModel = _schema_class("ShadowModel", "QcShadowModel", _CONCRETE, _SOURCE)
ProxyAPI = _schema_class("ProxyAPI", "QcProxyAPI", _API, _SOURCE)
LightAPI = _schema_class("LightAPI", "QcLightAPI", _API, _SOURCE)
BarycentricMaterialAPI = _schema_class("BarycentricMaterialAPI", "QcBarycentricMaterialAPI",
                                       _API, _SOURCE)
InsertAPI = _schema_class("InsertAPI", "QcInsertAPI", _API, _SOURCE)
RenderSettingsAPI = _schema_class("RenderSettingsAPI", "QcRenderSettingsAPI", _API, _SOURCE)

SCHEMA_CLASSES: tuple[type, ...] = (
    Plate, Mock3D, ShadowModel,
    ProxyAPI, LightAPI, BarycentricMaterialAPI, InsertAPI, RenderSettingsAPI,
)

_PROPERTIES: dict[str, PropertyInfo] = {}
for _cls in SCHEMA_CLASSES:
    for _info in _cls.GetPropertyInfos():
        # qc: names are unique across the qcusd schemas, so a name alone identifies its type.
        if _info.name in _PROPERTIES:
            raise QcusdError(f"qc property {_info.name} is defined by both "
                             f"{_PROPERTIES[_info.name].schema} and {_info.schema}")
        _PROPERTIES[_info.name] = _info
del _cls, _info



class Tokens:
    """Every qcusd token, like ``UsdGeom.Tokens``: property names under usdGenSchema's
    token identifiers (``Tokens.qcLightIndex == "qc:light:index"``), allowed token values
    (``Tokens.depth``, ``Tokens.shadowModel``) and schema identifiers (``Tokens.QcPlate``).

    For messages about a property that may not exist on the prim, where there is no
    attribute to ask ``GetName()``; everything else goes through the accessors.
    """


def _add_token(identifier: str, value: str) -> None:
    if getattr(Tokens, identifier, value) != value:
        raise QcusdError(f"token identifier {identifier} would mean both "
                         f"{getattr(Tokens, identifier)!r} and {value!r}")
    setattr(Tokens, identifier, value)


for _info in _PROPERTIES.values():
    _add_token(_default_api_name(_info.name), _info.name)
    for _token in _info.allowed_tokens:
        _add_token(_token, _token)
for _cls in SCHEMA_CLASSES:
    _add_token(_cls.GetSchemaTypeName(), _cls.GetSchemaTypeName())
del _info, _token, _cls


# --- names, for `qcusd check` --------------------------------------------------------------

def known_qc_attribute_names() -> set[str]:
    """Every ``qc:`` property name (attributes and relationships) of every qcusd schema."""
    return set(_PROPERTIES)


def property_info(name: str) -> PropertyInfo | None:
    """The registered definition of the ``qc:`` property ``name`` (None if unknown)."""
    return _PROPERTIES.get(name)


def closest_known_name(name: str, cutoff: float = 0.6) -> str | None:
    """The known ``qc:`` property name closest to ``name`` (difflib), or None if none is close.

    Case-insensitive; a known name returns itself. A name whose last component is that
    of exactly one known name (a wrong or missing namespace, "qc:ior") gives that name
    ("qc:proxy:ior"). For "did you mean ...?" messages.
    """
    if name in _PROPERTIES:
        return name
    base = name.rsplit(":", 1)[-1].lower()
    same_base = [known for known in sorted(_PROPERTIES) if known.rsplit(":", 1)[-1].lower() == base]
    if len(same_base) == 1:
        return same_base[0]
    by_lower = {known.lower(): known for known in sorted(_PROPERTIES)}
    matches = difflib.get_close_matches(name.lower(), list(by_lower), n=1, cutoff=cutoff)
    return by_lower[matches[0]] if matches else None
