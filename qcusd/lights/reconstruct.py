"""``qcusd lights``: everything between the command line and the USD edit (testable in-process)."""

from __future__ import annotations

import numpy as np

from qcusd import schema as qc
from qcusd.authoring.surfaces import shot_surfaces, surface_at
from qcusd.colour import LINEAR_REC709, convert, plate_spaces
from qcusd.exceptions import AuthoringError, QcusdError
from qcusd.imageio import read_image
from qcusd.shot import read_shot
from qcusd.usdgeom import matrix

from .authoring import (
    add_light_to_model,
    author_distant_light,
    author_ground_normal,
    light_prim,
    open_stage,
    save_and_resample,
    save_stage,
    set_light_angle,
)
from .chrome_ball import Pinhole, light_from_chrome_ball
from .correspondences import CLICK_NOISE_PX, angle_between, fit_directional_light
from .hemisphere import ground_normal_from_points, plane_normal
from .orientation import elevation_azimuth
from .pairs3d import PROBE_RADIUS, light_from_3d_pairs, probe_point
from .penumbra import angular_diameter, edge_profile

from pxr import Usd, UsdGeom, UsdLux  # noqa: E402  (after qcusd registers schemas)


def _read(path):
    shot = read_shot(path)
    if shot.camera is None:
        raise QcusdError(f"{path}: no readable QcPlate (expected one with qc:file, for the plate camera)")
    return shot


#: a 3-D pair whose shadow ray rises less than this over the shadow's surface is not an occluder
MIN_RAY_ELEVATION_DEG = 3.0
#: two 2-D hypotheses this far apart that fit equally well are reported as ambiguous
AMBIGUOUS_DEG = 10.0


def _pairs_3d(shot, surfaces, pairs):
    """The pairs' world points on the shot's proxies (qcusd.lights.pairs3d.probe_point), or the
    first pixel that is on none, as (None, message)."""
    if surfaces is None:
        return None, "the shot has no proxies"
    g = surfaces.gbuffer

    def exact(x, y):  # the click's own ray onto the local plane of the proxy there (sub-pixel)
        try:
            return surface_at(surfaces, x, y, radius=2).point
        except AuthoringError:
            return None

    occ, sh = [], []

    def rises(po, ps, n_s):  # O − S leaves the shadow's surface toward the light's side
        v = po - ps
        return n_s is None or np.dot(v, n_s) >= np.sin(np.radians(MIN_RAY_ELEVATION_DEG)) * np.linalg.norm(v)

    for k, (o, s) in enumerate(pairs):
        ps = exact(*s)
        if ps is None:
            return None, f"pair {k}'s shadow pixel {s[0]:g},{s[1]:g} is on no proxy"
        ix, iy = int(s[0]), int(s[1])
        n_s = g.normal[iy, ix] if np.all(np.isfinite(g.normal[iy, ix])) else None
        # the occluder's own pixel; where it sees past a silhouette (no data, or the receiver
        # itself: O − S would run along the shadow's surface, which no light casting that shadow
        # can do) the front-most proxy points around it
        po = exact(*o)
        if po is None or not rises(po, ps, n_s):
            po = probe_point(g.position, g.depth, *o, radius=PROBE_RADIUS)
        if po is None or not rises(po, ps, n_s):
            return None, (f"pair {k}'s occluder pixel {o[0]:g},{o[1]:g} is on no proxy above its shadow's "
                          "surface (the occluder has no proxy there)")
        occ.append(po)
        sh.append(ps)
    return (np.array(occ), np.array(sh)), None


def _ground(stage, shot, ground):
    """The ground normal for elevations: --ground's plane, else the DomeLight's
    qc:light:groundNormal when authored, else the stage's up axis."""
    if ground is not None:
        n, how = _ground_normal(stage, ground, shot.camera)
        return n, f"{how} of <{ground}>"
    for p in stage.Traverse():
        if p.IsA(UsdLux.DomeLight) and qc.LightAPI(p):
            attr = qc.LightAPI(p).GetGroundNormalAttr()
            if attr and attr.HasAuthoredValue():
                n = np.asarray(attr.Get(), np.float64)
                if np.linalg.norm(n) > 0:
                    return n / np.linalg.norm(n), f"qc:light:groundNormal of <{p.GetPath()}>"
    up = np.array([0.0, 0.0, 1.0]) if UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z else np.array([0.0, 1.0, 0.0])
    return up, "the stage's up axis"


def _orientations(directions: dict, normal, camera) -> dict:
    out = {}
    for name, d in directions.items():
        if d is not None:
            e, a = elevation_azimuth(d, normal, camera.forward, camera.cam_to_world[:3, 0])
            out[name] = {"elevation_deg": e, "azimuth_deg": a}
    return out


