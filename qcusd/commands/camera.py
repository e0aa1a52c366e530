"""``qcusd camera SHOT (--fx F [--fy F] --cx X --cy Y | --intrinsics FILE)``: the plate camera from
pinhole intrinsics (qcusd.authoring.camera). FILE is OpenCV/ROS YAML or JSON, COLMAP
``cameras.txt`` or a flat fx/fy/cx/cy file (qcusd.authoring.intrinsics). Rewrites SHOT atomically
(``--dry-run``: only prints)."""

from __future__ import annotations

from qcusd.exceptions import AuthoringError

from .edits import finish


def register(sub) -> None:
    p = sub.add_parser("camera", help="write the plate camera from intrinsics (fx, fy, cx, cy or a calibration file)")
    p.add_argument("shot", help="the shot's USD file (rewritten in place)")
    p.add_argument("--intrinsics", default=None, metavar="FILE",
                   help="OpenCV/ROS YAML or JSON, COLMAP cameras.txt, or a flat fx/fy/cx/cy YAML/JSON")
    p.add_argument("--fx", type=float, default=None, help="focal length along x (pixels)")
    p.add_argument("--fy", type=float, default=None, help="focal length along y (pixels; default fx)")
    p.add_argument("--cx", type=float, default=None, help="principal point x (pixels)")
    p.add_argument("--cy", type=float, default=None, help="principal point y (pixels)")
    p.add_argument("--pixel-centres", choices=("half", "integer"), default=None,
                   help="where the source puts pixel centres: 'half' (+0.5, qcusd and COLMAP) or 'integer' (0, "
                        "OpenCV and ROS); default: the file kind's convention, 'half' on the command line")
    p.add_argument("--camera", default=None, metavar="PRIM",
                   help="camera prim (default: the plate's qc:camera target, else /<defaultPrim>/Camera)")
    p.add_argument("--aperture", type=float, default=None, metavar="MM",
                   help="horizontal film-back width in mm (default 20.955, USD's)")
    p.add_argument("--dry-run", action="store_true", help="print, write nothing")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=run)


def intrinsics_from_args(args):
    from qcusd.authoring.intrinsics import Intrinsics, read_intrinsics, shift_centres

    given = [n for n in ("fx", "fy", "cx", "cy") if getattr(args, n) is not None]
    if args.intrinsics and given:
        raise AuthoringError(f"--intrinsics with --{', --'.join(given)}: give one or the other")
    if args.intrinsics:
        return read_intrinsics(args.intrinsics, pixel_centres=args.pixel_centres)
    missing = [n for n in ("fx", "cx", "cy") if getattr(args, n) is None]
    if missing:
        raise AuthoringError(f"--{', --'.join(missing)}: missing (expected --fx, --cx, --cy [--fy], or --intrinsics FILE)")
    cx, cy = shift_centres(args.cx, args.cy, args.pixel_centres or "half")
    return Intrinsics(args.fx, args.fy if args.fy is not None else args.fx, cx, cy)


def run(args) -> int:
    from qcusd.authoring.camera import DEFAULT_APERTURE, author_camera, format_report
    from qcusd.lights.authoring import open_stage
    from qcusd.shot import read_shot

    intr = intrinsics_from_args(args)
    shot = read_shot(args.shot)
    if shot.plate is None:
        raise AuthoringError(f"{args.shot}: no readable QcPlate (expected one with qc:file: its size fixes the camera's)")
    stage = open_stage(args.shot)
    report = author_camera(stage, args.shot, intr, camera=args.camera,
                           aperture=DEFAULT_APERTURE if args.aperture is None else args.aperture,
                           plate_size=(shot.plate.width, shot.plate.height))
    return finish(stage, args.shot, report, args, format_report)
