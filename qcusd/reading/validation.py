"""Validation of every authored property, once per shot (every time sample, not per frame):
qc: names known and on the right schema, types as the schema declares, tokens among the
allowed ones, numeric values inside their declared domains (:mod:`qcusd.domains`), and xform
ops USD can evaluate. A bad property is recorded in ``ReadContext.bad_attrs``; the per-kind
readers then take its fallback and build nothing from it."""

from __future__ import annotations

import numpy as np

from .. import schema as qc
from ..domains import qc_domain, usd_domain
from .context import ReadContext
from .diagnostics import tf_text, usd_error_reason

from pxr import Gf, Sdf, Tf, Usd, UsdGeom  # noqa: E402  (after qcusd registers schemas)


def check_properties(ctx: ReadContext, prims) -> None:
    """Every authored qc: property of every prim: a known name, on a prim whose schema defines
    it, an attribute or relationship as defined, of the defined type; then each prim's domains."""
    known = qc.known_qc_attribute_names()
    for prim in prims:
        defined = prim.GetPrimDefinition()
        for prop in prim.GetAuthoredProperties():
            name = prop.GetName()
            if not name.startswith(qc.NAMESPACE_PREFIX):
                continue
            if name not in known:
                close = qc.closest_known_name(name)
                hint = f"; did you mean {close}?" if close else ""
                ctx.problems.add(prim.GetPath(), name, f"unknown qcusd attribute{hint}")
                continue
            attr_def = defined.GetAttributeDefinition(name) if defined else None
            rel_def = defined.GetRelationshipDefinition(name) if defined else None
            if not attr_def and not rel_def:
                owner = owning_schema(name)
                ctx.problems.add(prim.GetPath(), name,
                                 f"authored but the prim has no {owner} (expected "
                                 f"{'the API applied' if owner.endswith('API') else 'a prim of that type'})")
                continue
            if isinstance(prop, Usd.Attribute):
                if rel_def:
                    ctx.problems.add(prim.GetPath(), name, "is an attribute (expected a relationship)")
                    continue
                # The composed type is the schema's; what the layers author may differ.
                for spec in prop.GetPropertyStack(Usd.TimeCode.Default()):
                    authored = getattr(spec, "typeName", None)
                    if authored is not None and authored != attr_def.GetTypeName():
                        ctx.bad_attrs.add(prop.GetPath())
                        ctx.problems.add(prim.GetPath(), name,
                                         f"has type {authored} (expected {attr_def.GetTypeName()})")
                        break
            elif isinstance(prop, Usd.Relationship) and attr_def:
                ctx.problems.add(prim.GetPath(), name,
                                 f"is a relationship (expected {attr_def.GetTypeName()})")
        check_domains(ctx, prim, defined)