def _penumbra(shot, surfaces, segment, direction, pts3d, pairs, blur_px):
    """The light's angular diameter from the marked edge (qcusd.lights.penumbra), its distance
    the 3-D occluder-to-shadow length of the pair whose shadow is nearest the segment."""
    if pts3d is None:
        raise QcusdError("--penumbra: needs every pair on the shot's proxies (their 3-D occluder-to-shadow distance)")
    # Rec.709 luminance of linear light: the plate from its own colour space to linear Rec.709
    rgb = convert(shot.plate.pixels(shot.time)[..., :3], plate_spaces(shot.plate.color_space).plate,
                  LINEAR_REC709).astype(np.float64)
    lum = rgb[..., :3] @ np.array([0.2126, 0.7152, 0.0722])  # Rec.709 luminance (linear light)
    prof = edge_profile(lum, *segment)
    g = surfaces.gbuffer  # the G-buffer the pairs were read from (pts3d implies it)
    p10 = probe_point(g.position, g.depth, *prof.p10)
    p90 = probe_point(g.position, g.depth, *prof.p90)
    if p10 is None or p90 is None:
        raise QcusdError("--penumbra: the edge is on no proxy (expected it on the receiver's surface)")
    mid = 0.5 * (np.asarray(segment[0]) + np.asarray(segment[1]))
    k = int(np.argmin([np.hypot(s[0] - mid[0], s[1] - mid[1]) for _, s in pairs]))
    occ, sh = pts3d
    dist = float(np.linalg.norm(occ[k] - sh[k]))
    angle = angular_diameter(p10, p90, direction, dist, width_px=prof.width_px, blur_px=blur_px)
    return {"segment": [list(map(float, segment[0])), list(map(float, segment[1]))],
            "width_10_90_px": prof.width_px, "p10_px": prof.p10.tolist(), "p90_px": prof.p90.tolist(),
            "pair": k, "occluder_to_shadow": dist, "blur_px": blur_px, "angle_deg": angle}


def _ground_normal(stage, prim_path: str, camera) -> tuple[np.ndarray, str]:
    prim = stage.GetPrimAtPath(prim_path) if prim_path.startswith("/") else None
    if not prim:
        raise QcusdError(f"--ground {prim_path}: no such prim (expected an absolute path to a plane or mesh proxy)")
    m = matrix(UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(Usd.TimeCode.Default()))
    if prim.IsA(UsdGeom.Plane):
        n = plane_normal(m, UsdGeom.Plane(prim).GetAxisAttr().Get() or "Z")
        centre = m[:3, 3]
        how = "plane axis"
    elif prim.IsA(UsdGeom.Mesh):
        pts = np.asarray(UsdGeom.Mesh(prim).GetPointsAttr().Get() or [], np.float64)
        if len(pts) == 0:
            raise QcusdError(f"<{prim_path}>.points: empty (expected a ground mesh)")
        world = pts @ m[:3, :3].T + m[:3, 3]
        n = ground_normal_from_points(world)
        centre = world.mean(0)
        how = "least-squares plane of the mesh points"
    else:
        raise QcusdError(f"--ground <{prim_path}> is a {prim.GetTypeName() or 'typeless prim'} "
                         "(expected a UsdGeom Plane or Mesh)")
    toward_camera = camera.position - centre if camera.projection == "perspective" else -camera.forward
    if np.dot(n, toward_camera) < 0:
        n = -n
    return n / np.linalg.norm(n), how


