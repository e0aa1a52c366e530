"""The plain values passed between qcusd's stages (DESIGN.md "Data flow").

shot reader ──► Camera, ProxySpec, LightSpec, ShadowModelSpec, MaterialSpec, CGMesh, RenderSettings
proxy       ──► GBuffer, ProxyMesh
renderer    ──► AOVs
compositor  ──► the comp image

Every value is a dataclass of numpy arrays and numbers: nothing here knows USD or Mitsuba.
Conventions: images are (H, W) or (H, W, C) float32, row 0 at the top; pixel (x, y) =
(column, row) with pixel centres at +0.5. World space is the USD stage's world space.
Camera space is USD's: +X right, +Y up, the camera looks down −Z.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np

from .exceptions import ShotError
from .light_kinds import LightKind


# --------------------------------------------------------------------------------------------
# Camera
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Camera:
    """The plate camera: a pinhole or an orthographic projection onto the plate's pixels.

    ``cam_to_world`` is a 4x4 matrix acting on column vectors (``world = M @ [x, y, z, 1]``);
    note USD's GfMatrix4d is row-vector convention: the reader transposes.

    Perspective: ``fx, fy`` focal lengths in pixels, ``cx, cy`` principal point in pixels
    (top-left origin). Orthographic: ``fx, fy`` are pixels per world unit and ``cx, cy`` the
    pixel where the camera axis meets the image. The book's default camera (DESIGN.md) is
    ``Camera.default(width, height)``: orthographic, 1 world unit = 1 pixel, image centre at the
    origin, looking down −Z, eye vector E = (0, 0, 1).
    """

    width: int
    height: int
    projection: str  # "perspective" | "orthographic"
    cam_to_world: np.ndarray
    fx: float
    fy: float
    cx: float
    cy: float
    near: float = 1e-3
    far: float = 1e7

    @staticmethod
    def default(width: int, height: int, *, distance: float = 1e4) -> "Camera":
        """The book's parallel projection (Ch. 7): ortho, 1 unit = 1 pixel, centred on the origin."""
        m = np.eye(4)
        m[2, 3] = distance  # far enough in +Z that the scene (around z = 0) is in front
        return Camera(width, height, "orthographic", m, 1.0, 1.0, width / 2.0, height / 2.0,
                      near=0.0, far=2.0 * distance)

    @property
    def world_to_cam(self) -> np.ndarray:
        return np.linalg.inv(self.cam_to_world)

    @property
    def position(self) -> np.ndarray:
        return self.cam_to_world[:3, 3].copy()

    @property
    def forward(self) -> np.ndarray:
        """The unit viewing axis in world space (camera −Z)."""
        f = -self.cam_to_world[:3, 2]
        return f / np.linalg.norm(f)

    def pixel_rays(self, px: np.ndarray, py: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World-space ray origins and unit directions through plate positions (px, py).

        ``px, py`` are continuous pixel coordinates (a pixel's centre is at +0.5).
        """
        px = np.asarray(px, dtype=np.float64)
        py = np.asarray(py, dtype=np.float64)
        rot = self.cam_to_world[:3, :3]
        if self.projection == "perspective":
            d_cam = np.stack([(px - self.cx) / self.fx, -(py - self.cy) / self.fy,
                              -np.ones_like(px)], axis=-1)
            d = d_cam @ rot.T
            d /= np.linalg.norm(d, axis=-1, keepdims=True)
            o = np.broadcast_to(self.position, d.shape).copy()
        else:
            o_cam = np.stack([(px - self.cx) / self.fx, -(py - self.cy) / self.fy,
                              np.zeros_like(px)], axis=-1)
            o = o_cam @ rot.T + self.position
            d = np.broadcast_to(self.forward, o.shape).copy()
        return o, d

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Plate pixel coordinates (px, py) and view depth (> 0 in front) of world points."""
        p = np.asarray(points, dtype=np.float64)
        pc = p @ self.world_to_cam[:3, :3].T + self.world_to_cam[:3, 3]
        depth = -pc[..., 2]
        if self.projection == "perspective":
            with np.errstate(divide="ignore", invalid="ignore"):
                px = self.cx + self.fx * pc[..., 0] / depth
                py = self.cy - self.fy * pc[..., 1] / depth
        else:
            px = self.cx + self.fx * pc[..., 0]
            py = self.cy - self.fy * pc[..., 1]
        return px, py, depth

    def view_vectors(self, points: np.ndarray) -> np.ndarray:
        """Unit eye vectors E (from the surface point toward the eye) at world points."""
        if self.projection == "orthographic":
            return np.broadcast_to(-self.forward, np.shape(points)).astype(np.float64)
        e = self.position - np.asarray(points, dtype=np.float64)
        return e / np.linalg.norm(e, axis=-1, keepdims=True)


# --------------------------------------------------------------------------------------------
# Proxies (the real scene) and their G-buffer
# --------------------------------------------------------------------------------------------


class Receives(enum.IntFlag):
    """What a proxy receives from the CG object (``qc:proxy:receives``)."""

    NONE = 0
    SHADOW = 1
    AMBIENT = 2
    REFLECTION = 4
    REFRACTION = 8

    @staticmethod
    def from_tokens(tokens) -> "Receives":
        flags = Receives.NONE
        for t in tokens:
            flags |= Receives[str(t).upper()]
        return flags


@dataclass
class ProxySpec:
    """One proxy of the real scene: a masked-3D gprim or a mock-3D map (Ch. 6, 11, 15).

    ``kind`` is one of "plane", "cube", "sphere", "cylinder", "cone", "mesh", "depth", "normal".
    ``to_world`` (4x4, column vectors) places the gprim; ``params`` holds its UsdGeom sizes in
    object space (plane: width, length, axis; cube: size; sphere: radius; cylinder/cone: radius,
    height, axis). ``mesh_points``/``mesh_faces`` (triangulated) for "mesh". For "depth": ``map``
    (H, W) view depth after scale/offset (0/NaN = no data) and for "normal": ``map`` (H, W, 3)
    camera-space normals and ``thickness_map`` (H, W) c in [0, 1].
    ``mask`` (H, W) float32 coverage in [0, 1], or None for "everywhere the geometry is".
    """

    path: str
    kind: str
    layer: int = 0
    receives: Receives = Receives.SHADOW | Receives.AMBIENT
    to_world: np.ndarray = field(default_factory=lambda: np.eye(4))
    params: dict = field(default_factory=dict)
    mesh_points: np.ndarray | None = None
    mesh_faces: np.ndarray | None = None
    map: np.ndarray | None = None
    thickness_map: np.ndarray | None = None
    mask: np.ndarray | None = None
    ior: float = 1.5
    thickness: float = 1.0
    reflectance: float = 1.0
    roughness: float = 0.0
    translucency_mask: np.ndarray | None = None
    holdout: bool = True
    shadow_model: int = -1  # index into Shot.shadow_models, -1 = the region/default model
    # normal maps only: where p_S is — "plane" (Ch. 7.2, p_S = (i, j, 0): the plane through
    # to_world's translation perpendicular to the camera axis), "poisson" (that plane plus the
    # height from the normals by a Poisson solve inside the mask, Ch. 6.5.3) or "lightPath"
    # (the plane, plus for each light's shadows the height integrated along the line to that
    # light, Ch. 7.1: GBuffer.light_pixels/light_points)
    normal_positions: str = "plane"
    # ``qc:proxy:glass``: "solid" (both interfaces traced, beyond the book), "shell" (the book's
    # thickness model, Ch. 7.3), or None = the fallback, solid for closed proxies (sphere, cube,
    # cylinder, cone, closed mesh), shell otherwise (qcusd.proxy.glass_model)
    glass: str | None = None


@dataclass
class GlassSolid:
    """A closed refraction receiver traced as solid glass (``qc:proxy:glass = "solid"``), in world
    space, built by the proxy stage (qcusd.proxy.glass_solids) for the renderer to intersect.

    ``proxy_id`` indexes the shot's proxies (its pixels in ``GBuffer.proxy_id``), ``ior`` is η of
    the glass (air outside). The surface is a closed triangle mesh ``points`` (V, 3) float64,
    ``faces`` (F, 3) int32 with ``normals`` (V, 3) per-vertex shading normals (None = the flat
    face normals); a sphere under a similarity transform is exact instead: ``sphere_center``
    (3,) and ``sphere_radius`` > 0 (then points/faces are empty).
    """

    proxy_id: int
    ior: float
    points: np.ndarray
    faces: np.ndarray
    normals: np.ndarray | None = None
    sphere_center: np.ndarray | None = None
    sphere_radius: float = 0.0


@dataclass
class GBuffer:
    """Plate-aligned images of the proxies (Ch. 6–7): one winning proxy per pixel.

    ``proxy_id`` (H, W) int32 indexes the shot's proxies (−1 where there is none). Position and
    normal are world space (NaN where there is no proxy); the normal faces the camera.
    ``depth`` is the view depth (distance along the viewing axis), +inf where there is no proxy.
    ``coverage`` is the winning proxy's mask value. ``receives`` (H, W) uint8 holds Receives bits.
    ``view`` (H, W, 3) is the unit eye vector E at each pixel (toward the camera).
    """

    position: np.ndarray
    normal: np.ndarray
    depth: np.ndarray
    coverage: np.ndarray
    proxy_id: np.ndarray
    receives: np.ndarray
    view: np.ndarray
    ior: np.ndarray
    thickness: np.ndarray  # c in [0, 1]
    thickness_scale: np.ndarray  # qc:proxy:thickness, world units
    reflectance: np.ndarray
    roughness: np.ndarray
    holdout: np.ndarray  # bool
    # the mixing weight f of Ch. 7.4 per pixel, float64 (qcusd.algebra.optics.mixing_weight: f_e on
    # refraction receivers, qc:proxy:reflectance on reflection-only ones, 0 elsewhere), computed
    # once by the proxy stage; None: not computed (the renderer computes it from the same function)
    fresnel: np.ndarray | None = None
    # what the refraction receivers hide: the G-buffer of the other proxies (same proxy ids),
    # for the refracted rays that continue behind the glass (None without refraction receivers)
    behind: "GBuffer | None" = None
    # the real scene behind the glass as triangles (Ch. 15): ``behind``'s proxies meshed within
    # 8 px of the refraction receivers (qcusd.proxy.behind_glass_mesh); None without them
    behind_mesh: "ProxyMesh | None" = None
    # where "lightPath" normal maps give each shadow-casting light (index order) its own height
    # (Ch. 7.1): the flat pixel indices y·W + x (S,) and each light's shadow-ray origins there
    # (n_lights, S, 3) float32 world points; elsewhere the rays start at ``position``. None when
    # no proxy needs it.
    light_pixels: np.ndarray | None = None
    light_points: np.ndarray | None = None
    # what the winner partly covers at its anti-aliased mask edges (coverage < 1): the G-buffer
    # of the best other proxy there (proxy id −1 elsewhere); None when there is no such pixel
    under: "GBuffer | None" = None
    # the refraction receivers traced as solid glass (qc:proxy:glass = "solid"); empty when none
    solids: list = field(default_factory=list)

    @property
    def shape(self) -> tuple[int, int]:
        return self.depth.shape

    def receives_mask(self, flag: Receives) -> np.ndarray:
        return (self.receives & int(flag)) != 0


@dataclass
class ProxyMesh:
    """World-space triangles of the real scene, built from the G-buffer (no triangle crosses a
    mask edge or a depth discontinuity). Rays that must hit the real scene use it."""

    points: np.ndarray  # (V, 3) float32
    faces: np.ndarray  # (F, 3) int32


# --------------------------------------------------------------------------------------------
# Lights, shadow models, materials, the CG object
# --------------------------------------------------------------------------------------------


@dataclass
class LightSpec:
    """A light of the shot (UsdLux + QcLightAPI), Ch. 8 and 12.

    kind: a :class:`qcusd.light_kinds.LightKind` (a kind's name is accepted and converted):
    DISTANT (``direction`` = unit n_L toward the light, ``angle`` = UsdLux inputs:angle, the full
    apex angle in degrees), SPHERE (``position``, ``radius``; ``treat_as_point``; spot cone
    ``cone_angle``/``cone_softness`` in degrees about ``axis``, the light's −Z), DOME (the
    hemispherical light, ``ground_normal``).
    ``shadow_mask`` (H, W) is the plate's own lit state o_i (1 = lit), None = lit everywhere.
    """

    path: str
    kind: LightKind
    index: int = -1
    direction: np.ndarray | None = None
    angle: float = 0.53
    position: np.ndarray | None = None
    radius: float = 0.0
    treat_as_point: bool = False
    axis: np.ndarray | None = None
    cone_angle: float = 180.0
    cone_softness: float = 0.0
    ground_normal: np.ndarray = field(default_factory=lambda: np.array([0.0, 1.0, 0.0]))
    shadow_mask: np.ndarray | None = None
    dropoff: bool = False
    #: Ch. 12.1 drop-off: "exact" or "ldr", and the world point where the factor is 1 (None: T/T_max)
    dropoff_form: str = "exact"
    dropoff_reference: np.ndarray | None = None

    def __post_init__(self):
        try:
            self.kind = LightKind(self.kind)
        except ValueError:
            raise ShotError(f"light {self.path!r}: unknown LightSpec.kind {self.kind!r} "
                            f"(expected one of {', '.join(k.value for k in LightKind)})") from None

    @property
    def indexed(self) -> bool:
        """The light casts a distinct shadow L_i (a shadow-casting kind with an index ≥ 0)."""
        return self.kind.casts_shadows and self.index >= 0


@dataclass
class ShadowModelSpec:
    """A QcShadowModel (Ch. 12): 2^n plate colours for the n lights it names (index Σ L_i 2^i).

    ``colors`` (2^n, 3) and ``ambient_color`` (3,) are in the plate's encoding, as sampled.
    ``light_indices`` are the light indices L0…Ln−1 in order; ``region`` (H, W) float32 or None.
    """

    path: str
    light_indices: list[int]
    colors: np.ndarray
    ambient_color: np.ndarray | None = None
    region: np.ndarray | None = None


@dataclass
class MaterialSpec:
    """A QcBarycentricMaterialAPI material (Ch. 9, 12).

    model "diffuse": the bilinear C(t, a) with control colours c00 = C(0,0), c01 = C(0,1),
    c10 = C(1,0), c11 = C(1,1); model "shadowModel": M·F′(t_0…t_{n−1}) with ``tint`` = M and the
    shadow model ``shadow_model`` (index into the shot's list). ``illumination_range`` is
    (cos θ0, cos θ1) of the control function F of the lights (Ch. 8.2), ``ambient_range`` that
    of the hemispherical light (Ch. 8.3; the book prefers θ0 = 0, θ1 = π, i.e. (−1, 1)).
    """

    path: str
    model: str = "diffuse"
    c00: np.ndarray = field(default_factory=lambda: np.zeros(3))
    c01: np.ndarray = field(default_factory=lambda: np.zeros(3))
    c10: np.ndarray = field(default_factory=lambda: np.zeros(3))
    c11: np.ndarray = field(default_factory=lambda: np.ones(3))
    shadow_model: int = -1
    tint: np.ndarray = field(default_factory=lambda: np.ones(3))
    illumination_range: tuple[float, float] = (-1.0, 1.0)
    ambient_range: tuple[float, float] = (-1.0, 1.0)
    #: "segment" (t ∈ [0, 1], the book's F) or "ray" (t unbounded above cos θ1; Ch. 5's [0, ∞) form)
    illumination_form: str = "segment"
    #: scale of the gathered bounce light (qc:bounceGain; 0 = none)
    bounce_gain: float = 1.0


@dataclass
class CGMesh:
    """One triangulated mesh of the CG object at one time code, in world space."""

    path: str
    points: np.ndarray  # (V, 3) float32
    faces: np.ndarray  # (F, 3) int32
    normals: np.ndarray | None = None  # (V, 3) per-vertex, or None for face normals
    material: int = -1  # index into the shot's materials
    casts_shadows: bool = True
    reflected: bool = True
    refracted: bool = True


@dataclass(frozen=True)
class RenderSettings:
    """QcRenderSettingsAPI values (Ch. 10)."""

    shadow_samples: int = 256
    ao_samples: int = 64
    ao_radius: float = 0.0  # 0 = the CG object's bounding-sphere diameter
    seed: int = 0
    spp: int = 4
    mirror_lights: bool = False
    #: qc:render:bounce: light between the real scene and the object (bounce.RGB, bleed.RGB)
    bounce: bool = True
    #: qc:render:adaptive: a first batch of 16 shadow samples, the rest only where it disagrees
    adaptive: bool = True


@dataclass(frozen=True)
class RenderProduct:
    """The shot's UsdRender.Product (the first product of the QcRenderSettingsAPI settings, else
    of any UsdRender.Settings), as qcusd.batch.naming uses it."""

    path: str
    #: ``productName`` (its default value) as a string; None when unset or empty
    name: str | None = None
    #: the non-empty ``sourceName`` of each RenderVar in ``orderedVars``, in order
    sources: tuple[str, ...] = ()


# --------------------------------------------------------------------------------------------
# What the renderer produces
# --------------------------------------------------------------------------------------------


@dataclass
class SecondaryHits:
    """The CG object seen by the reflected or refracted rays of receiver pixels (Ch. 7.2–7.3):
    the same per-pixel shading inputs as the primary pass, at the secondary hit.

    ``alpha`` (H, W) coverage (fraction of the pixel's secondary rays that hit the object before
    any proxy), ``material`` (H, W) int32 (−1 where none), ``objlight`` (n, H, W) t_i and
    ``objlight_a`` (H, W) a at the hit (lit by the scene's lights with visibility).
    """

    alpha: np.ndarray
    material: np.ndarray
    objlight: np.ndarray
    objlight_a: np.ndarray
    # the real scene seen by the same rays: fraction of the pixel's rays that met a proxy first
    # (H, W) and, averaged over those, the visibility of each light there past the CG object
    # (n, H, W) — the object's new shadows seen in the mirror / through the glass
    background_fraction: np.ndarray | None = None
    background_visibility: np.ndarray | None = None
    #: (H, W, 3) light gathered from the real scene at the hit (bounce.RGB), None: none gathered
    bounce: np.ndarray | None = None


@dataclass
class AOVs:
    """One frame's render passes at plate resolution (DESIGN.md "AOVs").

    ``shadow`` (n, H, W): fraction of light i reaching the proxy point past the CG object.
    ``ao`` (H, W): ambient visibility of the proxy point past the CG object.
    ``obj_alpha`` (H, W): the CG object's anti-aliased coverage after holdout; ``obj_depth``
    (H, W) its view depth (+inf where none); ``obj_material`` (H, W) int32 material index
    (−1 where none); ``objlight`` (n, H, W) the t_i and ``objlight_a`` (H, W) the a of the
    object's own illumination, averaged over the pixel's object samples.
    ``fresnel``/``thickness`` (H, W).
    ``refl_hits``/``refr_hits``: what the renderer traced for reflection/refraction receivers;
    the compositor shades them and returns the images (``CompositeResult.refl``/``refr``).
    The AOV table (:mod:`qcusd.aovs`) says which fields the object pass fills and which the EXR
    layers are made of.
    """

    shadow: np.ndarray
    ao: np.ndarray
    obj_alpha: np.ndarray
    obj_depth: np.ndarray
    obj_material: np.ndarray
    objlight: np.ndarray
    objlight_a: np.ndarray
    fresnel: np.ndarray | None = None
    thickness: np.ndarray | None = None
    refl_hits: SecondaryHits | None = None
    refr_hits: SecondaryHits | None = None
    # the G-buffer's under layer (anti-aliased mask edges): its shadow (n, H, W) and ambient
    # visibility (H, W); None without one
    shadow_under: np.ndarray | None = None
    ao_under: np.ndarray | None = None
    #: (H, W, 3) light gathered on the object from the real scene (E/π in the plate's linear
    #: values, weight-averaged like objlight); None when the frame gathered none
    bounce: np.ndarray | None = None
    stats: dict = field(default_factory=dict)  # timings and ray counts, for benchmarks


@dataclass
class ReceiverPasses:
    """The renderer's receiver passes of a frame, before the object's: what the real scene's new
    light depends on (the fields of :class:`AOVs` of the same names)."""

    shadow: np.ndarray  # (n, H, W)
    ao: np.ndarray  # (H, W)
    shadow_under: np.ndarray | None = None
    ao_under: np.ndarray | None = None


@dataclass
class RealRadiance:
    """The real scene's light as the CG object's bounce rays gather it (beyond the book; Ch. 8.3).

    ``image`` (H, W, 3) float32: the plate re-lit by the frame's new shadows and ambient
    occlusion, linear (decoded), at plate resolution — what a ray that hits the proxy mesh sees
    at the pixel its hit point projects to. ``ground`` (3,): the radiance of ground the camera
    does not see (a bounce ray that goes below the horizon and leaves the proxy mesh): the mean of
    ``image`` over the ground-facing proxy pixels.
    """

    image: np.ndarray
    ground: np.ndarray