def check_domains(ctx: ReadContext, prim, defined) -> None:
    """Every authored attribute the prim's schema defines: of its type, its tokens among the
    allowed ones, and every numeric value qcusd reads (default and every time sample) inside
    its declared domain (:mod:`qcusd.domains`); its xform ops evaluable."""
    type_name = prim.GetTypeName()
    for attr in prim.GetAuthoredAttributes():
        name = attr.GetName()
        if attr.GetPath() in ctx.bad_attrs:
            continue
        attr_def = defined.GetAttributeDefinition(name) if defined else None
        if attr_def and not name.startswith(qc.NAMESPACE_PREFIX):  # qc: ones: _check_properties
            authored = next((spec.typeName for spec in attr.GetPropertyStack(Usd.TimeCode.Default())
                             if getattr(spec, "typeName", None) is not None), None)
            if authored is not None and authored != attr_def.GetTypeName():
                ctx.bad_attrs.add(attr.GetPath())
                ctx.problems.add(prim.GetPath(), name,
                                 f"has type {authored} (expected {attr_def.GetTypeName()})")
                continue
        try:
            times = [Usd.TimeCode.Default()] + [Usd.TimeCode(t) for t in attr.GetTimeSamples()]
        except Tf.ErrorException as exc:  # e.g. a value clip's manifest that does not parse
            ctx.bad_attrs.add(attr.GetPath())
            ctx.problems.add(prim.GetPath(), name, f"its time samples cannot be read "
                                                   f"({usd_error_reason(tf_text(exc))})")
            continue
        allowed = attr_def.GetMetadata("allowedTokens") if attr_def else None
        if allowed:
            for tc in times:
                value = attr.Get(tc)
                values = [value] if isinstance(value, str) else list(value or [])
                bad = [v for v in values if v not in allowed]
                if bad:
                    when = "" if tc.IsDefault() else f" at time {tc.GetValue():g}"
                    ctx.bad_attrs.add(attr.GetPath())
                    ctx.problems.add(prim.GetPath(), name, f"{bad[0]!r}{when} (expected one of "
                                                           f"{', '.join(allowed)})")
                    break
            continue
        domain = qc_domain(name) if name.startswith(qc.NAMESPACE_PREFIX) else usd_domain(type_name, name)
        if domain is None:
            continue
        for tc in times:
            value = numeric(attr, tc)
            if value is None:
                continue
            if not domain.contains(value):
                bad = domain.first_outside(value) if isinstance(value, np.ndarray) else value
                when = "" if tc.IsDefault() else f" at time {tc.GetValue():g}"
                ctx.bad_attrs.add(attr.GetPath())
                ctx.problems.add(prim.GetPath(), name,
                                 f"{bad}{when} is outside its domain (expected {domain.text})")
                break
    if prim.IsA(UsdGeom.Xformable):
        check_xform_ops(ctx, prim)


def check_xform_ops(ctx: ReadContext, prim) -> None:
    """The prim's xformOpOrder names ops USD can evaluate, at every time sample (a token
    where a vector belongs, a garbage op name): a problem, never a traceback later."""
    xf = UsdGeom.Xformable(prim)
    order = xf.GetXformOpOrderAttr()
    if order.GetPath() in ctx.bad_attrs:
        return
    for name in order.Get() or []:
        base = name[len("!invert!"):] if name.startswith("!invert!") else name
        if base != "!resetXformStack!" and not prim.GetAttribute(base):
            ctx.bad_attrs.add(order.GetPath())
            ctx.problems.add(prim.GetPath(), order.GetName(),
                             f"names {name!r}, which the prim does not have (expected the prim's own xform "
                             "ops, e.g. xformOp:translate)")
            return
    try:
        ops = xf.GetOrderedXformOps()
        for op in ops:
            op_attr = op.GetAttr()
            for t in [Usd.TimeCode.Default()] + [Usd.TimeCode(t) for t in op_attr.GetTimeSamples()]:
                op.GetOpTransform(t)
    except Tf.ErrorException as exc:
        ctx.bad_attrs.add(order.GetPath())
        ctx.problems.add(prim.GetPath(), order.GetName(),
                         f"names xform ops USD cannot evaluate ({usd_error_reason(tf_text(exc))}; "
                         "expected ops such as xformOp:translate of their own types)")


def numeric(attr: Usd.Attribute, tc: Usd.TimeCode):
    """An attribute's value as a float64 array, None when it has none or is not numeric, or
    the text "unreadable" when USD cannot give it."""
    try:
        value = attr.Get(tc)
    except Exception:  # noqa: BLE001 - a value USD cannot convert (or a clip it cannot read)
        return "unreadable"
    if value is None or isinstance(value, (str, bool, Sdf.AssetPath)):
        return None
    if isinstance(value, (Gf.Quatf, Gf.Quatd, Gf.Quath)):
        value = [value.GetReal(), *value.GetImaginary()]
    try:
        return np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        return None


def owning_schema(prop_name: str) -> str:
    """The qcusd schema class that defines ``prop_name`` (for "the prim has no …" messages)."""
    for cls in (qc.Plate, qc.Mock3D, qc.ShadowModel, qc.ProxyAPI, qc.LightAPI, qc.BarycentricMaterialAPI,
                qc.InsertAPI, qc.RenderSettingsAPI):
        if any(p.name == prop_name for p in cls.GetPropertyInfos()):
            return cls.GetSchemaTypeName()
    return "qcusd schema"
