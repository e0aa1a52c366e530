"""The shot's lights as the renderer sees them: which lights cast shadows (L0…Ln−1, by
``LightSpec.index``), the hemispherical light's ground normal n_G, and per light the sampling
routine shared by the shadow pass and qc_aov (Ch. 8, 10.3, 12).

* DistantLight: directions uniform in the cone of half-angle ``angle``/2 about ``direction``
  (angle 0 → exactly ``direction``); rays are unbounded.
* SphereLight: directions uniform in the solid-angle cone the sphere subtends from the point,
  rays ending on the sphere (``treat_as_point`` or radius 0 → the centre). UsdLux ShapingAPI cone
  (``cone_angle``/``cone_softness`` about ``axis``): 1 inside cone_angle·(1 − softness),
  smoothstep (in cos) to 0 at cone_angle; used for the object's own illumination only.
* Drop-off (Ch. 12.1, ``LightSpec.dropoff``, point/sphere lights only; the object's own
  illumination ``objlight.L{i}`` only — the plate already shows the drop-off on the real
  surfaces, and shadows only take ratios of plate colours). On a plane lit by a point light at
  height d above it, the irradiance relative to the brightest point (the light's foot point) at
  a point r away from the foot point is

      T / T_max = d³ / (d² + r²)^{3/2} = 1 / (1 + (r/d)²)^{3/2}  (= (d/D)³, D the distance).

  For a shading point p we take the receiving ground plane {x : n_G·x = g} under the light (n_G
  the hemispherical light's ground normal; ``ground_offset`` g): d = n_G·c − g is the light's
  height above that plane, r = ‖(c − p) − n_G (n_G·(c − p))‖ the distance of p's projection onto
  the plane from the light's foot point. Without a ground offset the plane is the one through p
  (parallel to the ground), i.e. d = n_G·(c − p): the factor is then (cos φ)³ of the angle φ
  between −n_G and the direction from the light to p; on the ground itself both are the same.
  d ≤ 0 (the light at or below the plane) gives 0. The LDR form of the book,
  x³/(0.5x + 0.5)³ with x = d/r, normalised by its maximum 8 (r → 0), is (d/(d + r))³
  (``dropoff_form="ldr"``); the book notes the two are qualitatively alike.
  The factor multiplies the cone factor (:meth:`LightModel.cone_factor`), which qc_aov applies
  to the illumination control F of the object's own illumination. ``dropoff_reference`` (a world
  point, e.g. where the shadow model's C_1…1 was sampled: F′ is normalised there) divides it by
  its value at that point, T/T_ref, which may exceed 1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from qcusd.backend import mitsuba
from qcusd.light_kinds import DistantLight, LightKind, SphereLight
from qcusd.values import LightSpec

from .control import smoothstep

mi = mitsuba()
import drjit as dr  # noqa: E402

# Shadow rays toward a SphereLight end this (relative) bit short of the light.
_END_SHORT = 1e-5


def _unit(v, what: str) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64).reshape(3)
    n = float(np.linalg.norm(v))
    if not np.isfinite(n) or n == 0.0:
        raise RendererParameterError(f"{what} must be a non-zero finite vector, got {v.tolist()}")
    return v / n


def _vec(v) -> "mi.Vector3f":
    return mi.Vector3f(float(v[0]), float(v[1]), float(v[2]))


from qcusd.vocabulary import DROPOFF_FORMS  # noqa: E402,F401  (Ch. 12.1's two forms)
from qcusd.exceptions import RendererParameterError


def dropoff_factor(d, r, form: str = "exact"):
    """T/T_max of Ch. 12.1 (numpy): ``1/(1 + (r/d)²)^{3/2}`` ("exact") or ``(d/(d + r))³`` ("ldr",
    the book's x³/(0.5x + 0.5)³, x = d/r, over its maximum 8); 0 where d ≤ 0."""
    d = np.asarray(d, dtype=np.float64)
    r = np.abs(np.asarray(r, dtype=np.float64))
    pos = d > 0
    ds = np.where(pos, d, 1.0)
    if form == "exact":
        f = (ds * ds / (ds * ds + r * r)) ** 1.5
    elif form == "ldr":
        f = (ds / (ds + r)) ** 3
    else:
        raise RendererParameterError(f"drop-off form must be one of {DROPOFF_FORMS}, got {form!r}")
    return np.where(pos, f, 0.0)


# ============================================================================================
# One class per shadow-casting kind: the kind's geometry (qcusd.light_kinds) plus its sampling,
# its light-table row, its cone/drop-off factor and the validation of its parameters
# ============================================================================================


class LightModel:
    """What every shadow-casting light model shares: the Ch. 12.1 drop-off parameters.

    ``ground_normal`` (n_G) and ``ground_offset`` (g, the plane n_G·x = g; None = the plane through
    the shading point) define the receiving plane of the drop-off; ``dropoff_form`` is "exact" or
    "ldr" (see the module docstring). They matter only when ``spec.dropoff`` is set (sphere lights).
    ``LightModel(spec, …)`` builds the model of ``spec.kind`` (:data:`MODELS`).
    """

    def __new__(cls, spec: LightSpec, **options):
        if cls is LightModel:
            cls = MODELS.get(spec.kind)
            if cls is None:
                raise RendererParameterError(f"light {spec.path!r}: LightSpec.kind {spec.kind!r} cannot cast "
                                             f"shadows (expected one of {', '.join(k.value for k in MODELS)})")
        return super().__new__(cls)

    def __init__(self, spec: LightSpec, *, ground_normal=(0.0, 1.0, 0.0), ground_offset: float | None = None,
                 dropoff_form: str = "exact", dropoff_reference=None):
        super().__init__(spec)
        self.dropoff = bool(getattr(spec, "dropoff", False)) and self.has_dropoff
        if dropoff_form not in DROPOFF_FORMS:
            raise RendererParameterError(f"light {spec.path!r}: drop-off form must be one of {DROPOFF_FORMS}, "
                             f"got {dropoff_form!r}")
        self.dropoff_form = dropoff_form
        self.ground_normal = _unit(ground_normal, f"light {spec.path!r}: ground normal")
        self.ground_offset = None if ground_offset is None else float(ground_offset)
        # T/T_ref instead of T/T_max: the factor divided by its value at a world point (e.g. where
        # the shadow model's C_1…1 was sampled, whose colour F′ is normalised to); may exceed 1
        self.dropoff_scale = 1.0
        self._validate(spec)
        if dropoff_reference is not None and self.dropoff:
            ref = float(self.dropoff_factor_np(np.asarray(dropoff_reference, dtype=np.float64).reshape(1, 3))[0])
            if not ref > 0.0:
                raise RendererParameterError(f"light {spec.path!r}: the drop-off is 0 at the reference point "
                                 f"{list(map(float, np.ravel(dropoff_reference)))}")
            self.dropoff_scale = 1.0 / ref

    #: the kind has the Ch. 12.1 drop-off (a light at a position)
    has_dropoff = False

    def _validate(self, spec: LightSpec) -> None:
        raise NotImplementedError

    def table_row(self) -> list[float]:
        """This light as a row of the per-lane light table (:func:`sample_table`):
        [is_sphere, x, y, z, cos_max, radius]."""
        raise NotImplementedError

    def sample(self, p: "mi.Point3f", u: "mi.Point2f") -> tuple["mi.Vector3f", "mi.Float"]:
        """A direction from p toward the light and the ray length (inf for a distant light)."""
        raise NotImplementedError

    def toward(self, p: "mi.Point3f") -> "mi.Vector3f":
        """n_L at p (Dr.Jit): the unit direction to the light (its centre for a sphere light)."""
        raise NotImplementedError

    def cone_factor(self, p: "mi.Point3f"):
        """The per-point factor of the object's own illumination at p: the ShapingAPI cone factor
        (1 for lights without a cone) times the Ch. 12.1 drop-off when ``spec.dropoff`` is set."""
        return dr.full(mi.Float, 1.0, dr.width(p))

    def dropoff_factor(self, p: "mi.Point3f"):
        """T/T_max of Ch. 12.1 at p (Dr.Jit; see the module docstring); 1 for a light without
        ``spec.dropoff`` or a distant light."""
        if not self.dropoff:
            return dr.full(mi.Float, 1.0, dr.width(p))
        n = _vec(self.ground_normal)
        v = _vec(self.position) - mi.Vector3f(p)          # p → light
        h = dr.dot(v, n)                                  # light's height above p's plane
        r2 = dr.maximum(dr.squared_norm(v) - h * h, 0.0)  # squared horizontal distance
        if self.ground_offset is None:
            d = h
        else:
            d = dr.full(mi.Float, float(np.dot(self.position, self.ground_normal)) - self.ground_offset,
                        dr.width(p))
        ds = dr.select(d > 0, d, 1.0)
        if self.dropoff_form == "exact":
            q = ds * ds / (ds * ds + r2)
            f = q * dr.sqrt(q)
        else:
            q = ds / (ds + dr.sqrt(r2))
            f = q * q * q
        return dr.select(d > 0, f * self.dropoff_scale, 0.0)

    def dropoff_factor_np(self, p: np.ndarray) -> np.ndarray:
        """:meth:`dropoff_factor` in numpy for points p (..., 3) (culling, tests, tools)."""
        p = np.asarray(p, dtype=np.float64)
        if not self.dropoff:
            return np.ones(p.shape[:-1])
        v = self.position - p
        h = v @ self.ground_normal
        r = np.sqrt(np.maximum(np.sum(v * v, axis=-1) - h * h, 0.0))
        d = h if self.ground_offset is None else (
            np.full(h.shape, float(self.position @ self.ground_normal) - self.ground_offset))
        return dropoff_factor(d, r, self.dropoff_form) * self.dropoff_scale

    def direction_cone(self, p: np.ndarray, rho: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(axis, half_angle) containing every direction from within rho of p to the light
        (culling; numpy). Shapes (N, 3), (N,)."""
        raise NotImplementedError


class DistantModel(LightModel, DistantLight):
    """A DistantLight: directions uniform in the cone of half-angle ``angle``/2; unbounded rays."""

    def _validate(self, spec: LightSpec) -> None:
        if spec.direction is None:
            raise RendererParameterError(f"light {spec.path!r}: LightSpec.direction is required for a distant light")
        self.direction = _unit(spec.direction, f"light {spec.path!r}: LightSpec.direction")
        angle = float(spec.angle)
        if not (0.0 <= angle < 360.0):
            raise RendererParameterError(f"light {spec.path!r}: LightSpec.angle must be in [0, 360), got {angle}")
        self.half_angle = math.radians(angle) / 2.0
        self.cos_max = math.cos(self.half_angle)

    def table_row(self) -> list[float]:
        return [0.0, *map(float, self.direction), float(self.cos_max), 0.0]

    def sample(self, p, u):
        if self.half_angle == 0.0:
            d = dr.zeros(mi.Vector3f, dr.width(u)) + _vec(self.direction)
            return d, dr.full(mi.Float, dr.inf, dr.width(u))
        return sample_distant(_vec(self.direction), self.cos_max, u)

    def toward(self, p):
        return dr.zeros(mi.Vector3f, dr.width(p)) + _vec(self.direction)

    def direction_cone(self, p, rho):
        p = np.asarray(p, dtype=np.float64)
        axis = np.broadcast_to(self.direction, p.shape)
        return axis, np.full(p.shape[:-1], self.half_angle)


class SphereModel(LightModel, SphereLight):
    """A SphereLight: directions uniform in the solid-angle cone the sphere subtends, rays ending on
    it; the ShapingAPI spot cone and the Ch. 12.1 drop-off for the object's own illumination."""

    has_dropoff = True

    def _validate(self, spec: LightSpec) -> None:
        if spec.position is None:
            raise RendererParameterError(f"light {spec.path!r}: LightSpec.position is required for a sphere light")
        self.position = np.asarray(spec.position, dtype=np.float64).reshape(3)
        r = float(spec.radius)
        if not (r >= 0.0 and math.isfinite(r)):
            raise RendererParameterError(f"light {spec.path!r}: LightSpec.radius must be >= 0, got {spec.radius}")
        self.radius = 0.0 if spec.treat_as_point else r
        cone = float(spec.cone_angle)
        soft = float(spec.cone_softness)
        if not (0.0 <= soft <= 1.0):
            raise RendererParameterError(f"light {spec.path!r}: LightSpec.cone_softness must be in [0, 1], got {soft}")
        if cone < 0.0:
            raise RendererParameterError(f"light {spec.path!r}: LightSpec.cone_angle must be >= 0, got {cone}")
        self.spot = cone < 180.0
        if self.spot:
            if spec.axis is None:
                raise RendererParameterError(f"light {spec.path!r}: LightSpec.axis is required when cone_angle < 180")
            self.axis = _unit(spec.axis, f"light {spec.path!r}: LightSpec.axis")
            self.cos_outer = math.cos(math.radians(cone))
            self.cos_inner = math.cos(math.radians(cone * (1.0 - soft)))

    def table_row(self) -> list[float]:
        return [1.0, *map(float, self.position), 1.0, float(self.radius)]

    def sample(self, p, u):
        return sample_sphere(_vec(self.position), self.radius, p, u)

    def toward(self, p):
        return dr.normalize(_vec(self.position) - mi.Vector3f(p))

    def cone_factor(self, p):
        if not self.spot:
            f = dr.full(mi.Float, 1.0, dr.width(p))
        else:
            cos_phi = dr.dot(dr.normalize(mi.Vector3f(p) - _vec(self.position)), _vec(self.axis))
            if self.cos_inner > self.cos_outer:
                f = smoothstep(self.cos_outer, self.cos_inner, cos_phi)
            else:
                f = dr.select(cos_phi >= self.cos_outer, 1.0, 0.0)
        if self.dropoff:
            f = f * self.dropoff_factor(p)
        return f

    def direction_cone(self, p, rho):
        # A ray from q (|q − p| ≤ rho) to a light point s, moved to start at p, points at
        # s + (p − q): within the light grown by rho.
        p = np.asarray(p, dtype=np.float64)
        v = self.position - p
        dist = np.linalg.norm(v, axis=-1)
        grown = self.radius + np.asarray(rho, dtype=np.float64)
        with np.errstate(divide="ignore", invalid="ignore"):
            axis = v / dist[..., None]
            half = np.arcsin(np.clip(grown / dist, 0.0, 1.0))
        inside = ~(dist > grown)
        axis = np.where(inside[..., None], np.array([0.0, 0.0, 1.0]), axis)
        half = np.where(inside, math.pi, half)
        return axis, half


#: the renderer's model of each shadow-casting kind
MODELS: dict[LightKind, type[LightModel]] = {LightKind.DISTANT: DistantModel, LightKind.SPHERE: SphereModel}


def sample_distant(direction, cos_max, u: "mi.Point2f") -> tuple["mi.Vector3f", "mi.Float"]:
    """Uniform in the cone of cos(half-angle) ``cos_max`` about the unit ``direction`` (scalars or
    per-lane arrays; cos_max = 1 gives exactly ``direction``). Rays are unbounded."""
    direction = mi.Vector3f(direction)
    loc = mi.warp.square_to_uniform_cone(u, cos_max)
    d = mi.Frame3f(direction).to_world(loc)
    # (1 − u) + u·1 is not always exactly 1 in float: keep angle 0 exactly on the axis
    d = dr.select(mi.Float(cos_max) >= 1.0, direction, d)
    return d, dr.full(mi.Float, dr.inf, dr.width(u))


def sample_sphere(center, radius, p: "mi.Point3f", u: "mi.Point2f") -> tuple["mi.Vector3f", "mi.Float"]:
    """Uniform in the solid-angle cone the sphere (center, radius) subtends from p, the ray ending
    (a hair short) on the sphere; radius 0 → exactly toward the centre. From inside the sphere:
    toward the centre with length 0 (nothing can block)."""
    v = mi.Vector3f(center) - mi.Vector3f(p)
    dist2 = dr.squared_norm(v)
    dist = dr.sqrt(dist2)
    w = v / dist
    if isinstance(radius, (int, float)) and radius == 0.0:
        return w, dist * (1.0 - _END_SHORT)
    r2 = mi.Float(radius) * mi.Float(radius)
    inside = (dist2 <= r2) & (r2 > 0)
    cos_max = dr.sqrt(dr.maximum(1.0 - r2 / dist2, 0.0))
    loc = mi.warp.square_to_uniform_cone(u, cos_max)
    d = mi.Frame3f(w).to_world(loc)
    cos_t = loc.z
    t = dist * cos_t - dr.sqrt(dr.maximum(r2 - dist2 * (1.0 - cos_t * cos_t), 0.0))
    d = dr.select(r2 > 0, d, w)
    t = dr.select(r2 > 0, t, dist)
    return dr.select(inside, w, d), dr.select(inside, 0.0, t * (1.0 - _END_SHORT))


def sample_table(table: list["mi.Float"], light: "mi.UInt32", p: "mi.Point3f", u: "mi.Point2f"):
    """Sample per lane the light ``light`` of a light table (columns of :meth:`LightModel.table_row`
    as Float arrays): one code path for every light of the shot."""
    col = [dr.gather(mi.Float, c, light) for c in table]
    v = mi.Vector3f(col[1], col[2], col[3])
    d_dist, t_dist = sample_distant(v, col[4], u)
    d_sph, t_sph = sample_sphere(v, col[5], p, u)
    is_sphere = col[0] > 0.5
    return dr.select(is_sphere, d_sph, d_dist), dr.select(is_sphere, t_sph, t_dist)


@dataclass(frozen=True)
class ShotLights:
    """The shadow-casting lights in index order (shadow[i] ↔ index i) and n_G."""

    models: tuple[LightModel, ...]
    ground_normal: np.ndarray

    @property
    def count(self) -> int:
        return len(self.models)


def shot_lights(lights: list[LightSpec], *, ground_offset: float | None = None,
                dropoff_form: str = "exact", dropoff_reference=None) -> ShotLights:
    """Sort out a shot's LightSpecs: distant/sphere lights with index ≥ 0 cast shadows, ordered by
    index (which must be 0…n−1); the first "dome" light gives n_G (default (0, 1, 0)).
    ``ground_offset``/``dropoff_form``/``dropoff_reference``: the drop-off's receiving plane
    n_G·x = g (None = through the shading point), form and reference point, passed to every
    LightModel — except where a light has its own (``LightSpec.dropoff_form`` other than "exact",
    ``LightSpec.dropoff_reference``: qc:light:dropoffForm/dropoffReference)."""
    casting = [l for l in lights if l.indexed]
    casting.sort(key=lambda l: l.index)
    indices = [l.index for l in casting]
    if indices != list(range(len(casting))):
        raise RendererParameterError(f"LightSpec.index of the shadow-casting lights must be 0..n-1 without gaps or "
                         f"repeats, got {indices} ({[l.path for l in casting]})")
    domes = [l for l in lights if l.kind is LightKind.DOME]
    n_g = np.array([0.0, 1.0, 0.0])
    if domes:
        n_g = _unit(domes[0].ground_normal, f"light {domes[0].path!r}: LightSpec.ground_normal")
    # a light's own drop-off form and reference point (qc:light:dropoffForm/Reference) win
    return ShotLights(tuple(LightModel(l, ground_normal=n_g, ground_offset=ground_offset,
                                       dropoff_form=_own(l, "dropoff_form", "exact", dropoff_form),
                                       dropoff_reference=_own(l, "dropoff_reference", None, dropoff_reference))
                            for l in casting), n_g)


def _own(spec: LightSpec, name: str, unset, default):
    value = getattr(spec, name, unset)
    if value is None or (isinstance(value, str) and value == unset):
        return default
    return value
