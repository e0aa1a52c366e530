"""The domain of every numeric attribute qcusd reads, declared once.

The shot reader checks every authored value (its default and each time sample) against this
table, and ``tools/gen_schema.py`` writes each qc: attribute's domain into its ``doc`` in
``schemas/generatedSchema.usda`` (so usdview and the schema registry show it). A value outside
its domain is a ``check`` problem naming the attribute, the value and the domain.

A domain is written as text and parsed here: ``finite``, ``> a``, ``≥ a``, ``< a``, ``≤ a``, or
an interval ``[a, b]``, ``(a, b]``, ``[a, b)``, ``(a, b)``; every domain implies finite, and an
array or tuple value must have every component inside it.

This module imports nothing of qcusd (``tools/gen_schema.py`` loads it by path).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Domain:
    """Finite numbers, optionally bounded below and above (open or closed ends)."""

    text: str
    lo: float = -math.inf
    hi: float = math.inf
    lo_open: bool = True
    hi_open: bool = True

    def contains(self, value) -> bool:
        """Whether every component of ``value`` (a number, tuple or array) is in the domain."""
        try:
            a = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError):
            return False
        if a.size == 0:
            return True
        if not np.all(np.isfinite(a)):
            return False
        lo_ok = a > self.lo if self.lo_open else a >= self.lo
        hi_ok = a < self.hi if self.hi_open else a <= self.hi
        return bool(np.all(lo_ok & hi_ok))

    def first_outside(self, value):
        """The first component outside the domain (for the message), or None."""
        a = np.atleast_1d(np.asarray(value, dtype=np.float64)).ravel()
        with np.errstate(invalid="ignore"):
            lo_ok = a > self.lo if self.lo_open else a >= self.lo
            hi_ok = a < self.hi if self.hi_open else a <= self.hi
        bad = np.flatnonzero(~(np.isfinite(a) & lo_ok & hi_ok))
        if not len(bad):
            return None
        x = a[bad[0]]
        return int(x) if np.isfinite(x) and float(x).is_integer() else float(x)


_BOUND = re.compile(r"^(>=|<=|>|≥|<|≤)\s*(\S+)$")
_INTERVAL = re.compile(r"^([\[(])\s*(\S+)\s*,\s*(\S+)\s*([\])])$")


def parse(text: str) -> Domain:
    """A Domain from its text (see the module docstring)."""
    t = text.strip()
    if t == "finite":
        return Domain(t)
    m = _BOUND.match(t)
    if m:
        op, v = m.group(1), float(m.group(2))
        if math.isnan(v):
            raise ValueError(f"domain {text!r}: a NaN bound")
        if op in (">", "≥", ">="):
            return Domain(t, lo=v, lo_open=op == ">")
        return Domain(t, hi=v, hi_open=op == "<")
    m = _INTERVAL.match(t)
    if m:
        lo, hi = float(m.group(2)), float(m.group(3))
        if not lo <= hi:  # also NaN
            raise ValueError(f"domain {text!r}: expected lower bound ≤ upper bound")
        return Domain(t, lo=lo, hi=hi, lo_open=m.group(1) == "(", hi_open=m.group(4) == ")")
    raise ValueError(f"domain {text!r}: expected finite, > a, ≥ a, < a, ≤ a or an interval [a, b]")


# --------------------------------------------------------------------------------------------
# qcusd's own attributes (schemas/schema.usda); the doc of each gets "Domain: <text>."
# --------------------------------------------------------------------------------------------

#: lights L0…L15 cast distinct shadows (a shadow model holds 2^n colours): qc:light:index's domain
MAX_INDEXED_LIGHTS = 16

#: plate colours as sampled (encoded in [0, 1], or linear light up to half float's largest)
_COLOUR = "[0, 65504]"

QC_DOMAINS: dict[str, str] = {
    "qc:depthScale": "> 0",
    "qc:depthOffset": "finite",
    "qc:proxy:maskPolygon": "finite",
    "qc:proxy:layer": "[0, 1023]",
    "qc:proxy:ior": "[0.01, 100]",
    "qc:proxy:thickness": "> 0",
    "qc:proxy:reflectance": "[0, 1]",
    "qc:proxy:roughness": "[0, 1]",
    "qc:light:index": f"[0, {MAX_INDEXED_LIGHTS - 1}]",
    "qc:light:correspondences": "finite",
    "qc:light:focal": "> 0",
    "qc:light:groundNormal": "finite",
    "qc:light:dropoffReference": "finite",
    "qc:colors": _COLOUR,
    "qc:pixels": "≥ 0",
    "qc:ambientColor": _COLOUR,
    "qc:ambientPixel": "≥ 0",
    "qc:c00": _COLOUR,
    "qc:c01": _COLOUR,
    "qc:c10": "[-65504, 65504]",  # the dummy C(1, 0) may fall outside [0, 1] (qcusd material warns)
    "qc:c11": _COLOUR,
    "qc:tint": _COLOUR,
    "qc:illuminationRange": "finite",
    "qc:ambientRange": "finite",
    "qc:bounceGain": "[0, 100]",
    "qc:render:shadowSamples": "[1, 65535]",
    "qc:render:aoSamples": "[1, 65535]",
    "qc:render:aoRadius": "≥ 0",
    "qc:render:seed": "≥ 0",
    "qc:render:spp": "[1, 65535]",
}

# --------------------------------------------------------------------------------------------
# USD's attributes that qcusd reads, by prim type (UsdGeom, UsdLux)
# --------------------------------------------------------------------------------------------

_APERTURE = "[0.001, 1000000]"
USD_DOMAINS: dict[str, dict[str, str]] = {
    "Camera": {"focalLength": "[0.001, 1000000]", "horizontalAperture": _APERTURE,
               "verticalAperture": _APERTURE, "horizontalApertureOffset": "finite",
               "verticalApertureOffset": "finite", "clippingRange": "≥ 0"},
    "Plane": {"width": "> 0", "length": "> 0"},
    "Cube": {"size": "> 0"},
    "Sphere": {"radius": "> 0"},
    "Cylinder": {"radius": "> 0", "height": "> 0"},
    "Cone": {"radius": "> 0", "height": "> 0"},
    "Mesh": {"points": "finite", "normals": "finite", "primvars:normals": "finite"},
    "DistantLight": {"inputs:angle": "[0, 180)"},
    "SphereLight": {"inputs:radius": "≥ 0", "inputs:shaping:cone:angle": "[0, 180]",
                    "inputs:shaping:cone:softness": "[0, 1]"},
}

#: every xformOp (translate, rotate, scale, transform, …) of any prim: finite at every sample
XFORM_OP_DOMAIN = "finite"


def qc_domain(name: str) -> Domain | None:
    text = QC_DOMAINS.get(name)
    return parse(text) if text else None


def usd_domain(type_name: str, name: str) -> Domain | None:
    if name.startswith("xformOp:"):
        return parse(XFORM_OP_DOMAIN)
    text = USD_DOMAINS.get(type_name, {}).get(name)
    return parse(text) if text else None
