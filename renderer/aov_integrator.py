"""The ``qc_aov`` integrator: the CG object's own AOVs for one camera ray (book Ch. 8, 10.2, 12).

Registered with Mitsuba as ``qc_aov`` when this module is imported (qcusd.renderer imports it).
"""

from __future__ import annotations

import numpy as np

from qcusd.aovs import sample_names
from qcusd.backend import mitsuba
from qcusd.exceptions import RendererParameterError

from .control import illumination_control
from .plate_pixel import plate_pixel
from .lights import ShotLights
from .stratify import grid_sample

mi = mitsuba()
import drjit as dr  # noqa: E402


def _int_param(props, name: str, default: int, minimum: int) -> int:
    value = props.get(name, default)
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise RendererParameterError(f"qc_aov: parameter '{name}' must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _float_param(props, name: str, default: float, minimum: float) -> float:
    value = props.get(name, default)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (float(value) >= minimum):
        raise RendererParameterError(f"qc_aov: parameter '{name}' must be a number >= {minimum}, got {value!r}")
    return float(value)


class QcAovIntegrator(mi.SamplingIntegrator):
    r"""
    .. _integrator-qc_aov:

    qcusd object AOVs (:monosp:`qc_aov`)
    ------------------------------------

    .. pluginparameters::

     * - ao_samples
       - |int|
       - Ambient-occlusion rays per camera sample for ``objlight.a`` (stratified, cosine-weighted
         about the shading normal). 0 = no AO rays (visibility 1). (Default: 16)

     * - ao_radius
       - |float|
       - Length of the AO rays in world units; 0 = the diameter of the scene's bounding sphere.
         :py:meth:`set_frame` overrides it per frame. (Default: 0)

    For each camera ray, ``sample()`` finds the nearest hit on the CG object (the ``scene``
    argument) and returns, per sample (averaging over the pixel is the caller's job), the
    outputs of the AOV table's ``qcusd.aovs.SAMPLES`` in :meth:`aov_names` order:

    ==================  ================================================================
    AOV                 meaning
    ==================  ================================================================
    ``obj.A``           coverage weight after holdout: 0 (miss), 1 − c (held out by a proxy
                        in front with coverage c), or 1
    ``depth.Z``         view depth of the hit (+inf on a miss)
    ``obj.material``    material index of the hit mesh (−1 on a miss)
    ``objlight.L<i>``   t_i = F(n_L·n_S)[θ0, θ1] × spot-cone × visibility of light i through the
                        CG casters (self-shadow) and the proxy mesh (Ch. 10.2)
    ``objlight.a``      a = F(n_S·n_G)[ambient range] × sky visibility (the unoccluded fraction of
                        the cosine-weighted rays that go into the sky, d·n_G > 0; CG + proxy)
    ``bounce.RGB``      light gathered from the real scene (beyond the book): the mean over the
                        same cosine-weighted rays of the re-lit plate where they meet the proxy
                        mesh, the unseen ground below the horizon, 0 for sky and object (E/π)
    ``qc.rays``         rays traced for this sample
    ==================  ================================================================

    F is Eq. 8.1 with the hit mesh's illumination range (cos θ0, cos θ1), not clipped above
    cos θ1 for materials with the "ray" form (Ch. 5's [0, ∞) form; ``set_frame``'s ``shape_ray``). n_S is the interpolated
    shading normal (face normal without vertex normals), flipped to the side the ray came from.

    Shot state that Mitsuba properties cannot carry is set from Python: :py:meth:`configure`
    (lights, proxy scene, view-depth plane; once per shot) and :py:meth:`set_frame` (caster scene,
    per-shape material, range and form, AO radius, the bounce source; per frame). Without a bounce
    source ``bounce.RGB`` is 0 and the hemisphere rays are traced exactly as before it existed. Unconfigured, the integrator has no
    lights, no proxy, material −1 with range (−1, 1), depth = ray distance, and occludes with the
    rendered scene itself — so ``mi.render`` with ``{'type': 'qc_aov'}`` works on any scene.

    ``sample()`` takes two optional per-ray Float arrays beyond Mitsuba's interface:
    ``holdout_depth`` (view depth of a holdout proxy at the ray's pixel, +inf for none) and
    ``holdout_coverage`` (its coverage c).

    .. tabs::

        .. code-tab:: python

            'type': 'qc_aov',
            'ao_samples': 16
    """

    def __init__(self, props: "mi.Properties"):
        super().__init__(props)
        self.ao_samples = _int_param(props, "ao_samples", 16, 0)
        self.ao_radius = _float_param(props, "ao_radius", 0.0, 0.0)
        self.lights = ShotLights((), np.array([0.0, 1.0, 0.0]))
        self.proxy_scene = None
        self.depth_plane = None
        self.casters = None
        self.casters_set = False
        self.shape_material = None
        self.shape_c0 = None
        self.shape_c1 = None
        self.shape_ray = None
        self.bounce = None
        self._bounce_source = None  # the (image, ground, projection) tuple self.bounce was made from
        self.mirror_lights = None

    # ------------------------------------------------------------------ configuration

    def configure(self, lights: ShotLights | None = None, proxy_scene: "mi.Scene | None" = None,
                  depth_plane=None, mirror_lights=None) -> None:
        """Per-shot state: the shadow-casting lights and n_G, the proxy mesh's scene (or None),
        the view-depth plane ((a, b) with depth = a·p + b; None = ray distance), and the
        reflected light sources of Ch. 14 (``mirror_lights``: (images, projection, proxy_id) —
        images a list of (light index, LightModel of the image, Mirror), see
        :mod:`.mirror_lights`; None = none)."""
        if lights is not None:
            self.lights = lights
        self.proxy_scene = proxy_scene
        self.depth_plane = depth_plane
        self.mirror_lights = None
        if mirror_lights is not None and mirror_lights[0]:
            images, proj, pid = mirror_lights
            self.mirror_lights = (images, proj, mi.Int32(np.ascontiguousarray(pid, dtype=np.int32).ravel()))

    def set_frame(self, casters: "mi.Scene | None", shape_material: np.ndarray,
                  shape_range: np.ndarray, ao_radius: float, shape_ray: np.ndarray | None = None,
                  bounce=None) -> None:
        """Per-frame state: the casters scene (None = nothing casts shadows), per shape of the
        rendered scene (in ``scene.shapes()`` order) its material index and the control ranges
        (cos θ0, cos θ1) of the lights and, optionally, (cos θ0, cos θ1) of the hemispherical
        light — ``shape_range`` is (S, 2) or (S, 4); the ambient range defaults to (−1, 1).
        ``shape_ray`` (S,) bool: the shape's material has the "ray" illumination form (F not
        clipped above cos θ1; None = none has). ``bounce``: (image, ground, projection) — the
        real scene's re-lit plate (H, W, 3, linear), the unseen ground's radiance (3,) and
        :func:`.mirror_lights.camera_projection` — for the ``bounce.RGB`` gather; None = gather
        nothing (bounce.RGB = 0). The same tuple object again (the frame's next pass) reuses the
        arrays already uploaded."""
        if not (ao_radius >= 0.0):
            raise RendererParameterError(f"qc_aov: 'ao_radius' must be >= 0, got {ao_radius!r}")
        shape_material = np.asarray(shape_material, dtype=np.int32).reshape(-1)
        shape_range = np.asarray(shape_range, dtype=np.float32)
        if shape_range.size and shape_range.shape[-1] == 4:
            shape_range = shape_range.reshape(-1, 4)
        else:
            shape_range = shape_range.reshape(-1, 2)
            shape_range = np.concatenate([shape_range, np.tile(np.float32([-1.0, 1.0]), (len(shape_range), 1))],
                                         axis=1)
        if len(shape_range) != len(shape_material):
            raise RendererParameterError("qc_aov: 'shape_range' needs one range row per shape")
        self.casters = casters
        self.casters_set = True
        self.ao_radius = float(ao_radius)
        n = max(1, len(shape_material))
        pad = lambda a, v: np.concatenate([a, np.full(n - len(a), v, a.dtype)])  # noqa: E731
        self.shape_material = mi.Int32(pad(shape_material, -1))
        self.shape_c0 = mi.Float(pad(shape_range[:, 0], -1.0))
        self.shape_c1 = mi.Float(pad(shape_range[:, 1], 1.0))
        self.shape_a0 = mi.Float(pad(shape_range[:, 2], -1.0))
        self.shape_a1 = mi.Float(pad(shape_range[:, 3], 1.0))
        self.shape_ray = None
        if shape_ray is not None and np.any(shape_ray):
            ray = np.asarray(shape_ray, dtype=bool).reshape(-1)
            if len(ray) != len(shape_material):
                raise RendererParameterError("qc_aov: 'shape_ray' needs one flag per shape")
            self.shape_ray = mi.Bool(pad(ray, False))
        if bounce is None:
            self.bounce = self._bounce_source = None
        elif bounce is not self._bounce_source:  # the frame's passes share one upload
            self._bounce_source = None
            image, ground, proj = bounce
            image = np.ascontiguousarray(image, dtype=np.float32)
            _, _, _, _, _, _, width, height = proj
            if image.shape != (height, width, 3):
                raise RendererParameterError(f"qc_aov: 'bounce' image must be ({height}, {width}, 3), "
                                             f"got {image.shape}")
            ground = np.asarray(ground, dtype=np.float64).reshape(3)
            if not (np.all(np.isfinite(image)) and np.all(np.isfinite(ground))):
                raise RendererParameterError("qc_aov: 'bounce' radiance must be finite")
            self.bounce = (mi.Float(image.ravel()), mi.Color3f(*[float(v) for v in ground]), proj)
            self._bounce_source = bounce

    def aov_names(self):
        """The per-sample outputs of :meth:`sample`, in order (the AOV table, qcusd.aovs.SAMPLES)."""
        return sample_names(self.lights.count)

    def to_string(self):
        return (f"QcAovIntegrator[ao_samples={self.ao_samples}, ao_radius={self.ao_radius}, "
                f"lights={self.lights.count}, proxy={self.proxy_scene is not None}]")

    # ------------------------------------------------------------------ one camera ray

    def sample(self, scene: "mi.Scene", sampler, ray: "mi.Ray3f", medium=None, active=True,
               holdout_depth=None, holdout_coverage=None):
        active = mi.Bool(active) | dr.zeros(mi.Bool, dr.width(ray.o))  # full wavefront width
        casters = self.casters if self.casters_set else scene
        proxy = self.proxy_scene
        rays = dr.select(active, 1.0, 0.0)

        # --------------------------- Primary hit on the CG object ---------------------------

        pi = scene.ray_intersect_preliminary(ray, coherent=True, active=active)
        hit = active & pi.is_valid()
        si = pi.compute_surface_interaction(ray, mi.RayFlags.ShadingFrame, hit)
        facing_away = dr.dot(si.n, ray.d) > 0
        n_s = dr.select(facing_away, -si.sh_frame.n, si.sh_frame.n)
        p = si.p

        if self.depth_plane is not None:
            (a0, a1, a2), b = self.depth_plane
            depth = dr.fma(a0, p.x, dr.fma(a1, p.y, dr.fma(a2, p.z, b)))
        else:
            depth = mi.Float(si.t)
        depth = dr.select(hit, depth, dr.inf)

        # --------------------------- Material and illumination range ------------------------

        shape = dr.select(hit, pi.shape_index, 0)
        if self.shape_material is not None:
            material = dr.select(hit, dr.gather(mi.Int32, self.shape_material, shape, hit), -1)
            c0 = dr.gather(mi.Float, self.shape_c0, shape, hit)
            c1 = dr.gather(mi.Float, self.shape_c1, shape, hit)
            a0 = dr.gather(mi.Float, self.shape_a0, shape, hit)
            a1 = dr.gather(mi.Float, self.shape_a1, shape, hit)
            ray_form = None if self.shape_ray is None else dr.gather(mi.Bool, self.shape_ray, shape, hit)
        else:
            ray_form = None
            material = dr.full(mi.Int32, -1, dr.width(hit))
            c0 = a0 = mi.Float(-1.0)
            c1 = a1 = mi.Float(1.0)

        # --------------------------- Holdout by proxies in front ----------------------------

        weight = dr.select(hit, 1.0, 0.0)
        if holdout_depth is not None:
            cov = mi.Float(holdout_coverage) if holdout_coverage is not None else mi.Float(1.0)
            held = hit & (mi.Float(holdout_depth) < depth)
            weight = dr.select(held, 1.0 - cov, weight)

        # --------------------------- Direct lights: F × cone × visibility -------------------

        t_out = []
        for light in self.lights.models:
            u = sampler.next_2d()
            f = illumination_control(dr.dot(n_s, light.toward(p)), c0, c1, ray_form) * light.cone_factor(p)
            trace = hit & (f > 0)
            d, maxt = light.sample(p, u)
            shadow_ray = si.spawn_ray(d)
            shadow_ray.maxt = maxt
            blocked = mi.Bool(False)
            if casters is not None:
                blocked = casters.ray_test(shadow_ray, trace)
                rays += dr.select(trace, 1.0, 0.0)
            if proxy is not None:
                ask = trace & ~blocked
                blocked |= proxy.ray_test(shadow_ray, ask)
                rays += dr.select(ask, 1.0, 0.0)
            t_out.append(dr.select(trace & ~blocked, f, 0.0))

        # --------------------------- Reflected light sources (Ch. 14) ------------------------
        if self.mirror_lights is not None:
            images, proj, pid = self.mirror_lights
            width = proj[6]
            for index, image, mirror in images:
                u = sampler.next_2d()
                f = illumination_control(dr.dot(n_s, image.toward(p)), c0, c1, ray_form) * image.cone_factor(p)
                d, maxt = image.sample(p, u)
                nm = mi.Vector3f(*[float(v) for v in mirror.normal])
                p0 = mi.Point3f(*[float(v) for v in mirror.point])
                dn = dr.dot(d, nm)
                s_cross = dr.dot(p0 - p, nm) / dr.select(dn < 0, dn, -1.0)
                # where the ray to the image crosses the mirror plane, on the plate
                x = p + d * s_cross
                inside, ix, iy = plate_pixel(proj, x)
                on_mirror = inside & (dr.gather(mi.Int32, pid, iy * width + ix, inside) == mirror.proxy_id)
                trace = hit & (f > 0) & (dn < 0) & (s_cross > 0) & (s_cross < maxt) & on_mirror
                ray_m = si.spawn_ray(d)
                ray_m.maxt = s_cross * 0.999
                blocked = mi.Bool(False)
                for occ in (casters, proxy):
                    if occ is not None:
                        ask = trace & ~blocked
                        blocked |= occ.ray_test(ray_m, ask)
                        rays += dr.select(ask, 1.0, 0.0)
                t_out[index] = t_out[index] + float(mirror.reflectance) * dr.select(trace & ~blocked, f, 0.0)

        # --------------------------- Hemispherical light: F(n_S·n_G) × sky visibility -----
        # F (Ch. 8.3, with the material's ambient range) accounts for how much of the sky
        # hemisphere the orientation faces; the visibility is the unoccluded fraction of the
        # cosine-weighted rays that go INTO the sky (d·n_G > 0). Rays below the horizon are not
        # part of the hemispherical light: counting them as blocked by the ground proxy would
        # darken every non-horizontal surface twice.

        n_g = self.lights.ground_normal
        n_g_vec = mi.Vector3f(*[float(v) for v in n_g])
        f_a = illumination_control(dr.dot(n_s, n_g_vec), a0, a1)
        ambient = mi.Float(1.0)
        bounce = dr.zeros(mi.Color3f, dr.width(hit))
        n_ao = self.ao_samples
        occluders = [s for s in (casters, proxy) if s is not None]
        if n_ao > 0 and occluders:
            radius = self.ao_radius
            if radius == 0.0:
                radius = 2.0 * float(scene.bbox().bounding_sphere().radius)
            maxt = dr.opaque(mi.Float, radius)
            frame = mi.Frame3f(n_s)

            def body(j, sampler, acc, sky, rays):
                u = grid_sample(j, n_ao, sampler.next_2d())
                d = frame.to_world(mi.warp.square_to_cosine_hemisphere(u))
                into_sky = hit & (dr.dot(d, n_g_vec) > 0)
                ao_ray = si.spawn_ray(d)
                ao_ray.maxt = maxt
                blocked = mi.Bool(False)
                for s in occluders:
                    ask = into_sky & ~blocked
                    blocked |= s.ray_test(ao_ray, ask)
                    rays += dr.select(ask, 1.0, 0.0)
                acc += dr.select(into_sky & ~blocked, 1.0, 0.0)
                sky += dr.select(into_sky, 1.0, 0.0)
                return j + 1, sampler, acc, sky, rays

            zeros = dr.zeros(mi.Float, dr.width(hit))
            if self.bounce is None:
                _, sampler, acc, sky, rays = dr.while_loop(
                    (mi.UInt32(0), sampler, zeros, dr.zeros(mi.Float, dr.width(hit)), rays),
                    lambda j, *_: j < n_ao, body, labels=("j", "sampler", "acc", "sky", "rays"),
                    label="qc_aov ambient occlusion")
            else:
                sampler, acc, sky, rays, gathered = self._ambient_and_bounce(
                    si, hit, frame, n_g_vec, maxt, casters, proxy, sampler, rays, n_ao)
                bounce = dr.select(hit, gathered / float(n_ao), 0.0)
            ambient = dr.select(sky > 0, acc / dr.maximum(sky, 1.0), 1.0)
        a = dr.select(hit, f_a * ambient, 0.0)

        # --------------------------- Outputs ------------------------------------------------

        out = {"obj.A": weight, "depth.Z": depth, "obj.material": mi.Float(material), "objlight.a": a,
               "qc.rays": rays}
        out.update((f"objlight.L{i}", t) for i, t in enumerate(t_out))
        out.update({"bounce.R": bounce.x, "bounce.G": bounce.y, "bounce.B": bounce.z})
        return mi.Spectrum(weight), hit, [out[name] for name in self.aov_names()]

    # ------------------------------------------------------------------ bounce light

    def _ambient_and_bounce(self, si, hit, frame, n_g_vec, maxt, casters, proxy, sampler, rays, n_ao):
        """The hemisphere rays of ``objlight.a`` that also gather ``bounce.RGB`` (beyond the book).

        Every cosine-weighted ray is traced (not only those into the sky): the CG casters within
        the AO radius block it (no light from the object onto itself), else the proxy mesh,
        unbounded, is intersected. A proxy hit within the AO radius blocks the sky as before; any
        proxy hit gathers the re-lit plate at the pixel its point projects to (the proxy mesh is
        the surface the camera sees, so that pixel shows it); a ray that leaves the proxy mesh
        below the horizon (d·n_G < 0) gathers the unseen ground's radiance; the sky gathers
        nothing here (it is ``a``'s). The mean over the rays is E/π of the gathered light, in the
        plate's linear values (the cosine-weighted estimator).
        """
        image, ground, proj = self.bounce

        def body(j, sampler, acc, sky, rays, gathered):
            u = grid_sample(j, n_ao, sampler.next_2d())
            d = frame.to_world(mi.warp.square_to_cosine_hemisphere(u))
            up = dr.dot(d, n_g_vec) > 0
            into_sky = hit & up
            ray = si.spawn_ray(d)
            ray.maxt = maxt
            blocked = mi.Bool(False)
            if casters is not None:
                blocked = casters.ray_test(ray, hit)
                rays += dr.select(hit, 1.0, 0.0)
            ask = hit & ~blocked
            on_proxy = mi.Bool(False)
            t = mi.Float(dr.inf)
            if proxy is not None:
                far = si.spawn_ray(d)
                pi = proxy.ray_intersect_preliminary(far, coherent=False, active=ask)
                rays += dr.select(ask, 1.0, 0.0)
                on_proxy = ask & pi.is_valid()
                t = dr.select(on_proxy, pi.t, dr.inf)
                blocked |= on_proxy & (t < maxt)
            acc += dr.select(into_sky & ~blocked, 1.0, 0.0)
            sky += dr.select(into_sky, 1.0, 0.0)
            inside, ix, iy = plate_pixel(proj, si.p + d * dr.select(on_proxy, t, 0.0))
            seen = on_proxy & inside
            light = dr.gather(mi.Color3f, image, iy * proj[6] + ix, seen)
            unseen_ground = ask & ~on_proxy & ~up
            gathered += dr.select(seen, light, dr.select(unseen_ground, ground, 0.0))
            return j + 1, sampler, acc, sky, rays, gathered

        zeros = dr.zeros(mi.Float, dr.width(hit))
        _, sampler, acc, sky, rays, gathered = dr.while_loop(
            (mi.UInt32(0), sampler, zeros, dr.zeros(mi.Float, dr.width(hit)), rays,
             dr.zeros(mi.Color3f, dr.width(hit))),
            lambda j, *_: j < n_ao, body, labels=("j", "sampler", "acc", "sky", "rays", "gathered"),
            label="qc_aov ambient occlusion and bounce")
        return sampler, acc, sky, rays, gathered


mi.register_integrator("qc_aov", lambda props: QcAovIntegrator(props))