def run_lights(shot_path, *, light=None, pairs=(), focal=None, hypothesis=None, chrome_ball=None,
               ball_circle=None, crop_origin=None, ground=None, dome=None, dry_run=False, pairs_given=False,
               penumbra=None, blur_px=0.0, add_to=None, shadow_mask=None) -> dict:
    """Fit, author and save; returns the report (directions in camera and world space)."""
    if pairs_given and chrome_ball:
        raise QcusdError("--pairs and --chrome-ball: expected one way to find the light, not both")
    wants_light = pairs_given or chrome_ball is not None
    if wants_light and not light:
        raise QcusdError("--light NAME: required with --pairs or --chrome-ball")
    if light and not wants_light:
        raise QcusdError(f"--light {light}: expected --pairs or --chrome-ball to find its direction")
    if not wants_light and ground is None:
        raise QcusdError("nothing to do (expected --light with --pairs/--chrome-ball, or --ground)")
    if pairs_given and len(pairs) < 2:
        raise QcusdError(f"--pairs: {len(pairs)} pair(s) (expected at least 2 occluder:shadow pairs)")
    if chrome_ball is not None and ball_circle is None:
        raise QcusdError("--chrome-ball: expected --ball-circle cx,cy,r as well")
    if crop_origin is not None and chrome_ball is None:
        raise QcusdError("--crop-origin: only with --chrome-ball")

    if penumbra is not None and not pairs_given:
        raise QcusdError("--penumbra: only with --pairs (the occluder distance comes from them)")
    if (add_to is not None or shadow_mask is not None) and not wants_light:
        raise QcusdError("--add-to/--shadow-mask: only with a light found by --pairs or --chrome-ball")
    shot = _read(shot_path)
    camera = shot.camera
    rot = camera.cam_to_world[:3, :3]
    report: dict = {"shot": shot_path}
    stage = open_stage(shot_path)
    if True:  # every check happens before anything is written
        if pairs_given:
            path = light_prim(stage, light)
            existing = qc.LightAPI(stage.GetPrimAtPath(path)) if stage.GetPrimAtPath(path) else None
            f = focal
            if f is None and existing:
                attr = existing.GetFocalAttr()
                if attr and attr.HasAuthoredValue():
                    f = float(attr.Get())
            if f is None and camera.projection == "perspective":
                f = float(camera.fx)
            if f is not None and not f > 0:
                raise QcusdError(f"--focal {f:g}: expected a focal length > 0 (pixels)")
            o = np.array([p[0] for p in pairs])
            s = np.array([p[1] for p in pairs])
            # the proxies' G-buffer, built once for the 3-D pairs and the penumbra
            surfaces = shot_surfaces(shot) if shot.proxies and hypothesis in (None, "3d") else None
            pts3d, why_not_3d = _pairs_3d(shot, surfaces, pairs) if hypothesis in (None, "3d") else (None, "not asked")
            if hypothesis == "3d" and pts3d is None:
                raise QcusdError(f"--hypothesis 3d: {why_not_3d} (expected both points of every pair on a proxy)")
            directions = {}
            try:
                fit = fit_directional_light(o, s, principal_point=(camera.cx, camera.cy), focal=f,
                                            hypothesis=None if hypothesis == "3d" else hypothesis)
                report["fit"] = fit.as_dict()
                directions["parallel"] = rot @ fit.parallel_direction
                if fit.converging_direction is not None:
                    directions["converging"] = rot @ fit.converging_direction
                d_world = rot @ fit.direction
            except QcusdError as exc:
                if pts3d is None:
                    raise
                report["fit"] = {"error": str(exc)}
            if pts3d is not None:
                fit3 = light_from_3d_pairs(*pts3d)
                report["fit_3d"] = fit3.as_dict()
                directions["3d"] = fit3.direction
                d_world = fit3.direction
                report["hypothesis"] = "3d"
            else:
                report["hypothesis"] = fit.hypothesis
                report["why_not_3d"] = why_not_3d
                if (fit.residual_converging is not None and hypothesis is None
                        and abs(fit.residual_parallel - fit.residual_converging) <= CLICK_NOISE_PX
                        and fit.hypotheses_angle_deg > AMBIGUOUS_DEG):
                    report["ambiguous"] = (f"the parallel and converging fits explain the clicks equally well "
                                           f"(residuals {fit.residual_parallel:.2f} and {fit.residual_converging:.2f}"
                                           f" px) but are {fit.hypotheses_angle_deg:.0f}° apart: add pairs spread "
                                           "across the frame, click occluders on a proxy (3-D), or force "
                                           "--hypothesis")
            report["direction_world"] = [float(v) for v in d_world / np.linalg.norm(d_world)]
            n_ground, ground_from = _ground(stage, shot, ground)
            report["orientation"] = {"ground_normal": [float(v) for v in n_ground], "from": ground_from,
                                     **_orientations(directions, n_ground, camera)}
            flat = np.concatenate([np.stack([o, s], 1).reshape(-1, 2)])
            report.update(author_distant_light(stage, light, d_world, correspondences=flat,
                                               focal=focal))
            if penumbra is not None:
                report["penumbra"] = _penumbra(shot, surfaces, penumbra, d_world, pts3d, pairs, blur_px)
                set_light_angle(stage, report["light"], report["penumbra"]["angle_deg"])
        elif chrome_ball is not None:
            img = read_image(chrome_ball, channels=3)
            origin = crop_origin
            if origin is None and img.shape[:2] == (camera.height, camera.width):
                origin = (0.0, 0.0)  # the plate itself (or a same-size frame of it)
            elif origin == "none":  # a ball photographed head-on, whatever the image's size
                origin = None
            pinhole = None
            if origin is not None and camera.projection == "perspective":
                pinhole = Pinhole(camera.fx, camera.fy, camera.cx, camera.cy)
            cb = light_from_chrome_ball(img, tuple(ball_circle), camera=pinhole,
                                        origin=origin if origin is not None else (0.0, 0.0))
            d_world = rot @ cb.direction
            report["chrome_ball"] = {"image": chrome_ball, "projection": cb.projection,
                                     "crop_origin": None if origin is None else [float(v) for v in origin],
                                     "highlight": list(cb.highlight),
                                     "normal_camera": [float(v) for v in cb.normal],
                                     "direction_camera": [float(v) for v in cb.direction]}
            report["direction_world"] = [float(v) for v in d_world / np.linalg.norm(d_world)]
            report.update(author_distant_light(stage, light, d_world))
        if ground is not None:
            n, how = _ground_normal(stage, ground, camera)
            report["ground"] = {"prim": ground, "normal_world": [float(v) for v in n], "from": how}
            report["ground"].update(author_ground_normal(stage, n, dome))
    if add_to is not None:
        report["added_to"] = add_light_to_model(stage, add_to, report["light"], shadow_mask)
    if dry_run:
        report["written"] = False
        return report
    if add_to is not None:
        report["resampled"] = save_and_resample(stage, shot_path, add_to)
    else:
        save_stage(stage, shot_path)
    report["written"] = True
    return report


