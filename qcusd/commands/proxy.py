"""``qcusd proxy plane SHOT --name NAME [--region X0,Y0,X1,Y1 | --points X,Y X,Y X,Y]``: a plane proxy
fitted to the shot's depth map (robust RANSAC + Tukey IRLS), or through three clicked pixels
(qcusd.authoring.plane_proxy). Rewrites SHOT atomically (``--dry-run``: only prints)."""

from __future__ import annotations

from qcusd.exceptions import AuthoringError

from .edits import finish, ints, xy


def register(sub) -> None:
    p = sub.add_parser("proxy", help="author proxies from the shot's 3-D (proxy plane: fit a plane to the depth)")
    kinds = p.add_subparsers(dest="proxy_kind", required=True, metavar="KIND")
    q = kinds.add_parser("plane", help="a plane fitted to the depth map (a region, or three clicked pixels)")
    q.add_argument("shot", help="the shot's USD file (rewritten in place)")
    q.add_argument("--name", required=True, help="the plane prim: a name (under /<defaultPrim>/Proxies) or a path")
    q.add_argument("--region", default=None, metavar="X0,Y0,X1,Y1",
                   help="pixel rectangle whose depth points are fitted (x1, y1 exclusive; default: the whole plate)")
    q.add_argument("--points", nargs=3, default=None, metavar="X,Y", help="three pixels the plane passes through")
    q.add_argument("--from", dest="source", nargs="+", default=None, metavar="PROXY",
                   help="proxies whose points are used (default: the shot's QcMock3D depth maps)")
    q.add_argument("--threshold", type=float, default=None,
                   help="RANSAC inlier distance in world units (default: 1 cm by metersPerUnit)")
    q.add_argument("--seed", type=int, default=0, help="RANSAC seed (default 0; the fit is deterministic)")
    q.add_argument("--size", type=float, default=None,
                   help="the plane's side in world units (default: four times the fitted points' radius)")
    q.add_argument("--mask", default=None, metavar="FILE", help="qc:mask of the proxy (an asset path, as written)")
    q.add_argument("--layer", type=int, default=None, help="qc:proxy:layer (the higher layer wins where masks overlap)")
    q.add_argument("--shadow-model", default=None, metavar="PRIM", help="qc:proxy:shadowModel target")
    q.add_argument("--dry-run", action="store_true", help="print, write nothing")
    q.add_argument("--json", action="store_true", help="print JSON")
    q.set_defaults(func=run)


def run(args) -> int:
    from pxr import UsdGeom

    from qcusd.authoring.plane_fit import fit_plane, plane_through
    from qcusd.authoring.plane_proxy import author_plane_proxy, plane_report, plane_size
    from qcusd.authoring.surfaces import points_at_pixels, region_points, shot_surfaces
    from qcusd.lights.authoring import open_stage
    from qcusd.shot import read_shot

    if args.region and args.points:
        raise AuthoringError("--region with --points: give one or the other")
    region = ints(args.region, 4, "--region") if args.region else None
    clicks = [xy(t, "--points") for t in args.points] if args.points else None
    shot = read_shot(args.shot)
    source = args.source or [p.path for p in shot.proxies if p.kind == "depth"]
    if not source:
        raise AuthoringError(f"{args.shot}: no QcMock3D depth map (expected one, or --from PROXY with measured "
                             "geometry, to fit a plane to)")
    surfaces = shot_surfaces(shot, only=source, unmasked=True)
    stage = open_stage(args.shot)
    mpu = UsdGeom.GetStageMetersPerUnit(stage)
    cam = shot.camera
    toward = cam.position if cam.projection == "perspective" else cam.position - 1e9 * cam.forward
    if clicks:
        points = points_at_pixels(surfaces, clicks)
        fit = plane_through(points, toward=toward)
    else:
        points = region_points(surfaces, region)
        threshold = args.threshold if args.threshold is not None else 0.01 / mpu
        fit = fit_plane(points, threshold=threshold, seed=args.seed, toward=toward)
    size = args.size if args.size is not None else plane_size(fit, points)
    report = {"shot": args.shot, "from": source, "region": list(region) if region else None,
              "points_clicked": clicks, "fit": plane_report(fit, cam, mpu)}
    report.update(author_plane_proxy(stage, args.name, fit, cam.cam_to_world[:3, 0], size=size, mask=args.mask,
                                     layer=args.layer, shadow_model=args.shadow_model))
    return finish(stage, args.shot, report, args, lambda r: _lines(r, source, clicks))


def _lines(report: dict, source, clicks):
    f = report["fit"]
    yield (f"plane {report['prim']} ({report['size']:.4g} units square) from {f['points']} points of "
           f"{', '.join(source)}")
    yield (f"  normal {', '.join(f'{v:+.4f}' for v in f['normal'])}  through "
           f"{', '.join(f'{v:.4f}' for v in f['centroid'])}")
    if not clicks:
        yield (f"  inliers {f['inlier_fraction']:.1%} within {f['threshold_mm']:.3g} mm; RMS {f['rms_mm']:.3g} mm "
               f"(all points), {f['inlier_rms_mm']:.3g} mm (within 3 sigma = {3 * f['sigma_mm']:.3g} mm)")
    yield f"  camera {f['camera_height']:.4g} units above it, looking {f['camera_tilt_deg']:.1f} deg down onto it"
