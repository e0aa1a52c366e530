"""``qcusd place SHOT OBJECT --at X,Y [--on PROXY] [--scale S] [--yaw DEG]``: stand the CG object
on the proxy surface seen at plate pixel (X, Y) (qcusd.authoring.placement). ``--reference
ASSET`` adds OBJECT first, referencing ASSET. Rewrites SHOT atomically (``--dry-run``: only
prints)."""

from __future__ import annotations

import math

from qcusd.exceptions import AuthoringError

from .edits import finish, xy


def register(sub) -> None:
    p = sub.add_parser("place", help="stand a CG object on a proxy surface at a plate pixel")
    p.add_argument("shot", help="the shot's USD file (rewritten in place)")
    p.add_argument("object", help="the CG object's prim path")
    p.add_argument("--at", required=True, metavar="X,Y", help="plate pixel where the object stands")
    p.add_argument("--on", default=None, metavar="PROXY", help="the proxy to stand on (default: the one seen there)")
    p.add_argument("--scale", type=float, default=None, help="uniform scale (default: the object's current one)")
    p.add_argument("--yaw", type=float, default=0.0, metavar="DEG",
                   help="turn about the surface normal (0: the object's X axis along the camera's right)")
    p.add_argument("--anchor", choices=("bottom", "origin"), default="bottom",
                   help="what stands on the surface: the bounding box's bottom centre (default) or the origin")
    p.add_argument("--reference", default=None, metavar="ASSET", help="add OBJECT as a reference to this USD asset")
    p.add_argument("--dry-run", action="store_true", help="print, write nothing")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=run)


def run(args) -> int:
    from qcusd.authoring.placement import (anchor_point, current_scale, local_bound, object_prim,
                                           object_to_world, placement_report, set_world_transform, up_index)
    from qcusd.authoring.surfaces import shot_surfaces, surface_at
    from qcusd.lights.authoring import open_stage
    from qcusd.shot import read_shot

    x, y = xy(args.at, "--at")
    if args.scale is not None and not (math.isfinite(args.scale) and args.scale > 0):
        raise AuthoringError(f"--scale {args.scale}: expected a scale > 0")
    if not math.isfinite(args.yaw):
        raise AuthoringError(f"--yaw {args.yaw}: expected a finite angle in degrees")
    shot = read_shot(args.shot)
    surfaces = shot_surfaces(shot, only=[args.on] if args.on else None)
    hit = surface_at(surfaces, x, y)
    stage = open_stage(args.shot)
    prim = object_prim(stage, args.object, args.reference)
    up = up_index(stage)
    lo, hi = local_bound(prim)
    scale = args.scale if args.scale is not None else current_scale(prim)
    to_world = object_to_world(hit, shot.camera.cam_to_world[:3, 0], up=up,
                               anchor=anchor_point(lo, hi, up, args.anchor), scale=scale, yaw_deg=args.yaw)
    set_world_transform(prim, to_world)
    report = {"shot": args.shot, "at": [x, y], "scale": scale, "yaw_deg": args.yaw, "anchor": args.anchor}
    report.update(placement_report(prim, hit, to_world))
    return finish(stage, args.shot, report, args, _lines)


def _lines(report: dict):
    x, y = report["at"]
    yield f"{report['object']} stands on {report['on']} at pixel {x:g},{y:g}"
    yield (f"  point {', '.join(f'{v:.4f}' for v in report['point'])}  normal "
           f"{', '.join(f'{v:+.4f}' for v in report['normal'])} (local plane RMS {report['surface_rms']:.3g})")
    yield (f"  scale {report['scale']:.4g}, yaw {report['yaw_deg']:g} deg; lowest corner "
           f"{report['lowest_corner_height']:+.3g}, top {report['top_height']:.4g} units above the surface")
