"""``qcusd lights``: everything between the command line and the USD edit (testable in-process)."""

from __future__ import annotations

import numpy as np

from qcusd.exceptions import QcusdError

from .chrome_ball import Pinhole, light_from_chrome_ball
from .correspondences import angle_between, fit_directional_light
from .hemisphere import ground_normal_from_points, plane_normal


def _shot_camera(path):
    from qcusd.shot import read_shot

    shot = read_shot(path)
    if shot.camera is None:
        raise QcusdError(f"{path}: no readable QcPlate (expected one with qc:file, for the plate camera)")
    return shot.camera


def _ground_normal(stage, prim_path: str, camera) -> tuple[np.ndarray, str]:
    from pxr import Usd, UsdGeom

    from qcusd.usdgeom import matrix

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


def run_lights(shot_path, *, light=None, pairs=(), focal=None, hypothesis=None, parallel_tolerance=2.0,
               chrome_ball=None, ball_circle=None, crop_origin=None, ground=None, dome=None, dry_run=False,
               pairs_given=False) -> dict:
    """Fit, author and save; returns the report (directions in camera and world space)."""
    from qcusd import schema as qc
    from qcusd.imageio import read_image

    from .authoring import (
        author_distant_light,
        author_ground_normal,
        light_prim,
        open_stage,
        save_stage,
    )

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

    camera = _shot_camera(shot_path)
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
            fit = fit_directional_light(o, s, principal_point=(camera.cx, camera.cy), focal=f,
                                        parallel_tolerance_deg=parallel_tolerance, hypothesis=hypothesis)
            d_world = rot @ fit.direction
            report["fit"] = fit.as_dict()
            report["direction_world"] = [float(v) for v in d_world / np.linalg.norm(d_world)]
            flat = np.concatenate([np.stack([o, s], 1).reshape(-1, 2)])
            report.update(author_distant_light(stage, light, d_world, correspondences=flat,
                                               focal=focal))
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
    if dry_run:
        report["written"] = False
        return report
    save_stage(stage, shot_path)
    report["written"] = True
    return report


def format_report(r: dict) -> list[str]:
    lines = []
    if "fit" in r:
        f = r["fit"]
        vp = f["vanishing_point"]
        lines.append(f"hypothesis: {f['hypothesis']} (line spread {f['spread_deg']:.2f}°, tolerance decides)")
        lines.append(f"  parallel:   n_L(camera) = {_v(f['parallel_direction'])}, residual "
                     f"{f['residual_parallel_px']:.3f} px")
        if f["converging_direction"] is not None:
            lines.append(f"  converging: n_L(camera) = {_v(f['converging_direction'])}, vanishing point "
                         f"({vp[0]:.1f}, {vp[1]:.1f}), f = {f['focal']:.1f} px, residual "
                         f"{f['residual_converging_px']:.3f} px")
            lines.append(f"  angle between the hypotheses: {f['hypotheses_angle_deg']:.2f}°")
    if "chrome_ball" in r:
        c = r["chrome_ball"]
        lines.append(f"chrome ball ({c['projection']} view): highlight ({c['highlight'][0]:.2f}, "
                     f"{c['highlight'][1]:.2f}), normal "
                     f"{_v(c['normal_camera'])}, n_L(camera) = {_v(c['direction_camera'])}")
    if "direction_world" in r:
        lines.append(f"<{r['light']}> (qc:light:index {r['index']}, {'new' if r['created'] else 'replaced'}): "
                     f"direction (world) {_v(r['direction_world'])}")
    if "ground" in r:
        g = r["ground"]
        lines.append(f"<{g['dome']}> qc:light:groundNormal = {_v(g['normal_world'])} ({g['from']} of <{g['prim']}>)")
    lines.append(f"{r['shot']}: {'written' if r.get('written') else 'not written (--dry-run)'}")
    return lines


def _v(v) -> str:
    return "(" + ", ".join(f"{x:.4f}" for x in v) + ")"


__all__ = ["angle_between", "format_report", "run_lights"]