def format_report(r: dict) -> list[str]:
    lines = []
    orient = r.get("orientation", {})

    def over_ground(name):
        o = orient.get(name)
        return f", elevation {o['elevation_deg']:.1f}°, azimuth {o['azimuth_deg']:+.1f}°" if o else ""

    if "fit_3d" in r:
        f3 = r["fit_3d"]
        lines.append(f"hypothesis: 3d (both points of every pair on the proxies)")
        lines.append(f"  3d:         n_L(world) = {_v(f3['direction_world'])}, residual {f3['rms_deg']:.2f}° RMS "
                     f"(pairs {', '.join(f'{d:.2f}' for d in f3['deviations_deg'])}°){over_ground('3d')}")
    if "fit" in r and "error" in r["fit"]:
        lines.append(f"  image lines: {r['fit']['error']}")
    elif "fit" in r:
        f = r["fit"]
        vp = f["vanishing_point"]
        if "fit_3d" not in r:
            why = f" ({r['why_not_3d']}: not 3d)" if r.get("why_not_3d") else ""
            lines.append(f"hypothesis: {f['hypothesis']} (by residual; line spread {f['spread_deg']:.2f}°){why}")
        lines.append(f"  parallel:   n_L(camera) = {_v(f['parallel_direction'])}, residual "
                     f"{f['residual_parallel_px']:.3f} px{over_ground('parallel')}")
        if f["converging_direction"] is not None:
            lines.append(f"  converging: n_L(camera) = {_v(f['converging_direction'])}, vanishing point "
                         f"({vp[0]:.1f}, {vp[1]:.1f}), f = {f['focal']:.1f} px, residual "
                         f"{f['residual_converging_px']:.3f} px{over_ground('converging')}")
            lines.append(f"  angle between the hypotheses: {f['hypotheses_angle_deg']:.2f}°")
    if "chrome_ball" in r:
        c = r["chrome_ball"]
        lines.append(f"chrome ball ({c['projection']} view): highlight ({c['highlight'][0]:.2f}, "
                     f"{c['highlight'][1]:.2f}), normal "
                     f"{_v(c['normal_camera'])}, n_L(camera) = {_v(c['direction_camera'])}")
    if "direction_world" in r:
        lines.append(f"<{r['light']}> (qc:light:index {r['index']}, {'new' if r['created'] else 'replaced'}): "
                     f"direction (world) {_v(r['direction_world'])}")
    if "ambiguous" in r:
        lines.append(f"  warning: {r['ambiguous']}")
    if orient:
        lines.append(f"  (elevation over the ground from {orient['from']}; azimuth 0° = ahead of the camera, "
                     "+90° = from its right)")
    if "penumbra" in r:
        p = r["penumbra"]
        lines.append(f"penumbra: 10-90 % width {p['width_10_90_px']:.2f} px, occluder {p['occluder_to_shadow']:.4g} "
                     f"from its shadow (pair {p['pair']}): angle {p['angle_deg']:.2f}° written to <{r['light']}>")
    if "added_to" in r:
        a = r["added_to"]
        lines.append(f"<{a['model']}> qc:lights = {', '.join(a['lights'])}")
        if "resampled" in r:
            rs = r["resampled"]
            lines.append(f"  {rs['combinations']} combinations sampled again from the shadow masks"
                         + ("".join(f"; {n}" for n in rs["notes"])))
    if "ground" in r:
        g = r["ground"]
        lines.append(f"<{g['dome']}> qc:light:groundNormal = {_v(g['normal_world'])} ({g['from']} of <{g['prim']}>)")
    lines.append(f"{r['shot']}: {'written' if r.get('written') else 'not written (--dry-run)'}")
    return lines


def _v(v) -> str:
    return "(" + ", ".join(f"{x:.4f}" for x in v) + ")"


__all__ = ["angle_between", "format_report", "run_lights"]
