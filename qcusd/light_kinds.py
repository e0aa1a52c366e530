"""The kinds of light qcusd knows, declared once (Ch. 8, 10.3, 12): an enum and one class per kind.

=========  ===================  =====================================================================
kind       UsdLux prims         what it is to qcusd
=========  ===================  =====================================================================
distant    DistantLight         a direction n_L (its +Z) and a cone of ``angle`` degrees; casts shadows
sphere     SphereLight          a position and radius (``treat_as_point`` → a point), an optional
                                ShapingAPI spot cone about its −Z; casts shadows
dome       DomeLight(_1)        the hemispherical light (Ch. 8.3): its ground normal n_G; no shadow
                                index, its shadow is ``ao.A``
=========  ===================  =====================================================================

Each kind's class holds what is plain geometry (NumPy): the unit direction from world points
toward the light, its image in a planar mirror (Ch. 15's mirror lights) and a one-line
description. The renderer's class for a kind (``renderer/lights.py``) inherits it and adds its
sampling, its light-table row and the validation of its parameters; the reader
(``qcusd/reading/lights.py``) has one function per kind that reads its UsdLux prim. So adding a
kind touches this module, the renderer's lights module and the reader's (README "Where to change
what"). No pxr and no Mitsuba here.
"""

from __future__ import annotations

import dataclasses
import enum
from typing import TYPE_CHECKING, ClassVar

import numpy as np

if TYPE_CHECKING:
    from .values import LightSpec


class LightKind(str, enum.Enum):
    """The kind of a :class:`qcusd.values.LightSpec` (its value is the name used in messages)."""

    DISTANT = "distant"
    SPHERE = "sphere"
    DOME = "dome"

    # the value, not "LightKind.DISTANT", in messages and f-strings (also before Python 3.11's StrEnum)
    def __str__(self) -> str:
        return self.value

    def __format__(self, spec: str) -> str:
        return format(self.value, spec)

    @property
    def casts_shadows(self) -> bool:
        """Lights of this kind cast distinct shadows (an index L_i, a ``shadow.L{i}`` layer)."""
        return _CLASSES[self].casts_shadows


class Light:
    """A light's plain geometry, for one kind; ``spec`` is the LightSpec it wraps."""

    kind: ClassVar[LightKind]
    casts_shadows: ClassVar[bool]

    def __init__(self, spec: "LightSpec"):
        self.spec = spec

    def directions(self, points: np.ndarray) -> np.ndarray:
        """Unit directions (…, 3) from world points (…, 3) toward the light."""
        raise NotImplementedError(f"a {self.kind} light has no direction")

    def mirrored(self, normal: np.ndarray, point: np.ndarray) -> "LightSpec | None":
        """The LightSpec of the light's image in the plane through ``point`` with unit ``normal``
        (the mirror's front side), or None when the light is behind the mirror or has no image."""
        return None

    def describe(self) -> str:
        """One line for ``qcusd check``."""
        return f"L{self.spec.index} {self.kind} {self.spec.path}"


def _reflect(v, n: np.ndarray) -> np.ndarray:
    v = np.asarray(v, np.float64)
    return v - 2.0 * float(v @ n) * n


class DistantLight(Light):
    """UsdLux DistantLight: ``direction`` (unit n_L toward the light), ``angle`` (full apex angle, °)."""

    kind = LightKind.DISTANT
    casts_shadows = True

    def directions(self, points: np.ndarray) -> np.ndarray:
        p = np.asarray(points, np.float64)
        d = np.asarray(self.spec.direction, np.float64)
        return np.broadcast_to(d / np.linalg.norm(d), p.shape).copy()

    def mirrored(self, normal, point):
        d = np.asarray(self.spec.direction, np.float64)
        d = d / np.linalg.norm(d)
        if d @ normal <= 0:
            return None
        return dataclasses.replace(self.spec, direction=_reflect(d, normal))


class SphereLight(Light):
    """UsdLux SphereLight: ``position``, ``radius``, ``treat_as_point``; with ShapingAPI a spot cone
    (``cone_angle``/``cone_softness`` in degrees about ``axis``, the light's −Z)."""

    kind = LightKind.SPHERE
    casts_shadows = True

    def directions(self, points: np.ndarray) -> np.ndarray:
        v = np.asarray(self.spec.position, np.float64) - np.asarray(points, np.float64)
        with np.errstate(invalid="ignore", divide="ignore"):
            return v / np.linalg.norm(v, axis=-1, keepdims=True)

    def mirrored(self, normal, point):
        c = np.asarray(self.spec.position, np.float64)
        s = float((c - np.asarray(point, np.float64)) @ normal)
        if s <= 0:
            return None
        axis = None if self.spec.axis is None else _reflect(self.spec.axis, normal)
        return dataclasses.replace(self.spec, position=c - 2.0 * s * normal, axis=axis)


class DomeLight(Light):
    """UsdLux DomeLight: the hemispherical light of Ch. 8.3, ``ground_normal`` n_G."""

    kind = LightKind.DOME
    casts_shadows = False

    def describe(self) -> str:
        return f"dome {self.spec.path}"


_CLASSES: dict[LightKind, type[Light]] = {cls.kind: cls for cls in (DistantLight, SphereLight, DomeLight)}


def light(spec: "LightSpec") -> Light:
    """The geometry class of ``spec``'s kind around it."""
    return _CLASSES[LightKind(spec.kind)](spec)
