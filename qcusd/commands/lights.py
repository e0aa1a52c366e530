"""``qcusd lights SHOT``: lights from the photograph into the shot (Ch. 8, 11.3).

* ``--light NAME --pairs x0,y0:x1,y1 …`` — a DistantLight from occluder:shadow pixel pairs;
* ``--light NAME --chrome-ball IMAGE --ball-circle cx,cy,r`` — a DistantLight from a chrome
  ball's highlight;
* ``--ground PRIM`` — the hemispherical light's ground normal (qc:light:groundNormal on the
  DomeLight) from a proxy's plane.

Prints the fit (``--json``: as JSON) and rewrites SHOT atomically (``--dry-run``: only prints).
"""

from __future__ import annotations

import json
import math
import sys

from qcusd.exceptions import QcusdError


def _pair(text: str, what: str = "--pairs"):
    try:
        a, b = text.split(":")
        o = [float(v) for v in a.split(",")]
        s = [float(v) for v in b.split(",")]
        if len(o) != 2 or len(s) != 2:
            raise ValueError
    except ValueError:
        raise QcusdError(f"{what} {text!r}: expected x0,y0:x1,y1" + (" (occluder pixel : its shadow pixel)"
                                                                   if what == "--pairs" else "")) from None
    return o, s


def _floats(text: str, n: int, what: str):
    try:
        v = [float(x) for x in text.split(",")]
        if len(v) != n or not all(math.isfinite(x) for x in v):
            raise ValueError
    except ValueError:
        raise QcusdError(f"{what} {text!r}: expected {n} comma-separated finite numbers") from None
    return v


def _crop_origin(text: str | None):
    """None: decide from the image's size; "none": orthographic; else the crop's x,y."""
    if text is None:
        return None
    if text.strip().lower() == "none":
        return "none"
    return _floats(text, 2, "--crop-origin")


def register(sub) -> None:
    p = sub.add_parser("lights", help="reconstruct lights from the plate (shadow correspondences, chrome "
                                      "ball, ground plane) into the shot")
    p.add_argument("shot", help="the shot's USD file (rewritten in place)")
    p.add_argument("--light", default=None, help="DistantLight name or prim path to author/replace")
    p.add_argument("--pairs", nargs="+", default=None, metavar="X0,Y0:X1,Y1",
                   help="occluder pixel : its shadow pixel (≥ 2 pairs)")
    p.add_argument("--focal", type=float, default=None,
                   help="focal length in pixels for the vanishing point (default: qc:light:focal, "
                        "else the plate camera's)")
    p.add_argument("--hypothesis", choices=("3d", "parallel", "converging"), default=None,
                   help="force a hypothesis (default: 3d when both points of every pair lie on the shot's "
                        "proxies, else parallel or converging, whichever fits the pixels better by residual)")
    p.add_argument("--penumbra", default=None, metavar="X0,Y0:X1,Y1",
                   help="a segment across a shadow edge of this light: its softness (DistantLight angle) from the "
                        "penumbra's width (needs the pairs in 3-D)")
    p.add_argument("--blur-px", type=float, default=0.0,
                   help="the plate's own blur: 10-90%% width in px of a sharp edge, removed from the penumbra's")
    p.add_argument("--add-to", default=None, metavar="MODEL",
                   help="add the light to this QcShadowModel's qc:lights and sample its 2^n colours again "
                        "(automatically, from the lights' shadow masks)")
    p.add_argument("--shadow-mask", default=None, metavar="FILE",
                   help="the light's qc:light:shadowMask (as written, relative to the shot; 1 = lit), e.g. "
                        "from 'qcusd shadows'")
    p.add_argument("--chrome-ball", default=None, metavar="IMAGE", help="a chrome-ball crop")
    p.add_argument("--ball-circle", default=None, metavar="CX,CY,R", help="the ball's circle in the crop (pixels)")
    p.add_argument("--crop-origin", default=None, metavar="X,Y",
                   help="where the crop's top-left pixel sits in the plate: the ball is then seen through the "
                        "plate camera's perspective (automatic, 0,0, when IMAGE is the plate's size; 'none' or "
                        "without either: the view is taken as orthographic, a ball photographed head-on)")
    p.add_argument("--ground", default=None, metavar="PRIM", help="a plane/mesh proxy giving the ground normal")
    p.add_argument("--dome", default=None, help="DomeLight name for --ground (default: the shot's, else 'Sky')")
    p.add_argument("--dry-run", action="store_true", help="print the result, write nothing")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=run)


def run(args) -> int:
    from qcusd.lights import reconstruct

    report = reconstruct.run_lights(args.shot, light=args.light, pairs=[_pair(t) for t in args.pairs or []],
                                    focal=args.focal, hypothesis=args.hypothesis,
                                    chrome_ball=args.chrome_ball, penumbra=_pair(args.penumbra, "--penumbra")
                                    if args.penumbra else None, blur_px=args.blur_px, add_to=args.add_to,
                                    shadow_mask=args.shadow_mask,
                                    ball_circle=(_floats(args.ball_circle, 3, "--ball-circle")
                                                 if args.ball_circle else None),
                                    crop_origin=_crop_origin(args.crop_origin),
                                    ground=args.ground, dome=args.dome, dry_run=args.dry_run,
                                    pairs_given=args.pairs is not None)
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        for line in reconstruct.format_report(report):
            print(line)
    sys.stdout.flush()
    return 0
